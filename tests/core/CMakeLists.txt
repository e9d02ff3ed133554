bumpless_add_test(core_test
  SOURCES plant_test.cc controllers_test.cc simulator_test.cc trajectory_test.cc
  LIBRARIES bumpless::core)
