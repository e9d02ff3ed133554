// The friction analyses of friction.h under the sampled-data force law (controllers.h,
// ForceGains::sampled_force_law; issue 14): the loop's reaction to a force the model does not
// predict (derived in friction.h, point 5), the friction the load feels with the friction known
// and unknown to the model, the rest condition, the limit cycle, the supervisor's recognition and
// the sampled residual model, each against the closed loop simulated.
#include <algorithm>
#include <array>
#include <cmath>
#include <iostream>
#include <string>
#include <vector>

#include <Eigen/Dense>
#include <gtest/gtest.h>
#include <unsupported/Eigen/MatrixFunctions>

#include "bumpless/core/dead_zone.h"
#include "bumpless/core/friction.h"
#include "bumpless/core/integrator.h"
#include "bumpless/core/sampled_model.h"
#include "bumpless/core/simulator.h"
#include "friction_test_util.h"

namespace bumpless {
namespace {

constexpr double kYsp = 0.05;  // the default program's static phase [m]

ControllerOptions SampledLaw(ControllerOptions o = {}) {
  o.force.sampled_force_law = true;
  return o;
}

// Gamma(tau) = e_F^T int_0^tau exp(A s) ds e_v [N s / (m/s)]: the held period's force response
// to a unit unpredicted velocity rate, A = [[0, 1, 0], [-k/M, -b/M, 1/M], [0, -Kh, 0]] (friction.h,
// point 5), by the matrix exponential of the augmented 4x4 [[A, e_v], [0, 0]].
double Gamma(const PlantParams& p, double y_sp, double tau) {
  const double Kh = VelocityPressureGain(p, y_sp) * p.S;
  Eigen::Matrix4d aug = Eigen::Matrix4d::Zero();
  aug(0, 1) = 1.0;
  aug(1, 0) = -p.k / p.M;
  aug(1, 1) = -p.b / p.M;
  aug(1, 2) = 1.0 / p.M;
  aug(2, 1) = -Kh;
  aug(1, 3) = 1.0;
  const Eigen::Matrix4d e = (aug * tau).exp();
  return e(2, 3);
}

// c of friction.h point 5: -(w1 Gamma(Ts) + wh Gamma(Ts/2)) / ((1 - phi) M).
double SampledLawReaction(const PlantParams& p, const ControllerOptions& o, double y_sp) {
  const double phi = std::exp(-o.force.K_f * o.Ts);
  const double w1 = 0.75 + 0.25 * phi, wh = 0.5 * (1.0 - phi);
  return -(w1 * Gamma(p, y_sp, o.Ts) + wh * Gamma(p, y_sp, 0.5 * o.Ts)) / ((1.0 - phi) * p.M);
}

// The load stuck by a friction the controllers' model lacks: the force loop holds F0 with the
// spring offset by y0 [m] (the plant's stiction holds the load); after `t_end` [s] the force
// error e_F [N] and the force the stiction holds, f_p = F - L_0(y) - k y [N].
struct Stuck {
  double e_F = 0.0, f_p = 0.0, v = 0.0, y = 0.0;  // [N], [N], [m/s], [m]
};
Stuck HoldStuck(const PlantParams& plant, const PlantParams& model, const ControllerOptions& o,
                double y0, double t_end) {
  const ForceController law(model, o);
  const ForceReference r{LoadForce(model, kYsp, 0.0), 0.0};
  State x = EquilibriumState(plant, kYsp + y0);
  const double mean = 0.5 * (x[kP1] + x[kP2]);
  x[kP1] = mean + 0.5 * r.F / plant.S;
  x[kP2] = mean - 0.5 * r.F / plant.S;
  const int n = 100;
  for (long k = 0; static_cast<double>(k) * o.Ts < t_end; ++k) {
    const double u = law.Compute(x, r).u;
    const auto rhs = [&plant, u](const State& s) { return PlantDerivative(plant, s, u); };
    for (int i = 0; i < n; ++i) x = Rk4Step(rhs, x, o.Ts / n);
  }
  const double F = HydraulicForce(plant, x);
  PlantParams linear = plant;
  linear.F_C = linear.F_S = 0.0;
  return {F - r.F, F - LoadForce(linear, x[kY], 0.0), x[kV], x[kY]};
}

TEST(SampledLawFrictionTest, TheLoopReactionIsTheHoldsResponseToAnUnpredictedForce) {
  const PlantParams p = DefaultPlant();
  for (const ControllerOptions& base : {ControllerOptions{}, PaperControllerOptions()}) {
    const ControllerOptions o = SampledLaw(base);
    const double c = SampledLawReaction(p, o, kYsp);
    const FrictionAnalysis a = AnalyseResidualFriction(p, p, o, kYsp, 0.01);
    // The probe of the law moves y by f / k, and Kh with it: 3e-4.
    EXPECT_NEAR(a.c, c, 3e-4 * c) << o.force.K_f;
    // Leading order: Kh Ts^2 (7 + phi) / (16 (1 - phi) M) (friction.h), to O(w_h Ts)^2.
    const double phi = std::exp(-o.force.K_f * o.Ts);
    const double Kh = VelocityPressureGain(p, kYsp) * p.S;
    EXPECT_NEAR(c, Kh * o.Ts * o.Ts * (7.0 + phi) / (16.0 * (1.0 - phi) * p.M), 0.3 * c);
    // The prediction is the law's own: velocity_prediction does not change it.
    ControllerOptions other = o;
    other.velocity_prediction = !o.velocity_prediction;
    EXPECT_NEAR(AnalyseResidualFriction(p, p, other, kYsp, 0.01).c, a.c, 1e-9 * a.c);
  }
  // As Ts -> 0 (w_h Ts, K_f Ts -> 0) it tends to the continuous law's Kh Ts / (2 K_f M): the
  // same half-sample prediction error. At 1 kHz it is not that (w_h Ts ~ 2: the test above).
  ControllerOptions fast = SampledLaw();
  fast.Ts = 1e-5;
  const double Kh = VelocityPressureGain(p, kYsp) * p.S;
  const double limit = Kh * fast.Ts / (2.0 * fast.force.K_f * p.M);
  EXPECT_NEAR(SampledLawReaction(p, fast, kYsp), limit, 0.02 * limit);
  EXPECT_NEAR(AnalyseResidualFriction(p, p, fast, kYsp, 0.01).c, limit, 0.02 * limit);
}

// The closed loop: a load stuck by 1000 N of stiction that the model lacks leaves e_F = c f_p.
// Stuck, f_p = e_F - k y0, so de_F/dt ~ -K_f ((1 - c) e_F + c k y0): the stuck state is an
// equilibrium only for c < 1 (M = 30 kg: c ~ 0.3); at c > 1 (the default bench, M = 5.9 kg) the
// loop pushes the load off whatever its stiction (friction.h, point 5). With the stiction in the
// model the loop leaves none of it.
TEST(SampledLawFrictionTest, AStuckLoadLeavesTheReactionTimesTheHeldForce) {
  PlantParams plant = DefaultPlant();
  plant.F_C = plant.F_S = 1000.0;
  const ControllerOptions o = SampledLaw();
  const double y0 = 0.02;  // the spring pushes k y0 = 50 N at k = 2500 N/m
  {
    PlantParams heavy = plant;
    heavy.M = 30.0;
    PlantParams unknown = heavy;
    unknown.F_C = unknown.F_S = 0.0;
    const FrictionAnalysis a = AnalyseResidualFriction(heavy, unknown, o, kYsp, 0.01);
    ASSERT_LT(a.c, 1.0);
    EXPECT_NEAR(a.c, SampledLawReaction(heavy, o, kYsp), 3e-4 * a.c);
    const Stuck s = HoldStuck(heavy, unknown, o, y0, 0.3);
    ASSERT_GT(std::abs(s.f_p), 10.0);
    EXPECT_LT(std::abs(s.v), 1e-3);
    // c at the stuck position (Kh grows away from mid-stroke: 0.40 at 70 mm against 0.37 at
    // y_sp = 50 mm).
    const double c = SampledLawReaction(heavy, o, s.y);
    EXPECT_NEAR(s.e_F / s.f_p, c, 0.02 * c) << "e_F " << s.e_F << " N, f_p " << s.f_p << " N";
    EXPECT_GT(c, 1.04 * a.c);
    const Stuck known = HoldStuck(heavy, heavy, o, y0, 0.3);
    EXPECT_LT(std::abs(known.e_F), 0.02 * a.c * std::abs(known.f_p)) << known.e_F;
  }
  PlantParams unknown = plant;
  unknown.F_C = unknown.F_S = 0.0;
  ASSERT_GT(AnalyseResidualFriction(plant, unknown, o, kYsp, 0.01).c, 1.0);
  EXPECT_GT(std::abs(HoldStuck(plant, unknown, o, y0, 0.3).v), 0.1) << "pushed off";
  const Stuck known = HoldStuck(plant, plant, o, y0, 0.3);
  EXPECT_LT(std::abs(known.v), 1e-3);
  EXPECT_LT(std::abs(known.e_F), 0.05) << known.e_F;
}

// Friction known, the load creeping on the friction's steep slope (friction.h point 5; the
// state a run of friction_bound_test reached, M = 3 kg, k = 4e4 N/m, 56 N of stiction): one hold
// of the law's command on the plant meets the law's equation. With a Newton step on the
// frictionless gain alone it missed it by 42 N, (1 - phi) e_k: the force error stood.
TEST(SampledLawFrictionTest, TheLawMeetsItsHoldConditionOnACreepingLoad) {
  PlantParams plant = DefaultPlant();
  plant.M = 3.04743;
  plant.k = 39801.7;
  plant.b = 0.501909 * 2.0 * std::sqrt(plant.k * plant.M);
  plant.F_C = 39.5057;
  plant.F_S = 55.7671;
  const double y_sp = -0.0480365;
  const ControllerOptions o = SampledLaw();
  const ForceReference r{LoadForce(plant, y_sp, 0.0), 0.0};
  for (const std::array<double, 3>& s :
       {std::array<double, 3>{0.524e-3, 1.229e-3, 66.66}, std::array<double, 3>{0.47e-3, 0.0, 5.0},
        std::array<double, 3>{0.47e-3, -0.3e-3, -20.0}}) {
    State x = EquilibriumState(plant, y_sp + s[0]);
    x[kV] = s[1];
    const double mean = 0.5 * (x[kP1] + x[kP2]);
    x[kP1] = mean + 0.5 * (r.F + s[2]) / plant.S;
    x[kP2] = mean - 0.5 * (r.F + s[2]) / plant.S;
    const double u = ForceController(plant, o).Compute(x, r).u;
    const int n = 100;
    State z = x;
    double E_half = 0.0;
    for (int i = 0; i < n; ++i) {
      z = Rk4Step([&](const State& q) { return PlantDerivative<double, 4>(plant, q, u); }, z,
                  o.Ts / n);
      if (2 * (i + 1) == n) E_half = HydraulicForce(plant, z) - r.F;
    }
    const double E_one = HydraulicForce(plant, z) - r.F;
    const double phi = std::exp(-o.force.K_f * o.Ts);
    const double residual =
        (0.75 + 0.25 * phi) * E_one + 0.5 * (1.0 - phi) * E_half - (0.25 + 0.75 * phi) * s[2];
    EXPECT_LE(std::abs(residual), 0.05 * std::max(1.0, std::abs(s[2])))
        << "v = " << s[1] << " m/s, e_F = " << s[2] << " N";
  }
}

TEST(SampledLawFrictionTest, KnownFrictionIsFeltAsItIsAndTheMotionRests) {
  for (double F : {5.0, 20.0, 50.0}) {
    Scenario s = DefaultScenario();
    s.controller = SampledLaw();
    s.plant.F_C = s.plant.F_S = F;
    s.model = s.plant;
    const FrictionAnalysis a =
        AnalyseResidualFriction(s.plant, s.plant, s.controller, kYsp, s.switching.eps_F);
    ASSERT_EQ(a.rest, ResidualRest::kStops) << a.message;
    EXPECT_NEAR(a.felt_coulomb, F, 1e-9);
    const testing::Cycle c = testing::MeasureDeadZoneCycle(s, 3.0);
    EXPECT_LE(c.position, a.band + 1e-4) << F;
    EXPECT_LT(c.velocity, 5.0 * s.plant.v_t) << F;
  }
}

// Unknown friction: c > 1 reverses it into a limit cycle, in the default configuration and in
// the paper's (the sampled law predicts the hold whatever velocity_prediction says). The dead
// zone alone, from a 1 mm offset (with the program, 20 N in the paper's configuration leave the
// stroke in the force phase already); the cycle measured over the last second of 6 s.
TEST(SampledLawFrictionTest, UnknownFrictionIsReversedIntoALimitCycleThatTheSimulationShows) {
  for (const ControllerOptions& base : {ControllerOptions{}, PaperControllerOptions()}) {
    // The paper's K_f = 300 1/s reverses four times the friction: its cycle leaves the stroke
    // from 20 N on; 2 N and 5 N there.
    const bool paper = base.force.K_f != ControllerOptions{}.force.K_f;
    for (double F : paper ? std::vector<double>{2.0, 5.0} : std::vector<double>{5.0, 20.0}) {
      const ControllerOptions o = SampledLaw(base);
      PlantParams plant = DefaultPlant();
      plant.F_C = plant.F_S = F;
      PlantParams model = plant;
      model.F_C = model.F_S = 0.0;
      const FrictionAnalysis a = AnalyseResidualFriction(plant, model, o, kYsp, 0.01);
      const std::string where = std::to_string(F) + " N, K_f " + std::to_string(base.force.K_f);
      ASSERT_EQ(a.rest, ResidualRest::kLimitCycle) << where << ": " << a.message;
      EXPECT_LT(a.felt_coulomb, 0.0);
      EXPECT_EQ(a.message.find("no velocity prediction"), std::string::npos) << a.message;
      const testing::DeadZoneRun run =
          testing::RunDeadZone(plant, model, o, kYsp, 1e-3, 0.0, 0.0, 6.0, 1e-5);
      ASSERT_TRUE(run.ok) << where;
      testing::Cycle measured;
      double lo = 1e300, hi = -1e300;
      for (std::size_t i = 0; i < run.t.size(); ++i) {
        if (run.t[i] < run.t.back() - 1.0) continue;
        measured.position = std::max(measured.position, std::abs(run.y[i]));
        measured.velocity = std::max(measured.velocity, std::abs(run.v[i]));
        lo = std::min(lo, run.e_F[i]);
        hi = std::max(hi, run.e_F[i]);
      }
      measured.force = 0.5 * (hi - lo);
      ASSERT_GT(measured.velocity, 0.0);
      std::cout << where << ": predicted " << a.cycle_position << " m, " << a.cycle_velocity
                << " m/s, " << a.cycle_force << " N; simulated " << measured.position << " m, "
                << measured.velocity << " m/s, " << measured.force << " N\n";
      EXPECT_NEAR(a.cycle_velocity, measured.velocity, 0.3 * measured.velocity) << where;
      EXPECT_NEAR(a.cycle_position, measured.position, 0.3 * measured.position) << where;
      EXPECT_NEAR(a.cycle_force, measured.force, 0.3 * measured.force) << where;
    }
  }
}

TEST(SampledLawFrictionTest, TheSupervisorSaysSoWhenTheMotionDoesNotRest) {
  testing::ExpectTheSupervisorSaysSoWhenTheMotionDoesNotRest(SampledLaw());
}

// The sampled residual model linearises the sampled law: its spectral radius is the simulated
// growth, and its mechanical pair (M_eff, b_eff) with the slow projection predicts the residual
// motion the closed loop makes.
TEST(SampledLawFrictionTest, TheSampledResidualModelIsTheSampledLawsLoop) {
  for (double k : {1e3, 1e4, 1e5}) {
    for (bool critical : {false, true}) {
      PlantParams p = DefaultPlant();
      p.k = k;
      p.b = critical ? 2.0 * std::sqrt(k * p.M) : 100.0;
      const ControllerOptions o = SampledLaw();
      const SampledResidualModel m = AnalyseSampledForceLoop(p, p, o, kYsp);
      const std::string where = std::to_string(k) + (critical ? " critical" : " b = 100");
      ASSERT_TRUE(m.stable && m.mechanical_pair) << where;
      // Against the continuous law's model: a different loop (the test is not vacuous).
      ControllerOptions continuous;
      continuous.force.sampled_force_law = false;
      const SampledResidualModel old = AnalyseSampledForceLoop(p, p, continuous, kYsp);
      EXPECT_GT(std::abs(m.load.M - old.load.M), 1e-3 * p.M) << where;
      SwitchingOptions sw;
      const AnalyticDeadZoneModel dz = PrepareAnalyticDeadZone(p, o, sw, kYsp);
      ASSERT_TRUE(dz.unusable.empty()) << dz.unusable;
      const double y0 = 20.0 / k, v0 = 0.0, e_F0 = 0.5;  // 20 N of spring force
      const ResidualState x0 = ComputeAnalyticDeadZone(dz, y0, v0, e_F0).x_eff;
      const testing::DeadZoneRun run = testing::RunDeadZone(p, p, o, kYsp, y0, v0, e_F0, 1.0, 1e-5);
      ASSERT_TRUE(run.ok) << where;
      double err = 0.0, amp = 0.0;
      for (std::size_t i = 20; i < run.t.size(); ++i) {  // after the fast modes (20 periods)
        const Eigen::Vector2d pred = FreeResponse(m.load, x0, run.t[i]);
        err = std::max(err, std::abs(run.y[i] - pred[0]));
        amp = std::max(amp, std::abs(run.y[i]));
      }
      EXPECT_LT(err, 0.02 * y0) << where << ": max |y - y_model| " << err << " m";
      EXPECT_GT(amp, 0.1 * y0) << where;
    }
  }
}

}  // namespace
}  // namespace bumpless
