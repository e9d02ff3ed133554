# cmake -DMODE=consumer|core_only -DSOURCE_DIR=... -DWORK_DIR=... [-DBUILD_DIR=...]
#       -DCXX_COMPILER=... -DCOMPILER_LAUNCHER=... -DBUILD_TYPE=... [-DPYTHON=... -DPYTHON_SITE=...]
#       [-DMPI_TRANSPORT=<the module, relative to the prefix> -DMPIEXEC=...]
#       -P install_test.cmake
# See CMakeLists.txt beside it. Any failing step fails the test with its output.
cmake_minimum_required(VERSION 3.25)

function(run)
  message(STATUS "+ ${ARGN}")
  execute_process(COMMAND ${ARGN} RESULT_VARIABLE rc)
  if(NOT rc EQUAL 0)
    message(FATAL_ERROR "failed (${rc}): ${ARGN}")
  endif()
endfunction()

set(toolchain -DCMAKE_CXX_COMPILER=${CXX_COMPILER} -DCMAKE_BUILD_TYPE=${BUILD_TYPE})
if(COMPILER_LAUNCHER)
  list(APPEND toolchain -DCMAKE_CXX_COMPILER_LAUNCHER=${COMPILER_LAUNCHER})
endif()

if(MODE STREQUAL "consumer")
  set(prefix "${WORK_DIR}/prefix")
  set(examples "${WORK_DIR}/examples")
  file(REMOVE_RECURSE "${prefix}" "${examples}")
  run(${CMAKE_COMMAND} --install "${BUILD_DIR}" --prefix "${prefix}")
  foreach(f lib/cmake/bumpless/bumplessConfig.cmake include/bumpless/version.h
            include/bumpless/core/simulator.h bin/bumpless)
    if(NOT EXISTS "${prefix}/${f}")
      message(FATAL_ERROR "the install lacks ${f}")
    endif()
  endforeach()
  # The MPI transport (issue 15), when built: installed in the library folder, where the
  # installed program finds it under mpirun (a rank that cannot load it exits 1 naming it).
  if(MPI_TRANSPORT)
    if(NOT EXISTS "${prefix}/${MPI_TRANSPORT}")
      message(FATAL_ERROR "the install lacks ${MPI_TRANSPORT}")
    endif()
    run(${MPIEXEC} --allow-run-as-root --oversubscribe -n 2 "${prefix}/bin/bumpless" robustness
        "${SOURCE_DIR}/tests/apps/data/robustness_short.toml" --vary k=995:1005 --samples 2
        --quiet)
  endif()
  # The consumer sees the installed tree only: not this build tree, not the source's headers.
  run(${CMAKE_COMMAND} -S "${SOURCE_DIR}/apps/examples" -B "${examples}" ${toolchain}
      -DCMAKE_PREFIX_PATH=${prefix} -DCMAKE_FIND_USE_PACKAGE_REGISTRY=OFF
      -DCMAKE_CXX_FLAGS=-Wall\ -Wextra\ -Werror
      -DBUMPLESS_EXAMPLE_LOG=${SOURCE_DIR}/data/logs/rig.csv)
  file(READ "${examples}/CMakeCache.txt" cache)
  string(REGEX MATCH "bumpless_DIR:PATH=[^\n]*" bumpless_dir "${cache}")
  if(NOT bumpless_dir STREQUAL "bumpless_DIR:PATH=${prefix}/lib/cmake/bumpless")
    message(FATAL_ERROR "the examples found bumpless outside the install: ${bumpless_dir}")
  endif()
  run(${CMAKE_COMMAND} --build "${examples}" -j2)
  run(${CTEST_COMMAND} --test-dir "${examples}" --output-on-failure)
  # The Python module (issue 13's acceptance command) from the install alone.
  if(PYTHON)
    set(site "${prefix}/${PYTHON_SITE}")
    if(NOT EXISTS "${site}/bumpless.pyi")
      message(FATAL_ERROR "the install lacks ${site}/bumpless.pyi")
    endif()
    run(${CMAKE_COMMAND} -E env "PYTHONPATH=${site}" ${PYTHON} -c
        "import bumpless, sys; assert bumpless.__file__.startswith(sys.argv[1]), bumpless.__file__; r = bumpless.simulate(bumpless.default_scenario()); print(r.status, r.series['F'].max())"
        "${site}")
  endif()
  # A component that was not built is a clear failure, not a silent partial package.
  file(WRITE "${WORK_DIR}/missing/CMakeLists.txt"
    "cmake_minimum_required(VERSION 3.25)\nproject(missing LANGUAGES CXX)\n"
    "find_package(bumpless REQUIRED COMPONENTS core no_such_component)\n")
  execute_process(COMMAND ${CMAKE_COMMAND} -S "${WORK_DIR}/missing" -B "${WORK_DIR}/missing/build"
                  -DCMAKE_PREFIX_PATH=${prefix}
                  RESULT_VARIABLE rc OUTPUT_VARIABLE out ERROR_VARIABLE err)
  if(rc EQUAL 0 OR NOT err MATCHES "no_such_component")
    message(FATAL_ERROR "a missing component was accepted (rc ${rc}):\n${out}\n${err}")
  endif()
elseif(MODE STREQUAL "core_only")
  set(build "${BUILD_DIR}")
  file(REMOVE_RECURSE "${build}")
  run(${CMAKE_COMMAND} -S "${SOURCE_DIR}" -B "${build}" ${toolchain} -DBUMPLESS_WERROR=ON
      -DBUMPLESS_BUILD_OPTIM=OFF -DBUMPLESS_BUILD_IDENTIFICATION=OFF -DBUMPLESS_BUILD_IO=OFF
      -DBUMPLESS_BUILD_COMMISSIONING=OFF -DBUMPLESS_BUILD_APPS=OFF
      -DBUMPLESS_BUILD_TESTS=OFF -DBUMPLESS_BUILD_BENCHMARKS=OFF)
  file(STRINGS "${build}/CMakeCache.txt" entries REGEX "^[A-Za-z_]")
  foreach(entry IN LISTS entries)
    if(entry MATCHES "(Ceres|ceres|NLopt|nlopt|IPOPT|ipopt|MATIO|matio|CLI11|tomlplusplus|nlohmann|fmt_DIR|OpenSSL|GTest|PkgConfig|PKG_CONFIG)")
      message(FATAL_ERROR "a core-only configure searched for another package: ${entry}")
    endif()
  endforeach()
  if(NOT EXISTS "${build}/bumplessConfig.cmake")
    message(FATAL_ERROR "the core-only tree writes no package configuration")
  endif()
  run(${CMAKE_COMMAND} --build "${build}" --target bumpless_core -j2)
else()
  message(FATAL_ERROR "MODE must be consumer or core_only (got '${MODE}')")
endif()
