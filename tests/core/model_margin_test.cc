// The force loop's margin against model error (model_margin.h; issue 14, the point left when the
// sampled-data force law became the default): the predicted ratio interval of b is checked
// against the simulation of issue 14's repro (the robustness tests' short program with a 2 s
// supplied dead zone, model k = 1000 N/m, b = 100 N s/m, M = 5.9 kg).
#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <string>
#include <vector>

#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include "bumpless/core/model_margin.h"
#include "bumpless/core/sampled_model.h"
#include "bumpless/core/simulator.h"
#include "bumpless/core/validation.h"

namespace bumpless {
namespace {

PlantParams Model() {
  PlantParams m = DefaultScenario().plant;
  m.k = 1000.0;
  m.b = 100.0;
  m.M = 5.9;
  return m;
}

// The repro's plant at b = ratio * b_model.
PlantParams Plant(double ratio) {
  PlantParams p = Model();
  p.k = 997.83;
  p.M = 5.9127;
  p.b = ratio * Model().b;
  return p;
}

Scenario Repro(double ratio, bool sampled_law) {
  Scenario s = DefaultScenario();
  s.program.y_start = 0.0;
  s.program.segments = {HoldSegment{0.2}, MoveSegment{0.05, 1.0}, HoldSegment{0.1},
                        ForceSineSegment{50.0, 2.0, 2.0, 0.0}, HoldSegment{0.3}};
  s.switching.policy = SwitchPolicy::kSupplied;
  s.switching.supplied_widths = {2.0};
  s.simulation.plant_step = 5e-5;
  s.plant = Plant(ratio);
  s.model = Model();
  s.controller.force.sampled_force_law = sampled_law;
  return s;
}

struct SimulatedRun {
  bool completed = false;
  double peak_command = 0.0;  // max |u| over the force phase and its dead zone [V]
  double y_max = 0.0;         // [m]
};

SimulatedRun Simulated(double ratio, bool sampled_law) {
  const Scenario s = Repro(ratio, sampled_law);
  const SimulationResult r = Simulate(s);
  SimulatedRun out;
  out.completed = r.status == SimulationStatus::kCompleted;
  const std::vector<double>& t = r.series.column("t");
  const std::vector<double>& u = r.series.column("u");
  const std::vector<double>& y = r.series.column("y");
  for (std::size_t i = 0; i < t.size(); ++i) {
    if (t[i] < 1.3) continue;  // the force phase starts at 1.3 s
    out.peak_command = std::max(out.peak_command, std::abs(u[i]));
    out.y_max = std::max(out.y_max, y[i]);
  }
  return out;
}

ModelMarginOptions Options() {
  ModelMarginOptions o;
  o.cycles = ProgramForceCycles(Repro(1.0, true).program);
  return o;
}

// Where the simulated cycle is lost under the sampled law (the run leaves the physical domain),
// measured with Simulated(r) over a grid of r (the scenario of model_margin.h's header, [plant]
// b = 100 r): on a 0.005 grid every r up to 2.210 completes; from 2.215 the outcome is not
// monotone in r: over [2.215, 2.55] 14 of 68 ratios complete (valve saturated, y_max 0.155 to
// 0.157 m: the cycle at the stroke's end) and the rest
// leave the physical domain at t = 2.03 to 2.10 s; on a 0.001 grid every r in [2.470, 2.527]
// leaves it. (Before the nonlinear hold prediction for every model the loop was lost from
// between 1.95 and 1.9766, the issue-14 repro, which now completes.)
constexpr double kLastCompleting = 2.21;  // largest grid ratio before the first loss [1]
constexpr double kLost = 2.5;             // inside the 0.001-grid run [2.470, 2.527] [1]

TEST(ModelMarginTest, TheLoopAtRestStaysStableWhereTheForceCycleIsLost) {
  const ControllerOptions c = DefaultScenario().controller;
  ASSERT_TRUE(c.force.sampled_force_law);
  for (double r : {kLastCompleting, kLost}) {
    const SampledResidualModel m = AnalyseSampledForceLoop(Plant(r), Model(), c, 0.05);
    EXPECT_TRUE(m.stable) << r;
    EXPECT_GT(m.load.b, 0.0) << r;
  }
  // ... yet at b = 250 N s/m the cycle leaves the physical domain, where it completes at 221.
  EXPECT_FALSE(Simulated(kLost, true).completed);
  EXPECT_TRUE(Simulated(kLastCompleting, true).completed);
  // The stroke's end is unstable even with an exact model: the hydraulic mode at 1 kHz.
  EXPECT_GT(AnalyseSampledLoop(Model(), Model(), c, 0.15, SampledLoop::kForce).spectral_radius,
            1.0);
}

// How conservative the margin is (ThePredictedBoundaryBracketsTheSimulatedOne's printout, and
// Simulated(r) on a 0.025 grid of r): under the sampled law the simulated valve first
// saturates between r = 1.750 (peak |u| 9.76 V) and 1.775 (10 V), 1.17 to 1.185 times the
// margin's upper end 1.498, and at 1.15 times it (1.723) peaks at 9.51 V: inside the margin the
// loop is safe, and the margin is conservative by up to 18.5 %, because the sampled law's nonlinear
// hold prediction lowers the simulated peak command below the linear prediction's (7.84 V
// simulated at 1.498, where the prediction is 0.8 u_max = 8 V). Under the continuous law the
// valve saturates within 15 % (10 V at 2.075 = 1.15 x 1.804).
double Tightness(bool sampled_law) {
  return sampled_law ? 1.2 : 1.15;
}

TEST(ModelMarginTest, ThePredictedBoundaryBracketsTheSimulatedOne) {
  for (bool sampled : {true, false}) {
    ControllerOptions c = DefaultScenario().controller;
    c.force.sampled_force_law = sampled;
    const ModelMargin m = ForceLoopModelMargin(Model(), c, Options());
    ASSERT_TRUE(m.nominal_passes);
    EXPECT_EQ(m.upper_limit, CycleLimit::kValveSaturates);
    EXPECT_GT(m.upper, 1.3);  // not vacuous
    std::printf("%s law: %s, %d predictions\n", sampled ? "sampled" : "continuous",
                m.message.c_str(), m.evaluations);
    // Inside the interval the simulation completes and its valve does not saturate ...
    const SimulatedRun inside = Simulated(m.upper, sampled);
    EXPECT_TRUE(inside.completed);
    EXPECT_LT(inside.peak_command, Model().u_max);
    // ... and within the measured tightness above it (see Tightness) the simulated valve
    // saturates.
    const double above_ratio = Tightness(sampled) * m.upper;
    const SimulatedRun above = Simulated(above_ratio, sampled);
    EXPECT_GE(above.peak_command, Model().u_max);
    std::printf("  simulated at %.3f: peak |u| %.2f V, y_max %.4f m; at %.3f: %.2f V, %.4f m\n",
                m.upper, inside.peak_command, inside.y_max, above_ratio, above.peak_command,
                above.y_max);
    // Where the simulated loop is first lost (the sampled law from 2.215), the margin has ended.
    EXPECT_LT(m.upper, kLastCompleting);
  }
}

TEST(ModelMarginTest, ThePredictedCycleMatchesTheSimulatedOneWithAnExactModel) {
  ModelMarginOptions o = Options();
  const std::vector<CyclePrediction> p =
      PredictForceCycles(Plant(1.0), Model(), DefaultScenario().controller, o);
  ASSERT_EQ(p.size(), 1u);
  const SimulatedRun sim = Simulated(1.0, true);
  std::printf(
      "predicted: excursion %.4f m, peak |u| %.2f V, force error %.2f N; simulated: y_max "
      "%.4f m, peak |u| %.2f V\n",
      p[0].excursion, p[0].peak_command, p[0].force_error, sim.y_max, sim.peak_command);
  EXPECT_TRUE(p[0].passes());
  EXPECT_NEAR(0.05 + p[0].excursion, sim.y_max, 0.05 * sim.y_max);
  EXPECT_NEAR(p[0].peak_command, sim.peak_command, 0.1 * sim.peak_command);
}

// CheckModelMargin, what compare, simulate and tune report before their runs: the repro
// (b_plant / b_model = 1.9766, k and M within 0.3 %) is outside the b margin and inside the k
// and M margins; an exact model computes no margin and is inside.
TEST(ModelMarginTest, TheCheckFlagsTheReproOutsideTheBMarginAndAnExactModelInside) {
  const auto start = std::chrono::steady_clock::now();
  const ModelMarginCheck repro = CheckModelMargin(Repro(1.9766, true));
  const double seconds =
      std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
  std::printf("repro: %s\n  %.3f s for the check (3 margins, 1 cycle)\n", repro.message.c_str(),
              seconds);
  EXPECT_FALSE(repro.exact);
  EXPECT_FALSE(repro.inside);
  ASSERT_EQ(repro.parameters.size(), 3u);
  const ParameterMarginCheck& b = repro.parameters[0];
  EXPECT_EQ(b.parameter, "b");
  EXPECT_DOUBLE_EQ(b.ratio, 197.66 / 100.0);
  ASSERT_TRUE(b.margin.has_value());
  EXPECT_FALSE(b.inside);
  EXPECT_LT(b.margin->upper, b.ratio);
  // The margin about the model, the one ForceLoopModelMargin gives for b.
  ModelMarginOptions o = Options();
  EXPECT_DOUBLE_EQ(b.margin->upper,
                   ForceLoopModelMargin(Model(), DefaultScenario().controller, o).upper);
  EXPECT_THAT(repro.message, ::testing::HasSubstr("b / b_model = 1.977 OUTSIDE the margin"));
  for (std::size_t i : {1u, 2u}) {
    EXPECT_FALSE(repro.parameters[i].exact) << repro.parameters[i].parameter;
    EXPECT_TRUE(repro.parameters[i].inside) << repro.parameters[i].message;
  }
  EXPECT_EQ(repro.parameters[1].parameter, "k");
  EXPECT_EQ(repro.parameters[2].parameter, "M");
  // The actual plant's own cycle (all three ratios at once) fails too, by the valve.
  ASSERT_EQ(repro.actual.size(), 1u);
  EXPECT_EQ(repro.actual[0].limit, CycleLimit::kValveSaturates);
  EXPECT_TRUE(repro.other_differences.empty());

  // An exact model: nothing to scan, every parameter exact, the cycles pass.
  Scenario exact = Repro(1.0, true);
  exact.model = exact.plant;
  const ModelMarginCheck e = CheckModelMargin(exact);
  EXPECT_TRUE(e.exact);
  EXPECT_TRUE(e.inside) << e.message;
  EXPECT_THAT(e.message, ::testing::StartsWith("model exact"));
  for (const ParameterMarginCheck& p : e.parameters) {
    EXPECT_TRUE(p.exact) << p.parameter;
    EXPECT_FALSE(p.margin.has_value()) << p.parameter;
  }
  // The built-in scenario (no [model]: the plant itself) too.
  EXPECT_TRUE(CheckModelMargin(DefaultScenario()).exact);
  EXPECT_TRUE(CheckModelMargin(DefaultScenario()).inside);
  // A friction the model lacks is named, not scanned.
  exact.plant.F_C = exact.plant.F_S = 5.0;
  EXPECT_EQ(CheckModelMargin(exact).other_differences, (std::vector<std::string>{"F_C", "F_S"}));
}

// The check's boundary agrees with the simulation as ThePredictedBoundaryBracketsTheSimulatedOne
// has it: just inside the b margin the repro completes with an unsaturated valve, and 20 % above
// its end (Tightness) the check says outside and the simulated valve saturates.
TEST(ModelMarginTest, TheCheckedBoundaryAgreesWithTheSimulation) {
  const ModelMarginCheck at_repro = CheckModelMargin(Repro(1.9766, true));
  ASSERT_TRUE(at_repro.parameters[0].margin.has_value());
  const double upper = at_repro.parameters[0].margin->upper;
  const double below = 0.99 * upper, above = Tightness(true) * upper;
  const ModelMarginCheck in = CheckModelMargin(Repro(below, true));
  EXPECT_TRUE(in.parameters[0].inside) << in.parameters[0].message;
  EXPECT_TRUE(in.inside) << in.message;
  const SimulatedRun inside = Simulated(below, true);
  EXPECT_TRUE(inside.completed);
  EXPECT_LT(inside.peak_command, Model().u_max);
  const ModelMarginCheck out = CheckModelMargin(Repro(above, true));
  EXPECT_FALSE(out.parameters[0].inside) << out.parameters[0].message;
  EXPECT_FALSE(out.inside);
  EXPECT_GE(Simulated(above, true).peak_command, Model().u_max);
  std::printf("b margin upper %.4f: at %.4f inside, simulated peak |u| %.2f V; at %.4f outside\n",
              upper, below, inside.peak_command, above);
}

// The band's frozen points are judged stable as the loop at rest is (SampledLoopModel::stable,
// every Re s < 0), not on |z| < 1: at b = 1e18 N s/m on the default bench the slow pole is
// z = 1 - 1e-18, whose |z| rounds to 1 in double while s = log1p(z - 1) / Ts = -1e-15 1/s keeps
// its digits (sampled_model.h, "Conditioning"). With `spectral_radius < 1` the same loop at the
// same position (the band's middle point is y_sp) was stable at rest and "unstable in the band".
TEST(ModelMarginTest, TheBandIsJudgedStableOnReSAsTheLoopAtRest) {
  const Scenario s = DefaultScenario();
  PlantParams plant = s.plant;
  plant.b = 1e18;
  ModelMarginOptions o;
  o.cycles = ProgramForceCycles(s.program);
  ASSERT_FALSE(o.cycles.empty());
  for (const ForceCycle& cycle : o.cycles) {
    const SampledLoopModel rest =
        AnalyseSampledLoop(plant, plant, s.controller, cycle.y_sp, SampledLoop::kForce);
    // The premise: a stable loop whose radius rounds to 1.
    EXPECT_TRUE(rest.stable) << cycle.y_sp;
    EXPECT_EQ(rest.spectral_radius, 1.0) << cycle.y_sp;
    EXPECT_LT(rest.poles_s[0].real(), 0.0) << cycle.y_sp;
    EXPECT_LT(std::abs(rest.poles_w[0]), 1e-15) << cycle.y_sp;
  }
  const std::vector<CyclePrediction> predicted = PredictForceCycles(plant, plant, s.controller, o);
  ASSERT_EQ(predicted.size(), o.cycles.size());
  for (const CyclePrediction& p : predicted) {
    EXPECT_EQ(p.band_radius, 1.0);
    EXPECT_NE(p.limit, CycleLimit::kUnstableInBand) << ToString(p.limit);
    EXPECT_TRUE(p.passes()) << ToString(p.limit);
  }
}

TEST(ModelMarginTest, InvalidInputThrowsNamingTheField) {
  const ControllerOptions c = DefaultScenario().controller;
  const auto path = [&](ModelMarginOptions o, PlantParams model = Model()) -> std::string {
    try {
      ForceLoopModelMargin(model, c, o);
    } catch (const FieldError& e) {
      return e.path();
    }
    return "no error";
  };
  ModelMarginOptions o = Options();
  o.parameter = "beta";
  EXPECT_EQ(path(o), "margin.parameter");
  o = Options();
  o.cycles.clear();
  EXPECT_EQ(path(o), "margin.cycles");
  o = Options();
  o.cycles[0].frequency = 0.0;
  EXPECT_EQ(path(o), "margin.cycles[0].frequency");
  o = Options();
  o.cycles[0].y_sp = 0.2;
  EXPECT_EQ(path(o), "margin.cycles[0].y_sp");
  o = Options();
  o.max_ratio = 1.0;
  EXPECT_EQ(path(o), "margin.max_ratio");
  o = Options();
  o.band_points = 1;
  EXPECT_EQ(path(o), "margin.band_points");
  o = Options();
  o.upper_reach = 0.9;
  EXPECT_EQ(path(o), "margin.upper_reach");
  o = Options();
  o.lower_reach = 1.5;
  EXPECT_EQ(path(o), "margin.lower_reach");
  PlantParams no_damping = Model();
  no_damping.b = 0.0;
  EXPECT_EQ(path(Options(), no_damping), "model.b");
}

// The reach (the tuner's margin constraint asks only whether a margin reaches a ratio): a scan
// stopped at the reach agrees with the whole scan on every ratio up to the reach, and a bound
// short of the reach is the whole scan's, bit for bit; fewer predictions are made.
TEST(ModelMarginTest, AScanStoppedAtItsReachAgreesWithTheWholeScanUpToIt) {
  const ControllerOptions c = DefaultScenario().controller;  // b margin [0.1, 1.498] (header)
  const ModelMargin whole = ForceLoopModelMargin(Model(), c, Options());
  ASSERT_TRUE(whole.nominal_passes);
  ASSERT_LT(whole.upper, 1.6);
  for (const double reach : {1.2, 1.4, 1.6, 2.0}) {
    ModelMarginOptions o = Options();
    o.upper_reach = reach;
    o.lower_reach = 1.0;  // the side below: one step
    const ModelMargin m = ForceLoopModelMargin(Model(), c, o);
    EXPECT_LT(m.evaluations, whole.evaluations) << reach;
    for (const double r : {1.1, 1.3, 1.45, 1.49, 1.5, 1.55, 1.9}) {
      if (r > reach) continue;
      EXPECT_EQ(MarginCovers(m, r, r), MarginCovers(whole, r, r))
          << "reach " << reach << ", r " << r;
    }
    if (whole.upper < reach) {
      EXPECT_EQ(m.upper, whole.upper) << reach;
      EXPECT_FALSE(m.upper_open);
      EXPECT_EQ(m.upper_limit, whole.upper_limit);
    } else {
      EXPECT_TRUE(m.upper_open) << reach;
      EXPECT_GE(m.upper, reach);
    }
  }
  // Below 1 the same: the k margin, reach 0.5.
  ModelMarginOptions o = Options();
  o.parameter = "k";
  const ModelMargin k_whole = ForceLoopModelMargin(Model(), c, o);
  o.lower_reach = 0.5;
  o.upper_reach = 1.0;
  const ModelMargin k = ForceLoopModelMargin(Model(), c, o);
  EXPECT_LE(k.lower, 0.5);
  EXPECT_TRUE(k.lower_open);
  EXPECT_EQ(MarginCovers(k, 0.6, 0.6), MarginCovers(k_whole, 0.6, 0.6));
  EXPECT_LT(k.evaluations, k_whole.evaluations);
}

}  // namespace
}  // namespace bumpless
