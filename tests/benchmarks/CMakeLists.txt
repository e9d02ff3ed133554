# Benchmarks are separate executables; ctest never runs them.
find_package(benchmark 1.7 REQUIRED CONFIG)
