# bumpless_io: the file boundary (issue 12). A C++ (or future Python) user reads and writes the
# project's files by linking bumpless::io alone, without the CLI (CLI11) or the report's hashing
# (OpenSSL):
#   log readers      CSV / delimited text, raw DAQ exports, MATLAB MAT (matio, loaded at the
#                    first MAT read) into identification's Log (log_reader.h); a raw log's
#                    mapping given as text, the flags of identify and commission and the
#                    Python keywords (log_mapping.h, setting_text.h);
#   scenario files   the TOML reader with includes, units and field locations, the writer that
#                    reads back bit for bit, the [commission] table (config.h; toml++);
#   grid files       `tune --grid` (grid.h);
#   box files        `verify --box`: the verification boxes, derived for a scenario
#                    (verification_boxes.h);
#   CSV text         of a time series (csv.h; apps/ writes it atomically).
# Depends on core, identification, optim (the grid's ScenarioGrid, the boxes' ResidualBox) and
# commissioning (the [commission] table's CommissionSettings). toml++ stays private:
# src/toml_values.h is not installed.
bumpless_add_module(bumpless_io io
  SOURCES
    src/text_log.cc
    src/log_mapping.cc
    src/setting_text.cc
    src/mat_log.cc
    src/matio_library.cc
    src/runtime_library.cc
    src/config.cc
    src/config_writer.cc
    src/toml_values.cc
    src/grid.cc
    src/verification_boxes.cc
    src/csv.cc
  PUBLIC bumpless::core bumpless::identification bumpless::optim bumpless::commissioning
  PRIVATE fmt::fmt tomlplusplus::tomlplusplus ${CMAKE_DL_LIBS})
# matio's headers only: the library is loaded at the first MAT read (src/matio_library.h), so a
# program linking bumpless_io maps libmatio, HDF5 and HDF5's curl and TLS libraries only when it
# reads a MAT file.
target_include_directories(bumpless_io PRIVATE
  $<TARGET_PROPERTY:PkgConfig::MATIO,INTERFACE_INCLUDE_DIRECTORIES>)
target_compile_definitions(bumpless_io PRIVATE
  BUMPLESS_MATIO_SONAME="${BUMPLESS_MATIO_SONAME}" BUMPLESS_MATIO_FILE="${BUMPLESS_MATIO_FILE}")
