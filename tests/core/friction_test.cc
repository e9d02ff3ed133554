// Friction-aware residual analysis (issue 14): the friction the load feels in the sampled force
// loop, whether the residual motion comes to rest, and the time to enter the tolerance set.
#include "bumpless/core/friction.h"

#include <cmath>
#include <variant>

#include <gtest/gtest.h>

#include "bumpless/core/dead_zone.h"
#include "bumpless/core/integrator.h"
#include "bumpless/core/simulator.h"
#include "friction_test_util.h"

namespace bumpless {
namespace {

TEST(FrictionTest, TheLoopReactionIsKhHOverKfM) {
  const PlantParams p = DefaultPlant();
  const double y_sp = 0.05;
  const double Kh = VelocityPressureGain(p, y_sp) * p.S;
  ControllerOptions c;  // half-sample prediction, K_f = 1000 1/s
  // The continuous-time force law, whose loop reaction DESIGN.md section 11 states (the
  // sampled-data law, the default since issue 14: friction.h point 5).
  c.force.sampled_force_law = false;
  const FrictionAnalysis a = AnalyseResidualFriction(p, p, c, y_sp, 0.01);
  // 1e-4: the probe of the law moves y by f / k, and Kh with it.
  EXPECT_NEAR(a.c, Kh * 0.5 * c.Ts / (c.force.K_f * p.M), 1e-4 * a.c);
  EXPECT_NEAR(a.c, 1.35, 0.01);  // DESIGN.md section 11
  EXPECT_NEAR(a.horizon, 0.5 * c.Ts, 1e-4 * c.Ts);
  // Without the prediction the loop adds no reaction.
  EXPECT_NEAR(AnalyseResidualFriction(p, p, PaperControllerOptions(), y_sp, 0.01).c, 0.0, 1e-9);
}

TEST(FrictionTest, KnownFrictionIsFeltAsItIsAndTheMotionRests) {
  PlantParams p = DefaultPlant();
  p.F_C = p.F_S = 5.0;
  const FrictionAnalysis a = AnalyseResidualFriction(p, p, ControllerOptions{}, 0.05, 0.01);
  EXPECT_EQ(a.rest, ResidualRest::kStops) << a.message;
  EXPECT_NEAR(a.felt_coulomb, 5.0, 1e-9);
  EXPECT_NEAR(a.band, 5.01 / p.k, 1e-12);
  p.b = 3.0 * 2.0 * std::sqrt(p.k * p.M);
  EXPECT_EQ(AnalyseResidualFriction(p, p, ControllerOptions{}, 0.05, 0.01).rest,
            ResidualRest::kCreeps);
}

// The measurement: 5 N (20 N) of friction unknown to the controllers leave a limit
// cycle of about +-2.1 mm, 23 mm/s, 7 N (+-8.8 mm, 99 mm/s, 29 N) after a 5 s dead zone.
TEST(FrictionTest, UnknownFrictionIsReversedIntoALimitCycleThatTheSimulationShows) {
  for (double F : {5.0, 20.0}) {
    Scenario s = DefaultScenario();
    s.plant.F_C = s.plant.F_S = F;
    s.model = s.plant;
    s.model->F_C = s.model->F_S = 0.0;
    const FrictionAnalysis a =
        AnalyseResidualFriction(s.plant, *s.model, s.controller, 0.05, s.switching.eps_F);
    ASSERT_EQ(a.rest, ResidualRest::kLimitCycle) << a.message;
    EXPECT_FALSE(ComesToRest(a.rest));
    EXPECT_LT(a.felt_coulomb, 0.0);
    const testing::Cycle measured = testing::MeasureDeadZoneCycle(s, 5.0);
    ASSERT_GT(measured.velocity, 0.0);
    // The describing function against the closed loop: within 30 %.
    EXPECT_NEAR(a.cycle_velocity, measured.velocity, 0.3 * measured.velocity) << F;
    EXPECT_NEAR(a.cycle_position, measured.position, 0.3 * measured.position) << F;
    EXPECT_NEAR(a.cycle_force, measured.force, 0.3 * measured.force) << F;
  }
}

TEST(FrictionTest, ThePapersConfigurationDoesNotReverseTheFriction) {
  Scenario s = DefaultScenario();
  s.controller = PaperControllerOptions();
  s.plant.F_C = s.plant.F_S = 5.0;
  s.model = s.plant;
  s.model->F_C = s.model->F_S = 0.0;
  const FrictionAnalysis a =
      AnalyseResidualFriction(s.plant, *s.model, s.controller, 0.05, s.switching.eps_F);
  EXPECT_TRUE(ComesToRest(a.rest)) << a.message;
  const testing::Cycle measured = testing::MeasureDeadZoneCycle(s, 5.0);
  EXPECT_LT(measured.velocity, 5e-3) << "the paper's configuration comes to rest";
}

// The creep bound inside the band: the root of b v + F_C tanh(v / v_t) = f, above the steady
// creep of the full Stribeck curve, and 0 without friction in the model.
TEST(FrictionTest, CreepVelocityBoundsTheSteadyCreep) {
  PlantParams p = DefaultPlant();
  p.F_C = 15.0;
  p.F_S = 20.0;
  const double f = 18.0;
  const double v = CreepVelocityBound(p, f);
  EXPECT_NEAR(p.b * v + p.F_C * std::tanh(v / p.v_t), f, 1e-9);
  // The steady creep under the Stribeck curve (b v + h(v) = f, smallest root) is slower.
  double lo = 0.0, hi = v;
  for (int i = 0; i < 60; ++i) {
    const double mid = 0.5 * (lo + hi);
    (p.b * mid + FrictionForce(p, mid) < f ? lo : hi) = mid;
  }
  EXPECT_LE(hi, v);
  EXPECT_GT(hi, 0.0);
  // With F_C = F_S the bound is the creep.
  p.F_C = p.F_S = 20.0;
  const double tight = CreepVelocityBound(p, f);
  EXPECT_NEAR(p.b * tight + FrictionForce(p, tight), f, 1e-9);
  p.F_C = p.F_S = 0.0;
  EXPECT_EQ(CreepVelocityBound(p, f), 0.0);
}

// The supervisor recognises it before the switch: the measured motion leaves the model's
// envelope, and the dead zone is not feasible (no bumpless claim).
TEST(FrictionTest, TheSupervisorSaysSoWhenTheMotionDoesNotRest) {
  testing::ExpectTheSupervisorSaysSoWhenTheMotionDoesNotRest(DefaultScenario().controller);
}

}  // namespace
}  // namespace bumpless
