# The log readers of bumpless_io: every class of bad log with its exact message, unit
# conversion, column mappings, MAT files (written through matio); the MTS raw DAQ export read
# with its column mapping and identified.
bumpless_add_test(io_test
  SOURCES log_reader_test.cc mts_test.cc
  LIBRARIES bumpless::io bumpless::identification PkgConfig::MATIO fmt::fmt)
