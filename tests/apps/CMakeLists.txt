# Shared helpers of the report and file tests (a sample report, scratch directories).
add_library(bumpless_report_test_util STATIC report_test_util.cc)
target_link_libraries(bumpless_report_test_util PUBLIC bumpless::report PRIVATE bumpless_warnings)

# Unit tests of the apps library (configuration, units, CSV, summaries, the simulate command).
bumpless_add_test(apps_test
  SOURCES config_test.cc units_test.cc csv_test.cc run_summary_test.cc simulate_command_test.cc
          atomic_file_test.cc verify_command_test.cc
  LIBRARIES bumpless::app bumpless_report_test_util nlohmann_json::nlohmann_json)

# Command-line tests run the real `bumpless` executable.
bumpless_add_test(cli_test
  SOURCES cli_test.cc
  LIBRARIES bumpless::app)
add_dependencies(cli_test bumpless)
target_compile_definitions(cli_test PRIVATE
  BUMPLESS_EXECUTABLE="$<TARGET_FILE:bumpless>")

# Report kit: charts, HTML (xmllint from libxml2-utils is run by the tests).
bumpless_add_test(report_test
  SOURCES report_test.cc
  LIBRARIES bumpless::report bumpless_report_test_util)
# Headless Chromium renders the sample report (~5 s): labelled slow.
find_package(ZLIB REQUIRED)
bumpless_add_test(report_browser_test
  SOURCES report_browser_test.cc
  LIBRARIES bumpless::app bumpless_report_test_util ZLIB::ZLIB
  LABELS slow)
