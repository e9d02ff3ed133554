// Control laws in closed loop: the error systems of DESIGN.md sections 2 and 3 at
// quasi-continuous sampling, and tracking at the default 1 kHz.
#include "bumpless/core/controllers.h"

#include <algorithm>
#include <cmath>

#include <gtest/gtest.h>
#include <unsupported/Eigen/MatrixFunctions>

#include "bumpless/core/simulator.h"

namespace bumpless {
namespace {

// DESIGN.md's acceptance tolerance: the sampled loop at 100 kHz follows the continuous error
// system within 2 % of the initial error.
constexpr double kQuasiContinuousTol = 0.02;

// The continuous-time laws (DESIGN.md sections 2 and 3) sampled fast, and the program's own
// force reference from the switch on: pinned, since the defaults (issue 14) are the sampled-data
// force law and the bumpless force start.
Scenario QuasiContinuous() {
  Scenario s = DefaultScenario();
  s.controller.Ts = 1e-5;
  s.controller.force.sampled_force_law = false;
  s.switching.force_start_periods = 0.0;
  s.simulation.plant_step = 1e-6;
  return s;
}

TEST(PositionLawTest, ErrorSystemFollowsTheTriangularModel) {
  Scenario s = QuasiContinuous();
  s.program.segments = {HoldSegment{0.2}};
  State x0 = EquilibriumState(s.plant, 0.0);
  x0[kY] += 1e-3;  // [m]
  x0[kV] += 5e-3;  // [m/s]
  x0[kP1] += 2e5;  // [Pa]
  x0[kP2] -= 1e5;  // [Pa]
  s.simulation.x0 = x0;
  const SimulationResult r = Simulate(s);
  ASSERT_TRUE(r.ok()) << r.message;

  const PlantParams& p = s.plant;
  const PositionGains& g = s.controller.position;
  const PositionController law(p, s.controller);
  Eigen::Matrix3d Ae;
  Ae << -g.c1, 1.0, 0.0, 0.0, -g.c2, p.S / p.M, 0.0, 0.0, -g.c3;
  // Weights that put the three errors in metres: e2 / c1, e3 S / (M c1 c2).
  const Eigen::Vector3d w(1.0, 1.0 / g.c1, p.S / (p.M * g.c1 * g.c2));
  auto errors_at = [&](std::size_t i) {
    const TimeSeries& ts = r.series;
    State x;
    x << ts.column("y")[i], ts.column("v")[i], ts.column("p1")[i], ts.column("p2")[i];
    const PositionErrorsT<double> e = law.Errors(x, {ts.column("y_d")[i], 0.0, 0.0, 0.0});
    return Eigen::Vector3d(e.e1, e.e2, e.e3);
  };
  const Eigen::Vector3d e0 = errors_at(0);
  const double scale = e0.cwiseProduct(w).norm();
  double worst = 0.0;
  for (std::size_t i = 0; i < r.series.rows(); i += 50) {
    const double t = r.series.column("t")[i];
    const Eigen::Vector3d predicted = (Ae * t).exp() * e0;
    worst = std::max(worst, (errors_at(i) - predicted).cwiseProduct(w).norm() / scale);
  }
  EXPECT_LT(worst, kQuasiContinuousTol);
}

TEST(ForceLawTest, ForceErrorDecaysAtKf) {
  Scenario s = QuasiContinuous();
  // One control period of position control, then a constant force reference F_d = F0.
  s.program.segments = {HoldSegment{s.controller.Ts}, ForceSineSegment{0.0, 1.0, 0.2, 0.0}};
  State x0 = EquilibriumState(s.plant, 0.0);
  x0[kP1] += 2e4;  // e_F(0) of about 50 N
  x0[kP2] -= 2e4;
  s.simulation.x0 = x0;
  s.switching.policy = SwitchPolicy::kNaive;
  const SimulationResult r = Simulate(s);
  ASSERT_TRUE(r.ok()) << r.message;
  const auto& t = r.series.column("t");
  const auto& F = r.series.column("F");
  const auto& Fd = r.series.column("F_d");
  const auto& mode = r.series.column("mode");
  std::size_t i0 = 0;
  while (mode[i0] != static_cast<double>(Mode::kForce)) ++i0;
  const double e0 = F[i0] - Fd[i0];
  ASSERT_GT(std::abs(e0), 10.0);
  const double K_f = s.controller.force.K_f;
  double worst = 0.0;
  for (std::size_t i = i0; i < t.size() && t[i] < t[i0] + 5.0 / K_f; ++i) {
    const double predicted = std::exp(-K_f * (t[i] - t[i0])) * e0;
    worst = std::max(worst, std::abs(F[i] - Fd[i] - predicted) / std::abs(e0));
  }
  EXPECT_LT(worst, kQuasiContinuousTol);
}

TEST(PositionLawTest, DefaultApproachMoveIsTrackedAtOneKilohertz) {
  Scenario s = DefaultScenario();
  s.simulation.t_end = 2.1;  // the approach move and its static phase, up to the first switch
  const SimulationResult r = Simulate(s);
  ASSERT_TRUE(r.ok()) << r.message;
  const auto& y = r.series.column("y");
  const auto& yd = r.series.column("y_d");
  double worst = 0.0;
  for (std::size_t i = 0; i < y.size(); ++i) worst = std::max(worst, std::abs(y[i] - yd[i]));
  EXPECT_LT(worst, 1e-3);                            // max |y - y_d| < 1 mm over the move
  EXPECT_LT(std::abs(y.back() - yd.back()), 10e-6);  // < 10 um at the end of the static phase
  EXPECT_NEAR(yd.back(), 0.050, 1e-12);
}

TEST(ControllerTest, SaturatesAtTheValveLimit) {
  const PlantParams p = DefaultPlant();
  const PositionController law(p, ControllerOptions{});
  State x = EquilibriumState(p, 0.0);
  x[kV] = 1.2;  // faster than the valve's no-load speed (0.87 m/s): the demand exceeds u_max
  const Command c = law.Compute(x, {0.0, 1.2, 0.0, 0.0});
  EXPECT_TRUE(c.saturated);
  EXPECT_DOUBLE_EQ(std::abs(c.u), p.u_max);
  EXPECT_GT(std::abs(c.u_demand), p.u_max);
}

TEST(ControllerTest, ForceLawCancelsTheHydraulicRateInContinuousTime) {
  // With u = u_F, dF/dt = dF_d - K_f e_F exactly (the inversion uses the plant's own G).
  PlantParams p = DefaultPlant();
  ControllerOptions o;
  o.velocity_prediction = false;
  o.force.sampled_force_law = false;  // the continuous-time law (DESIGN.md section 3)
  const ForceController law(p, o);
  State x = EquilibriumState(p, 0.02);
  x[kV] = 0.05;
  x[kP1] += 3e4;
  const ForceReference r{HydraulicForce(p, x) - 12.0, 400.0};
  const double u = law.Compute(x, r).u;
  const State dx = PlantDerivative(p, x, u);
  const double dF = p.S * (dx[kP1] - dx[kP2]);
  EXPECT_NEAR(dF, r.dF - o.force.K_f * 12.0, 1e-6 * std::abs(dF));
}

TEST(ControllerTest, InvalidGainsAreRejectedWithTheFieldNamed) {
  ControllerOptions o;
  o.position.c2 = 0.0;
  try {
    Validate(o);
    FAIL();
  } catch (const std::invalid_argument& e) {
    EXPECT_STREQ(e.what(), "controller.position.c2: must be a finite number > 0 1/s (got 0)");
  }
}

// The sampled-data force law (controllers.h, "Sampled-data force law") meets its own
// sampled-data condition on the plant: one hold of its command, integrated by the simulator's
// RK4 at 10 us from a moving load with a force error, gives E(Ts/2) and E(Ts) that satisfy
//   (3/4 + phi/4) E(Ts) + ((1 - phi)/2) E(Ts/2) = (1/4 + 3 phi/4) e_k,   phi = exp(-K_f Ts),
// to what freezing Kh and the valve gain over the hold leaves. The continuous law misses it by
// the apparent added mass. Without and with friction in the model (the nonlinear prediction).
TEST(ForceLawTest, SampledLawMeetsItsHoldConditionOnThePlant) {
  for (double friction : {0.0, 20.0}) {
    PlantParams plant = DefaultPlant();
    plant.F_C = plant.F_S = friction;
    State x = EquilibriumState(plant, 0.05);
    x[kV] = 0.05;  // [m/s]: sliding, against the friction
    const double F = HydraulicForce(plant, x);
    const ForceReference r{F + 5.0, 300.0};  // e_k = -5 N, dF_d = 300 N/s
    const auto residual = [&](bool sampled) {
      ControllerOptions o;
      o.force.sampled_force_law = sampled;
      const double u = ForceController(plant, o).Compute(x, r).u;
      const double h = 1e-5;
      const int n = static_cast<int>(std::lround(o.Ts / h));
      State z = x;
      double E_half = 0.0;
      for (int i = 0; i < n; ++i) {
        z = Rk4Step([&](const State& s) { return PlantDerivative<double, 4>(plant, s, u); }, z, h);
        if (2 * (i + 1) == n) E_half = HydraulicForce(plant, z) - (r.F + r.dF * 0.5 * o.Ts);
      }
      const double E_one = HydraulicForce(plant, z) - (r.F + r.dF * o.Ts);
      const double phi = std::exp(-o.force.K_f * o.Ts);
      return (0.75 + 0.25 * phi) * E_one + 0.5 * (1.0 - phi) * E_half -
             (0.25 + 0.75 * phi) * (F - r.F);
    };
    // [N]: the frozen Kh and valve gain over a hold (F moves by ~5 N, y by 50 um).
    constexpr double kHoldTol = 0.05;
    EXPECT_LE(std::abs(residual(true)), kHoldTol) << friction << " N";
    EXPECT_GT(std::abs(residual(false)), 10.0 * kHoldTol) << friction << " N";
  }
}

// The law's cost per period is bounded whatever the model: its nonlinear period takes
// SampledLawHalfSteps RK4 steps per half (the damping's and the friction's slope at rest,
// ceil(0.5 Ts (b + F_S / v_t) / M), and at least kSampledLawSteps / 2), twice per period and
// twice per law (the Newton and the secant steps), or none where the model asks for more than
// kSampledLawMaxHalfSteps: the law then returns its linear solution. The case that made the
// cap: b = 1e12 N s/m asked for 8.5e7 steps per half (a SampledModelTest case took
// 189 s in release before the cap).
TEST(ForceLawTest, TheNonlinearPeriodsCostIsBoundedForEveryModel) {
  const ControllerOptions o;
  for (double F_S : {0.0, 20.0, 500.0, 1e4}) {
    for (double b = 1.0; b <= 1e15; b *= 10.0) {
      PlantParams model = DefaultPlant();
      model.F_C = model.F_S = F_S;
      model.b = b;
      const int half = SampledLawHalfSteps(model, o.Ts);
      const double wanted = std::ceil(0.5 * o.Ts * (b + F_S / model.v_t) / model.M);
      if (wanted > kSampledLawMaxHalfSteps) {
        EXPECT_EQ(half, 0) << "b = " << b << " N s/m, F_S = " << F_S << " N";
      } else {
        EXPECT_EQ(half, std::max<int>(kSampledLawSteps / 2, static_cast<int>(wanted)))
            << "b = " << b << " N s/m, F_S = " << F_S << " N";
      }
    }
  }
  // The cap's two sides on the frictionless default bench: b = 499 M / Ts asks for exactly
  // kSampledLawMaxHalfSteps (the nonlinear period runs, and moves the solution off the linear
  // one); 1 % more, and b = 1e12, keep the linear solution bit for bit.
  const double b_edge = 2.0 * (kSampledLawMaxHalfSteps - 0.5) * DefaultPlant().M / o.Ts;
  for (double b : {b_edge, 1.01 * b_edge, 1e12}) {
    PlantParams model = DefaultPlant();
    model.b = b;
    State x = EquilibriumState(model, 0.05);
    x[kV] = 1e-4;  // [m/s]: b v = 294 N at the edge
    const ForceReference r{HydraulicForce(model, x) + 5.0, 300.0};
    const double law = SampledForceLawNumerator(model, o, x, r);
    const double linear = SampledForceLawLinear(model, o, x, r).c / model.S;
    ASSERT_TRUE(std::isfinite(law)) << "b = " << b << " N s/m";
    if (b == b_edge) {
      EXPECT_EQ(SampledLawHalfSteps(model, o.Ts), kSampledLawMaxHalfSteps);
      EXPECT_NE(law, linear) << "b = " << b << " N s/m: the nonlinear period did not run";
    } else {
      EXPECT_EQ(SampledLawHalfSteps(model, o.Ts), 0) << "b = " << b << " N s/m";
      EXPECT_EQ(law, linear) << "b = " << b << " N s/m";
    }
  }
}

// The law's linear solution is the exact ZOH solution of its period's linear model for any
// model: against Eigen's matrix exponential (Pade, scaling and squaring) of the augmented
// [[A, D], [0, 0]] at Ts/2 and Ts, from light to absurd damping and for a stiff hydraulic mode
// (10 x the bulk modulus: w_h Ts ~ 6). A Taylor series on Ts itself (before) lost every digit past |A Ts| ~ 10
// (b = 1e5 N s/m: a linear solution 41 times the nonlinear one).
TEST(ForceLawTest, TheLinearSolutionIsTheExactZohSolutionForAnyModel) {
  const ControllerOptions o;
  for (double stiffness_scale : {1.0, 10.0}) {
    for (double b : {1.0, 100.0, 1e3, 1e4, 1e5, 1e6, 1e9, 1e12}) {
      PlantParams model = DefaultPlant();
      model.b = b;
      model.beta *= stiffness_scale;
      State x = EquilibriumState(model, 0.05);
      x[kV] = 1e-3;  // [m/s]
      const ForceReference r{HydraulicForce(model, x) + 5.0, 300.0};
      const double F = HydraulicForce(model, x);
      const double Kh = VelocityPressureGain(model, x[kY]) * model.S;  // [N/m]
      const double rest = LoadForce(model, x[kY], x[kV]) - model.k * x[kY] - model.b * x[kV];
      Eigen::Matrix<double, 5, 5> aug = Eigen::Matrix<double, 5, 5>::Zero();
      aug.topLeftCorner<3, 3>() << 0.0, 1.0, 0.0, -model.k / model.M, -b / model.M, 1.0 / model.M,
          0.0, -Kh, 0.0;
      aug(1, 3) = -rest / model.M;
      aug(2, 4) = 1.0;
      const Eigen::Matrix<double, 5, 1> z0(x[kY], x[kV], F, 1.0, 0.0);
      const auto at = [&](double tau) {  // (P(tau), G(tau))
        const Eigen::Matrix<double, 5, 5> e = (aug * tau).exp();
        return std::pair<double, double>{e.row(2).dot(z0), e(2, 4)};
      };
      const auto [P_half, G_half] = at(0.5 * o.Ts);
      const auto [P_one, G_one] = at(o.Ts);
      const double phi = std::exp(-o.force.K_f * o.Ts);
      const double w1 = 0.75 + 0.25 * phi, wh = 0.5 * (1.0 - phi), w0 = 0.25 + 0.75 * phi;
      const double c = (w0 * (F - r.F) - w1 * (P_one - r.F - r.dF * o.Ts) -
                        wh * (P_half - r.F - r.dF * 0.5 * o.Ts)) /
                       (w1 * G_one + wh * G_half);
      const double den = w1 * G_one + wh * G_half;  // [s]
      const SampledForceLawLinearT<double> linear = SampledForceLawLinear(model, o, x, r);
      // [N]: the two solutions' difference as a force over the hold, den (c - c_ref); both
      // cancel forces of ~1e4 N to reach it (1e-9 of them).
      EXPECT_NEAR(linear.c * std::abs(den), c * std::abs(den), 1e-5)
          << "b = " << b << " N s/m, bulk modulus x" << stiffness_scale;
      EXPECT_NEAR(linear.den, den, 1e-7 * std::abs(den))
          << "b = " << b << " N s/m, bulk modulus x" << stiffness_scale;
    }
  }
}

}  // namespace
}  // namespace bumpless
