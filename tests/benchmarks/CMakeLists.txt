# Benchmarks are separate executables; ctest never runs them.
find_package(benchmark 1.7 REQUIRED CONFIG)

add_executable(residual_benchmark residual_benchmark.cc)
target_link_libraries(residual_benchmark PRIVATE bumpless::core benchmark::benchmark
  bumpless_warnings)
