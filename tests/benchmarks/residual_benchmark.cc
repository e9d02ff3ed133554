// Timings of the residual analysis: the closed-form T_res (real-time budget < 5 us per call),
// the exact worst-case search and the sampled-data model. Not run by ctest.
//
//   ./build/release/tests/benchmarks/residual_benchmark
#include <benchmark/benchmark.h>

#include <cmath>

#include "bumpless/core/residual.h"
#include "bumpless/core/sampled_model.h"

namespace bumpless {
namespace {

constexpr ResidualTolerances kTolerances{1e-5, 1e-4, 1e-3};  // [m], [m/s], [N]
constexpr ResidualState kState{1e-3, 1e-2};                  // [m], [m/s]

// The bench (complex roots), critically damped (double root) and overdamped (real roots).
ResidualLoad Load(int root_case) {
  const ResidualLoad bench{5.9, 100.0, 1000.0};
  const double critical = 2.0 * std::sqrt(bench.k * bench.M);
  switch (root_case) {
    case 1:
      return {bench.M, critical, bench.k};
    case 2:
      return {bench.M, 3.0 * critical, bench.k};
    default:
      return bench;
  }
}

void BM_ClosedFormConvergenceTime(benchmark::State& state) {
  const ResidualLoad load = Load(static_cast<int>(state.range(0)));
  ResidualState x0 = kState;
  for (auto _ : state) {
    benchmark::DoNotOptimize(x0);
    const ConvergenceTime r = ClosedFormConvergenceTime(load, kTolerances, x0);
    benchmark::DoNotOptimize(r.T);
  }
}
BENCHMARK(BM_ClosedFormConvergenceTime)->Arg(0)->Arg(1)->Arg(2)->ArgName("case");

void BM_ExactConvergenceTime(benchmark::State& state) {
  const ResidualLoad load = Load(static_cast<int>(state.range(0)));
  for (auto _ : state) {
    const ConvergenceTime r = ExactConvergenceTime(load, kTolerances, kState);
    benchmark::DoNotOptimize(r.T);
  }
  state.SetLabel("time_tolerance 1e-9 s");
}
BENCHMARK(BM_ExactConvergenceTime)
    ->Arg(0)
    ->Arg(1)
    ->Arg(2)
    ->ArgName("case")
    ->Unit(benchmark::kMicrosecond);

void BM_AnalyseSampledForceLoop(benchmark::State& state) {
  const PlantParams plant = DefaultPlant();
  const ControllerOptions options =
      state.range(0) == 0 ? PaperControllerOptions() : ControllerOptions{};
  for (auto _ : state) {
    const SampledResidualModel m = AnalyseSampledForceLoop(plant, plant, options, 0.05);
    benchmark::DoNotOptimize(m.load.M);
  }
}
BENCHMARK(BM_AnalyseSampledForceLoop)
    ->Arg(0)
    ->Arg(1)
    ->ArgName("defaults")
    ->Unit(benchmark::kMicrosecond);

void BM_ComputePeakGains(benchmark::State& state) {
  const PlantParams plant = DefaultPlant();
  for (auto _ : state) {
    const PeakGains g = ComputePeakGains(plant, PositionGains{});
    benchmark::DoNotOptimize(g.kappa_y);
  }
}
BENCHMARK(BM_ComputePeakGains)->Unit(benchmark::kMicrosecond);

}  // namespace
}  // namespace bumpless

BENCHMARK_MAIN();
