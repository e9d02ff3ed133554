bumpless_add_test(identification_test
  SOURCES solver_info_test.cc log_test.cc
  LIBRARIES bumpless::identification PkgConfig::MATIO)
bumpless_add_test(shooting_test
  SOURCES shooting_test.cc
  LIBRARIES bumpless::identification)
bumpless_add_test(equation_error_test
  SOURCES equation_error_test.cc
  LIBRARIES bumpless::identification)
