# The pytest suite of the Python module (issue 13), one ctest per file (label fast, python), with
# the module of this build on PYTHONPATH, the CLI of this build (BUMPLESS_CLI) to compare with and
# the repository's data. test_gil measures the speed-up of two threads, so it runs alone.
set(bumpless_pytest_env
  "PYTHONPATH=${PROJECT_BINARY_DIR}/python"
  "BUMPLESS_DATA_DIR=${PROJECT_SOURCE_DIR}/data"
  "PYTHONDONTWRITEBYTECODE=1"
  "MPLBACKEND=Agg")
if(TARGET bumpless)
  list(APPEND bumpless_pytest_env "BUMPLESS_CLI=$<TARGET_FILE:bumpless>")
endif()
foreach(name scenario simulate analysis identify_tune examples stubs interrupt gil)
  add_test(NAME python_${name}
    COMMAND "${Python3_EXECUTABLE}" -m pytest -q -rs -p no:cacheprovider
            "${CMAKE_CURRENT_SOURCE_DIR}/test_${name}.py"
    WORKING_DIRECTORY "${CMAKE_CURRENT_BINARY_DIR}")
  set_tests_properties(python_${name} PROPERTIES
    LABELS "fast;python" ENVIRONMENT "${bumpless_pytest_env}" TIMEOUT 300)
endforeach()
set_tests_properties(python_gil PROPERTIES RUN_SERIAL TRUE)
# Two commissioning runs (the CLI's and Python's): slow.
add_test(NAME python_commission
  COMMAND "${Python3_EXECUTABLE}" -m pytest -q -rs -p no:cacheprovider
          "${CMAKE_CURRENT_SOURCE_DIR}/test_commission.py"
  WORKING_DIRECTORY "${CMAKE_CURRENT_BINARY_DIR}")
set_tests_properties(python_commission PROPERTIES
  LABELS "slow;python" ENVIRONMENT "${bumpless_pytest_env}" TIMEOUT 900)
