bumpless_add_test(identification_test
  SOURCES solver_info_test.cc log_test.cc
  LIBRARIES bumpless::identification PkgConfig::MATIO)
