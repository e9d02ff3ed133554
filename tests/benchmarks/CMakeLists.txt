# Benchmarks are separate executables; ctest never runs them.
find_package(benchmark 1.7 REQUIRED CONFIG)

# bumpless_add_benchmark(NAME SOURCES ... LIBRARIES ...)
function(bumpless_add_benchmark name)
  cmake_parse_arguments(ARG "" "" "SOURCES;LIBRARIES" ${ARGN})
  add_executable(${name} ${ARG_SOURCES})
  target_link_libraries(${name} PRIVATE ${ARG_LIBRARIES} benchmark::benchmark bumpless_warnings)
endfunction()

bumpless_add_benchmark(core_benchmark SOURCES core_benchmark.cc LIBRARIES bumpless::core)
bumpless_add_benchmark(residual_benchmark SOURCES residual_benchmark.cc LIBRARIES bumpless::core)
bumpless_add_benchmark(identification_benchmark SOURCES identification_benchmark.cc
  LIBRARIES bumpless::identification)
target_include_directories(identification_benchmark PRIVATE
  ${PROJECT_SOURCE_DIR}/tests/identification)
bumpless_add_benchmark(tuner_benchmark SOURCES tuner_benchmark.cc LIBRARIES bumpless::optim)
bumpless_add_benchmark(verifier_benchmark SOURCES verifier_benchmark.cc
  LIBRARIES bumpless::optim bumpless::app)
bumpless_add_benchmark(valve_sweep_benchmark SOURCES valve_sweep_benchmark.cc
  LIBRARIES bumpless::optim)
target_include_directories(valve_sweep_benchmark PRIVATE ${PROJECT_SOURCE_DIR}/tests/optim)
bumpless_add_benchmark(robustness_benchmark SOURCES robustness_benchmark.cc
  LIBRARIES bumpless::optim)
