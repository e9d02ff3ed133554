// Identification benchmarks (Google Benchmark; not run by ctest).
//   build/release/tests/benchmarks/identification_benchmark
// Targets (issue 4): shooting on a 1e5-sample log with 8 free parameters < 10 s on one core;
// the equation-error method on the same log < 0.5 s. The log is the commissioning run of
// data/logs (Simulate of the acceptance bench, synthetic_log.h) with its program repeated 11
// times, cut at 1e5 samples (100 s at 1 kHz), made once outside the timing.
//
// Measured (CPU time, 2-core VM shared with other builds, load average ~6, so absolute numbers
// are inflated by ~1.3x; the commit before the Schur covariance and the Jet changes, run on the
// same log and conditions, gave 8 free 13.3-14.1 s, 4 free 11.8-15.0 s, no covariance 9.3-11.7 s):
//   BM_Shooting8Free                 7.3 s   (covariance from the Schur complement: ~0.8 s)
//   BM_Shooting8FreeCeresCovariance  10.2 s  (ceres::Covariance: ~3.7 s)
//   BM_Shooting4Free                 4.8-5.8 s (Jet<8>)
//   BM_Shooting8FreeNoCovariance     6.1-6.5 s
//   BM_EquationError                 0.15 s
// The robust interval and the window check apart (2026-12-24, load average ~11, CPU time, mean of
// 3 with --benchmark_repetitions=3; the (1, 4) rows from one run):
//   BM_Shooting4FreeChecks/0/0   3.37 s   (estimate and covariance)
//   BM_Shooting4FreeChecks/1/0   3.35 s   (+ HAC interval: no cost above the noise, < 1 %)
//   BM_Shooting4FreeChecks/1/4   5.08 s   (+ 4-window check: +1.7 s, +50 %)
//   BM_EquationErrorChecks/0/0   35.8 ms
//   BM_EquationErrorChecks/1/0   36.8 ms  (+ HAC interval: +1.0 ms, +3 %)
//   BM_EquationErrorChecks/1/4   74.1 ms  (+ 4-window check: +37 ms, about 2x)
// The shooting solve segment by segment (segment_solver.h, issue 16 long logs; 2026-12-24, load
// average ~12, CPU time, one run each; the rows above were Ceres on the whole Jacobian):
//   BM_Shooting4FreeChecks/0/0   2.02 s   (3.37 s before: 49,500 samples/s against 29,700)
//   BM_Shooting4FreeChecks/1/4   3.09 s   (5.08 s before)
//   BM_Shooting4Free             3.10 s   (10 iterations)
//   BM_Shooting8Free             6.21 s   (11 iterations)
// Peak memory: 120 B per sample (tests/apps/long_log_cli_test.cc, a 1-hour 1 kHz log: 452 MB).
// The instrumental-variable estimates streamed (issue 16, long logs; 2026-12-24, load average
// ~8, CPU time, --benchmark_min_time=2, the frozen binaries of the commit before and after run
// alternately, twice each):
//   BM_EquationErrorInstrument/0  173-180 k samples/s before, 325-327 k after (--iv-reference --zoh)
//   BM_EquationErrorInstrument/1  182 k samples/s before, 418 k after (--iv-lag 60)
#include <cstdint>
#include <vector>

#include <benchmark/benchmark.h>

#include "bumpless/identification/estimation.h"
#include "synthetic_log.h"

namespace bumpless::identification {
namespace {

const Log& BenchmarkLog() {
  static const Log log = [] {
    Scenario s = testing::CommissioningScenario();
    const std::vector<Segment> once = s.program.segments;
    for (int i = 1; i < 11; ++i) {
      s.program.segments.insert(s.program.segments.end(), once.begin(), once.end());
    }
    s.simulation.t_end = 99.999;  // samples t = 0 ... 99.999 s: 1e5
    return testing::SimulatedLog(s);
  }();
  return log;
}

void BM_Shooting8Free(benchmark::State& state) {
  const Log& log = BenchmarkLog();
  ShootingOptions o;
  o.initial = DefaultPlant();
  o.static_equals_coulomb = true;
  o.free = {"M", "k", "b", "F_C", "F_offset", "ra", "beta", "V0"};
  o.num_threads = 1;
  for (auto _ : state) {
    const IdentificationResult r = EstimateByShooting(log, o);
    benchmark::DoNotOptimize(r.final_cost);
    state.counters["iterations"] = r.iterations;
    state.counters["usable"] = r.ok();
    state.counters["k_rel_err"] = r.Parameter("k").value / 2500.0 - 1.0;
    state.counters["k_std_error"] = r.Parameter("k").std_error;
  }
}
BENCHMARK(BM_Shooting8Free)->Unit(benchmark::kSecond)->Iterations(1);

// The same with ceres::Covariance (SuiteSparseQR) instead of the Schur complement.
void BM_Shooting8FreeCeresCovariance(benchmark::State& state) {
  const Log& log = BenchmarkLog();
  ShootingOptions o;
  o.initial = DefaultPlant();
  o.static_equals_coulomb = true;
  o.free = {"M", "k", "b", "F_C", "F_offset", "ra", "beta", "V0"};
  o.covariance = CovarianceAlgorithm::kCeres;
  for (auto _ : state) {
    const IdentificationResult r = EstimateByShooting(log, o);
    benchmark::DoNotOptimize(r.final_cost);
    state.counters["k_std_error"] = r.Parameter("k").std_error;
  }
}
BENCHMARK(BM_Shooting8FreeCeresCovariance)->Unit(benchmark::kSecond)->Iterations(1);

// The acceptance set (4 free: Jet<8> instead of Jet<12>).
void BM_Shooting4Free(benchmark::State& state) {
  const Log& log = BenchmarkLog();
  ShootingOptions o;
  o.initial = DefaultPlant();
  o.static_equals_coulomb = true;
  o.free = {"k", "b", "F_C", "ra"};
  for (auto _ : state) {
    const IdentificationResult r = EstimateByShooting(log, o);
    benchmark::DoNotOptimize(r.final_cost);
    state.counters["iterations"] = r.iterations;
    state.counters["k_rel_err"] = r.Parameter("k").value / 2500.0 - 1.0;
  }
}
BENCHMARK(BM_Shooting4Free)->Unit(benchmark::kSecond)->Iterations(1);

// The same without the covariance (solve only), to separate the two costs.
void BM_Shooting8FreeNoCovariance(benchmark::State& state) {
  const Log& log = BenchmarkLog();
  ShootingOptions o;
  o.initial = DefaultPlant();
  o.static_equals_coulomb = true;
  o.free = {"M", "k", "b", "F_C", "F_offset", "ra", "beta", "V0"};
  o.compute_covariance = false;
  for (auto _ : state) {
    const IdentificationResult r = EstimateByShooting(log, o);
    benchmark::DoNotOptimize(r.final_cost);
    state.counters["iterations"] = r.iterations;
  }
}
BENCHMARK(BM_Shooting8FreeNoCovariance)->Unit(benchmark::kSecond)->Iterations(1);

void BM_EquationError(benchmark::State& state) {
  const Log& log = BenchmarkLog();
  EquationErrorOptions o;
  o.initial = DefaultPlant();
  o.static_equals_coulomb = true;
  o.free = {"M", "b", "k", "F_offset", "F_C"};
  for (auto _ : state) {
    const IdentificationResult r = EstimateMechanical(log, o);
    benchmark::DoNotOptimize(r.final_cost);
  }
}
BENCHMARK(BM_EquationError)->Unit(benchmark::kMillisecond);

// The cost of the robust interval and of the window check apart (issue 16, benchmark): the
// acceptance set with Args({robust, windows}): (0, 0) the estimate and the covariance only, (1, 0)
// with the HAC interval, (1, 4) with the 4-window check as `bumpless identify` runs it.
void BM_Shooting4FreeChecks(benchmark::State& state) {
  const Log& log = BenchmarkLog();
  ShootingOptions o;
  o.initial = DefaultPlant();
  o.static_equals_coulomb = true;
  o.free = {"k", "b", "F_C", "ra"};
  o.uncertainty.robust = state.range(0) != 0;
  o.uncertainty.windows = static_cast<int>(state.range(1));
  for (auto _ : state) {
    const IdentificationResult r = EstimateByShooting(log, o);
    benchmark::DoNotOptimize(r.final_cost);
    state.counters["k_robust_std_error"] = r.Parameter("k").robust_std_error;
  }
}
BENCHMARK(BM_Shooting4FreeChecks)
    ->Args({0, 0})
    ->Args({1, 0})
    ->Args({1, 4})
    ->Unit(benchmark::kSecond)
    ->Iterations(1);

void BM_EquationErrorChecks(benchmark::State& state) {
  const Log& log = BenchmarkLog();
  EquationErrorOptions o;
  o.initial = DefaultPlant();
  o.static_equals_coulomb = true;
  o.free = {"M", "b", "k", "F_offset", "F_C"};
  o.uncertainty.robust = state.range(0) != 0;
  o.uncertainty.windows = static_cast<int>(state.range(1));
  for (auto _ : state) {
    const IdentificationResult r = EstimateMechanical(log, o);
    benchmark::DoNotOptimize(r.final_cost);
  }
}
BENCHMARK(BM_EquationErrorChecks)
    ->Args({0, 0})
    ->Args({1, 0})
    ->Args({1, 4})
    ->Unit(benchmark::kMillisecond);

// The instrumental-variable estimates (issue 16, long logs), in samples per second: Arg 0 the
// reference instrument with the ZOH force average (`identify --iv-reference --zoh`), Arg 1 the
// instruments lagged by 60 samples (`--iv-lag 60`), each with the checks `identify` runs.
void BM_EquationErrorInstrument(benchmark::State& state) {
  const Log& log = BenchmarkLog();
  EquationErrorOptions o;
  o.initial = DefaultPlant();
  o.static_equals_coulomb = true;
  o.free = {"M", "b", "k", "F_offset", "F_C"};
  if (state.range(0) == 0) {
    o.reference = log.y_d;
    o.zoh_force = true;
  } else {
    o.instrument_lag = 60;
  }
  for (auto _ : state) {
    const IdentificationResult r = EstimateMechanical(log, o);
    benchmark::DoNotOptimize(r.final_cost);
    state.counters["M"] = r.Parameter("M").value;
  }
  state.SetItemsProcessed(state.iterations() * static_cast<std::int64_t>(log.size()));
}
BENCHMARK(BM_EquationErrorInstrument)->Arg(0)->Arg(1)->Unit(benchmark::kMillisecond);

// The discontinuity detection (log.h, issue 16): the detector alone in samples per second, and
// the estimates with it (Arg 1, the default) and without (Arg 0), so that its cost is measured
// against what it is part of.
void BM_FindDiscontinuities(benchmark::State& state) {
  const Log& log = BenchmarkLog();
  for (auto _ : state) {
    const std::vector<Discontinuity> d = FindDiscontinuities(log);
    benchmark::DoNotOptimize(d.data());
  }
  state.SetItemsProcessed(state.iterations() * static_cast<std::int64_t>(log.size()));
}
BENCHMARK(BM_FindDiscontinuities)->Unit(benchmark::kMillisecond);

void BM_EquationErrorDetection(benchmark::State& state) {
  const Log& log = BenchmarkLog();
  EquationErrorOptions o;
  o.initial = DefaultPlant();
  o.static_equals_coulomb = true;
  o.free = {"M", "b", "k", "F_offset", "F_C"};
  o.discontinuities.detect = state.range(0) != 0;
  for (auto _ : state) {
    const IdentificationResult r = EstimateMechanical(log, o);
    benchmark::DoNotOptimize(r.final_cost);
  }
  state.SetItemsProcessed(state.iterations() * static_cast<std::int64_t>(log.size()));
}
BENCHMARK(BM_EquationErrorDetection)->Arg(0)->Arg(1)->Unit(benchmark::kMillisecond);

void BM_Shooting4FreeDetection(benchmark::State& state) {
  const Log& log = BenchmarkLog();
  ShootingOptions o;
  o.initial = DefaultPlant();
  o.static_equals_coulomb = true;
  o.free = {"k", "b", "F_C", "ra"};
  o.uncertainty.windows = 0;
  o.discontinuities.detect = state.range(0) != 0;
  for (auto _ : state) {
    const IdentificationResult r = EstimateByShooting(log, o);
    benchmark::DoNotOptimize(r.final_cost);
  }
  state.SetItemsProcessed(state.iterations() * static_cast<std::int64_t>(log.size()));
}
BENCHMARK(BM_Shooting4FreeDetection)->Arg(0)->Arg(1)->Unit(benchmark::kSecond)->Iterations(1);

}  // namespace
}  // namespace bumpless::identification

BENCHMARK_MAIN();
