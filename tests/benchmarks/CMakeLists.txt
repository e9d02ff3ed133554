# Benchmarks are separate executables; ctest never runs them.
find_package(benchmark 1.7 REQUIRED CONFIG)

add_executable(identification_benchmark identification_benchmark.cc)
target_include_directories(identification_benchmark PRIVATE
  ${PROJECT_SOURCE_DIR}/tests/identification)
target_link_libraries(identification_benchmark PRIVATE bumpless::identification
  benchmark::benchmark bumpless_warnings)
