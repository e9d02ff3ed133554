// Core benchmarks (issue 2): simulation speed at plant steps 10 us and 50 us on the default
// 10 s scenario, the force difference between the two, controller evaluation cost, the
// sub-step metric and the re-initialised path per control period, the friction analysis, and
// heap allocations inside the stepping loop. Not run by ctest:
//   ./build/release/tests/benchmarks/core_benchmark
#include <atomic>
#include <cmath>
#include <cstdlib>
#include <new>

#include <benchmark/benchmark.h>

#include "bumpless/core/controllers.h"
#include "bumpless/core/friction.h"
#include "bumpless/core/integrator.h"
#include "bumpless/core/metrics.h"
#include "bumpless/core/plant.h"
#include "bumpless/core/simulator.h"
#include "bumpless/core/trajectory.h"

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
void operator delete(void* p) noexcept {
  std::free(p);
}
void operator delete(void* p, std::size_t) noexcept {
  std::free(p);
}

namespace bumpless {
namespace {

// The default scenario of DESIGN.md section 6: the first force phase with its dead zone, the
// return, 10 s in all with the paper's fixed layout (naive switching keeps the length fixed).
Scenario TenSecondScenario(double plant_step) {
  Scenario s = DefaultScenario();
  s.switching.policy = SwitchPolicy::kFixed;
  s.switching.fixed_width = 0.0;
  s.program.segments = {HoldSegment{0.5}, MoveSegment{0.05, 1.5},
                        HoldSegment{0.1}, ForceSineSegment{50.0, 1.0, 6.0, 0.0},
                        HoldSegment{0.4}, MoveSegment{0.0, 1.0},
                        HoldSegment{0.5}};
  s.simulation.plant_step = plant_step;
  return s;
}

// range(1): the valve model (0 static, 1 first order, 2 second order; 150 Hz, zeta 0.7).
void BM_Simulate(benchmark::State& state) {
  const double h = static_cast<double>(state.range(0)) * 1e-6;
  Scenario s = TenSecondScenario(h);
  s.plant.valve = static_cast<ValveModel>(state.range(1));
  s.plant.valve_bandwidth = 150.0;
  double simulated = 0.0;
  for (auto _ : state) {
    const SimulationResult r = Simulate(s);
    benchmark::DoNotOptimize(r.series.rows());
    simulated += r.series.column("t").back();
  }
  state.counters["realtime_factor"] =
      benchmark::Counter(simulated, benchmark::Counter::kIsRate);  // simulated s per wall s
}
BENCHMARK(BM_Simulate)
    ->Args({10, 0})
    ->Args({50, 0})
    ->Args({10, 1})
    ->Args({10, 2})
    ->Unit(benchmark::kMillisecond)
    ->UseRealTime();

// The default program (DefaultScenario: analytic sampled dead zones, 10 us plant step) with
// range(0) the valve model (0 static, 1 first order, 2 second order; 150 Hz, zeta 0.7; known to
// the controllers, as after commissioning): simulated seconds per wall-clock second (issue 17).
void BM_SimulateDefaultProgram(benchmark::State& state) {
  Scenario s = DefaultScenario();
  s.plant.valve = static_cast<ValveModel>(state.range(0));
  s.plant.valve_bandwidth = 150.0;
  s.plant.valve_damping = 0.7;
  double simulated = 0.0;
  for (auto _ : state) {
    const SimulationResult r = Simulate(s);
    if (!r.ok()) state.SkipWithError(r.message.c_str());
    benchmark::DoNotOptimize(r.series.rows());
    simulated += r.series.column("t").back();
  }
  state.counters["realtime_factor"] =
      benchmark::Counter(simulated, benchmark::Counter::kIsRate);  // simulated s per wall s
}
BENCHMARK(BM_SimulateDefaultProgram)
    ->Arg(0)
    ->Arg(1)
    ->Arg(2)
    ->Unit(benchmark::kMillisecond)
    ->UseRealTime();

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

// The default force law (the sampled-data law: its linear solution and the two nonlinear
// periods of its prediction, controllers.h) per control period; range(0) the friction F_C =
// F_S in the model [N] (20: a steeper friction slope, the same work at the default Ts).
void BM_ForceLaw(benchmark::State& state) {
  PlantParams p = DefaultPlant();
  p.F_C = p.F_S = static_cast<double>(state.range(0));
  const ForceController law(p, ControllerOptions{});
  State x = EquilibriumState(p, 0.01);
  x[kV] = 0.02;
  ForceReference r{70.0, 10.0};
  for (auto _ : state) {
    benchmark::DoNotOptimize(x);
    benchmark::DoNotOptimize(law.Compute(x, r).u);
  }
}
BENCHMARK(BM_ForceLaw)->Arg(0)->Arg(20);

// One RK4 step of the plant alone (four PlantDerivative evaluations), each step starting from
// the last: the latency of the simulator's inner loop without the control period's work.
void BM_PlantRk4Step(benchmark::State& state) {
  const PlantParams p = DefaultPlant();
  State x = EquilibriumState(p, 0.01);
  x[kV] = 0.01;
  const double u = 0.2, h = 50e-6;
  const auto rhs = [&p, u](const State& s) { return PlantDerivative(p, s, u); };
  const State x0 = x;
  long n = 0;
  for (auto _ : state) {
    x = Rk4Step(rhs, x, h);
    if (++n % 1000 == 0) x = x0;  // stay near the operating point
    benchmark::DoNotOptimize(x);
  }
}
BENCHMARK(BM_PlantRk4Step);

// The same with the spool states: N = 5 (first order) and 6 (second order), 150 Hz.
template <int N>
void BM_ValvePlantRk4Step(benchmark::State& state) {
  PlantParams p = DefaultPlant();
  p.valve = N == 5 ? ValveModel::kFirstOrder : ValveModel::kSecondOrder;
  p.valve_bandwidth = 150.0;
  PlantStateT<double, N> x = JoinState<N>(EquilibriumState(p, 0.01), ValveState(0.02, 1.0));
  x[kV] = 0.01;
  const double u = 0.2, h = 50e-6;
  const auto rhs = [&p, u](const PlantStateT<double, N>& s) { return PlantDerivative(p, s, u); };
  const PlantStateT<double, N> x0 = x;
  long n = 0;
  for (auto _ : state) {
    x = Rk4Step(rhs, x, h);
    if (++n % 1000 == 0) x = x0;
    benchmark::DoNotOptimize(x);
  }
}
BENCHMARK(BM_ValvePlantRk4Step<5>);
BENCHMARK(BM_ValvePlantRk4Step<6>);

// The floor under any RK4 step of this model: the dependent chain that one chamber pressure
// alone imposes, per stage x_s = x + c h k (a multiply-add), the orifice root sqrt(pP - p_s),
// the flow and the pressure rate (a multiply-add and a multiply), four stages in sequence, and
// nothing else (no second chamber, no mechanics, no division). The simulator's step cannot be
// faster than this; at a 50 us plant step, 1 ms of simulation costs at least 20 of them.
void BM_Rk4LatencyFloor(benchmark::State& state) {
  double p1 = 1e7, k = 0.0;
  const double pP = 2.1e7, h = 25e-6, flow = 1e-7, leak = 1e-5, gain = 1e8;
  long n = 0;
  for (auto _ : state) {
    double ks[4];
    double kprev = k;
    for (int stage = 0; stage < 4; ++stage) {
      const double ps = p1 + h * kprev;
      kprev = gain * (flow * std::sqrt(pP - ps) - leak);
      ks[stage] = kprev;
    }
    k = ks[3];
    p1 += (h / 6.0) * (ks[0] + 2.0 * ks[1] + 2.0 * ks[2] + ks[3]) * 1e-9;
    if (++n % 1000 == 0) p1 = 1e7;
    benchmark::DoNotOptimize(p1);
  }
}
BENCHMARK(BM_Rk4LatencyFloor);

// The sub-step switching metric (metrics.h) for one control period at the default 10 us plant
// step: one Record and 99 RecordSubStep calls, with no window open (Arg 0: between switches and
// moves), a switch back's window (Arg 1) or a switch to force's (Arg 2: the costly case, the
// hold-ripple floor of switch_floor.h on top). One iteration is one control period.
void BM_SubStepMetricPerControlPeriod(benchmark::State& state) {
  const PlantParams p = DefaultPlant();
  const bool window = state.range(0) != 0;
  MetricsRecorder rec(p, p, 1e-3, window ? 1e9 : 0.0, 4);
  SupervisorOutput out;
  out.mode = state.range(0) == 2 ? Mode::kForce : Mode::kPosition;
  out.position = {0.05, 0.0, 0.0, 0.0};
  out.force = {LoadForce(p, 0.05, 0.0) + p.M * 2.0, 0.0};  // a_expected = 2 m/s^2 (to force)
  State x = EquilibriumState(p, 0.05);
  out.switched = true;
  rec.Record(0.0, x, 0.0, out, 0.0, 0);
  out.switched = false;
  constexpr int kSubSteps = 100;
  constexpr double Ts = 1e-3, h = Ts / kSubSteps;
  double t = Ts;
  for (auto _ : state) {
    rec.Record(t, x, 0.01, out, 0.0, 0);
    for (int i = 1; i < kSubSteps; ++i) {
      x[kV] = 1e-6 * i;
      rec.RecordSubStep(t + i * h, x, 0.01 * i, TrackedReference(out));
    }
    t += Ts;
    benchmark::DoNotOptimize(rec.switches().data());
  }
}
BENCHMARK(BM_SubStepMetricPerControlPeriod)->Arg(0)->Arg(1)->Arg(2);

// The re-initialised switch back (issue 14): planning the path at the switch (once per switch
// back: the bisection on T within the program's jerk), and evaluating it (once per control
// period while it runs).
void BM_PlanRestingPath(benchmark::State& state) {
  const double j_max = ProgramPeakJerk(DefaultProgram());
  for (auto _ : state) {
    const PathPlan plan = PlanRestingPath(0.0, 0.0315, 1.5e-3, -0.01, 0.05, j_max, 3.0, 0.16, 20.0);
    benchmark::DoNotOptimize(plan.path.c[7]);
  }
}
BENCHMARK(BM_PlanRestingPath)->Unit(benchmark::kMicrosecond);

void BM_RestingPathPerControlPeriod(benchmark::State& state) {
  const RestingPath p = MakeRestingPath(0.0, 2.5, 0.0315, 1.5e-3, -0.01, 0.0, 0.05);
  double t = 0.0;
  for (auto _ : state) {
    benchmark::DoNotOptimize(p.Evaluate(t).j);
    t = t < 2.5 ? t + 1e-3 : 0.0;
  }
}
BENCHMARK(BM_RestingPathPerControlPeriod);

// The friction analysis of one force phase (friction.h), once per phase before the run.
void BM_AnalyseResidualFriction(benchmark::State& state) {
  PlantParams plant = DefaultPlant();
  plant.F_C = plant.F_S = 5.0;
  PlantParams model = plant;
  model.F_C = model.F_S = 0.0;  // the limit-cycle case: the describing-function root too
  for (auto _ : state) {
    benchmark::DoNotOptimize(
        AnalyseResidualFriction(plant, model, ControllerOptions{}, 0.05, 0.01).cycle_velocity);
  }
}
BENCHMARK(BM_AnalyseResidualFriction)->Unit(benchmark::kMicrosecond);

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
