add_subdirectory(report)

# The default verification boxes, built in (`bumpless verify` without --box).
set(BUMPLESS_BOXES_FILE "${PROJECT_SOURCE_DIR}/data/verification/boxes.toml")
set_property(DIRECTORY APPEND PROPERTY CMAKE_CONFIGURE_DEPENDS "${BUMPLESS_BOXES_FILE}")
file(READ "${BUMPLESS_BOXES_FILE}" BUMPLESS_DEFAULT_BOXES)
configure_file(src/default_boxes.cc.in "${CMAKE_CURRENT_BINARY_DIR}/default_boxes.cc" @ONLY)

# bumpless_app: everything the `bumpless` program does except main(): configuration files
# (TOML), units, atomic file output (CSV, JSON), the command-line interface. Tests link it as
# bumpless::app; the executable is main.cc alone.
add_library(bumpless_app STATIC
  src/units.cc
  src/config.cc
  src/atomic_file.cc
  src/csv.cc
  src/run_summary.cc
  src/simulate_command.cc
  src/verification_boxes.cc
  src/verify_command.cc
  ${CMAKE_CURRENT_BINARY_DIR}/default_boxes.cc
  src/cli.cc
)
add_library(bumpless::app ALIAS bumpless_app)
target_include_directories(bumpless_app PUBLIC
  $<BUILD_INTERFACE:${CMAKE_CURRENT_SOURCE_DIR}/include>)
target_link_libraries(bumpless_app
  PUBLIC bumpless::core bumpless::optim bumpless::report
  PRIVATE CLI11::CLI11 fmt::fmt tomlplusplus::tomlplusplus nlohmann_json::nlohmann_json
          bumpless_warnings)
target_compile_definitions(bumpless_app PRIVATE BUMPLESS_VERSION="${PROJECT_VERSION}")

add_executable(bumpless src/main.cc)
target_link_libraries(bumpless PRIVATE bumpless::app bumpless::core bumpless_warnings)
