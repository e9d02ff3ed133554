# bumpless::commissioning as a library: the pipeline on the repository's default log, the
# specification check, the verification boxes and verifiers. Links no apps code; the log is read
# with bumpless::io.
if(NOT BUMPLESS_BUILD_IO)
  return()
endif()
bumpless_add_test(commissioning_test
  SOURCES commissioning_test.cc
  LIBRARIES bumpless::commissioning bumpless::io)
bumpless_add_test(commissioning_pipeline_test
  SOURCES commissioning_pipeline_test.cc
  LIBRARIES bumpless::commissioning bumpless::io
  LABELS slow)
if(TARGET commissioning_pipeline_test)
  # The valved run's log is made by tests/identification's synthetic_log.h (Simulate).
  target_include_directories(commissioning_pipeline_test PRIVATE
    ${PROJECT_SOURCE_DIR}/tests/identification)
endif()
