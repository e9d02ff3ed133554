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
  src/cli.cc
)
add_library(bumpless::app ALIAS bumpless_app)
target_include_directories(bumpless_app PUBLIC
  $<BUILD_INTERFACE:${CMAKE_CURRENT_SOURCE_DIR}/include>)
target_link_libraries(bumpless_app
  PUBLIC bumpless::core
  PRIVATE CLI11::CLI11 fmt::fmt tomlplusplus::tomlplusplus nlohmann_json::nlohmann_json
          bumpless_warnings)
target_compile_definitions(bumpless_app PRIVATE BUMPLESS_VERSION="${PROJECT_VERSION}")

# The simulate command calls core symbols that issue 2 is adding to core in parallel
# (DefaultScenario, Validate(const Scenario&), Simulate, ToString(SimulationStatus),
# ToString(Mode)). src/core_api.cc is the only file that names them; it is always compiled, and
# linked into the executable only when core defines them. Otherwise src/core_api_pending.cc is
# linked and `bumpless simulate` reports that the simulator is not in this build (exit 1).
# Remove this block (and core_api_pending.cc) once the simulator is merged.
set(_bumpless_core_has_simulator OFF)
file(GLOB _bumpless_core_sources "${PROJECT_SOURCE_DIR}/core/src/*.cc")
foreach(_source IN LISTS _bumpless_core_sources)
  file(STRINGS "${_source}" _hit REGEX "^SimulationResult Simulate\\(const Scenario")
  if(_hit)
    set(_bumpless_core_has_simulator ON)
  endif()
endforeach()
option(BUMPLESS_APP_SIMULATOR "Link the simulate command to core's simulator"
  ${_bumpless_core_has_simulator})
message(STATUS "bumpless: simulate command linked to core's simulator: ${BUMPLESS_APP_SIMULATOR}")

add_library(bumpless_app_core_api OBJECT src/core_api.cc)
target_link_libraries(bumpless_app_core_api PRIVATE bumpless_app bumpless_warnings)
add_library(bumpless_app_core_api_pending OBJECT src/core_api_pending.cc)
target_link_libraries(bumpless_app_core_api_pending PRIVATE bumpless_app bumpless_warnings)

add_executable(bumpless src/main.cc)
if(BUMPLESS_APP_SIMULATOR)
  target_sources(bumpless PRIVATE $<TARGET_OBJECTS:bumpless_app_core_api>)
else()
  target_sources(bumpless PRIVATE $<TARGET_OBJECTS:bumpless_app_core_api_pending>)
endif()
target_link_libraries(bumpless PRIVATE bumpless::app bumpless::core bumpless_warnings)

# Reports (apps/report/) are added here by their own CMakeLists.txt:
# add_subdirectory(report)
