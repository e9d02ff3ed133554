// The force loop's margin against model error (model_margin.h; issue 14, the point left when the
// sampled-data force law became the default): the predicted ratio interval of b is checked
// against the simulation of issue 14's repro (the robustness tests' short program with a 2 s
// supplied dead zone, model k = 1000 N/m, b = 100 N s/m, M = 5.9 kg).
#include <algorithm>
#include <cmath>
#include <cstdio>
#include <string>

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

TEST(ModelMarginTest, TheLoopAtRestStaysStableWhereTheForceCycleIsLost) {
  const ControllerOptions c = DefaultScenario().controller;
  ASSERT_TRUE(c.force.sampled_force_law);
  for (double r : {1.85, 1.9766}) {
    const SampledResidualModel m = AnalyseSampledForceLoop(Plant(r), Model(), c, 0.05);
    EXPECT_TRUE(m.stable) << r;
    EXPECT_GT(m.load.b, 0.0) << r;
  }
  // ... yet the repro (b = 197.66 N s/m) leaves the physical domain, where it completes at 1.95.
  EXPECT_FALSE(Simulated(1.9766, true).completed);
  EXPECT_TRUE(Simulated(1.95, true).completed);
  // The stroke's end is unstable even with an exact model: the hydraulic mode at 1 kHz.
  EXPECT_GT(AnalyseSampledLoop(Model(), Model(), c, 0.15, SampledLoop::kForce).spectral_radius,
            1.0);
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
    // ... and 15 % above it the simulated valve saturates.
    const SimulatedRun above = Simulated(1.15 * m.upper, sampled);
    EXPECT_GE(above.peak_command, Model().u_max);
    std::printf("  simulated at %.3f: peak |u| %.2f V, y_max %.4f m; at %.3f: %.2f V, %.4f m\n",
                m.upper, inside.peak_command, inside.y_max, 1.15 * m.upper, above.peak_command,
                above.y_max);
    // Where the simulated loop is lost (the sampled law between 1.95 and 1.9766), the margin
    // has ended.
    EXPECT_LT(m.upper, 1.95);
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
  PlantParams no_damping = Model();
  no_damping.b = 0.0;
  EXPECT_EQ(path(Options(), no_damping), "model.b");
}

}  // namespace
}  // namespace bumpless
