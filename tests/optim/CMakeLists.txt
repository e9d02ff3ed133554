bumpless_add_test(optim_test
  SOURCES solvers_test.cc
  LIBRARIES bumpless::optim)
