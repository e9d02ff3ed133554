# Command-line tests run the real `bumpless` executable.

# Report kit: charts, HTML, atomic writer (xmllint from libxml2-utils is run by the tests).
add_library(bumpless_report_test_util STATIC report_test_util.cc)
target_link_libraries(bumpless_report_test_util PUBLIC bumpless::report PRIVATE bumpless_warnings)
bumpless_add_test(report_test
  SOURCES report_test.cc atomic_file_test.cc
  LIBRARIES bumpless::report bumpless_report_test_util)
# Headless Chromium renders the sample report (~5 s): labelled slow.
find_package(ZLIB REQUIRED)
bumpless_add_test(report_browser_test
  SOURCES report_browser_test.cc
  LIBRARIES bumpless::report bumpless_report_test_util ZLIB::ZLIB
  LABELS slow)
