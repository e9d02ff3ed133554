include(GoogleTest)

# ASAN_OPTIONS of the tests that run with ASan's detect_stack_use_after_return (the sanitize
# build only): the sanitize test preset's (CMakePresets.json, detect_leaks=1:abort_on_error=1;
# keep the two alike) and the option, which puts each instrumented frame on a fake stack that
# outlives the return, so a read of a dead frame is reported ("stack-use-after-return") instead
# of reading what the dead stack still holds. The bug it finds: a lambda of a law templated on
# the scalar whose deduced return type was an Eigen::AutoDiffScalar expression holding
# references to its dead locals (7569c5a, SampledForceLawNumerator); without the option
# SampledModelTest.ForceLawGainWithFriction... passed in this build. The option doubles those
# tests' time, so only the executables that test the laws on AutoDiff scalars take it.
set(BUMPLESS_STACK_USE_AFTER_RETURN_ASAN_OPTIONS
  "detect_leaks=1:abort_on_error=1:detect_stack_use_after_return=1")

# bumpless_add_test(name SOURCES ... LIBRARIES ... [LABELS ...] [STACK_USE_AFTER_RETURN]): a
# GoogleTest executable whose tests ctest discovers, labelled `fast` unless LABELS says
# otherwise. An executable labelled only `slow` is not built when BUMPLESS_BUILD_SLOW_TESTS is
# off (the sanitize preset, which excludes that label anyway); callers test `if(TARGET name)`
# before touching it. STACK_USE_AFTER_RETURN: under BUMPLESS_SANITIZE its tests get
# ASAN_OPTIONS=${BUMPLESS_STACK_USE_AFTER_RETURN_ASAN_OPTIONS} as a test property, which ctest
# sets over the environment it inherits (the preset's).
function(bumpless_add_test name)
  cmake_parse_arguments(ARG "STACK_USE_AFTER_RETURN" "" "SOURCES;LIBRARIES;LABELS" ${ARGN})
  if(ARG_LABELS STREQUAL "slow" AND NOT BUMPLESS_BUILD_SLOW_TESTS)
    return()
  endif()
  add_executable(${name} ${ARG_SOURCES})
  target_link_libraries(${name} PRIVATE ${ARG_LIBRARIES} GTest::gtest GTest::gmock
    GTest::gtest_main bumpless_warnings)
  target_compile_definitions(${name} PRIVATE
    BUMPLESS_SOURCE_DIR="${PROJECT_SOURCE_DIR}"
    BUMPLESS_DATA_DIR="${PROJECT_SOURCE_DIR}/data")
  set(labels ${ARG_LABELS})
  if(NOT labels)
    set(labels fast)
  endif()
  set(environment "")
  if(ARG_STACK_USE_AFTER_RETURN AND BUMPLESS_SANITIZE)
    set(environment ENVIRONMENT "ASAN_OPTIONS=${BUMPLESS_STACK_USE_AFTER_RETURN_ASAN_OPTIONS}")
  endif()
  gtest_discover_tests(${name} PROPERTIES LABELS "${labels}" ${environment} DISCOVERY_TIMEOUT 60)
endfunction()

# The tests of each module that is built; optim's verifier test and the benchmarks use the apps'
# file readers, so they come with the apps.
add_subdirectory(core)
if(BUMPLESS_BUILD_OPTIM)
  add_subdirectory(optim)
endif()
if(BUMPLESS_BUILD_IDENTIFICATION)
  add_subdirectory(identification)
endif()
if(BUMPLESS_BUILD_IO)
  add_subdirectory(io)
endif()
if(BUMPLESS_BUILD_COMMISSIONING)
  add_subdirectory(commissioning)
endif()
if(BUMPLESS_BUILD_APPS)
  add_subdirectory(apps)
  add_subdirectory(fuzz)
  if(BUMPLESS_BUILD_BENCHMARKS)
    add_subdirectory(benchmarks)
  endif()
endif()
if(BUMPLESS_INSTALL AND BUMPLESS_BUILD_APPS)
  add_subdirectory(install)
endif()
if(TARGET bumpless_python)
  add_subdirectory(python)
endif()

# Style (.clang-format at the top): every C++ source and header is as clang-format writes it.
# Fix a failure with: clang-format -i <the files it names>.
find_program(BUMPLESS_CLANG_FORMAT NAMES clang-format clang-format-14)
if(BUMPLESS_CLANG_FORMAT)
  file(GLOB_RECURSE bumpless_format_sources CONFIGURE_DEPENDS
    ${PROJECT_SOURCE_DIR}/core/*.h ${PROJECT_SOURCE_DIR}/core/*.cc
    ${PROJECT_SOURCE_DIR}/optim/*.h ${PROJECT_SOURCE_DIR}/optim/*.cc
    ${PROJECT_SOURCE_DIR}/identification/*.h ${PROJECT_SOURCE_DIR}/identification/*.cc
    ${PROJECT_SOURCE_DIR}/apps/*.h ${PROJECT_SOURCE_DIR}/apps/*.cc
    ${PROJECT_SOURCE_DIR}/tests/*.h ${PROJECT_SOURCE_DIR}/tests/*.cc)
  add_test(NAME clang_format
    COMMAND ${BUMPLESS_CLANG_FORMAT} --dry-run -Werror --style=file ${bumpless_format_sources}
    WORKING_DIRECTORY ${PROJECT_SOURCE_DIR})
  set_tests_properties(clang_format PROPERTIES LABELS "fast;format")
endif()
