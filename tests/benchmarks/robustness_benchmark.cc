// The robustness study's cost (issue 18, benchmark): samples per second of the default program
// on 1 and 2 threads at a plant step h, and the accuracy of that step against the 10 us run.
//
//   cmake --build build/release --target robustness_benchmark
//   ./build/release/tests/benchmarks/robustness_benchmark
#include <algorithm>
#include <cmath>
#include <cstddef>

#include <benchmark/benchmark.h>

#include "bumpless/core/metrics.h"
#include "bumpless/optim/robustness.h"

namespace bumpless::optim {
namespace {

Scenario DefaultAt(double plant_step) {
  Scenario s = DefaultScenario();
  s.simulation.plant_step = plant_step;
  return s;
}

// range(0): threads; range(1): plant step [us]. 8 samples per thread per iteration, the loads of
// a +-1 % box in k and +-10 % in b around the default bench.
void BM_RobustnessDefaultProgram(benchmark::State& state) {
  RobustnessOptions o;
  o.scenario = DefaultAt(static_cast<double>(state.range(1)) * 1e-6);
  o.scenario.simulation.decimation = 100;
  o.box = {{"k", 990.0, 1010.0}, {"b", 90.0, 110.0}};
  o.threads = static_cast<int>(state.range(0));
  o.samples = 8 * static_cast<std::size_t>(o.threads);
  std::size_t done = 0;
  for (auto _ : state) {
    const RobustnessResult r = StudyRobustness(o);
    benchmark::DoNotOptimize(r.switches.size());
    done += r.samples;
    ++o.seed;
  }
  state.counters["samples_per_s"] =
      benchmark::Counter(static_cast<double>(done), benchmark::Counter::kIsRate);
}
BENCHMARK(BM_RobustnessDefaultProgram)
    ->Args({1, 10})
    ->Args({2, 10})
    ->Args({1, 20})
    ->Args({2, 20})
    ->Args({1, 50})
    ->Args({2, 50})
    ->Iterations(1)
    ->Unit(benchmark::kSecond)
    ->UseRealTime();

// range(0): plant step [us]. The default program at h against h = 10 us: the largest |F|
// difference over the logged control instants and over the switch peaks [N].
void BM_PlantStepForceError(benchmark::State& state) {
  const double h = static_cast<double>(state.range(0)) * 1e-6;
  double max_force = 0.0, max_peak = 0.0;
  for (auto _ : state) {
    const SimulationResult ref = Simulate(DefaultAt(10e-6));
    const SimulationResult run = Simulate(DefaultAt(h));
    const auto& Fa = ref.series.column("F");
    const auto& Fb = run.series.column("F");
    max_force = 0.0;
    for (std::size_t i = 0; i < std::min(Fa.size(), Fb.size()); ++i) {
      max_force = std::max(max_force, std::abs(Fa[i] - Fb[i]));
    }
    max_peak = 0.0;
    for (std::size_t i = 0; i < std::min(ref.switches.size(), run.switches.size()); ++i) {
      max_peak = std::max(max_peak, std::abs(ref.switches[i].peak_force_deviation -
                                             run.switches[i].peak_force_deviation));
    }
    if (Fa.size() != Fb.size() || ref.switches.size() != run.switches.size()) {
      state.SkipWithError("the runs differ in length");
    }
  }
  state.counters["max_force_difference_N"] = max_force;
  state.counters["max_peak_difference_N"] = max_peak;
}
BENCHMARK(BM_PlantStepForceError)
    ->Arg(20)
    ->Arg(25)
    ->Arg(50)
    ->Arg(100)
    ->Iterations(1)
    ->Unit(benchmark::kMillisecond);

}  // namespace
}  // namespace bumpless::optim

BENCHMARK_MAIN();
