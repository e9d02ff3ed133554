// The valve sweep of issue 17 (acceptance; label slow): second order at 100, 150, 200 and
// 300 Hz (zeta 0.7) and first order at 100, 200 and 300 Hz, k in {1e3, 1e4, 1e5} N/m, the
// default program, the valve known to the laws and the analysis (valve_sweep.h, shared with
// tests/benchmarks/valve_sweep_benchmark.cc, which prints the table).
//   - every configuration the sampled-loop analysis calls stable keeps every switch, both
//     directions, within F_tol (sub-step maxima) with the valve-aware analytic dead zone;
//   - every configuration it calls unstable is confirmed by the nonlinear plant (the error
//     grows at the predicted rate) and has a tuned gain set that is stable and within F_tol;
//   - the valve-aware laws' force RMS is within 2x the static valve's at 150 Hz and above.
#include <cmath>
#include <cstdio>
#include <vector>

#include <gtest/gtest.h>

#include "valve_sweep.h"

namespace bumpless::optim {
namespace {

struct SweepRow {
  ValveCase c;
  LoopVerdict verdict;
  RunSummary run;  // filled by Simulated() only
};

std::vector<ValveCase> SweepCases() {
  std::vector<ValveCase> cases;
  for (double k : {1e3, 1e4, 1e5}) {
    for (double f : {100.0, 150.0, 200.0, 300.0}) cases.push_back({ValveModel::kSecondOrder, f, k});
    for (double f : {100.0, 200.0, 300.0}) cases.push_back({ValveModel::kFirstOrder, f, k});
  }
  return cases;
}

// The analysis of every configuration (cheap); gtest_discover_tests runs each test in its own
// process, so each test simulates only the rows it needs.
std::vector<SweepRow> Analysed() {
  std::vector<SweepRow> out;
  for (const ValveCase& c : SweepCases()) out.push_back({c, AnalyseLoops(ValveScenario(c)), {}});
  return out;
}

void Simulated(SweepRow& r) {
  r.run = Summarise(Simulate(ValveScenario(r.c)));
}

const double kFtol = DefaultScenario().switching.F_tol;

TEST(ValveSweepTest, EveryConfigurationCalledStableKeepsEverySwitchWithinFtol) {
  int stable = 0, withdrawn = 0;
  for (SweepRow& r : Analysed()) {
    if (!r.verdict.stable) {
      std::printf("%-26s UNSTABLE rho %.5f  %s (tuned below)\n", Name(r.c).c_str(),
                  r.verdict.spectral_radius, r.verdict.what.c_str());
      continue;
    }
    Simulated(r);
    std::printf("%-26s stable   rho %.5f  peak %.3f N (back %.3f N)  force RMS %.4f N%s\n",
                Name(r.c).c_str(), r.verdict.spectral_radius, r.run.max_peak, r.run.max_peak_back,
                r.run.force_rms,
                r.run.claims_withdrawn > 0 ? "  (residual watch withdrew a claim)" : "");
    ++stable;
    ASSERT_TRUE(r.run.completed) << Name(r.c) << ": " << r.run.message;
    EXPECT_TRUE(r.run.all_windows_complete) << Name(r.c);
    EXPECT_EQ(r.run.switches, 4) << Name(r.c);  // two force phases, both directions
    EXPECT_TRUE(r.run.dead_zones_feasible) << Name(r.c);
    EXPECT_LE(r.run.max_peak, kFtol) << Name(r.c);
    withdrawn += r.run.claims_withdrawn;
  }
  // The supervisor's residual watch (issue 14) may withdraw a claim whose measured peak is
  // within F_tol (a guard near the envelope's edge with the spool's lag): reported, not hidden.
  std::printf("claims withdrawn by the residual watch: %d\n", withdrawn);
  EXPECT_GE(stable, 1);
}

// The fast mode the issue names: a 100 Hz second-order valve at K_f = 1000 1/s, flagged even
// with the valve known to the laws (they cannot invert the lag of -K_f e_F itself).
TEST(ValveSweepTest, TheAnalysisFlagsTheFastModeOfA100HzSecondOrderValve) {
  for (const SweepRow& r : Analysed()) {
    if (r.c.valve != ValveModel::kSecondOrder || r.c.bandwidth != 100.0 || r.c.k == 1e5) continue;
    EXPECT_FALSE(r.verdict.stable) << Name(r.c);
    EXPECT_EQ(r.verdict.worst_loop, SampledLoop::kForce) << Name(r.c);
    EXPECT_NEAR(r.verdict.unstable_frequency, 276.0, 15.0) << Name(r.c) << ": " << r.verdict.what;
  }
}

TEST(ValveSweepTest, EveryConfigurationCalledUnstableIsConfirmedAndTunedStableWithinFtol) {
  int unstable = 0;
  for (const SweepRow& r : Analysed()) {
    if (r.verdict.stable) continue;
    ++unstable;
    const Scenario s = ValveScenario(r.c);
    // Confirmed by the nonlinear plant (spool states included) at the worst loop and phase.
    const LoopGrowth g = SimulatedLoopGrowth(s.plant, s.plant, s.controller, r.verdict.worst_y_sp,
                                             r.verdict.worst_loop, 3000);
    EXPECT_FALSE(g.left_domain) << Name(r.c);
    EXPECT_GT(g.per_period, 0.0) << Name(r.c) << ": " << r.verdict.what;
    EXPECT_NEAR(g.per_period, std::log(r.verdict.spectral_radius),
                0.3 * std::log(r.verdict.spectral_radius))
        << Name(r.c);
    // A tuned gain set: stable by the analysis, and every switch within F_tol.
    const TuneResult t = Tune(ValveTuneOptions(s, 40));
    ASSERT_TRUE(t.ok()) << Name(r.c) << ": " << t.message;
    Scenario tuned = s;
    tuned.controller = t.gains_after;
    const LoopVerdict tv = AnalyseLoops(tuned);
    const RunSummary tr = Summarise(Simulate(tuned));
    std::printf(
        "%-26s tuned K_f = %.0f 1/s, force_valve_lead = %.2f: rho %.5f, peak %.3f N "
        "(back %.3f N), force RMS %.4f N\n",
        Name(r.c).c_str(), t.gains_after.force.K_f, t.gains_after.force.valve_lead,
        tv.spectral_radius, tr.max_peak, tr.max_peak_back, tr.force_rms);
    EXPECT_TRUE(tv.stable) << Name(r.c) << ": " << tv.what;
    ASSERT_TRUE(tr.completed) << Name(r.c) << ": " << tr.message;
    EXPECT_TRUE(tr.all_windows_complete) << Name(r.c);
    EXPECT_LE(tr.max_peak, kFtol) << Name(r.c);
  }
  EXPECT_GE(unstable, 1);  // the fast mode above
}

// Two baselines on the ideal (static) valve. `still`: the static-valve laws of the time,
// its reference (no lead term: tau_v = 0; the continuous-time force law, pinned). `led`: the same static plant, its model given a 1 kHz
// first-order valve, so the laws carry the valve lead's reference feed-forward
// lambda (tau_v a_ref) with a short tau_v and no spool lag to cover. The lead feed-forward also
// removes most of the static law's own tracking error (a leftover added mass of 2-3 kg at
// k = 1e3), so `still` alone would credit the valve-aware laws with that; the valve-aware RMS is
// held within 2x of both. RMS is of F - F_d at the control instants over whole force phases.
TEST(ValveSweepTest, ValveAwareForceRmsIsWithinTwiceTheStaticValveAt150HzAndAbove) {
  for (double k : {1e3, 1e4, 1e5}) {
    // The reference, pinned: the continuous-time static-valve law (the sampled-data law,
    // the default since issue 14, predicts the hold exactly and has no valve-aware
    // counterpart; its RMS is printed beside, not a target).
    Scenario still_case = ValveScenario({ValveModel::kStatic, 0.0, k});
    still_case.controller.force.sampled_force_law = false;
    const RunSummary still = Summarise(Simulate(still_case));
    ASSERT_TRUE(still.completed) << still.message;
    const RunSummary sampled = Summarise(Simulate(ValveScenario({ValveModel::kStatic, 0.0, k})));
    ASSERT_TRUE(sampled.completed) << sampled.message;
    std::printf("static, k = %g N/m: force RMS %.4f N (continuous-time law), %.4f N (sampled)\n", k,
                still.force_rms, sampled.force_rms);
    Scenario with_lead = ValveScenario({ValveModel::kStatic, 0.0, k});
    PlantParams lead_model = with_lead.plant;
    lead_model.valve = ValveModel::kFirstOrder;
    lead_model.valve_bandwidth = 1000.0;
    with_lead.model = lead_model;
    const RunSummary led = Summarise(Simulate(with_lead));
    ASSERT_TRUE(led.completed) << led.message;
    for (SweepRow& r : Analysed()) {
      if (r.c.k != k || r.c.bandwidth < 150.0) continue;
      Simulated(r);
      ASSERT_TRUE(r.run.completed) << Name(r.c) << ": " << r.run.message;
      std::printf(
          "%-26s force RMS %.4f N; static valve: today's laws %.4f N (x%.2f), with a 1 kHz "
          "lead %.4f N (x%.2f)\n",
          Name(r.c).c_str(), r.run.force_rms, still.force_rms, r.run.force_rms / still.force_rms,
          led.force_rms, r.run.force_rms / led.force_rms);
      EXPECT_LE(r.run.force_rms, 2.0 * still.force_rms) << Name(r.c);
      EXPECT_LE(r.run.force_rms, 2.0 * led.force_rms) << Name(r.c) << " against the led baseline";
    }
  }
}

}  // namespace
}  // namespace bumpless::optim
