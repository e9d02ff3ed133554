bumpless_add_test(optim_test
  SOURCES solvers_test.cc
  LIBRARIES bumpless::optim)

bumpless_add_test(tuner_test
  SOURCES tuner_test.cc
  LIBRARIES bumpless::optim)
