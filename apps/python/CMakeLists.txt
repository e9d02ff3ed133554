# The Python module `bumpless` (issue 13): pybind11 bindings of the library (core, io and the
# modules above them, and the apps layer's report writer, bumpless_output). Built into <build>/python/ so that PYTHONPATH=<build>/python imports it
# from the build tree; `cmake --install` puts it with its type stubs (bumpless.pyi) into the
# interpreter's site directory (BUMPLESS_PYTHON_INSTALL_DIR).
pybind11_add_module(bumpless_python MODULE NO_EXTRAS
  src/module.cc
  src/bind_scenario.cc
  src/bind_simulate.cc
  src/bind_analysis.cc
  src/bind_identify.cc
  src/bind_tune.cc
  src/bind_commission.cc)
set_target_properties(bumpless_python PROPERTIES
  OUTPUT_NAME bumpless
  LIBRARY_OUTPUT_DIRECTORY "${PROJECT_BINARY_DIR}/python")
target_link_libraries(bumpless_python PRIVATE bumpless::core bumpless::optim bumpless::identification
  bumpless::commissioning bumpless::io bumpless::output bumpless_warnings)
# The stubs next to the module, in the build tree as after install.
configure_file(bumpless.pyi "${PROJECT_BINARY_DIR}/python/bumpless.pyi" COPYONLY)

# The interpreter's site directory, relative to the install prefix when it lies under it (Debian's
# /usr/bin/python3 with the default prefix /usr/local: lib/python3.11/dist-packages), else the
# interpreter's layout under the prefix (lib/python3.11/site-packages).
execute_process(
  COMMAND "${Python3_EXECUTABLE}" -c
    "import sysconfig, os, sys; p = sysconfig.get_path('platlib'); pre = sys.argv[1]; print(os.path.relpath(p, pre) if os.path.commonpath([p, pre]) == pre else os.path.relpath(sysconfig.get_path('platlib', 'posix_prefix', vars={'platbase': pre, 'base': pre}), pre))"
    "${CMAKE_INSTALL_PREFIX}"
  OUTPUT_VARIABLE bumpless_python_site OUTPUT_STRIP_TRAILING_WHITESPACE
  RESULT_VARIABLE bumpless_python_site_result)
if(NOT bumpless_python_site_result EQUAL 0 OR bumpless_python_site STREQUAL "")
  set(bumpless_python_site "lib/python${Python3_VERSION_MAJOR}.${Python3_VERSION_MINOR}/site-packages")
endif()
set(BUMPLESS_PYTHON_INSTALL_DIR "${bumpless_python_site}" CACHE STRING
  "Where cmake --install puts the Python module, relative to the prefix (or absolute)")
if(BUMPLESS_INSTALL)
  install(TARGETS bumpless_python LIBRARY DESTINATION "${BUMPLESS_PYTHON_INSTALL_DIR}"
    COMPONENT python)
  install(FILES bumpless.pyi DESTINATION "${BUMPLESS_PYTHON_INSTALL_DIR}" COMPONENT python)
endif()
