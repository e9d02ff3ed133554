bumpless_add_test(optim_test
  SOURCES solvers_test.cc
  LIBRARIES bumpless::optim)

bumpless_add_test(tuner_test
  SOURCES tuner_test.cc
  LIBRARIES bumpless::optim)

# The verifier (Ipopt): acceptance tests of issue 6. The shipped boxes are read through
# bumpless_io's box-file reader; the W_0 mutation lives here, not in the library.
if(BUMPLESS_BUILD_IO)
  bumpless_add_test(verifier_test
    SOURCES verifier_test.cc verifier_mutations.cc
    LIBRARIES bumpless::optim bumpless::io Boost::headers
    STACK_USE_AFTER_RETURN)
endif()

# Issue 14: Ipopt against the friction time-to-rest bound, boxes over F_C and F_S.
bumpless_add_test(verifier_friction_test
  SOURCES verifier_friction_test.cc
  LIBRARIES bumpless::optim
  LABELS slow)

# White box: the Ipopt adapter's Newton-then-quasi-Newton strategy.
bumpless_add_test(ipopt_adapter_test
  SOURCES ipopt_adapter_test.cc
  LIBRARIES bumpless::optim)
target_include_directories(ipopt_adapter_test PRIVATE ${PROJECT_SOURCE_DIR}/optim/src)

# Issue 17: the valve sweep (valve-aware laws, analysis, dead zone, tuning of the unstable ones).
bumpless_add_test(valve_sweep_test
  SOURCES valve_sweep_test.cc
  LIBRARIES bumpless::optim
  LABELS slow)

# Issue 18: the robustness study (estimate, threads, intervals, bad input).
bumpless_add_test(robustness_test
  SOURCES robustness_test.cc
  LIBRARIES bumpless::optim)

# Issue 18: the intervals' coverage of a known probability of simulated bumps (about 2000 short
# runs).
bumpless_add_test(robustness_coverage_test
  SOURCES robustness_coverage_test.cc
  LIBRARIES bumpless::optim
  LABELS slow)

# Issue 18: the robust dead zone on a fresh sample set (about 1500 short runs).
bumpless_add_test(robust_dead_zone_test
  SOURCES robust_dead_zone_test.cc
  LIBRARIES bumpless::optim
  LABELS slow)
