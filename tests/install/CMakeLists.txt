# The library's shape as a user sees it (issue 12), run by ctest (labels slow, install):
#
#   install_consumer   `cmake --install` of this build tree to a fresh prefix, then the separate
#                      project apps/examples configured with find_package(bumpless REQUIRED
#                      COMPONENTS core optim identification), built and its examples run;
#   core_only          a configure of this source tree with every module but core off and no
#                      tests: CMake's cache must show that no package but Eigen (and Boost's
#                      headers) was searched for, and bumpless::core must build.
#
# Both need the whole tree built first (the ci workflow does) and run once per build type; the
# sanitize tree skips them (its libraries need the sanitizer runtime in every consumer).
if(BUMPLESS_SANITIZE OR NOT BUMPLESS_BUILD_SLOW_TESTS)
  return()
endif()

set(install_script "${CMAKE_CURRENT_SOURCE_DIR}/install_test.cmake")
set(common_args
  -DSOURCE_DIR=${PROJECT_SOURCE_DIR}
  -DWORK_DIR=${CMAKE_CURRENT_BINARY_DIR}
  -DCXX_COMPILER=${CMAKE_CXX_COMPILER}
  -DCOMPILER_LAUNCHER=${CMAKE_CXX_COMPILER_LAUNCHER}
  -DBUILD_TYPE=${CMAKE_BUILD_TYPE}
  -DCTEST_COMMAND=${CMAKE_CTEST_COMMAND})

# With the Python module, install_consumer also imports it from the install and simulates.
set(python_args)
if(BUMPLESS_PYTHON)
  set(python_args -DPYTHON=${Python3_EXECUTABLE} -DPYTHON_SITE=${BUMPLESS_PYTHON_INSTALL_DIR})
endif()
# With MPI, it also runs the installed program under mpirun (the transport module's install).
set(mpi_args)
if(TARGET bumpless_mpi_transport)
  set(mpi_args
    -DMPI_TRANSPORT=${CMAKE_INSTALL_LIBDIR}/bumpless_mpi_transport${CMAKE_SHARED_MODULE_SUFFIX}
    -DMPIEXEC=${MPIEXEC_EXECUTABLE})
endif()
add_test(NAME install_consumer
  COMMAND ${CMAKE_COMMAND} ${common_args} ${python_args} ${mpi_args} -DMODE=consumer
          -DBUILD_DIR=${PROJECT_BINARY_DIR} -P "${install_script}")
# The core-only tree sits beside this one, at the same depth, so that ccache (CCACHE_BASEDIR at
# the checkout) finds core's objects of this build: identical flags and relative paths.
add_test(NAME core_only
  COMMAND ${CMAKE_COMMAND} ${common_args} -DMODE=core_only -DBUILD_DIR=${PROJECT_BINARY_DIR}-core-only
          -P "${install_script}")
set_tests_properties(install_consumer core_only PROPERTIES LABELS "slow;install" TIMEOUT 900)
