// Core benchmarks (issue 2): simulation speed at plant steps 10 us and 50 us on the default
// 10 s scenario, the force difference between the two, controller evaluation cost, and heap
// allocations inside the stepping loop. Not run by ctest:
//   ./build/release/tests/benchmarks/core_benchmark
#include <atomic>
#include <cmath>
#include <cstdlib>
#include <new>

#include <benchmark/benchmark.h>

#include "bumpless/core/controllers.h"
#include "bumpless/core/simulator.h"

namespace {
std::atomic<long> g_allocations{0};
}  // namespace

// Counting replacements of the global allocation functions (malloc/free underneath, which GCC
// cannot see through: the pairing is correct).
#pragma GCC diagnostic ignored "-Wmismatched-new-delete"

void* operator new(std::size_t n) {
  g_allocations.fetch_add(1, std::memory_order_relaxed);
  if (void* p = std::malloc(n ? n : 1)) return p;
  throw std::bad_alloc();
}
void operator delete(void* p) noexcept { std::free(p); }
void operator delete(void* p, std::size_t) noexcept { std::free(p); }

namespace bumpless {
namespace {

// The default scenario of DESIGN.md section 6: the first force phase with its dead zone, the
// return, 10 s in all with the paper's fixed layout (naive switching keeps the length fixed).
Scenario TenSecondScenario(double plant_step) {
  Scenario s = DefaultScenario();
  s.switching.policy = SwitchPolicy::kFixed;
  s.switching.fixed_width = 0.0;
  s.program.segments = {HoldSegment{0.5}, MoveSegment{0.05, 1.5}, HoldSegment{0.1},
                        ForceSineSegment{50.0, 1.0, 6.0, 0.0}, HoldSegment{0.4},
                        MoveSegment{0.0, 1.0}, HoldSegment{0.5}};
  s.simulation.plant_step = plant_step;
  return s;
}

void BM_Simulate(benchmark::State& state) {
  const double h = static_cast<double>(state.range(0)) * 1e-6;
  const Scenario s = TenSecondScenario(h);
  double simulated = 0.0;
  for (auto _ : state) {
    const SimulationResult r = Simulate(s);
    benchmark::DoNotOptimize(r.series.rows());
    simulated += r.series.column("t").back();
  }
  state.counters["realtime_factor"] =
      benchmark::Counter(simulated, benchmark::Counter::kIsRate);  // simulated s per wall s
}
BENCHMARK(BM_Simulate)->Arg(10)->Arg(50)->Unit(benchmark::kMillisecond)->UseRealTime();

void BM_ForceDifference10vs50us(benchmark::State& state) {
  double max_diff = 0.0;
  for (auto _ : state) {
    const SimulationResult a = Simulate(TenSecondScenario(10e-6));
    const SimulationResult b = Simulate(TenSecondScenario(50e-6));
    const auto& Fa = a.series.column("F");
    const auto& Fb = b.series.column("F");
    max_diff = 0.0;
    for (std::size_t i = 0; i < std::min(Fa.size(), Fb.size()); ++i) {
      max_diff = std::max(max_diff, std::abs(Fa[i] - Fb[i]));
    }
  }
  state.counters["max_force_difference_N"] = max_diff;
}
BENCHMARK(BM_ForceDifference10vs50us)->Iterations(1)->Unit(benchmark::kMillisecond);

void BM_PositionLaw(benchmark::State& state) {
  const PlantParams p = DefaultPlant();
  const PositionController law(p, ControllerOptions{});
  State x = EquilibriumState(p, 0.01);
  x[kV] = 0.02;
  PositionReference r{0.011, 0.01, 0.1, 1.0};
  for (auto _ : state) {
    benchmark::DoNotOptimize(x);
    benchmark::DoNotOptimize(law.Compute(x, r).u);
  }
}
BENCHMARK(BM_PositionLaw);

void BM_ForceLaw(benchmark::State& state) {
  const PlantParams p = DefaultPlant();
  const ForceController law(p, ControllerOptions{});
  State x = EquilibriumState(p, 0.01);
  x[kV] = 0.02;
  ForceReference r{70.0, 10.0};
  for (auto _ : state) {
    benchmark::DoNotOptimize(x);
    benchmark::DoNotOptimize(law.Compute(x, r).u);
  }
}
BENCHMARK(BM_ForceLaw);

// Allocations of a whole run minus those of a run 10x shorter: what the stepping loop adds.
void BM_AllocationsInTheLoop(benchmark::State& state) {
  long extra = 0;
  for (auto _ : state) {
    Scenario shortrun = TenSecondScenario(10e-6), longrun = TenSecondScenario(10e-6);
    shortrun.simulation.t_end = 1.0;
    longrun.simulation.t_end = 10.0;
    const long a0 = g_allocations.load();
    benchmark::DoNotOptimize(Simulate(shortrun).series.rows());
    const long a1 = g_allocations.load();
    benchmark::DoNotOptimize(Simulate(longrun).series.rows());
    const long a2 = g_allocations.load();
    extra = (a2 - a1) - (a1 - a0);
  }
  state.counters["allocations_per_9s_of_stepping"] = static_cast<double>(extra);
}
BENCHMARK(BM_AllocationsInTheLoop)->Iterations(1)->Unit(benchmark::kMillisecond);

}  // namespace
}  // namespace bumpless

BENCHMARK_MAIN();
