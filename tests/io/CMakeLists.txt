# The log readers of bumpless_io: every class of bad log with its exact message, unit
# conversion, column mappings, MAT files (written through matio); the MTS raw DAQ export read
# with its column mapping and identified.
bumpless_add_test(io_test
  SOURCES log_reader_test.cc mts_test.cc
  LIBRARIES bumpless::io bumpless::identification PkgConfig::MATIO fmt::fmt)

# The scenario reader and writer of bumpless_io (includes, units, field locations, the
# [commission] table, the round trip): linked with bumpless::io alone, no CLI11 or OpenSSL
# (the scratch-directory helpers are tests/apps/test_files.h, header only).
bumpless_add_test(io_config_test
  SOURCES config_test.cc
  LIBRARIES bumpless::io)
target_include_directories(io_config_test PRIVATE ${PROJECT_SOURCE_DIR}/tests/apps)

# libmatio loaded at the first MAT read (issue 15, start-up): linked with bumpless::io and not
# matio, as the `bumpless` program is; checks /proc/self/maps before and after a read.
bumpless_add_test(io_mat_loading_test
  SOURCES mat_loading_test.cc
  LIBRARIES bumpless::io)
