bumpless_add_test(core_test
  SOURCES plant_test.cc
  LIBRARIES bumpless::core)
