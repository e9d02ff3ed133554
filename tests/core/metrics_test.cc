// Honest switching metrics (issue 14): maxima over every plant sub-step, both directions,
// unknown (not a number) when the run did not see a switch's window.
#include "bumpless/core/metrics.h"

#include <algorithm>
#include <cmath>
#include <memory>
#include <stop_token>
#include <vector>

#include <gtest/gtest.h>

#include "bumpless/core/integrator.h"
#include "bumpless/core/policy_comparison.h"
#include "bumpless/core/simulator.h"

namespace bumpless {
namespace {

// An independent recomputation of a switch-back's force peak: every control period of the
// window is re-integrated from the logged state with the logged (held) command by the same RK4
// sub-steps, and |F - F_d| is taken at each sub-step. After the switch back the reference is the
// held position y_sp (F_expected constant), so the expected force needs no interpolation.
struct Recomputed {
  double sub_step_peak = 0.0;  // [N]
  double sample_peak = 0.0;    // the same at the control instants only [N]
};

Recomputed RecomputeSwitchBackPeak(const Scenario& s, const SimulationResult& r,
                                   const SwitchEvent& e) {
  const TimeSeries& ts = r.series;
  const auto& t = ts.column("t");
  const int n = static_cast<int>(std::lround(s.controller.Ts / s.simulation.plant_step));
  const double h = s.controller.Ts / n;
  Recomputed out;
  for (std::size_t i = 0; i + 1 < t.size(); ++i) {
    if (t[i] < e.t - 1e-12 || t[i] > e.window_end) continue;
    State x(ts.column("y")[i], ts.column("v")[i], ts.column("p1")[i], ts.column("p2")[i]);
    const double u = ts.column("u")[i];
    const double F_d = ts.column("F_d")[i];
    const auto rhs = [&](const State& z) { return PlantDerivative(s.plant, z, u); };
    out.sample_peak = std::max(out.sample_peak, std::abs(HydraulicForce(s.plant, x) - F_d));
    for (int j = 0; j < n; ++j) {
      if (t[i] + j * h > e.window_end) break;
      out.sub_step_peak = std::max(out.sub_step_peak, std::abs(HydraulicForce(s.plant, x) - F_d));
      x = Rk4Step(rhs, x, h);
    }
  }
  return out;
}

TEST(MetricsTest, SwitchPeaksAreMaximaOverEveryPlantSubStep) {
  Scenario s = DefaultScenario();
  s.switching.policy = SwitchPolicy::kNaive;
  const SimulationResult r = Simulate(s);
  ASSERT_TRUE(r.ok()) << r.message;
  int backs = 0;
  for (const SwitchEvent& e : r.switches) {
    EXPECT_TRUE(e.window_complete);
    if (e.to != Mode::kPosition) continue;
    ++backs;
    const Recomputed ref = RecomputeSwitchBackPeak(s, r, e);
    // Same arithmetic on the same states: equal to rounding of the logged pressures.
    EXPECT_NEAR(e.peak_force_deviation, ref.sub_step_peak, 1e-6 * ref.sub_step_peak)
        << "switch at t = " << e.t;
    // The rig feels more than the control instants show (150 N against 106 N here).
    EXPECT_GT(e.peak_force_deviation, ref.sample_peak * 1.2) << "switch at t = " << e.t;
  }
  EXPECT_EQ(backs, 2);
}

TEST(MetricsTest, NaiveIsStillBadWithTheSubStepMetric) {
  Scenario s = DefaultScenario();  // k = 1e3 N/m
  s.switching.policy = SwitchPolicy::kNaive;
  const SimulationResult r = Simulate(s);
  ASSERT_TRUE(r.ok()) << r.message;
  const std::optional<SwitchPeaks> back = WorstSwitch(r.switches, Mode::kPosition);
  ASSERT_TRUE(back);
  EXPECT_GE(back->force_deviation, 50.0);
  EXPECT_GT(back->jerk, 0.0);
  EXPECT_GT(back->acceleration, 0.0);
}

TEST(MetricsTest, BothDirectionsAreMeasured) {
  const SimulationResult r = Simulate(DefaultScenario());
  ASSERT_TRUE(r.ok()) << r.message;
  const std::optional<SwitchPeaks> to_force = WorstSwitch(r.switches, Mode::kForce);
  const std::optional<SwitchPeaks> back = WorstSwitch(r.switches, Mode::kPosition);
  ASSERT_TRUE(to_force && back);
  EXPECT_EQ(to_force->count, 2);
  EXPECT_EQ(back->count, 2);
  EXPECT_LE(back->force_deviation, DefaultScenario().switching.F_tol);
  // The program's moves were measured too, at the same sub-step sampling.
  EXPECT_GT(r.move_peak_jerk, 0.0);
}

// The S1 -> S2 window of the default program's plain sine measures the force loop tracking the
// start of the sine. Between two control instants the valve command is held while the mass
// accelerates: F(t_k + s) - F(t_k) - (mean rate) s = Kh a (Ts s - s^2) / 2, whatever the law,
// so the sub-step deviation has the floor Kh |a| Ts^2 / 8 (2.0 N per m/s^2 at y_sp = 50 mm on
// the default bench). This is why no switching policy brings that direction under F_tol = 1 N
// at 1 kHz for the plain sine (issue 14); at Ts = 0.25 ms the same switch reads 0.2 N.
TEST(MetricsTest, TheForceEntryPeakHasTheZeroOrderHoldFloor) {
  Scenario s = DefaultScenario();
  s.simulation.t_end = 2.35;
  const SimulationResult r = Simulate(s);
  ASSERT_TRUE(r.ok()) << r.message;
  ASSERT_GE(r.switches.size(), 1u);
  const SwitchEvent& e = r.switches[0];
  ASSERT_EQ(e.to, Mode::kForce);
  const double y_sp = 0.05;
  const double Kh = VelocityPressureGain(s.plant, y_sp) * s.plant.S;  // [N/m]
  const double Ts = s.controller.Ts;
  double a_max = 0.0;
  const auto& t = r.series.column("t");
  const auto& a = r.series.column("a");
  for (std::size_t i = 0; i < t.size(); ++i) {
    if (t[i] >= e.t && t[i] <= e.window_end) a_max = std::max(a_max, std::abs(a[i]));
  }
  const double floor = Kh * a_max * Ts * Ts / 8.0;
  EXPECT_GT(floor, s.switching.F_tol);
  EXPECT_GE(e.peak_force_deviation, floor);
  // Four times faster sampling: the floor drops 16-fold and the entry is within F_tol.
  Scenario fast = s;
  fast.controller.Ts = 0.25e-3;
  const SimulationResult f = Simulate(fast);
  ASSERT_TRUE(f.ok()) << f.message;
  EXPECT_LE(f.switches[0].peak_force_deviation, s.switching.F_tol);
}

TEST(MetricsTest, ARunThatLeavesTheStrokeHasNoPeaks) {
  Scenario s = DefaultScenario();
  // 400 N on a 1000 N/m spring asks for 0.4 m: the piston hits the end of stroke in the phase.
  s.program.segments = {HoldSegment{0.1}, ForceSineSegment{400.0, 1.0, 1.0, 0.0}, HoldSegment{0.5}};
  const SimulationResult r = Simulate(s);
  ASSERT_EQ(r.status, SimulationStatus::kLeftPhysicalDomain);
  ASSERT_EQ(r.switches.size(), 1u);
  // The S1 -> S2 window (0.2 s) closed before the event; the unseen rest is not claimed.
  EXPECT_TRUE(r.switches[0].window_complete);
  Scenario early = s;
  early.switching.metrics_window = 5.0;  // the event falls inside the window
  const SimulationResult cut = Simulate(early);
  ASSERT_EQ(cut.switches.size(), 1u);
  EXPECT_FALSE(cut.switches[0].window_complete);
  EXPECT_FALSE(WorstSwitch(cut.switches, Mode::kForce));

  const std::vector<PolicyRun> runs = ComparePolicies(s);
  for (const PolicyRun& p : runs) {
    EXPECT_NE(p.status, SimulationStatus::kCompleted) << p.name;
    EXPECT_FALSE(p.switch_back) << p.name;
    EXPECT_FALSE(p.switch_to_force) << p.name;
    EXPECT_FALSE(p.peak_force_deviation()) << p.name;
    EXPECT_FALSE(p.all_feasible) << p.name;
    EXPECT_FALSE(p.WithinTolerance(1e9)) << p.name;
  }
}

TEST(PolicyComparisonTest, AStopRequestCancelsEveryRunAndClaimsNoPeak) {
  // On the heap: GCC 12 under -fsanitize=address reads a local stop_source's constructor
  // (_M_state(*this)) as a use of it uninitialised (-Wmaybe-uninitialized).
  const auto source = std::make_unique<std::stop_source>();
  source->request_stop();
  PolicyComparisonOptions options;
  options.threads = 2;
  options.stop = source->get_token();
  const std::vector<PolicyRun> runs = ComparePolicies(DefaultScenario(), options);
  ASSERT_EQ(runs.size(), 6u);
  for (const PolicyRun& p : runs) {
    EXPECT_EQ(p.status, SimulationStatus::kCancelled) << p.name;
    EXPECT_FALSE(p.peak_force_deviation()) << p.name;
    EXPECT_FALSE(p.all_feasible) << p.name;
    EXPECT_FALSE(p.WithinTolerance(1e9)) << p.name;
  }
}

}  // namespace
}  // namespace bumpless
