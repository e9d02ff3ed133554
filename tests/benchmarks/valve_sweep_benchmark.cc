// The valve sweep of issue 17 as a table (the acceptance test tests/optim/valve_sweep_test.cc
// asserts it): second order 100/150/200/300 Hz (zeta 0.7) and first order 100/200/300 Hz,
// k in {1e3, 1e4, 1e5} N/m, the default program, the valve known to the laws and the analysis.
// Per configuration: the sampled-loop verdict, the run with the valve-aware analytic dead zones
// (worst switch peak over both directions, force RMS against the static valve's), and for an
// unstable one the simulation check of the unstable loop and a tuned gain set. Then the
// baseline (the valve unknown to the laws and the analysis). Not run by ctest:
//   ./build/release/tests/benchmarks/valve_sweep_benchmark [evaluations]
#include <chrono>
#include <cstdio>
#include <cstdlib>

#include "valve_sweep.h"

using namespace bumpless;
using namespace bumpless::optim;

int main(int argc, char** argv) {
  const int evaluations = argc > 1 ? std::atoi(argv[1]) : 40;
  const auto t0 = std::chrono::steady_clock::now();
  std::vector<ValveCase> cases;
  for (double k : {1e3, 1e4, 1e5}) {
    cases.push_back({ValveModel::kStatic, 0.0, k});
    for (double f : {100.0, 150.0, 200.0, 300.0}) cases.push_back({ValveModel::kSecondOrder, f, k});
    for (double f : {100.0, 200.0, 300.0}) cases.push_back({ValveModel::kFirstOrder, f, k});
  }
  const double F_tol = DefaultScenario().switching.F_tol;
  std::printf("valve sweep: default program, F_tol = %g N, peaks over both switch directions\n\n",
              F_tol);
  std::printf("%-24s %-8s %8s %8s %9s %9s %8s %7s  %s\n", "configuration", "analysis", "rho",
              "M_eff", "peak [N]", "back [N]", "RMS [N]", "xstatic", "unstable: check / tune");
  double static_rms = 0.0;
  int stable_ok = 0, stable_total = 0, unstable_confirmed = 0, unstable_total = 0, tuned_ok = 0;
  for (const ValveCase& c : cases) {
    const Scenario s = ValveScenario(c);
    const LoopVerdict v = AnalyseLoops(s);
    const SampledResidualModel r =
        AnalyseSampledForceLoop(s.plant, s.plant, s.controller, ForcePhasePositions(s.program)[0]);
    const RunSummary run = Summarise(Simulate(s));
    if (c.valve == ValveModel::kStatic) static_rms = run.force_rms;
    std::printf("%-24s %-8s %8.5f %8.3f %9.3g %9.3g %8.3g %7.2f", Name(c).c_str(),
                v.stable ? "stable" : "UNSTABLE", v.spectral_radius, r.load.M, run.max_peak,
                run.max_peak_back, run.force_rms, run.force_rms / static_rms);
    if (v.stable) {
      ++stable_total;
      stable_ok += run.completed && run.max_peak <= F_tol;
      std::printf("  %s\n",
                  run.completed && run.max_peak <= F_tol ? "within F_tol" : "EXCEEDS F_tol");
      continue;
    }
    ++unstable_total;
    const LoopGrowth g =
        SimulatedLoopGrowth(s.plant, s.plant, s.controller, v.worst_y_sp, v.worst_loop, 3000);
    const bool confirmed = g.per_period > 0.0;
    unstable_confirmed += confirmed;
    std::printf("  %s; sim growth %.3g/period vs ln(rho) %.3g (%s)", v.what.c_str(), g.per_period,
                std::log(v.spectral_radius), confirmed ? "confirmed" : "NOT confirmed");
    const TuneResult t = Tune(ValveTuneOptions(s, evaluations));
    if (!t.ok()) {
      std::printf("; tune %s: %s\n", ToString(t.status).data(), t.message.c_str());
      continue;
    }
    Scenario tuned = s;
    tuned.controller = t.gains_after;
    const LoopVerdict tv = AnalyseLoops(tuned);
    const RunSummary tr = Summarise(Simulate(tuned));  // the base's 10 us plant step
    const bool ok = tv.stable && tr.completed && tr.max_peak <= F_tol;
    tuned_ok += ok;
    std::printf(
        "; tuned (%d evaluations) K_f = %.0f 1/s, force_valve_lead = %.2f: rho "
        "%.5f, peak %.3g N (back %.3g N), RMS %.3g N (x%.2f) %s\n",
        t.evaluations, t.gains_after.force.K_f, t.gains_after.force.valve_lead, tv.spectral_radius,
        tr.max_peak, tr.max_peak_back, tr.force_rms, tr.force_rms / static_rms,
        ok ? "stable, within F_tol" : "NOT OK");
  }
  std::printf(
      "\nstable: %d of %d within F_tol; unstable: %d of %d confirmed by simulation, %d tuned "
      "stable and within F_tol\n",
      stable_ok, stable_total, unstable_confirmed, unstable_total, tuned_ok);

  std::printf("\nbaseline: the valve unknown to the laws and the analysis (static model)\n");
  for (double k : {1e3, 1e4, 1e5}) {
    for (double f : {150.0, 200.0, 300.0}) {
      const ValveCase c{ValveModel::kSecondOrder, f, k};
      const RunSummary blind = Summarise(Simulate(ValveScenario(c, false)));
      std::printf("%-24s peak %9.3g N (back %9.3g N), RMS %8.3g N %s\n", Name(c).c_str(),
                  blind.max_peak, blind.max_peak_back, blind.force_rms,
                  blind.max_peak > F_tol ? "exceeds F_tol" : "within F_tol");
    }
  }
  std::printf("\nwall time %.1f s\n",
              std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count());
  return 0;
}
