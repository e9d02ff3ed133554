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

# Modules. core needs Eigen alone (and Boost.Math's headers while it is built); each other module
# finds its own dependencies, so a core-only configure searches for nothing else.
option(BUMPLESS_BUILD_OPTIM "Build bumpless::optim (the tuner, NLopt; the verifier, Ipopt)" ON)
option(BUMPLESS_BUILD_IDENTIFICATION "Build bumpless::identification (Ceres)" ON)
include(CMakeDependentOption)
option(BUMPLESS_BUILD_COMMISSIONING
  "Build bumpless::commissioning (the commissioning pipeline; needs optim and identification; fmt)" ON)
cmake_dependent_option(BUMPLESS_BUILD_IO
  "Build bumpless::io, the file boundary (log, scenario, grid readers: matio, loaded at run time; toml++; needs commissioning)"
  ON "BUMPLESS_BUILD_COMMISSIONING" OFF)
option(BUMPLESS_BUILD_APPS
  "Build the bumpless program (CLI11, toml++, nlohmann_json, fmt, OpenSSL; needs optim, identification and commissioning)" ON)
option(BUMPLESS_MPI
  "Run `bumpless robustness` over MPI ranks under mpirun where MPI is found (Open MPI: libopenmpi-dev)" ON)
option(BUMPLESS_INSTALL "Generate the install rules and the bumplessConfig.cmake package" ON)
if(BUMPLESS_BUILD_COMMISSIONING AND NOT (BUMPLESS_BUILD_OPTIM AND BUMPLESS_BUILD_IDENTIFICATION))
  message(FATAL_ERROR "BUMPLESS_BUILD_COMMISSIONING needs BUMPLESS_BUILD_OPTIM and"
    " BUMPLESS_BUILD_IDENTIFICATION: turn them on, or configure with -DBUMPLESS_BUILD_COMMISSIONING=OFF")
endif()
if(BUMPLESS_BUILD_APPS AND NOT (BUMPLESS_BUILD_COMMISSIONING AND BUMPLESS_BUILD_IO))
  message(FATAL_ERROR "BUMPLESS_BUILD_APPS needs BUMPLESS_BUILD_IO and BUMPLESS_BUILD_COMMISSIONING (and so"
    " BUMPLESS_BUILD_OPTIM and BUMPLESS_BUILD_IDENTIFICATION): turn them on, or configure with"
    " -DBUMPLESS_BUILD_APPS=OFF")
endif()
if(BUMPLESS_FUZZ AND NOT BUMPLESS_BUILD_APPS)
  message(FATAL_ERROR "BUMPLESS_FUZZ fuzzes the file readers of the apps: it needs BUMPLESS_BUILD_APPS")
endif()

include(GNUInstallDirs)

# The Python module `bumpless` (apps/python, pybind11): on where pybind11 and a Python 3 with its
# development files are found (Debian: pybind11-dev, python3-dev; the tests: python3-numpy,
# python3-pytest, python3-matplotlib). Off under the sanitizers and the fuzzer: an extension
# built with ASan cannot be loaded by the uninstrumented interpreter without preloading the ASan
# runtime, whose reports would then cover the interpreter too (the sanitize preset turns it off).
# Debian's /usr/bin/python3 is preferred to another python3 on PATH (a pyenv shim without numpy);
# -DPython3_EXECUTABLE=... chooses another. The module links the static libraries into a shared
# object, so with the option on they are compiled as position-independent code (-fPIC).
option(BUMPLESS_BUILD_PYTHON
  "Build the Python module bumpless (pybind11; needs bumpless::io and the apps layer's report writer) where pybind11 and Python 3 are found" ON)
set(BUMPLESS_PYTHON OFF)
if(BUMPLESS_BUILD_PYTHON)
  if(BUMPLESS_SANITIZE OR BUMPLESS_FUZZ)
    message(STATUS "bumpless: the Python module is not built with the sanitizers (BUMPLESS_SANITIZE, BUMPLESS_FUZZ)")
  elseif(NOT BUMPLESS_BUILD_IO OR NOT BUMPLESS_BUILD_APPS)
    message(STATUS "bumpless: the Python module needs BUMPLESS_BUILD_IO and BUMPLESS_BUILD_APPS (its report writer); not built")
  else()
    if(NOT DEFINED Python3_EXECUTABLE AND EXISTS /usr/bin/python3)
      set(Python3_EXECUTABLE /usr/bin/python3)
    endif()
    find_package(Python3 3.9 COMPONENTS Interpreter Development.Module)
    if(Python3_FOUND)
      find_package(pybind11 2.10 CONFIG QUIET)
    endif()
    if(Python3_FOUND AND pybind11_FOUND)
      set(BUMPLESS_PYTHON ON)
    else()
      message(STATUS "bumpless: Python 3 (Interpreter, Development.Module) or pybind11 not found;"
        " the Python module is not built")
    endif()
  endif()
endif()

# bumpless_runtime_library(<prefix> <file>): for a shared library the program loads at run time
# (dlopen, bumpless/io/runtime_library.h) rather than links, so that only the commands that use
# it pay its start-up: sets <prefix>_SONAME, the name the dynamic loader searches as for a linked
# library (read with objdump -p from `file`, e.g. libmatio.so.11), and <prefix>_FILE, the same
# file by its full path in file's folder.
function(bumpless_runtime_library prefix file)
  execute_process(COMMAND "${CMAKE_OBJDUMP}" -p "${file}"
    OUTPUT_VARIABLE headers RESULT_VARIABLE result ERROR_QUIET)
  if(NOT result EQUAL 0 OR NOT headers MATCHES "SONAME +([^ \t\r\n]+)")
    message(FATAL_ERROR "cannot read the SONAME of ${file} (`${CMAKE_OBJDUMP} -p`: ${result});"
      " bumpless loads it at run time")
  endif()
  get_filename_component(directory "${file}" DIRECTORY)
  set(${prefix}_SONAME "${CMAKE_MATCH_1}" PARENT_SCOPE)
  set(${prefix}_FILE "${directory}/${CMAKE_MATCH_1}" PARENT_SCOPE)
  message(STATUS "bumpless: ${CMAKE_MATCH_1} loaded at run time, where it is used")
endfunction()

# Dependencies: Debian 12 packages, found as DESIGN.md section 10 describes. The versions and the
# way each is found are written once, here; core/cmake/bumplessConfig.cmake.in finds the same
# ones for an installed static library (find_dependency).
set(BUMPLESS_EIGEN_VERSION 3.4)
set(BUMPLESS_NLOPT_VERSION 2.7)
set(BUMPLESS_IPOPT_VERSION 3.11)
set(BUMPLESS_CERES_VERSION 2.1)
set(BUMPLESS_FMT_VERSION 9)
find_package(Eigen3 ${BUMPLESS_EIGEN_VERSION} REQUIRED CONFIG)
find_package(Boost 1.74 REQUIRED)
if(BUMPLESS_BUILD_OPTIM OR BUMPLESS_BUILD_IO)
  find_package(PkgConfig REQUIRED)
endif()
find_package(Threads REQUIRED)  # core's thread pool (std::thread)
if(BUMPLESS_BUILD_OPTIM)
  find_package(NLopt ${BUMPLESS_NLOPT_VERSION} REQUIRED CONFIG
    HINTS "/usr/lib/${CMAKE_LIBRARY_ARCHITECTURE}/cmake/nlopt_cxx")
  pkg_check_modules(IPOPT REQUIRED IMPORTED_TARGET ipopt>=${BUMPLESS_IPOPT_VERSION})
endif()
if(BUMPLESS_BUILD_IDENTIFICATION)
  find_package(Ceres ${BUMPLESS_CERES_VERSION} REQUIRED)
endif()
if(BUMPLESS_BUILD_IO)
  pkg_check_modules(MATIO REQUIRED IMPORTED_TARGET matio)
  # bumpless_io does not link matio (with HDF5, curl and a TLS stack behind it, it cost every
  # command 32 shared objects at start-up): it loads the library at the first MAT read
  # (apps/io/src/matio_library.h; bumpless_runtime_library above).
  set(matio_file "")
  foreach(library IN LISTS MATIO_LINK_LIBRARIES)
    if(library MATCHES "/libmatio[^/]*\\.so")
      set(matio_file "${library}")
      break()
    endif()
  endforeach()
  if(matio_file STREQUAL "")
    message(FATAL_ERROR "matio: no shared library libmatio.so among pkg-config's libraries"
      " (${MATIO_LINK_LIBRARIES}); bumpless_io loads it at run time (Debian: libmatio-dev)")
  endif()
  bumpless_runtime_library(BUMPLESS_MATIO "${matio_file}")
endif()
if(BUMPLESS_BUILD_IDENTIFICATION OR BUMPLESS_BUILD_COMMISSIONING OR BUMPLESS_BUILD_APPS)
  find_package(fmt ${BUMPLESS_FMT_VERSION} REQUIRED CONFIG)
endif()
set(BUMPLESS_TOMLPLUSPLUS_VERSION 3.3)
if(BUMPLESS_BUILD_IO OR BUMPLESS_BUILD_APPS)
  find_package(tomlplusplus ${BUMPLESS_TOMLPLUSPLUS_VERSION} REQUIRED CONFIG)
endif()
if(BUMPLESS_BUILD_APPS)
  find_package(CLI11 2.1 REQUIRED CONFIG)
  find_package(nlohmann_json 3.11 REQUIRED CONFIG)
  if(BUMPLESS_MPI)
    find_package(MPI COMPONENTS CXX)  # optional: without it robustness runs on one process
  endif()
endif()

# bumpless/version.h: the toolkit's version for C++ code, generated from project(VERSION).
configure_file(core/include/bumpless/version.h.in "${PROJECT_BINARY_DIR}/include/bumpless/version.h"
  @ONLY)

# bumpless_install_module(target component): installs a module's library as bumpless::<component>
# (export set bumpless-<component>) and its headers. The package configuration is written at the
# end of this file, once every module has been added.
function(bumpless_install_module target component)
  if(NOT BUMPLESS_INSTALL)
    return()
  endif()
  set_target_properties(${target} PROPERTIES EXPORT_NAME ${component})
  install(TARGETS ${target} EXPORT bumpless-${component}
    ARCHIVE DESTINATION ${CMAKE_INSTALL_LIBDIR}
    LIBRARY DESTINATION ${CMAKE_INSTALL_LIBDIR}
    RUNTIME DESTINATION ${CMAKE_INSTALL_BINDIR}
    INCLUDES DESTINATION ${CMAKE_INSTALL_INCLUDEDIR})
  install(DIRECTORY include/ DESTINATION ${CMAKE_INSTALL_INCLUDEDIR} FILES_MATCHING PATTERN "*.h")
  install(EXPORT bumpless-${component} NAMESPACE bumpless::
    FILE bumpless-${component}-targets.cmake
    DESTINATION ${CMAKE_INSTALL_LIBDIR}/cmake/bumpless)
  set_property(GLOBAL APPEND PROPERTY BUMPLESS_INSTALLED_COMPONENTS ${component})
endfunction()

# bumpless_add_module(<target> <component> SOURCES ... [PUBLIC deps...] [PRIVATE deps...]): a
# module's static library with its alias bumpless::<component>, its include/ folder, the project's
# warnings and its installation (bumpless_install_module). Called from the module's folder.
function(bumpless_add_module target component)
  cmake_parse_arguments(PARSE_ARGV 2 ARG "" "" "SOURCES;PUBLIC;PRIVATE")
  add_library(${target} ${ARG_SOURCES})
  add_library(bumpless::${component} ALIAS ${target})
  target_include_directories(${target} PUBLIC
    $<BUILD_INTERFACE:${CMAKE_CURRENT_SOURCE_DIR}/include>)
  target_link_libraries(${target}
    PUBLIC ${ARG_PUBLIC}
    PRIVATE ${ARG_PRIVATE} $<BUILD_INTERFACE:bumpless_warnings>)
  # -fPIC whenever the option is on, found or not, so that a tree without Python (install's
  # core_only test) compiles the libraries with the same flags (ccache).
  if(BUMPLESS_BUILD_PYTHON)
    set_target_properties(${target} PROPERTIES POSITION_INDEPENDENT_CODE ON)
  endif()
  bumpless_install_module(${target} ${component})
endfunction()

add_subdirectory(core)
if(BUMPLESS_BUILD_OPTIM)
  add_subdirectory(optim)
endif()
if(BUMPLESS_BUILD_IDENTIFICATION)
  add_subdirectory(identification)
endif()
# optim/commissioning: a module of its own inside optim/ (the top level is fixed), built after
# identification, which it needs besides optim.
if(BUMPLESS_BUILD_COMMISSIONING)
  add_subdirectory(optim/commissioning)
endif()
# apps/io: the file boundary, above every library module (the [commission] table of a scenario
# file is commissioning's settings).
if(BUMPLESS_BUILD_IO)
  add_subdirectory(apps/io)
endif()
if(BUMPLESS_BUILD_APPS)
  add_subdirectory(apps)
endif()
if(BUMPLESS_PYTHON)
  add_subdirectory(apps/python)
endif()

# The CMake package: find_package(bumpless REQUIRED COMPONENTS core optim identification).
if(BUMPLESS_INSTALL)
  include(CMakePackageConfigHelpers)
  get_property(BUMPLESS_COMPONENTS GLOBAL PROPERTY BUMPLESS_INSTALLED_COMPONENTS)
  if(BUILD_SHARED_LIBS)
    set(BUMPLESS_STATIC FALSE)
  else()
    set(BUMPLESS_STATIC TRUE)
  endif()
  install(FILES "${PROJECT_BINARY_DIR}/include/bumpless/version.h"
    DESTINATION ${CMAKE_INSTALL_INCLUDEDIR}/bumpless)
  configure_package_config_file(core/cmake/bumplessConfig.cmake.in
    "${PROJECT_BINARY_DIR}/bumplessConfig.cmake"
    INSTALL_DESTINATION ${CMAKE_INSTALL_LIBDIR}/cmake/bumpless)
  write_basic_package_version_file("${PROJECT_BINARY_DIR}/bumplessConfigVersion.cmake"
    COMPATIBILITY SameMinorVersion)
  install(FILES "${PROJECT_BINARY_DIR}/bumplessConfig.cmake"
    "${PROJECT_BINARY_DIR}/bumplessConfigVersion.cmake"
    DESTINATION ${CMAKE_INSTALL_LIBDIR}/cmake/bumpless)
endif()

if(BUMPLESS_BUILD_TESTS)
  enable_testing()
  find_package(GTest 1.12 REQUIRED CONFIG)
  add_subdirectory(tests)
elseif(BUMPLESS_FUZZ)
  enable_testing()
  add_subdirectory(tests/fuzz)
endif()
