# bumpless examples: small programs that use the *installed* library, as your own project would.
#
#   cmake --install build/release --prefix /opt/bumpless
#   cmake -S apps/examples -B build/examples -DCMAKE_PREFIX_PATH=/opt/bumpless
#   cmake --build build/examples && ctest --test-dir build/examples
#
# CI builds and runs them against a fresh install of the tree (tests/install).
cmake_minimum_required(VERSION 3.25)
project(bumpless_examples LANGUAGES CXX)

find_package(bumpless 0.1 REQUIRED COMPONENTS core optim identification io)

add_executable(01_simulate 01_simulate.cc)
target_link_libraries(01_simulate PRIVATE bumpless::core)

add_executable(02_dead_zone 02_dead_zone.cc)
target_link_libraries(02_dead_zone PRIVATE bumpless::core)

add_executable(03_identify_log 03_identify_log.cc)
target_link_libraries(03_identify_log PRIVATE bumpless::identification bumpless::io)

add_executable(04_verify_bound 04_verify_bound.cc)
target_link_libraries(04_verify_bound PRIVATE bumpless::optim)

# bumpless::io alone: the scenario reader and writer, without the program's CLI11 or OpenSSL.
add_executable(05_read_scenario 05_read_scenario.cc)
target_link_libraries(05_read_scenario PRIVATE bumpless::io)

# The examples' data: the sample commissioning log of the repository (data/logs/rig.csv).
set(BUMPLESS_EXAMPLE_LOG "${CMAKE_CURRENT_SOURCE_DIR}/../../data/logs/rig.csv"
  CACHE FILEPATH "Log identified by 03_identify_log")

enable_testing()
add_test(NAME 01_simulate COMMAND 01_simulate)
add_test(NAME 02_dead_zone COMMAND 02_dead_zone)
add_test(NAME 03_identify_log COMMAND 03_identify_log "${BUMPLESS_EXAMPLE_LOG}")
add_test(NAME 04_verify_bound COMMAND 04_verify_bound)
add_test(NAME 05_read_scenario COMMAND 05_read_scenario)
