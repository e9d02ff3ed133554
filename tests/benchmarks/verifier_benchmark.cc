// Wall time of the verifier per bound and box of the shipped verification set, 8 starts
// (target < 2 s each), and of the peak-gain verification. Not run by ctest.
//
//   ./build/release/tests/benchmarks/verifier_benchmark
//   (one iteration each: --benchmark_min_time is not needed, every case is ~1 s)
#include <benchmark/benchmark.h>

#include <string>
#include <vector>

#include "bumpless/app/default_boxes.h"
#include "bumpless/io/verification_boxes.h"
#include "bumpless/core/simulator.h"
#include "bumpless/optim/verifier.h"

namespace bumpless::optim {
namespace {

const io::VerificationSet& Set() {
  static const io::VerificationSet set = io::ReadVerificationBoxesString(
      app::DefaultVerificationBoxesToml(), app::kDefaultBoxesName, DefaultScenario());
  return set;
}

void BM_VerifyConvergenceBound(benchmark::State& state, int index, int bound_kind) {
  const io::VerificationCase& c = Set().residual[static_cast<size_t>(index)];
  const ConvergenceBound bound = bound_kind == 0 ? CorrectedClosedFormBound()
                                 : bound_kind == 1
                                     ? PaperPrintedCaseOneBound()
                                     : ScaledBound(CorrectedClosedFormBound(), 1.0 / 1.5);
  VerifierOptions o;
  o.starts = 8;
  int iterations = 0, sub_problems = 0, exact = 0, quasi_newton = 0, intervals = 0;
  for (auto _ : state) {
    const ConvergenceVerification r = VerifyConvergenceBound(c.box, bound, o);
    intervals = r.intervals;
    benchmark::DoNotOptimize(r.margin_y);
    state.SetLabel(std::string(ToString(r.verdict)) + " " + std::to_string(r.starts_converged) +
                   "/" + std::to_string(r.starts_total));
    iterations = exact = quasi_newton = 0;
    sub_problems = static_cast<int>(r.sub_problems.size());
    for (const SubProblemReport& s : r.sub_problems) {
      iterations += s.iterations;
      exact += s.exact_hessian_iterations;
      quasi_newton += s.quasi_newton ? 1 : 0;
    }
  }
  state.counters["ipopt_iterations"] = iterations;
  state.counters["exact_hessian_iterations"] = exact;
  state.counters["quasi_newton_solves"] = quasi_newton;
  state.counters["sub_problems"] = sub_problems;
  state.counters["intervals"] = intervals;
}

void BM_VerifyPeakGains(benchmark::State& state) {
  VerifierOptions o;
  o.starts = 8;
  int iterations = 0, sub_problems = 0;
  for (auto _ : state) {
    const PeakGainVerification r = VerifyPeakGains(*Set().peak_gains, ComputedPeakGainBound(), o);
    benchmark::DoNotOptimize(r.margin);
    state.SetLabel(std::string(ToString(r.verdict)));
    iterations = 0;
    sub_problems = static_cast<int>(r.sub_problems.size());
    for (const SubProblemReport& s : r.sub_problems) iterations += s.iterations;
  }
  state.counters["ipopt_iterations"] = iterations;
  state.counters["sub_problems"] = sub_problems;
}

int Register() {
  const char* names[] = {"closed_form", "paper_printed", "closed_form_div_1.5"};
  for (int kind = 0; kind < 3; ++kind) {
    for (size_t i = 0; i < Set().residual.size(); ++i) {
      const io::VerificationCase& c = Set().residual[i];
      const std::string name = std::string("VerifyConvergenceBound/") + names[kind] + "/" +
                               c.box.name + "/" + std::string(ToString(c.model));
      benchmark::RegisterBenchmark(name.c_str(), BM_VerifyConvergenceBound, static_cast<int>(i),
                                   kind)
          ->Unit(benchmark::kMillisecond)
          ->Iterations(1);
    }
  }
  benchmark::RegisterBenchmark("VerifyPeakGains", BM_VerifyPeakGains)
      ->Unit(benchmark::kMillisecond)
      ->Iterations(1);
  return 0;
}
const int kRegistered = Register();

}  // namespace
}  // namespace bumpless::optim

BENCHMARK_MAIN();
