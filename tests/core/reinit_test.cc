// The re-initialised switch back (issue 14): the path from a measured non-zero state, the
// law's errors at the switch, the switch with known friction, and no chattering at rest.
#include <algorithm>
#include <cmath>
#include <optional>
#include <numeric>
#include <variant>

#include <gtest/gtest.h>

#include "bumpless/core/policy_comparison.h"
#include "bumpless/core/simulator.h"
#include "bumpless/core/trajectory.h"

namespace bumpless {
namespace {

TEST(RestingPathTest, StartsAtTheStateAndRestsAtTheTarget) {
  const RestingPath p = MakeRestingPath(1.0, 0.8, 0.012, -0.03, 0.4, 2.0, 0.05);
  const PositionReference a = p.Evaluate(1.0), b = p.Evaluate(1.8), after = p.Evaluate(2.5);
  EXPECT_NEAR(a.y, 0.012, 1e-15);
  EXPECT_NEAR(a.v, -0.03, 1e-14);
  EXPECT_NEAR(a.a, 0.4, 1e-12);
  EXPECT_NEAR(a.j, 2.0, 1e-10);
  EXPECT_NEAR(b.y, 0.05, 1e-14);
  for (double d : {b.v, b.a, b.j}) EXPECT_NEAR(d, 0.0, 1e-9);
  EXPECT_EQ(after.y, b.y);
  // Derivatives consistent (central differences).
  const double h = 1e-6;
  for (double t : {1.1, 1.37, 1.6}) {
    const PositionReference r = p.Evaluate(t), n = p.Evaluate(t + h), m = p.Evaluate(t - h);
    EXPECT_NEAR((n.y - m.y) / (2 * h), r.v, 1e-7);
    EXPECT_NEAR((n.v - m.v) / (2 * h), r.a, 1e-6);
    EXPECT_NEAR((n.a - m.a) / (2 * h), r.j, 1e-4);
  }
  // From rest it is the program's rest-to-rest move.
  const RestingPath rest = MakeRestingPath(0.0, 1.5, 0.0, 0.0, 0.0, 0.0, 0.05);
  const RestToRestMove move{0.0, 1.5, 0.0, 0.05};
  for (double t : {0.2, 0.75, 1.3}) EXPECT_NEAR(rest.Evaluate(t).j, move.Evaluate(t).j, 1e-12);
}

TEST(RestingPathTest, PlanKeepsTheProgramsJerkAndTheFactor) {
  const double j_max = ProgramPeakJerk(DefaultProgram());
  EXPECT_GT(j_max, 0.0);
  const PathPlan plan = PlanRestingPath(0.0, 0.0485, 2e-3, -0.01, 0.05, j_max, 3.0, 0.16, 10.0);
  ASSERT_TRUE(plan.feasible) << plan.message;
  EXPECT_NEAR(plan.path.duration, 3.0 * plan.min_duration, 1e-12);
  EXPECT_LE(plan.peak_jerk, j_max);
  EXPECT_NEAR(MakeRestingPath(0.0, plan.min_duration, 0.0485, 2e-3, -0.01, 0.0, 0.05).PeakJerk(),
              j_max, 1e-3 * j_max);
  // A load moving fast towards the end of stroke has no admissible path.
  const PathPlan away = PlanRestingPath(0.0, 0.15, 0.3, 0.0, 0.05, j_max, 1.0, 0.16, 10.0);
  EXPECT_FALSE(away.feasible);
  EXPECT_FALSE(away.message.empty());
}

Scenario WithFriction(double F) {
  Scenario s = DefaultScenario();
  s.plant.F_C = s.plant.F_S = F;  // the controllers' model is the plant: friction known
  return s;
}

TEST(ReinitialisedTest, TheLawsErrorsAreZeroAtTheSwitch) {
  Scenario s = WithFriction(5.0);
  s.switching.policy = SwitchPolicy::kReinitialised;
  const SimulationResult r = Simulate(s);
  ASSERT_TRUE(r.ok()) << r.message;
  const PositionController law(s.plant, s.controller);
  const TimeSeries& ts = r.series;
  for (const SwitchEvent& e : r.switches) {
    if (e.to != Mode::kPosition) continue;
    std::size_t i = 0;
    while (ts.column("t")[i] < e.t - 1e-9) ++i;
    const State x(ts.column("y")[i], ts.column("v")[i], ts.column("p1")[i], ts.column("p2")[i]);
    const PositionReference ref{ts.column("y_d")[i], ts.column("v_d")[i], ts.column("a_d")[i], 0.0};
    const PositionErrorsT<double> err = law.Errors(x, ref);
    EXPECT_NEAR(err.e1, 0.0, 1e-15);
    EXPECT_NEAR(err.e2, 0.0, 1e-15);
    EXPECT_NEAR(err.e3, 0.0, 1e-6);  // [Pa], against pressures of 1e7 Pa
  }
}

/// The worst switch-back peak [N] (metrics.h); a run without a complete one fails the test.
double WorstBack(const SimulationResult& r) {
  const std::optional<SwitchPeaks> back = WorstSwitch(r.switches, Mode::kPosition);
  if (!back || back->count == 0) ADD_FAILURE() << "no complete switch back";
  return back ? back->force_deviation : INFINITY;
}

TEST(ReinitialisedTest, KnownFrictionSwitchesBackWithinFtolOverTheWholePath) {
  for (double F : {0.0, 5.0, 20.0}) {
    Scenario s = WithFriction(F);
    s.switching.policy = SwitchPolicy::kReinitialised;
    const SimulationResult r = Simulate(s);
    ASSERT_TRUE(r.ok()) << r.message;
    for (const DeadZoneDecision& d : r.dead_zones) {
      EXPECT_TRUE(d.feasible) << F << " N: " << d.detail;
      EXPECT_TRUE(d.reinitialised) << d.detail;
      EXPECT_LE(d.path_jerk, d.path_jerk_limit);
    }
    for (const SwitchEvent& e : r.switches) {
      if (e.to != Mode::kPosition) continue;
      EXPECT_TRUE(e.window_complete);
      EXPECT_GT(e.window_end, e.t + s.switching.metrics_window);  // the whole path
      EXPECT_LE(e.peak_force_deviation, s.switching.F_tol) << F << " N, t = " << e.t;
      EXPECT_LE(e.peak_jerk, r.move_peak_jerk) << F << " N: jerk against the program's moves";
    }
    // The plain analytic dead zone cannot hold 1 N with this friction: its band is reported.
    if (F >= 5.0) {
      s.switching.policy = SwitchPolicy::kAnalytic;
      const SimulationResult plain = Simulate(s);
      ASSERT_TRUE(plain.ok());
      EXPECT_FALSE(plain.dead_zones.front().feasible);
      EXPECT_NE(plain.dead_zones.front().detail.find("friction band"), std::string::npos);
      EXPECT_GT(WorstBack(plain), s.switching.F_tol);
    }
  }
}

TEST(ReinitialisedTest, WithoutADeadZoneThePathIsNotClaimed) {
  Scenario s = WithFriction(5.0);
  s.switching.policy = SwitchPolicy::kNaive;
  s.switching.reinitialise = true;
  const SimulationResult r = Simulate(s);
  ASSERT_TRUE(r.ok()) << r.message;
  // The load still moves at t_ZM: whatever the path, the comparison lists it; the plan is
  // either refused (stroke, length) or run, never both unnoticed.
  for (const DeadZoneDecision& d : r.dead_zones) {
    EXPECT_NE(std::abs(d.path_start_v), 0.0);
    if (!d.reinitialised) {
      EXPECT_FALSE(d.feasible) << d.detail;
    }
  }
}

TEST(ReinitialisedTest, ComparisonListsThePolicy) {
  const std::vector<PolicyRun> runs = ComparePolicies(WithFriction(5.0));
  const auto it = std::find_if(runs.begin(), runs.end(),
                               [](const PolicyRun& p) { return p.name == "reinitialised"; });
  ASSERT_NE(it, runs.end());
  ASSERT_TRUE(it->switch_back);
  EXPECT_LE(it->switch_back->force_deviation, 1.0);
}

// Friction unknown to the controllers: the analysis of the phase says the loop reverses it
// into a limit cycle (about +-2 mm, 23 mm/s, issue 14), and no policy claims F_tol.
TEST(ReinitialisedTest, UnknownFrictionNoPolicyClaimsTheTolerance) {
  Scenario s = WithFriction(5.0);
  s.model = s.plant;
  s.model->F_C = s.model->F_S = 0.0;
  s.program.segments.resize(5);  // hold, move, hold, force, hold
  const std::vector<PhaseFriction> phases = AnalysePhaseFriction(s);
  ASSERT_EQ(phases.size(), 1u);
  EXPECT_EQ(phases[0].analysis.rest, ResidualRest::kLimitCycle) << phases[0].analysis.message;
  EXPECT_GT(phases[0].analysis.cycle_position, 1e-3);
  for (const PolicyRun& r : ComparePolicies(s)) {
    EXPECT_FALSE(r.residual_rests) << r.name;
    EXPECT_FALSE(r.WithinTolerance(s.switching.F_tol)) << r.name;
  }
  // Known, the same phase rests and the re-initialised switch back claims it.
  s.model = s.plant;
  EXPECT_TRUE(ComesToRest(AnalysePhaseFriction(s)[0].analysis.rest));
}

// The force floor of a noisy hold (issue 14, point 5; the friction terms themselves are
// friction_rest_test's). With velocity noise at the level where sign(v) flips (sigma_v ~ v_t =
// 1 mm/s) the laws' own velocity feed-forward Kh v puts some 10 N of force noise on a
// frictionless hold (Kh = 1.6e7 N/m times 1 mm/s is 16 N per control period): a clean velocity
// (an observer) is what would lower it. The laws' model acceleration no longer switches on
// sign(v) (LawFriction, controllers.h), but the spread is still larger with 20 N of stiction
// (15.8 N against 10.6 N): the stuck piston turns the feed-forward's noise flow into pressure
// instead of motion. (With the friction at the measured v, a hold at 50 mm, seed 3, gave 12.5 N
// where it gives 16.9 N now: that term, F_S tanh(v / v_t) Kh Ts / (2 M), cancelled 1.7 times
// the feed-forward's Kh v for |v| < v_t and switched with sign(v) beyond.) Measured here so
// that a change to the laws shows.
double ForceSpreadAtRest(double friction, double sigma_v) {
  Scenario s = WithFriction(friction);
  s.program.segments = {HoldSegment{1.0}};
  s.simulation.noise.sigma_v = sigma_v;  // [m/s], a differentiated encoder
  s.simulation.noise.sigma_y = 1e-6;
  s.simulation.noise.seed = 3;
  const SimulationResult r = Simulate(s);
  EXPECT_TRUE(r.ok()) << r.message;
  const auto& F = r.series.column("F");
  const std::size_t from = 100;  // after the first 0.1 s
  double mean = 0.0;
  for (std::size_t i = from; i < F.size(); ++i) mean += F[i];
  mean /= static_cast<double>(F.size() - from);
  double var = 0.0;
  for (std::size_t i = from; i < F.size(); ++i) var += (F[i] - mean) * (F[i] - mean);
  return std::sqrt(var / static_cast<double>(F.size() - from));
}

TEST(ReinitialisedTest, VelocityNoiseAtRestMeasuredFloor) {
  const double clean = ForceSpreadAtRest(20.0, 0.0);
  const double frictionless = ForceSpreadAtRest(0.0, 1e-3);
  const double with_friction = ForceSpreadAtRest(20.0, 1e-3);
  RecordProperty("F_std_no_noise_N", std::to_string(clean));
  RecordProperty("F_std_frictionless_sigma_v_1mm_s_N", std::to_string(frictionless));
  RecordProperty("F_std_20N_friction_sigma_v_1mm_s_N", std::to_string(with_friction));
  EXPECT_LT(clean, 0.2);  // measured 0.0043 N: the 1 um position noise alone
  EXPECT_GT(frictionless, 5.0) << "the velocity feed-forward floor";
  EXPECT_GT(with_friction, frictionless) << "the stuck piston compresses the noise flow";
}

}  // namespace
}  // namespace bumpless
