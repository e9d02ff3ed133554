# bumpless_io: the file boundary (issue 12). Log readers (CSV / delimited text, raw DAQ exports,
# MATLAB MAT through matio) into identification's Log. Depends on core and identification.
add_library(bumpless_io
  src/text_log.cc
  src/mat_log.cc
)
add_library(bumpless::io ALIAS bumpless_io)
target_include_directories(bumpless_io PUBLIC
  $<BUILD_INTERFACE:${CMAKE_CURRENT_SOURCE_DIR}/include>)
target_link_libraries(bumpless_io
  PUBLIC bumpless::core bumpless::identification
  PRIVATE PkgConfig::MATIO fmt::fmt $<BUILD_INTERFACE:bumpless_warnings>)
bumpless_install_module(bumpless_io io)
