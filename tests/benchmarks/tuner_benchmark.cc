// Tuner benchmarks (issue 5). Not run by ctest:
//   ./build/release/tests/benchmarks/tuner_benchmark
// Targets: dead-zone-only search on the default scenario < 1 s; joint tuning over the
// 3-stiffness grid on 2 threads < 60 s (goal < 10 s). Counters: simulations per second (a
// "simulation" is a run from t = 0 or from a checkpoint), evaluations, objective before/after.
#include <benchmark/benchmark.h>

#include "bumpless/optim/tuner.h"

namespace bumpless::optim {
namespace {

void BM_DeadZoneSearchDefaultScenario(benchmark::State& state) {
  TuneOptions o = DefaultTuneOptions(DefaultScenario());
  o.threads = static_cast<int>(state.range(0));
  int simulations = 0;
  for (auto _ : state) {
    const DeadZoneSearchResult r = FindMinimalDeadZones(o);
    benchmark::DoNotOptimize(r.dead_zones.data());
    simulations += r.simulations;
    state.counters["width0_s"] = r.dead_zones.at(0).minimal_width;
    state.counters["width1_s"] = r.dead_zones.at(1).minimal_width;
  }
  state.counters["simulations_per_s"] =
      benchmark::Counter(simulations, benchmark::Counter::kIsRate);
}
BENCHMARK(BM_DeadZoneSearchDefaultScenario)
    ->Arg(1)
    ->Arg(2)
    ->Unit(benchmark::kMillisecond)
    ->UseRealTime();

void BM_JointTuningThreeStiffnesses(benchmark::State& state) {
  TuneOptions o = DefaultTuneOptions(DefaultScenario());
  o.grid.stiffness = {1000.0, 3000.0, 10000.0};
  o.solver.max_evaluations = static_cast<int>(state.range(0));
  o.threads = 2;
  int simulations = 0;
  for (auto _ : state) {
    const TuneResult r = Tune(o);
    simulations += r.simulations;
    state.counters["evaluations"] = r.evaluations;
    state.counters["objective_initial_s"] = r.objective_initial;
    state.counters["objective_best_s"] = r.objective_best;
    state.counters["feasible"] = r.best_feasible;
  }
  state.counters["simulations_per_s"] =
      benchmark::Counter(simulations, benchmark::Counter::kIsRate);
}
BENCHMARK(BM_JointTuningThreeStiffnesses)
    ->Arg(25)
    ->Arg(150)
    ->Iterations(1)
    ->Unit(benchmark::kMillisecond)
    ->UseRealTime();

}  // namespace
}  // namespace bumpless::optim
BENCHMARK_MAIN();
