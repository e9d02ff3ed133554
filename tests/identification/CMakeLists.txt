bumpless_add_test(identification_test
  SOURCES solver_info_test.cc log_test.cc
  LIBRARIES bumpless::identification PkgConfig::MATIO)
bumpless_add_test(shooting_test
  SOURCES shooting_test.cc
  LIBRARIES bumpless::identification)
