// Switching with dead zones (issue 3): the analytic dead zone against the naive switch, the
// residual oscillation of the nonlinear loop against the sampled model, per-phase dead zones.
#include <cmath>
#include <string>
#include <variant>
#include <vector>

#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include "bumpless/core/dead_zone.h"
#include "bumpless/core/policy_comparison.h"
#include "bumpless/core/sampled_model.h"
#include "bumpless/core/simulator.h"
#include "bumpless/core/validation.h"

namespace bumpless {
namespace {

std::vector<const SwitchEvent*> SwitchBacks(const SimulationResult& r) {
  std::vector<const SwitchEvent*> out;
  for (const SwitchEvent& e : r.switches) {
    if (e.to == Mode::kPosition) out.push_back(&e);
  }
  return out;
}

TEST(SwitchingTest, NaiveSwitchBackPeaksAndTheAnalyticDeadZoneRemovesThem) {
  Scenario s = DefaultScenario();  // k = 1000 N/m, b = 100 N s/m
  s.switching.policy = SwitchPolicy::kNaive;
  const SimulationResult naive = Simulate(s);
  ASSERT_TRUE(naive.ok()) << naive.message;
  const auto naive_backs = SwitchBacks(naive);
  ASSERT_EQ(naive_backs.size(), 2u);
  EXPECT_GE(naive_backs[0]->peak_force_deviation, 50.0);  // the paper's Fig. 3 problem

  s.switching.policy = SwitchPolicy::kAnalytic;  // sampled residual model, the default
  const SimulationResult analytic = Simulate(s);
  ASSERT_TRUE(analytic.ok()) << analytic.message;
  const auto backs = SwitchBacks(analytic);
  ASSERT_EQ(backs.size(), 2u);
  for (const SwitchEvent* e : backs) {
    EXPECT_LE(e->peak_force_deviation, s.switching.F_tol) << "switch at t = " << e->t;
    EXPECT_GT(e->dead_zone, 0.0);
  }
  for (const DeadZoneDecision& d : analytic.dead_zones) EXPECT_TRUE(d.feasible) << d.detail;
}

TEST(SwitchingTest, EachForcePhaseGetsItsOwnDeadZoneFromItsOwnMeasuredState) {
  const Scenario s = DefaultScenario();
  const SimulationResult r = Simulate(s);
  ASSERT_TRUE(r.ok()) << r.message;
  ASSERT_EQ(r.dead_zones.size(), 2u);
  const DeadZoneDecision& a = r.dead_zones[0];
  const DeadZoneDecision& b = r.dead_zones[1];
  EXPECT_NE(a.y0, b.y0);
  EXPECT_NE(a.width, b.width);
  // Each width is the analytic function of that phase's own measured state.
  const double y_sp[2] = {0.050, 0.020};  // the program's static positions
  for (int i = 0; i < 2; ++i) {
    const DeadZoneDecision& d = r.dead_zones[static_cast<std::size_t>(i)];
    EXPECT_DOUBLE_EQ(d.y_sp, y_sp[i]);
    const AnalyticDeadZoneModel m =
        PrepareAnalyticDeadZone(s.plant, s.controller, s.switching, y_sp[i]);
    const AnalyticDeadZone w = ComputeAnalyticDeadZone(m, d.y0, d.v0, d.e_F0);
    ASSERT_TRUE(w.feasible);
    EXPECT_DOUBLE_EQ(d.width, w.width) << "phase " << i;
  }
  // And the switch back happens at the first control instant after t_ZM + width.
  const auto backs = SwitchBacks(r);
  for (int i = 0; i < 2; ++i) {
    const DeadZoneDecision& d = r.dead_zones[static_cast<std::size_t>(i)];
    EXPECT_GE(backs[static_cast<std::size_t>(i)]->t, d.t_zm + d.width - 1e-9);
    EXPECT_LT(backs[static_cast<std::size_t>(i)]->t, d.t_zm + d.width + s.controller.Ts);
  }
}

// Frequency and decay rate of the residual oscillation y(t) - y_sp in a long dead zone, from
// its extrema (where v changes sign): successive extrema are half a damped period apart and
// shrink by exp(-sigma * half period).
struct Oscillation {
  double omega_d = 0.0;  // [rad/s]
  double sigma = 0.0;    // [1/s]
  int extrema = 0;
};

Oscillation MeasureResidualOscillation(const SimulationResult& r, double t_from, double t_to,
                                       double y_sp) {
  const auto& t = r.series.column("t");
  const auto& y = r.series.column("y");
  const auto& v = r.series.column("v");
  std::vector<double> times, amplitudes;
  for (std::size_t i = 1; i < t.size(); ++i) {
    if (t[i] < t_from || t[i] > t_to) continue;
    if (v[i - 1] * v[i] < 0.0) {
      // Linear interpolation of the zero of v; the extremum value at the nearer sample.
      const double f = v[i - 1] / (v[i - 1] - v[i]);
      times.push_back(t[i - 1] + f * (t[i] - t[i - 1]));
      amplitudes.push_back(std::abs((f < 0.5 ? y[i - 1] : y[i]) - y_sp));
    }
  }
  Oscillation o;
  o.extrema = static_cast<int>(times.size());
  if (times.size() < 4) return o;
  const std::size_t n = times.size() - 1;
  const double half_period = (times.back() - times.front()) / static_cast<double>(n);
  o.omega_d = M_PI / half_period;
  o.sigma = std::log(amplitudes.front() / amplitudes.back()) / (times.back() - times.front());
  return o;
}

void ExpectOscillationMatchesTheSampledModel(const ControllerOptions& controller) {
  Scenario s = DefaultScenario();
  s.controller = controller;
  s.switching.policy = SwitchPolicy::kFixed;
  s.switching.fixed_width = 4.0;
  s.program.segments.resize(5);  // the first force phase, its dead zone, a hold
  const SimulationResult r = Simulate(s);
  ASSERT_TRUE(r.ok()) << r.message;
  const double t_zm = r.dead_zones.at(0).t_zm;
  // Skip the force transient of t_ZM (a few samples); stop before the amplitude reaches the
  // micrometre level where rounding and the valve's regularisation dominate.
  const Oscillation o = MeasureResidualOscillation(r, t_zm + 0.02, t_zm + 2.0, 0.050);
  ASSERT_GE(o.extrema, 4);
  const SampledResidualModel m = AnalyseSampledForceLoop(s.plant, s.plant, controller, 0.050);
  const std::complex<double> p = m.poles_s[0].imag() != 0.0 ? m.poles_s[0] : m.poles_s[1];
  const double omega_model = std::abs(p.imag());
  const double sigma_model = -p.real();
  EXPECT_NEAR(o.omega_d, omega_model, 0.10 * omega_model);
  EXPECT_NEAR(o.sigma, sigma_model, 0.10 * sigma_model);
}

TEST(SwitchingTest, NonlinearResidualOscillationMatchesTheSampledModelPaperConfiguration) {
  const ControllerOptions paper = PaperControllerOptions();
  const SampledResidualModel m =
      AnalyseSampledForceLoop(DefaultPlant(), DefaultPlant(), paper, 0.05);
  EXPECT_GT(m.load.M, 3.0 * DefaultPlant().M);  // several times M
  ExpectOscillationMatchesTheSampledModel(paper);
}

TEST(SwitchingTest, NonlinearResidualOscillationMatchesTheSampledModelDefaultConfiguration) {
  const SampledResidualModel m =
      AnalyseSampledForceLoop(DefaultPlant(), DefaultPlant(), ControllerOptions{}, 0.05);
  EXPECT_NEAR(m.load.M, DefaultPlant().M, 0.15 * DefaultPlant().M);
  ExpectOscillationMatchesTheSampledModel(ControllerOptions{});
}

// Issue 14: in the sampled loop the force error is not an independent eps_F: on the slow
// subspace it follows the residual motion, e_F = g (y - y_sp, v) (dead_zone.h). Checked twice:
// against the sampled map itself, and against the nonlinear loop in a dead zone.
TEST(SwitchingTest, TheForceErrorFollowsTheResidualMotion) {
  Scenario s = DefaultScenario();
  s.controller = PaperControllerOptions();
  s.plant.k = 1e5;
  s.plant.b = 2.0 * std::sqrt(s.plant.k * s.plant.M);
  const AnalyticDeadZoneModel m = PrepareAnalyticDeadZone(s.plant, s.controller, s.switching, 0.05);
  // Stiff load: g_y is of the order of k, the e_F that eps_F = 0.01 N used to stand for.
  EXPECT_GT(std::abs(m.force_gain.g_y), 0.1 * s.plant.k);
  const SampledResidualModel lin = AnalyseSampledForceLoop(s.plant, s.plant, s.controller, 0.05);
  Eigen::Vector3d x(1e-4, 0.0, 3.0);  // off the slow subspace: the force pole decays first
  for (int n = 0; n < 40; ++n) x = lin.Phi_r * x;
  const double predicted = m.force_gain.g_y * x[0] + m.force_gain.g_v * x[1];
  EXPECT_NEAR(x[2], predicted, 1e-6 * (std::abs(x[2]) + 1e-12));

  // The nonlinear loop in a long dead zone after the first force phase.
  for (Segment& seg : s.program.segments) {
    if (auto* f = std::get_if<ForceSineSegment>(&seg)) f->amplitude *= 100.0;
  }
  s.switching.policy = SwitchPolicy::kFixed;
  s.switching.fixed_width = 0.3;
  s.program.segments.resize(5);
  const SimulationResult r = Simulate(s);
  ASSERT_TRUE(r.ok()) << r.message;
  const double t_zm = r.dead_zones.at(0).t_zm;
  const TimeSeries& ts = r.series;
  int checked = 0;
  for (std::size_t i = 0; i < ts.rows(); ++i) {
    const double t = ts.column("t")[i];
    if (t < t_zm + 0.03 || t > t_zm + 0.25) continue;
    const double e_F = ts.column("F")[i] - ts.column("F_d")[i];
    const double e_pred =
        m.force_gain.g_y * (ts.column("y")[i] - 0.05) + m.force_gain.g_v * ts.column("v")[i];
    // 1 %: the linearisation about rest (e_F is some hundred newtons here).
    EXPECT_NEAR(e_F, e_pred, 0.01 * std::abs(e_F) + 0.05) << "t = " << t;
    ++checked;
  }
  EXPECT_GT(checked, 100);
}

// Issue 14: the paper's configuration, k = 1e5 N/m, b = 2 sqrt(k M). The sampled-model dead zone
// of the old budget (eps_F assumed independent: 0.2345 s) left 1.52 N; with the force error the
// residual motion carries, the switch back is within F_tol (sub-step maxima).
TEST(SwitchingTest, TheSoundBudgetHoldsThePapersStiffCriticallyDampedCase) {
  Scenario s = DefaultScenario();
  s.controller = PaperControllerOptions();
  s.plant.k = 1e5;
  s.plant.b = 2.0 * std::sqrt(s.plant.k * s.plant.M);
  for (Segment& seg : s.program.segments) {
    if (auto* f = std::get_if<ForceSineSegment>(&seg)) f->amplitude *= 100.0;
  }
  const SimulationResult r = Simulate(s);
  ASSERT_TRUE(r.ok()) << r.message;
  for (const DeadZoneDecision& d : r.dead_zones) {
    EXPECT_TRUE(d.feasible) << d.detail;
    EXPECT_GT(d.width, 0.245) << "the first width that keeps <= 1 N is about 0.245 s";
  }
  for (const SwitchEvent* e : SwitchBacks(r)) EXPECT_LE(e->peak_force_deviation, s.switching.F_tol);
}

TEST(SwitchingTest, HysteresisRelayReleasesOnThePositionBand) {
  Scenario s = DefaultScenario();
  s.switching.policy = SwitchPolicy::kHysteresis;
  s.switching.hysteresis = {HysteresisSignal::kPosition, 1e-3, 5e-3};
  const SimulationResult r = Simulate(s);
  ASSERT_TRUE(r.ok()) << r.message;
  const auto backs = SwitchBacks(r);
  ASSERT_EQ(backs.size(), 2u);
  for (const SwitchEvent* e : backs) {
    EXPECT_EQ(e->reason, SwitchReason::kHysteresisRelease);
    EXPECT_LT(std::abs(e->position_error), 1e-3);  // released inside the band
  }
}

TEST(SwitchingTest, ContactThresholdStartsTheForcePhaseDuringTheApproach) {
  Scenario s = DefaultScenario();
  s.switching.entry = ForceEntry::kForceThreshold;
  s.switching.entry_threshold = 20.0;  // [N]: the spring force rises by 20 N at y = 20 mm
  const SimulationResult r = Simulate(s);
  ASSERT_TRUE(r.ok()) << r.message;
  ASSERT_GE(r.switches.size(), 1u);
  EXPECT_EQ(r.switches[0].to, Mode::kForce);
  EXPECT_GT(r.switches[0].t, 0.5);  // during the approach move (0.5 s .. 2.0 s)
  EXPECT_LT(r.switches[0].t, 2.0);
  // The phase holds where the approach's reference was at contact.
  ASSERT_EQ(r.dead_zones.size(), 2u);
  const RestToRestMove approach{0.5, 1.5, 0.0, 0.050};
  EXPECT_DOUBLE_EQ(r.dead_zones[0].y_sp, approach.Evaluate(r.switches[0].t).y);
  // There the force had risen by the threshold: k y + b v + M a = 20 N (plus tracking error).
  const PositionReference ref = approach.Evaluate(r.switches[0].t);
  const double rise = s.plant.k * ref.y + s.plant.b * ref.v + s.plant.M * ref.a;
  EXPECT_NEAR(rise, 20.0, 1.0);
}

}  // namespace
}  // namespace bumpless

namespace bumpless {
namespace {

TEST(PolicyComparisonTest, EveryPolicyRunsWithTheSameMetrics) {
  PolicyComparisonOptions options;
  options.tuned_widths = std::vector<double>{0.6, 0.6};
  const std::vector<PolicyRun> runs = ComparePolicies(DefaultScenario(), options);
  ASSERT_EQ(runs.size(), 7u);
  const std::vector<std::string> names = {"naive",    "hysteresis",    "fixed", "analytic-paper",
                                          "analytic", "reinitialised", "tuned"};
  for (std::size_t i = 0; i < runs.size(); ++i) {
    EXPECT_EQ(runs[i].name, names[i]);
    EXPECT_EQ(runs[i].status, SimulationStatus::kCompleted) << runs[i].message;
    EXPECT_EQ(runs[i].switches.size(), 4u) << runs[i].name;
  }
  EXPECT_EQ(runs[0].dead_zone, 0.0);
  ASSERT_TRUE(runs[0].switch_back && runs[4].switch_back);
  EXPECT_GE(runs[0].switch_back->force_deviation, 50.0);
  EXPECT_NEAR(runs[2].dead_zone, 2 * DefaultScenario().switching.fixed_width, 1e-9);
  EXPECT_LE(runs[4].switch_back->force_deviation, 1.0);
  for (const PolicyRun& r : runs) {
    ASSERT_TRUE(r.switch_to_force) << r.name;
    EXPECT_EQ(r.switch_to_force->count, 2) << r.name;
    EXPECT_EQ(r.switch_back->count, 2) << r.name;
  }
  EXPECT_NEAR(runs[6].dead_zone, 1.2, 1e-9);
  // Cycle time = nominal program (14.5 s) + the dead zones, to a control period each; the
  // re-initialised switch back adds the paths that outlast their holds.
  for (const PolicyRun& r : runs) {
    if (r.name == "reinitialised") {
      EXPECT_GT(r.cycle_time, 14.5 + r.dead_zone) << r.name;
    } else {
      EXPECT_NEAR(r.cycle_time, 14.5 + r.dead_zone, 2.1e-3) << r.name;
    }
  }
}

}  // namespace
}  // namespace bumpless

namespace bumpless {
namespace {

TEST(PolicyComparisonTest, InvalidWidthsAreRefusedBeforeAnyRunNamingTheField) {
  // The default program has 2 force phases: one width per phase, each finite and >= 0 s.
  const Scenario s = DefaultScenario();
  const auto refused = [&s](PolicyComparisonOptions o) {
    try {
      Validate(o, s);
    } catch (const FieldError& e) {
      return std::string(e.what());
    }
    return std::string("(accepted)");
  };
  PolicyComparisonOptions o;
  EXPECT_EQ(refused(o), "(accepted)");
  o.tuned_widths = std::vector<double>{0.5, 0.0};
  EXPECT_EQ(refused(o), "(accepted)");
  o.tuned_widths = std::vector<double>{0.5};
  EXPECT_EQ(refused(o), "compare.tuned_widths: must have one width per force phase (2) (got 1)");
  o.tuned_widths = std::vector<double>{0.5, -1.0};
  EXPECT_EQ(refused(o), "compare.tuned_widths[1]: must be a finite width >= 0 s (got -1)");
  o.tuned_widths = std::vector<double>{std::nan(""), 0.5};
  EXPECT_EQ(refused(o), "compare.tuned_widths[0]: must be a finite width >= 0 s (got nan)");
  o.tuned_widths.reset();
  o.robust_widths = std::vector<double>{0.5, 0.5, 0.5};
  EXPECT_EQ(refused(o), "compare.robust_widths: must have one width per force phase (2) (got 3)");
  o.robust_widths = std::vector<double>{0.5, INFINITY};
  EXPECT_EQ(refused(o), "compare.robust_widths[1]: must be a finite width >= 0 s (got inf)");
  o.robust_widths.reset();
  o.threads = -1;
  EXPECT_THAT(refused(o), ::testing::StartsWith("compare.threads: must be in [0, "));
  // ComparePolicies validates them up front.
  o = {};
  o.tuned_widths = std::vector<double>{0.5};
  EXPECT_THROW(ComparePolicies(s, o), FieldError);
}

}  // namespace
}  // namespace bumpless
