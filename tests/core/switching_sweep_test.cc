// The stiffness x damping sweep of issue 3 (slow: 54 simulations of ~15-25 simulated seconds).
// Peaks are the sub-step maxima of metrics.h (issue 14).
//
// k in {1e3, 1e4, 1e5} N/m x b in {0.5, 1, 2} x 2 sqrt(k M); the force amplitudes are scaled
// with k so the motion stays near 5 cm. The analytic dead zone from the sampled residual model
// keeps every switch-back peak <= F_tol with the default controller and with the paper's
// configuration; the paper's residual
// model in the paper's configuration (1 kHz, no velocity prediction, K_f = 300 1/s) lets a
// peak above F_tol through for at least one under-damped load. The paper configuration is the
// one `preset = "paper"` sets: PaperControllerOptions() and kPaperForceStartPeriods.
#include <cmath>
#include <optional>
#include <string>
#include <variant>

#include <gtest/gtest.h>

#include "bumpless/core/simulator.h"

namespace bumpless {
namespace {

Scenario SweepScenario(double k, double damping_ratio) {
  Scenario s = DefaultScenario();
  s.plant.k = k;
  s.plant.b = damping_ratio * 2.0 * std::sqrt(k * s.plant.M);
  for (Segment& seg : s.program.segments) {
    if (auto* f = std::get_if<ForceSineSegment>(&seg)) f->amplitude *= k / 1000.0;
  }
  return s;
}

/// The worst switch-back peak [N] (metrics.h); a run without a complete one fails the test.
double WorstSwitchBackPeak(const SimulationResult& r) {
  const std::optional<SwitchPeaks> back = WorstSwitch(r.switches, Mode::kPosition);
  if (!back || back->count == 0) ADD_FAILURE() << "no complete switch back";
  return back ? back->force_deviation : INFINITY;
}

TEST(SwitchingSweepTest, SampledModelHoldsAndThePaperModelFailsUnderDamped) {
  int paper_failures_underdamped = 0;
  int paper_configuration_checked = 0;      // cases whose paper-configuration run was judged
  int paper_configuration_left_stroke = 0;  // ... of them with the bumpless start (above)
  for (double k : {1e3, 1e4, 1e5}) {
    for (double zeta : {0.5, 1.0, 2.0}) {
      const std::string name = "k = " + std::to_string(k) + ", b/b_crit = " + std::to_string(zeta);
      Scenario s = SweepScenario(k, zeta);
      const SimulationResult sampled = Simulate(s);
      ASSERT_TRUE(sampled.ok()) << name << ": " << sampled.message;
      ASSERT_EQ(sampled.dead_zones.size(), 2u) << name;
      for (const DeadZoneDecision& d : sampled.dead_zones)
        EXPECT_TRUE(d.feasible) << name << d.detail;
      EXPECT_LE(WorstSwitchBackPeak(sampled), s.switching.F_tol) << name;

      // The paper's configuration, as `preset = "paper"` sets it (config.cc): its controllers
      // and its switch to force, the program's sine from the switch on (kPaperForceStartPeriods;
      // DESIGN.md section 5: F0 + F_max sin(w (t - t_s)) from the switch).
      s.controller = PaperControllerOptions();
      s.switching.force_start_periods = kPaperForceStartPeriods;
      // The sampled model holds in the paper's configuration too (issue 14: with the force
      // error the residual motion carries in the budget, k = 1e5 N/m, b = 2 sqrt(k M) included).
      SimulationResult sampled_paper = Simulate(s);
      if (!sampled_paper.ok()) {
        // One case leaves the stroke before its first switch back (measured: k = 1e3 N/m,
        // b = 0.5 b_crit, end of stroke at t = 3.759 s, 1.66 s into the 1 Hz phase): the apparent
        // added mass (M_eff ~ 30 kg at K_f = 300 1/s) puts the lightly damped load near
        // resonance at 1 Hz, and the sine started at the switch rings it up. A domain event of
        // the force phase, not a switch-back peak: that case is judged with the same
        // controllers and the bumpless start (kDefaultForceStartPeriods), where it completes.
        EXPECT_EQ(sampled_paper.status, SimulationStatus::kLeftPhysicalDomain) << name;
        for (const SwitchEvent& e : sampled_paper.switches) {
          EXPECT_NE(e.to, Mode::kPosition) << name << ": left the stroke after a switch back";
        }
        ++paper_configuration_left_stroke;
        s.switching.force_start_periods = kDefaultForceStartPeriods;
        sampled_paper = Simulate(s);
        s.switching.force_start_periods = kPaperForceStartPeriods;
        ASSERT_TRUE(sampled_paper.ok())
            << name << " (paper controllers, bumpless start): " << sampled_paper.message;
      }
      ++paper_configuration_checked;
      for (const DeadZoneDecision& d : sampled_paper.dead_zones) {
        EXPECT_TRUE(d.feasible) << name << " (paper configuration) " << d.detail;
      }
      EXPECT_LE(WorstSwitchBackPeak(sampled_paper), s.switching.F_tol)
          << name << " (paper configuration)";
      s.switching.residual_model = ResidualModelKind::kPaper;
      const SimulationResult paper = Simulate(s);
      // The paper's configuration can fail before any switch: its apparent added mass
      // (M_eff ~ 30 kg at K_f = 300 1/s) puts the k = 1e3 load near resonance at 1 Hz and the
      // piston reaches the end of the stroke. That is a domain event, not a switching peak.
      if (!paper.ok()) {
        EXPECT_EQ(paper.status, SimulationStatus::kLeftPhysicalDomain) << name << paper.message;
        continue;
      }
      if (zeta < 1.0 && WorstSwitchBackPeak(paper) > s.switching.F_tol) {
        ++paper_failures_underdamped;
      }
    }
  }
  EXPECT_GE(paper_failures_underdamped, 1);
}

}  // namespace
}  // namespace bumpless
