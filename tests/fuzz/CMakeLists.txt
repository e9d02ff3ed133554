# Fuzz targets (issue 11): the file readers under libFuzzer, and their regression corpus.
#
#   scenario   ReadScenarioString + CheckScenario(Validate) + the writer's round trip
#   text_log   ParseTextLog (CSV / delimited / DAQ text) + ValidateLog
#   mat_log    ReadMatLog (matio, v4 / v5) + ValidateLog
#   boxes      ReadVerificationBoxesString
#   grid       ReadGridString
#
# BUMPLESS_FUZZ=ON (the `fuzz` preset, clang): each target is a libFuzzer executable
# bumpless_fuzz_<name>; ctest runs each for kFuzzSeconds (label fuzz) on a seed corpus from data/
# and tests/fuzz/corpus/<name>/ with its dictionary, and any crash, leak, timeout or
# out-of-memory fails the test, the input saved as build/fuzz/artifacts/<name>-crash-<sha1>.
# Add that file to tests/fuzz/regression/<name>/ with the fix.
#
# Otherwise (GCC: release and sanitize presets), each target is linked with standalone_main.cc
# and ctest runs it once over the regression corpus and the seeds (fuzz_regression_<name>,
# label fast), so a fixed crash stays fixed in the ordinary test suite.

set(BUMPLESS_FUZZ_SECONDS 30 CACHE STRING "Seconds each libFuzzer target runs under ctest")
# libFuzzer's random seed (printed as "INFO: Seed: N"): fixed, so that a CI failure replays
# with the same mutations (the time budget still makes the amount of work machine-dependent).
set(BUMPLESS_FUZZ_SEED 1 CACHE STRING "libFuzzer -seed of the ctest runs")

# name | seed directories | -max_len | dictionary
set(fuzz_targets scenario text_log mat_log boxes grid)
set(fuzz_seeds_scenario "${PROJECT_SOURCE_DIR}/data/bench;${PROJECT_SOURCE_DIR}/data/programs")
set(fuzz_seeds_text_log "${PROJECT_SOURCE_DIR}/data/logs")
set(fuzz_seeds_mat_log "")
set(fuzz_seeds_boxes "${PROJECT_SOURCE_DIR}/data/verification")
set(fuzz_seeds_grid "")
set(fuzz_max_len_scenario 8192)
set(fuzz_max_len_text_log 4096)
set(fuzz_max_len_mat_log 4096)
set(fuzz_max_len_boxes 8192)
set(fuzz_max_len_grid 2048)
set(fuzz_dict_scenario toml.dict)
set(fuzz_dict_text_log log.dict)
set(fuzz_dict_mat_log mat.dict)
set(fuzz_dict_boxes toml.dict)
set(fuzz_dict_grid toml.dict)
# matio 1.5 sizes some buffers from a MAT file's fields before checking them against the file
# (a 130-byte file asks malloc for 8.5 GB, which the machine grants as untouched virtual
# memory). The MAT target therefore runs as on a machine where an allocation above 64 MiB fails
# (malloc returns NULL, matio reports an error, the reader a LogError); the other targets keep
# libFuzzer's default, under which any allocation above -rss_limit_mb is a failure.
set(fuzz_asan_mat_log "max_allocation_size_mb=64:allocator_may_return_null=1:")

if(BUMPLESS_FUZZ)
  # The readers alone (not the solvers' and estimators' translation units), instrumented for
  # coverage through bumpless_warnings. The verification boxes use optim (box derivation).
  # The include directories are those of the libraries the sources belong to, read from the
  # targets (a header directory added to one of them is seen here too), plus io's private
  # directory (toml_values.h, which the TOML readers use).
  add_library(bumpless_fuzz_readers STATIC
    ${PROJECT_SOURCE_DIR}/apps/io/src/config.cc
    ${PROJECT_SOURCE_DIR}/apps/io/src/config_writer.cc
    ${PROJECT_SOURCE_DIR}/apps/io/src/toml_values.cc
    ${PROJECT_SOURCE_DIR}/apps/io/src/grid.cc
    ${PROJECT_SOURCE_DIR}/apps/io/src/verification_boxes.cc
    ${PROJECT_SOURCE_DIR}/identification/src/log.cc
    ${PROJECT_SOURCE_DIR}/apps/io/src/text_log.cc
    ${PROJECT_SOURCE_DIR}/apps/io/src/mat_log.cc
    ${PROJECT_SOURCE_DIR}/apps/io/src/matio_library.cc
    ${PROJECT_SOURCE_DIR}/apps/io/src/runtime_library.cc)
  foreach(owner bumpless_io bumpless_identification bumpless_commissioning)
    target_include_directories(bumpless_fuzz_readers PUBLIC
      $<TARGET_PROPERTY:${owner},INTERFACE_INCLUDE_DIRECTORIES>)
  endforeach()
  target_include_directories(bumpless_fuzz_readers PRIVATE ${PROJECT_SOURCE_DIR}/apps/io/src)
  target_link_libraries(bumpless_fuzz_readers
    PUBLIC bumpless::core bumpless::optim
    PRIVATE fmt::fmt tomlplusplus::tomlplusplus ${CMAKE_DL_LIBS} bumpless_warnings)
  # As bumpless_io: matio's headers, the library loaded at the first MAT read.
  target_include_directories(bumpless_fuzz_readers PRIVATE
    $<TARGET_PROPERTY:PkgConfig::MATIO,INTERFACE_INCLUDE_DIRECTORIES>)
  target_compile_definitions(bumpless_fuzz_readers PRIVATE
    BUMPLESS_MATIO_SONAME="${BUMPLESS_MATIO_SONAME}" BUMPLESS_MATIO_FILE="${BUMPLESS_MATIO_FILE}")
  set(fuzz_readers bumpless_fuzz_readers)
else()
  set(fuzz_readers bumpless::identification bumpless::io)
endif()

add_custom_target(bumpless_fuzzers)
foreach(name IN LISTS fuzz_targets)
  set(exe bumpless_fuzz_${name})
  set(dict "${CMAKE_CURRENT_SOURCE_DIR}/${fuzz_dict_${name}}")
  set(regression "${CMAKE_CURRENT_SOURCE_DIR}/regression/${name}")
  set(seeds "${CMAKE_CURRENT_SOURCE_DIR}/corpus/${name}" ${fuzz_seeds_${name}})
  if(BUMPLESS_FUZZ)
    add_executable(${exe} ${name}_fuzzer.cc)
    target_link_libraries(${exe} PRIVATE ${fuzz_readers} bumpless_warnings)
    target_link_options(${exe} PRIVATE -fsanitize=fuzzer)
    add_dependencies(bumpless_fuzzers ${exe})
    set(work "${CMAKE_BINARY_DIR}/fuzz-corpus/${name}")
    set(artifacts "${CMAKE_BINARY_DIR}/artifacts")
    file(MAKE_DIRECTORY "${work}" "${artifacts}")
    # New inputs go to the build's work corpus (the first directory); the others are read.
    add_test(NAME fuzz_${name}
      COMMAND ${exe} -seed=${BUMPLESS_FUZZ_SEED} -max_total_time=${BUMPLESS_FUZZ_SECONDS}
              -timeout=10 -rss_limit_mb=2048
              -max_len=${fuzz_max_len_${name}} -dict=${dict} -print_final_stats=1
              -artifact_prefix=${artifacts}/${name}- ${work} ${regression} ${seeds})
    set_tests_properties(fuzz_${name} PROPERTIES LABELS fuzz
      TIMEOUT 300
      ENVIRONMENT "ASAN_OPTIONS=${fuzz_asan_${name}}detect_leaks=1;UBSAN_OPTIONS=print_stacktrace=1:halt_on_error=1")
    # The regression corpus alone, every input once.
    add_test(NAME fuzz_regression_${name}
      COMMAND ${exe} -runs=0 -max_len=${fuzz_max_len_${name}} ${regression} ${seeds})
    set_tests_properties(fuzz_regression_${name} PROPERTIES LABELS fuzz_regression
      ENVIRONMENT "ASAN_OPTIONS=${fuzz_asan_${name}}detect_leaks=1")
  else()
    add_executable(${exe} ${name}_fuzzer.cc standalone_main.cc)
    target_link_libraries(${exe} PRIVATE ${fuzz_readers} bumpless_warnings)
    add_dependencies(bumpless_fuzzers ${exe})
    add_test(NAME fuzz_regression_${name}
      COMMAND ${exe} -max_len=${fuzz_max_len_${name}} ${regression} ${seeds})
    set_tests_properties(fuzz_regression_${name} PROPERTIES LABELS fast
      ENVIRONMENT "ASAN_OPTIONS=${fuzz_asan_${name}}detect_leaks=1:abort_on_error=1")
  endif()
endforeach()
