# Unit tests of the apps library (configuration, units, CSV, summaries, the simulate command).
bumpless_add_test(apps_test
  SOURCES config_test.cc units_test.cc csv_test.cc run_summary_test.cc simulate_command_test.cc
  LIBRARIES bumpless::app nlohmann_json::nlohmann_json)

# Command-line tests run the real `bumpless` executable.
bumpless_add_test(cli_test
  SOURCES cli_test.cc
  LIBRARIES bumpless::app)
add_dependencies(cli_test bumpless)
target_compile_definitions(cli_test PRIVATE
  BUMPLESS_EXECUTABLE="$<TARGET_FILE:bumpless>")
