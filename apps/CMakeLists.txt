add_subdirectory(report)

# The commit the program is built from, known at configure time only (the program never calls
# git): `git describe --always --dirty`, or "unknown" outside a git checkout. Reconfigure to
# refresh it. Only build_info.cc sees it, so a new commit recompiles one file.
set(BUMPLESS_GIT_COMMIT "unknown")
find_package(Git QUIET)
if(GIT_FOUND)
  execute_process(
    COMMAND "${GIT_EXECUTABLE}" -C "${PROJECT_SOURCE_DIR}" describe --always --dirty --abbrev=12
    OUTPUT_VARIABLE git_describe
    RESULT_VARIABLE git_result
    ERROR_QUIET OUTPUT_STRIP_TRAILING_WHITESPACE)
  if(git_result EQUAL 0 AND NOT git_describe STREQUAL "")
    set(BUMPLESS_GIT_COMMIT "${git_describe}")
  endif()
endif()
set_source_files_properties(src/build_info.cc PROPERTIES COMPILE_DEFINITIONS
  "BUMPLESS_GIT_COMMIT=\"${BUMPLESS_GIT_COMMIT}\"")

# SHA-256 of the input files (report provenance): OpenSSL's libcrypto (Debian libssl-dev),
# loaded at the first digest rather than linked (src/sha256.cc): only `commission` hashes files,
# and linked, libcrypto cost every command about 3 ms of CPU at start-up.
find_package(OpenSSL 3 REQUIRED COMPONENTS Crypto)
bumpless_runtime_library(BUMPLESS_CRYPTO "${OPENSSL_CRYPTO_LIBRARY}")

# The default verification boxes, built in (`bumpless verify` without --box).
set(BUMPLESS_BOXES_FILE "${PROJECT_SOURCE_DIR}/data/verification/boxes.toml")
set_property(DIRECTORY APPEND PROPERTY CMAKE_CONFIGURE_DEPENDS "${BUMPLESS_BOXES_FILE}")
file(READ "${BUMPLESS_BOXES_FILE}" BUMPLESS_DEFAULT_BOXES)
configure_file(src/default_boxes.cc.in "${CMAKE_CURRENT_BINARY_DIR}/default_boxes.cc" @ONLY)

# bumpless_output: the apps layer's file output without the command line: atomic files (CSV,
# JSON), the one JSON form of each result type (result_json.h, nlohmann_json public), the
# commissioning inputs with their SHA-256, and the commissioning report (HTML, JSON, run.csv). The `bumpless` program and the Python module (commission(..., out=DIR)) write the
# report through it; position-independent when the Python module links it.
add_library(bumpless_output STATIC
  src/atomic_file.cc
  src/build_info.cc
  src/sha256.cc
  src/commission.cc
  src/commission_report.cc
  src/result_json.cc
)
add_library(bumpless::output ALIAS bumpless_output)
target_include_directories(bumpless_output PUBLIC
  $<BUILD_INTERFACE:${CMAKE_CURRENT_SOURCE_DIR}/include>)
target_link_libraries(bumpless_output
  PUBLIC bumpless::core bumpless::report bumpless::identification bumpless::io bumpless::optim
         bumpless::commissioning nlohmann_json::nlohmann_json
  PRIVATE fmt::fmt bumpless_warnings)
# OpenSSL's headers only (the library is loaded by src/sha256.cc).
target_include_directories(bumpless_output PRIVATE
  $<TARGET_PROPERTY:OpenSSL::Crypto,INTERFACE_INCLUDE_DIRECTORIES>)
set_source_files_properties(src/sha256.cc PROPERTIES COMPILE_DEFINITIONS
  "BUMPLESS_CRYPTO_SONAME=\"${BUMPLESS_CRYPTO_SONAME}\";BUMPLESS_CRYPTO_FILE=\"${BUMPLESS_CRYPTO_FILE}\"")
# The default commissioning log where `bumpless commission` runs from another folder
# (FindDefaultCommissioningLog): the installed copy (below) and the source tree's.
target_compile_definitions(bumpless_output PRIVATE
  BUMPLESS_SOURCE_DIR="${PROJECT_SOURCE_DIR}"
  BUMPLESS_INSTALL_DATADIR="${CMAKE_INSTALL_DATADIR}")
if(BUMPLESS_PYTHON)
  set_target_properties(bumpless_output bumpless_report PROPERTIES POSITION_INDEPENDENT_CODE ON)
endif()

# bumpless_app: everything else the `bumpless` program does except main(): the command-line
# interface and the built-in verification boxes. The file formats it reads and writes are
# bumpless_io's (apps/io), the verification-box files included. Tests link it as bumpless::app;
# the executable is main.cc alone.
add_library(bumpless_app STATIC
  src/run_summary.cc
  src/simulate_command.cc
  src/identify_command.cc
  src/verify_command.cc
  ${CMAKE_CURRENT_BINARY_DIR}/default_boxes.cc
  src/cli.cc
  src/command.cc
  src/compare_command.cc
  src/tune_command.cc
  src/commission_command.cc
  src/log_flags.cc
  src/robustness_command.cc
)
add_library(bumpless::app ALIAS bumpless_app)
target_include_directories(bumpless_app PUBLIC
  $<BUILD_INTERFACE:${CMAKE_CURRENT_SOURCE_DIR}/include>)
# The library modules come through bumpless::output's public links.
target_link_libraries(bumpless_app
  PUBLIC bumpless::output
  PRIVATE CLI11::CLI11 fmt::fmt tomlplusplus::tomlplusplus nlohmann_json::nlohmann_json
          bumpless_warnings)

# `bumpless robustness` under mpirun (issue 18): the samples over the ranks when MPI is found.
# The MPI calls are in a module of their own, bumpless_mpi_transport.so (src/mpi_transport.h),
# which the program loads (bumpless/io/runtime_library.h) only when mpirun launched it: linked,
# libmpi and its 10 libraries cost every command their start-up, and Open MPI's build RUNPATH
# had an empty entry (the current folder). The module sits beside the program in the build tree
# and in the library folder of the installed tree; src/robustness_mpi.cc looks in both.
if(BUMPLESS_MPI AND MPI_CXX_FOUND)
  add_library(bumpless_mpi_transport MODULE src/mpi_transport.cc)
  # The installed module's RUNPATH from the start: Open MPI's library folder (link path), built
  # in, so that CMake does not pad the build tree's with an empty entry (the current folder) to
  # rewrite it at install.
  set_target_properties(bumpless_mpi_transport PROPERTIES PREFIX "" BUILD_WITH_INSTALL_RPATH ON
    INSTALL_RPATH_USE_LINK_PATH ON)
  # The C API only: no C++ bindings (deprecated, and not warning-clean); --as-needed drops
  # libmpi_cxx, which FindMPI's CXX component links.
  target_compile_definitions(bumpless_mpi_transport PRIVATE OMPI_SKIP_MPICXX=1 MPICH_SKIP_MPICXX=1)
  target_link_libraries(bumpless_mpi_transport PRIVATE MPI::MPI_CXX bumpless_warnings)
  target_link_options(bumpless_mpi_transport PRIVATE LINKER:--as-needed)
  add_dependencies(bumpless_app bumpless_mpi_transport)
  file(RELATIVE_PATH mpi_transport_from_bindir "${CMAKE_INSTALL_FULL_BINDIR}"
    "${CMAKE_INSTALL_FULL_LIBDIR}")
  target_sources(bumpless_app PRIVATE src/robustness_mpi.cc)
  set_source_files_properties(src/robustness_mpi.cc PROPERTIES COMPILE_DEFINITIONS
    "BUMPLESS_MPI_TRANSPORT=\"bumpless_mpi_transport${CMAKE_SHARED_MODULE_SUFFIX}\";BUMPLESS_MPI_TRANSPORT_FROM_BINDIR=\"${mpi_transport_from_bindir}\"")
  target_link_libraries(bumpless_app PRIVATE ${CMAKE_DL_LIBS})
  if(BUMPLESS_INSTALL)
    install(TARGETS bumpless_mpi_transport LIBRARY DESTINATION ${CMAKE_INSTALL_LIBDIR})
  endif()
else()
  target_sources(bumpless_app PRIVATE src/robustness_local.cc)
endif()

add_executable(bumpless src/main.cc)
target_link_libraries(bumpless PRIVATE bumpless::app bumpless::core bumpless_warnings)
if(BUMPLESS_INSTALL)
  install(TARGETS bumpless RUNTIME DESTINATION ${CMAKE_INSTALL_BINDIR})
  # The default commissioning log and its ground truth (data/logs/README.md).
  install(FILES "${PROJECT_SOURCE_DIR}/data/logs/rig.csv" "${PROJECT_SOURCE_DIR}/data/logs/rig.toml"
    DESTINATION ${CMAKE_INSTALL_DATADIR}/bumpless/logs)
endif()
