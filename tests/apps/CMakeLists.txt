# Shared helpers of the report and file tests (a sample report, scratch directories).
find_package(ZLIB REQUIRED)
add_library(bumpless_report_test_util STATIC report_test_util.cc)
target_link_libraries(bumpless_report_test_util PUBLIC bumpless::report
  PRIVATE ZLIB::ZLIB GTest::gtest bumpless_warnings)

# Unit tests of the apps library (CSV files, atomic output, summaries, the simulate command).
bumpless_add_test(apps_test
  SOURCES csv_test.cc run_summary_test.cc simulate_command_test.cc
          atomic_file_test.cc verify_command_test.cc commission_report_test.cc
  LIBRARIES bumpless::app bumpless_report_test_util nlohmann_json::nlohmann_json fmt::fmt)

# Every verdict of `verify --mutations` on the built-in boxes, pinned (issue 15; ~10 s of CPU
# after the speed-up, 40 s before): labelled slow.
bumpless_add_test(verify_verdicts_test
  SOURCES verify_verdicts_test.cc
  LIBRARIES bumpless::app nlohmann_json::nlohmann_json
  LABELS slow)

# `verify` on a friction box (issue 14): the friction verifier through the command (about 1 min
# of CPU): labelled slow.
bumpless_add_test(verify_friction_cli_test
  SOURCES verify_friction_cli_test.cc
  LIBRARIES bumpless::app nlohmann_json::nlohmann_json
  LABELS slow)

# Command-line tests run the real `bumpless` executable.
# identify_cli_test.cc identifies the shipped commissioning log (about 2 s of CPU), writes a MAT
# file through matio, and compares the log with tests/identification's C++ copy of its scenario.
# real_logs_cli_test.cc runs the real records of data/logs/mts and data/logs/faster (about 5 s
# of CPU; issue 16 acceptance). log_flags_cli_test.cc: each bad log flag of identify and
# commission, refused before any work.
bumpless_add_test(cli_test
  SOURCES cli_test.cc identify_cli_test.cc reliability_cli_test.cc real_logs_cli_test.cc
          log_flags_cli_test.cc
  LIBRARIES bumpless::app bumpless::identification bumpless::io nlohmann_json::nlohmann_json
            PkgConfig::MATIO fmt::fmt)
target_include_directories(cli_test PRIVATE ${PROJECT_SOURCE_DIR}/tests/identification)
add_dependencies(cli_test bumpless)
target_compile_definitions(cli_test PRIVATE
  BUMPLESS_EXECUTABLE="$<TARGET_FILE:bumpless>" BUMPLESS_READELF="${CMAKE_READELF}")
if(TARGET bumpless_mpi_transport)
  target_compile_definitions(cli_test PRIVATE
    BUMPLESS_MPI_TRANSPORT_FILE="$<TARGET_FILE:bumpless_mpi_transport>")
endif()

# Issue 16, long logs: peak RSS of `identify --method equation-error` (least squares and the two
# instruments) and of the shooting method on 1-hour 1 kHz logs (3.6 M samples, files of 190 to
# 400 MB written by the test; ~30 s to a few minutes each): labelled slow.
bumpless_add_test(long_log_cli_test
  SOURCES long_log_cli_test.cc
  LIBRARIES bumpless::app nlohmann_json::nlohmann_json
  LABELS slow)
if(TARGET long_log_cli_test)
  target_include_directories(long_log_cli_test PRIVATE ${PROJECT_SOURCE_DIR}/tests/identification)
  add_dependencies(long_log_cli_test bumpless)
  target_compile_definitions(long_log_cli_test PRIVATE
    BUMPLESS_EXECUTABLE="$<TARGET_FILE:bumpless>")
endif()

# Issue 16: `identify --iv-reference` on a 120 s closed-loop log with noisy sensors, written by
# the simulate CSV writer (~20 s of CPU): labelled slow.
bumpless_add_test(reference_iv_cli_test
  SOURCES reference_iv_cli_test.cc
  LIBRARIES bumpless::app nlohmann_json::nlohmann_json
  LABELS slow)
if(TARGET reference_iv_cli_test)
  target_include_directories(reference_iv_cli_test PRIVATE ${PROJECT_SOURCE_DIR}/tests/identification)
  add_dependencies(reference_iv_cli_test bumpless)
  target_compile_definitions(reference_iv_cli_test PRIVATE
    BUMPLESS_EXECUTABLE="$<TARGET_FILE:bumpless>")
endif()

# Issue 17: `identify --free valve_bandwidth` on a 10 s log of a 150 Hz second-order valve
# (~15 s of CPU): labelled slow.
bumpless_add_test(identify_valve_cli_test
  SOURCES identify_valve_cli_test.cc
  LIBRARIES bumpless::app nlohmann_json::nlohmann_json
  LABELS slow)
if(TARGET identify_valve_cli_test)
  target_include_directories(identify_valve_cli_test PRIVATE ${PROJECT_SOURCE_DIR}/tests/identification)
  add_dependencies(identify_valve_cli_test bumpless)
  target_compile_definitions(identify_valve_cli_test PRIVATE
    BUMPLESS_EXECUTABLE="$<TARGET_FILE:bumpless>")
endif()

# Report kit: charts, HTML (xmllint from libxml2-utils is run by the tests).
bumpless_add_test(report_test
  SOURCES report_test.cc
  LIBRARIES bumpless::report bumpless_report_test_util)
# Headless Chromium renders the sample report (~5 s): labelled slow.
bumpless_add_test(report_browser_test
  SOURCES report_browser_test.cc
  LIBRARIES bumpless::app bumpless_report_test_util
  LABELS slow)

# `bumpless commission` end to end (the real executable on a log made with Simulate): files,
# rerun bytes, xmllint, headless Chromium, HTML numbers = JSON numbers, bad inputs; ~10 s per
# run on 2 cores: labelled slow. The in-process pieces (report values, verifier hook) too.
bumpless_add_test(commission_test
  SOURCES commission_test.cc
  LIBRARIES bumpless::app bumpless_report_test_util nlohmann_json::nlohmann_json
  LABELS slow)
if(TARGET commission_test)
  # GCC 12 reports a false -Wmaybe-uninitialized inside <regex> (std::function in the NFA
  # states) when the code is instrumented by the sanitizers; this test parses the report's
  # tables with it.
  if(BUMPLESS_SANITIZE)
    target_compile_options(commission_test PRIVATE -Wno-maybe-uninitialized)
  endif()
  add_dependencies(commission_test bumpless)
  target_compile_definitions(commission_test PRIVATE
    BUMPLESS_EXECUTABLE="$<TARGET_FILE:bumpless>")
endif()

# Golden outputs (issue 12 acceptance): simulate --json and compare --json on the default
# scenario (~3 s) against tests/apps/golden/, modulo README.md's changelog of renamed keys.
bumpless_add_test(golden_test
  SOURCES golden_test.cc
  LIBRARIES nlohmann_json::nlohmann_json)
add_dependencies(golden_test bumpless)
target_compile_definitions(golden_test PRIVATE BUMPLESS_EXECUTABLE="$<TARGET_FILE:bumpless>")
# The same for `bumpless commission`'s report.json on the default bench and data/logs/rig.csv
# (one commissioning run, ~8 s on a loaded 2-core machine): labelled slow.
bumpless_add_test(golden_commission_test
  SOURCES golden_commission_test.cc
  LIBRARIES nlohmann_json::nlohmann_json
  LABELS slow)
if(TARGET golden_commission_test)
  add_dependencies(golden_commission_test bumpless)
  target_compile_definitions(golden_commission_test PRIVATE
    BUMPLESS_EXECUTABLE="$<TARGET_FILE:bumpless>")
endif()

# Issue 18: `bumpless robustness` (threads, bad input), and under mpirun with 2 ranks against the
# threaded run, byte for byte (when built with MPI; not under the sanitizers, whose leak check
# reports Open MPI's own allocations at exit).
# compare, simulate and tune judge the model against the force loop's margin before their runs
# (issue 14, bumpless/core/model_margin.h), on the real executable.
bumpless_add_test(model_margin_cli_test
  SOURCES model_margin_cli_test.cc
  LIBRARIES nlohmann_json::nlohmann_json)
add_dependencies(model_margin_cli_test bumpless)
target_compile_definitions(model_margin_cli_test PRIVATE
  BUMPLESS_EXECUTABLE="$<TARGET_FILE:bumpless>")

bumpless_add_test(robustness_cli_test
  SOURCES robustness_cli_test.cc
  LIBRARIES bumpless::app nlohmann_json::nlohmann_json)
add_dependencies(robustness_cli_test bumpless)
target_compile_definitions(robustness_cli_test PRIVATE
  BUMPLESS_EXECUTABLE="$<TARGET_FILE:bumpless>")
if(TARGET bumpless_mpi_transport)
  target_compile_definitions(robustness_cli_test PRIVATE BUMPLESS_MPI_TRANSPORT_BUILT=1)
endif()
if(BUMPLESS_MPI AND MPI_CXX_FOUND AND NOT BUMPLESS_SANITIZE)
  add_test(NAME robustness_mpi
    COMMAND ${CMAKE_COMMAND} -DBUMPLESS=$<TARGET_FILE:bumpless> -DMPIEXEC=${MPIEXEC_EXECUTABLE}
            -DSCENARIO=${PROJECT_SOURCE_DIR}/tests/apps/data/robustness_short.toml
            -DDIR=${CMAKE_CURRENT_BINARY_DIR}/robustness_mpi
            -P ${CMAKE_CURRENT_SOURCE_DIR}/robustness_mpi_test.cmake)
  set_tests_properties(robustness_mpi PROPERTIES LABELS fast TIMEOUT 120)
endif()
