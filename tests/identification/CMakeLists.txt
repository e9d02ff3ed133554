bumpless_add_test(identification_test
  SOURCES solver_info_test.cc free_parameters_test.cc identify_test.cc
  LIBRARIES bumpless::identification)
bumpless_add_test(shooting_test
  SOURCES shooting_test.cc
  LIBRARIES bumpless::identification Ceres::ceres)
# The residual block types are private (identification/src); the tests check their derivatives.
target_include_directories(shooting_test PRIVATE ${PROJECT_SOURCE_DIR}/identification/src)
# Reads data/logs/rig.csv through bumpless_io (when it is built).
if(BUMPLESS_BUILD_IO)
  bumpless_add_test(equation_error_test
    SOURCES equation_error_test.cc
    LIBRARIES bumpless::identification bumpless::io)
  # Issue 16: the Cramer-Rao bound on M that data/logs/rig.csv allows.
  bumpless_add_test(cramer_rao_test
    SOURCES cramer_rao_test.cc
    LIBRARIES bumpless::identification bumpless::io)
  # Issue 16: discontinuities in a log (the project's clean logs, joined records; ~10 s release).
  bumpless_add_test(discontinuity_test
    SOURCES discontinuity_test.cc
    LIBRARIES bumpless::identification bumpless::io fmt::fmt)
endif()
# Issue 16: coverage over 200 seeds, matched and mismatched (~12 s of one core each, release).
bumpless_add_test(coverage_test
  SOURCES coverage_test.cc
  LIBRARIES bumpless::identification
  LABELS slow)
bumpless_add_test(adequacy_test
  SOURCES adequacy_test.cc
  LIBRARIES bumpless::identification Ceres::ceres)
target_include_directories(adequacy_test PRIVATE ${PROJECT_SOURCE_DIR}/identification/src)
bumpless_add_test(sampled_force_test
  SOURCES sampled_force_test.cc
  LIBRARIES bumpless::identification)
target_include_directories(sampled_force_test PRIVATE ${PROJECT_SOURCE_DIR}/identification/src)
# Issue 17: the valve's spool constants by shooting with the spool states (~13 s release).
bumpless_add_test(valve_identification_test
  SOURCES valve_identification_test.cc
  LIBRARIES bumpless::identification
  LABELS slow)
# Issue 16: equation error on a 120 s noisy closed loop, no interval excluding the truth (~20 s).
bumpless_add_test(closed_loop_test
  SOURCES closed_loop_test.cc
  LIBRARIES bumpless::identification
  LABELS slow)
# The force side of --zoh (sampled_force.h, private) for the diagnosis of least squares. A slow
# test is not a target of every preset (sanitize leaves them out).
if(TARGET closed_loop_test)
  target_include_directories(closed_loop_test PRIVATE ${PROJECT_SOURCE_DIR}/identification/src)
endif()
