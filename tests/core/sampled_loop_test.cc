// The one sampled-loop analysis (core sampled_model.h, AnalyseSampledLoop): the position loop
// against the simulated decay, the force gain that leaves the unit circle, and the loops with
// spool dynamics (issue 17): the exact reduction with the valve states, the added mass of a
// valve the laws do not know of, the instabilities it causes, each confirmed by integrating the
// nonlinear plant under the law, and the valve-aware laws.
#include <cmath>
#include <cstdio>
#include <complex>
#include <numbers>

#include <gtest/gtest.h>

#include "bumpless/core/integrator.h"
#include "bumpless/core/sampled_model.h"
#include "bumpless/core/simulator.h"

namespace bumpless {
namespace {

constexpr double kYsp = 0.05;  // the default program's first static position [m]

PlantParams ValvedPlant(ValveModel model, double bandwidth, double k = 1000.0) {
  PlantParams p = DefaultPlant();
  p.valve = model;
  p.valve_bandwidth = bandwidth;
  p.valve_damping = 0.7;
  p.k = k;
  return p;
}

PlantParams StaticModelOf(PlantParams p) {
  p.valve = ValveModel::kStatic;
  return p;
}

TEST(SampledLoopTest, PositionLoopRadiusMatchesTheSimulatedDecay) {
  Scenario s = DefaultScenario();
  const double rho =
      AnalyseSampledLoop(s.plant, s.plant, s.controller, kYsp, SampledLoop::kPosition)
          .spectral_radius;
  ASSERT_LT(rho, 1.0);
  // Hold y_sp from a 1 um offset: after n periods the error envelope is ~ rho^n.
  s.program.y_start = kYsp;
  s.program.segments = {HoldSegment{0.3}};
  State x0 = EquilibriumState(s.plant, kYsp);
  x0[kY] += 1e-6;
  s.simulation.x0 = x0;
  const SimulationResult r = Simulate(s);
  ASSERT_TRUE(r.ok()) << r.message;
  const auto& y = r.series.column("y");
  const auto envelope = [&](std::size_t from) {
    double m = 0.0;
    for (std::size_t i = from; i < from + 50; ++i) m = std::max(m, std::abs(y[i] - kYsp));
    return m;
  };
  const double measured = std::log(envelope(200) / envelope(0)) / 200.0;  // ln(rho) per period
  EXPECT_NEAR(measured, std::log(rho), 0.15 * std::abs(std::log(rho)));
}

TEST(SampledLoopTest, AnExcessiveForceGainLeavesTheUnitCircle) {
  const PlantParams p = DefaultPlant();
  ControllerOptions o;
  // The continuous-time force law (the sampled-data law, the default since issue 14, makes the
  // force error decay as exp(-K_f Ts) per period at any K_f: controllers.h).
  o.force.sampled_force_law = false;
  o.force.K_f = 2500.0;
  EXPECT_LT(AnalyseSampledLoop(p, p, o, kYsp, SampledLoop::kForce).spectral_radius, 1.0);
  o.force.K_f = 3500.0;
  EXPECT_GT(AnalyseSampledLoop(p, p, o, kYsp, SampledLoop::kForce).spectral_radius, 1.0);
}

TEST(SampledLoopTest, ForcePhasePositionsFollowTheMoves) {
  const std::vector<double> y = ForcePhasePositions(DefaultProgram());
  ASSERT_EQ(y.size(), 2u);
  EXPECT_EQ(y[0], 0.050);
  EXPECT_EQ(y[1], 0.020);
}

TEST(SampledLoopTest, ReductionIsExactWithTheValveStates) {
  for (ValveModel v : {ValveModel::kFirstOrder, ValveModel::kSecondOrder}) {
    const PlantParams p = ValvedPlant(v, 150.0);
    for (SampledLoop loop : {SampledLoop::kForce, SampledLoop::kPosition}) {
      const SampledLoopModel m = AnalyseSampledLoop(p, p, ControllerOptions{}, kYsp, loop);
      EXPECT_EQ(m.plant_states, PlantStateSize(v));
      EXPECT_EQ(m.poles_z.size(), PlantStateSize(v) - 1);
      EXPECT_LT(m.reduction_error, 1e-9);
      EXPECT_NEAR(m.sum_mode_z.real(), 1.0, 1e-12);
      // The spool is a state of the plant, not of the law.
      EXPECT_EQ(m.plant_jacobian.J.rows(), PlantStateSize(v));
      EXPECT_NE(m.plant_jacobian.J(kP1, kXv), 0.0);
      EXPECT_EQ(m.plant_jacobian.Bu[kP1], 0.0);
    }
  }
}

// A valve the laws do not know of (static model) adds the mass m_a ~ Kh tau_v / K_f
// (controllers.h) on top of the zero-order hold's.
TEST(SampledLoopTest, AnUnknownValveAddsTheMassOfItsLag) {
  const ControllerOptions o;
  const PlantParams still = DefaultPlant();
  const double M_static = AnalyseSampledForceLoop(still, still, o, kYsp).load.M;
  const double Kh = VelocityPressureGain(still, kYsp) * still.S;
  for (double f : {100.0, 200.0, 300.0}) {
    const PlantParams p = ValvedPlant(ValveModel::kFirstOrder, f);
    const SampledResidualModel m = AnalyseSampledForceLoop(p, StaticModelOf(p), o, kYsp);
    ASSERT_TRUE(m.stable && m.mechanical_pair);
    const double tau = 1.0 / (2 * std::numbers::pi * f);
    EXPECT_NEAR(m.load.M - M_static, Kh * tau / o.force.K_f, 0.15 * Kh * tau / o.force.K_f)
        << f << " Hz";
  }
}

TEST(SampledLoopTest, ValveAwareLawsRemoveTheAddedMass) {
  const ControllerOptions o;  // valve_lead = 1
  const double M_static = AnalyseSampledForceLoop(DefaultPlant(), DefaultPlant(), o, kYsp).load.M;
  for (ValveModel v : {ValveModel::kFirstOrder, ValveModel::kSecondOrder}) {
    for (double f : {150.0, 200.0, 300.0}) {
      const PlantParams p = ValvedPlant(v, f);
      const SampledResidualModel m = AnalyseSampledForceLoop(p, p, o, kYsp);
      ASSERT_TRUE(m.stable && m.mechanical_pair) << ToString(v) << " " << f;
      EXPECT_NEAR(m.load.M, M_static, 0.15 * M_static) << ToString(v) << " " << f;
      EXPECT_GT(m.load.b, 0.0);
    }
  }
}

// Growth of the force error per period under the nonlinear plant (core's simulation check).
double SimulatedForceGrowth(const PlantParams& plant, const PlantParams& model,
                            const ControllerOptions& o, int periods) {
  const LoopGrowth g = SimulatedLoopGrowth(plant, model, o, kYsp, SampledLoop::kForce, periods);
  EXPECT_FALSE(g.left_domain);
  return g.per_period;
}

TEST(SampledLoopTest, UnknownSlowSecondOrderValveMakesTheFastModeUnstable) {
  // 100 Hz second order, K_f = 1000 1/s, static-valve laws: a fast mode near 276 Hz.
  // The continuous-time static-valve force law (the sampled-data law: the test below).
  const PlantParams p = ValvedPlant(ValveModel::kSecondOrder, 100.0);
  ControllerOptions o;
  o.force.sampled_force_law = false;
  const SampledLoopModel m = AnalyseSampledLoop(p, StaticModelOf(p), o, kYsp, SampledLoop::kForce);
  ASSERT_FALSE(m.stable);
  const std::complex<double> worst = m.poles_s[m.poles_s.size() - 1];
  for (int i = 0; i < m.poles_z.size(); ++i) {
    if (std::abs(m.poles_z[i]) >= 1.0) {
      EXPECT_NEAR(std::abs(m.poles_s[i].imag()) / (2 * std::numbers::pi), 276.0, 15.0);
    }
  }
  (void)worst;
  // Confirmed by the nonlinear plant: a 0.5 N force error grows at the predicted rate.
  const double growth = SimulatedForceGrowth(p, StaticModelOf(p), o, 1000);
  EXPECT_GT(growth, 0.0);
  EXPECT_NEAR(growth, std::log(m.spectral_radius), 0.3 * std::log(m.spectral_radius));
}

// The default controller (the sampled-data force law, issue 14) on a plant whose spool the
// controllers' model lacks: the law predicts a static valve's held period, so it is not the
// plant's; the sampled-loop analysis linearises the law as it runs against the plant's spool
// states, and the nonlinear plant's force error decays as it predicts, or faster. With a
// spool in the model the continuous-time valve-aware laws apply (controllers.h), whose analysis
// the tests above and below check.
TEST(SampledLoopTest, TheSampledForceLawAgainstAnUnknownValveDecaysAsAnalysed) {
  struct Case {
    ValveModel valve;
    double f_v, k;  // [Hz], [N/m]
  };
  const ControllerOptions o;
  ASSERT_TRUE(o.force.sampled_force_law);
  for (const Case& c :
       {Case{ValveModel::kSecondOrder, 100.0, 1e3}, Case{ValveModel::kSecondOrder, 150.0, 1e5},
        Case{ValveModel::kFirstOrder, 100.0, 1e3}}) {
    const PlantParams p = ValvedPlant(c.valve, c.f_v, c.k);
    const SampledLoopModel m =
        AnalyseSampledLoop(p, StaticModelOf(p), o, kYsp, SampledLoop::kForce);
    const double growth = SimulatedForceGrowth(p, StaticModelOf(p), o, 2000);
    std::printf(
        "%s %.0f Hz, k = %.0e N/m: %s, rho %.5f; simulated ln growth per period %.5f, "
        "predicted %.5f\n",
        c.valve == ValveModel::kFirstOrder ? "1st order" : "2nd order", c.f_v, c.k,
        m.stable ? "stable" : "UNSTABLE", m.spectral_radius, growth, std::log(m.spectral_radius));
    EXPECT_EQ(growth < 0.0, m.stable) << c.f_v << " Hz, k = " << c.k;
    // The analysis does not overstate the margin: the nonlinear plant's force error decays at
    // least at 70 % of the predicted rate (measured: 1.0x and 0.92x at 150 Hz, k = 1e5 and the
    // first-order 100 Hz valve; 2.9x, faster, at the second-order 100 Hz valve).
    EXPECT_LE(growth, 0.7 * std::log(m.spectral_radius)) << c.f_v << " Hz, k = " << c.k;
  }
}

TEST(SampledLoopTest, StiffLoadSlowModeWithTheValve) {
  // k = 1e5 N/m, second order 150 Hz. Static-valve laws: the residual mode carries the added
  // mass (M_eff ~ 30 kg, about 9 Hz) and keeps a reduced damping; the nonlinear plant decays at
  // the predicted rate. Inverting only the lag tau_v (a first-order model with the same tau_v:
  // the law without its curvature term j_ref / w_v^2, controllers.h) removes the added mass (the
  // mode moves to sqrt(k / M) = 21 Hz) but leaves the damping -Kh w^2 / (w_v^2 K_f): negative,
  // unstable, and the nonlinear plant grows at the predicted rate. The whole inversion (the
  // valve-aware laws) keeps the 21 Hz mode damped: stable, confirmed by the nonlinear plant.
  const PlantParams p = ValvedPlant(ValveModel::kSecondOrder, 150.0, 1e5);
  ControllerOptions o;
  o.force.sampled_force_law = false;  // the continuous-time law (the sampled-data one: below)
  const SampledResidualModel blind = AnalyseSampledForceLoop(p, StaticModelOf(p), o, kYsp);
  ASSERT_TRUE(blind.stable && blind.mechanical_pair);
  EXPECT_NEAR(std::abs(blind.poles_s[0].imag()) / (2 * std::numbers::pi), 9.2, 0.5);
  EXPECT_LT(blind.load.b, p.b);
  const double decay = SimulatedForceGrowth(p, StaticModelOf(p), o, 2000);
  EXPECT_NEAR(decay, std::log(blind.spectral_radius),
              0.3 * std::abs(std::log(blind.spectral_radius)));

  PlantParams lag_only = p;
  lag_only.valve = ValveModel::kFirstOrder;
  lag_only.valve_bandwidth = p.valve_bandwidth / (2.0 * p.valve_damping);  // same tau_v
  ASSERT_NEAR(ValveLag(lag_only), ValveLag(p), 1e-15);
  const SampledResidualModel lag = AnalyseSampledForceLoop(p, lag_only, o, kYsp);
  ASSERT_FALSE(lag.stable);
  ASSERT_TRUE(lag.mechanical_pair);
  EXPECT_GE(std::abs(lag.poles_z[0]), 1.0);  // the slowest pair is the unstable one
  EXPECT_NEAR(std::abs(lag.poles_s[0].imag()) / (2 * std::numbers::pi),
              std::sqrt(p.k / p.M) / (2 * std::numbers::pi), 1.0);
  EXPECT_LT(lag.load.b, 0.0);
  const double growth = SimulatedForceGrowth(p, lag_only, o, 3000);
  EXPECT_GT(growth, 0.0);
  EXPECT_NEAR(growth, std::log(lag.spectral_radius), 0.3 * std::log(lag.spectral_radius));

  const SampledResidualModel aware = AnalyseSampledForceLoop(p, p, o, kYsp);
  ASSERT_TRUE(aware.stable && aware.mechanical_pair);
  EXPECT_NEAR(std::abs(aware.poles_s[0].imag()) / (2 * std::numbers::pi),
              std::sqrt(p.k / p.M) / (2 * std::numbers::pi), 1.0);
  EXPECT_GT(aware.load.b, 0.4 * p.b);
  const double aware_decay = SimulatedForceGrowth(p, p, o, 3000);
  EXPECT_LT(aware_decay, 0.0);
  EXPECT_NEAR(aware_decay, std::log(aware.spectral_radius),
              0.1 * std::abs(std::log(aware.spectral_radius)));
}

TEST(SampledLoopTest, ValveAwarePositionLawRestoresTheDesignedPoles) {
  // The static position law on a valved plant leaves a lightly damped pair (about 2 Hz); with the
  // valve's lag in its horizon the loop returns close to the design poles -c1, -c2 = -50 1/s.
  for (double f : {100.0, 150.0, 300.0}) {
    const PlantParams p = ValvedPlant(ValveModel::kSecondOrder, f);
    const ControllerOptions o;
    const SampledLoopModel blind =
        AnalyseSampledLoop(p, StaticModelOf(p), o, kYsp, SampledLoop::kPosition);
    const SampledLoopModel aware = AnalyseSampledLoop(p, p, o, kYsp, SampledLoop::kPosition);
    ASSERT_TRUE(blind.stable && aware.stable);
    EXPECT_GT(-blind.poles_s[0].real(), 1.0);
    EXPECT_LT(-blind.poles_s[0].real(), 10.0);  // slow: |Re s| < 10 1/s
    EXPECT_GT(-aware.poles_s[0].real(), 35.0);  // near the design's 50 1/s
    EXPECT_EQ(aware.poles_s[0].imag(), 0.0);
  }
}

}  // namespace
}  // namespace bumpless
