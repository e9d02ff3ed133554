cmake_minimum_required(VERSION 3.25)
project(bumpless
  VERSION 0.1.0
  DESCRIPTION "Hybrid position/force control of electrohydraulic servo-actuators with bumpless switching"
  LANGUAGES CXX)

set(CMAKE_CXX_STANDARD 20)
set(CMAKE_CXX_STANDARD_REQUIRED ON)
set(CMAKE_CXX_EXTENSIONS OFF)
set(CMAKE_EXPORT_COMPILE_COMMANDS ON)
if(NOT CMAKE_BUILD_TYPE AND NOT CMAKE_CONFIGURATION_TYPES)
  set(CMAKE_BUILD_TYPE Release CACHE STRING "Build type" FORCE)
endif()

option(BUMPLESS_WERROR "Treat compiler warnings as errors" OFF)
option(BUMPLESS_SANITIZE "Build with AddressSanitizer and UndefinedBehaviorSanitizer" OFF)
option(BUMPLESS_BUILD_TESTS "Build the GoogleTest suite" ON)
option(BUMPLESS_BUILD_SLOW_TESTS
  "Also build the test executables whose tests are all labelled slow (the sanitize preset runs
  none of them)" ON)
option(BUMPLESS_BUILD_BENCHMARKS "Build the benchmark executables (never run by ctest)" ON)
option(BUMPLESS_FUZZ
  "Build the libFuzzer targets of tests/fuzz with ASan + UBSan (clang only; the fuzz preset)" OFF)
if(BUMPLESS_FUZZ AND NOT CMAKE_CXX_COMPILER_ID STREQUAL "Clang")
  message(FATAL_ERROR "BUMPLESS_FUZZ needs clang (libFuzzer): configure with the fuzz preset")
endif()

find_program(CCACHE_PROGRAM ccache)
if(CCACHE_PROGRAM)
  set(CMAKE_CXX_COMPILER_LAUNCHER "${CCACHE_PROGRAM}")
endif()

# Warnings and sanitizers apply to the project's own targets only.
add_library(bumpless_warnings INTERFACE)
target_compile_options(bumpless_warnings INTERFACE -Wall -Wextra -Wpedantic -Wshadow -Wconversion
  -Wno-sign-conversion $<$<BOOL:${BUMPLESS_WERROR}>:-Werror>)
if(BUMPLESS_SANITIZE)
  # GCC's -fsanitize=undefined leaves out float-cast-overflow (a double outside the range of the
  # integer it is converted to, e.g. a step count of inf): named here, as clang's group has it.
  target_compile_options(bumpless_warnings INTERFACE -fsanitize=address,undefined,float-cast-overflow
    -fno-sanitize-recover=undefined,float-cast-overflow -fno-omit-frame-pointer)
  target_link_options(bumpless_warnings INTERFACE -fsanitize=address,undefined,float-cast-overflow)
  # Eigen switches to its own aligned allocator under AddressSanitizer, while the packaged
  # libceres (not instrumented) uses glibc's 16-byte-aligned malloc: an Eigen matrix allocated
  # in libceres and freed in our code (ceres::GradientChecker's results) would then be freed
  # with the wrong function. glibc's malloc on x86-64 is aligned already; say so everywhere.
  target_compile_definitions(bumpless_warnings INTERFACE EIGEN_MALLOC_ALREADY_ALIGNED=1)
endif()
if(BUMPLESS_FUZZ)
  # Coverage instrumentation for libFuzzer on every project target; the fuzz executables add
  # -fsanitize=fuzzer (its main) at link time (tests/fuzz/CMakeLists.txt).
  target_compile_options(bumpless_warnings INTERFACE -fsanitize=fuzzer-no-link,address,undefined
    -fno-sanitize-recover=undefined -fno-omit-frame-pointer)
  target_link_options(bumpless_warnings INTERFACE -fsanitize=address,undefined)
  target_compile_definitions(bumpless_warnings INTERFACE EIGEN_MALLOC_ALREADY_ALIGNED=1)
endif()

# Dependencies: Debian 12 packages, found as DESIGN.md section 10 describes.
find_package(Eigen3 3.4 REQUIRED CONFIG)
find_package(Boost 1.74 REQUIRED)
find_package(NLopt 2.7 REQUIRED CONFIG
  HINTS "/usr/lib/${CMAKE_LIBRARY_ARCHITECTURE}/cmake/nlopt_cxx")
find_package(Ceres 2.1 REQUIRED)
find_package(PkgConfig REQUIRED)
pkg_check_modules(IPOPT REQUIRED IMPORTED_TARGET ipopt>=3.11)
pkg_check_modules(MATIO REQUIRED IMPORTED_TARGET matio)
find_package(CLI11 2.1 REQUIRED CONFIG)
find_package(tomlplusplus 3.3 REQUIRED CONFIG)
find_package(nlohmann_json 3.11 REQUIRED CONFIG)
find_package(fmt 9 REQUIRED CONFIG)

add_subdirectory(core)
add_subdirectory(optim)
add_subdirectory(identification)
add_subdirectory(apps)

if(BUMPLESS_BUILD_TESTS)
  enable_testing()
  find_package(GTest 1.12 REQUIRED CONFIG)
  add_subdirectory(tests)
elseif(BUMPLESS_FUZZ)
  enable_testing()
  add_subdirectory(tests/fuzz)
endif()
