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
    LIBRARIES bumpless::optim bumpless::io Boost::headers)
endif()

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
