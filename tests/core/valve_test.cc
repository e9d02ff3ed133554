// Servo-valve spool dynamics in the plant (issue 17): the spool equations against their closed
// forms, the flow seen through the saturated opening, the static valve unchanged, automatic
// differentiation through the valve, and the simulator with the valve states.
#include <cmath>
#include <string>
#include <cstdio>
#include <numbers>

#include <Eigen/Core>
#include <Eigen/LU>
#include <unsupported/Eigen/AutoDiff>

#include <gtest/gtest.h>

#include "bumpless/core/integrator.h"
#include "bumpless/core/plant.h"
#include "bumpless/core/simulator.h"

namespace bumpless {
namespace {

PlantParams ValvedPlant(ValveModel model, double bandwidth, double damping = 0.7) {
  PlantParams p = DefaultPlant();
  p.valve = model;
  p.valve_bandwidth = bandwidth;
  p.valve_damping = damping;
  return p;
}

// Integrates the N-state plant with a held command from rest at y = 0 (spool at 0) for t [s].
template <int N>
PlantStateT<double, N> Integrate(const PlantParams& p, double u, double t, double h = 1e-6) {
  PlantStateT<double, N> x = JoinState<N>(EquilibriumState(p, 0.0), ValveState::Zero());
  const auto f = [&](const PlantStateT<double, N>& s) { return PlantDerivative(p, s, u); };
  const long n = std::lround(t / h);
  for (long i = 0; i < n; ++i) x = Rk4Step(f, x, h);
  return x;
}

TEST(ValvePlantTest, FirstOrderSpoolIsTheExponentialLag) {
  const PlantParams p = ValvedPlant(ValveModel::kFirstOrder, 100.0);
  const double w = 2 * std::numbers::pi * 100.0, u = 0.5;  // 5 % of u_max: far from the stroke
  for (double t : {0.5e-3, 1.59e-3, 4e-3}) {
    const PlantStateT<double, 5> x = Integrate<5>(p, u, t);
    EXPECT_NEAR(x[kXv], u / p.u_max * (1 - std::exp(-w * t)), 1e-12) << "t = " << t;
  }
}

TEST(ValvePlantTest, SecondOrderSpoolIsTheDampedStepResponse) {
  const double f = 150.0, zeta = 0.7, u = 0.5;
  const PlantParams p = ValvedPlant(ValveModel::kSecondOrder, f, zeta);
  const double w = 2 * std::numbers::pi * f, wd = w * std::sqrt(1 - zeta * zeta);
  for (double t : {0.5e-3, 1e-3, 2e-3, 5e-3}) {
    const PlantStateT<double, 6> x = Integrate<6>(p, u, t);
    const double decay = std::exp(-zeta * w * t);
    const double step =
        1 - decay * (std::cos(wd * t) + zeta / std::sqrt(1 - zeta * zeta) * std::sin(wd * t));
    const double rate = decay * w * w / wd * std::sin(wd * t);  // d(step)/dt
    EXPECT_NEAR(x[kXv], u / p.u_max * step, 1e-12) << "t = " << t;
    EXPECT_NEAR(x[kXvRate], u / p.u_max * rate, 1e-9) << "t = " << t;
  }
}

TEST(ValvePlantTest, SecondOrderPhaseIsMinus90DegreesAtTheBandwidth) {
  // The datasheet's bandwidth: the -90 degree point of x_v / (u / u_max). From the linear
  // spool equation dx/dt = A x + B u evaluated by PlantDerivative itself (not the formula):
  // H(jw) = e1' (jw I - A)^-1 B.
  const double f = 200.0;
  const PlantParams p = ValvedPlant(ValveModel::kSecondOrder, f, 0.7);
  const PlantStateT<double, 6> rest = JoinState<6>(EquilibriumState(p, 0.0), ValveState::Zero());
  Eigen::Matrix2d A;
  Eigen::Vector2d B;
  const PlantStateT<double, 6> f0 = PlantDerivative(p, rest, 0.0);
  for (int j = 0; j < 2; ++j) {
    PlantStateT<double, 6> x = rest;
    x[kXv + j] += 1e-3;  // exact: the spool equation is linear
    A.col(j) = (PlantDerivative(p, x, 0.0) - f0).tail<2>() / 1e-3;
  }
  B = (PlantDerivative(p, rest, 1e-3 * p.u_max) - f0).tail<2>() / 1e-3;
  const std::complex<double> jw(0.0, 2 * std::numbers::pi * f);
  const Eigen::Matrix2cd M = jw * Eigen::Matrix2cd::Identity() - A.cast<std::complex<double>>();
  const std::complex<double> H = (M.inverse() * B.cast<std::complex<double>>())[0];
  EXPECT_NEAR(std::arg(H), -std::numbers::pi / 2, 1e-9);
}

TEST(ValvePlantTest, FlowSeesTheSaturatedOpeningInVolts) {
  // Inside the stroke the metering edges see u_max x_v; beyond it, the full opening.
  for (ValveModel m : {ValveModel::kFirstOrder, ValveModel::kSecondOrder}) {
    const PlantParams p = ValvedPlant(m, 150.0);
    State x = EquilibriumState(p, 0.02);
    x[kV] = 0.05;
    for (double x_v : {0.3, -0.45, 1.2, -3.0}) {
      const double u_flow = p.u_max * std::clamp(x_v, -1.0, 1.0);
      const State expected = PlantDerivative(p, x, u_flow);
      ValveState xv(x_v, 2.0);
      const auto check = [&](const auto& dx) {
        for (int i = 0; i < 4; ++i) EXPECT_EQ(dx[i], expected[i]) << "x_v = " << x_v << " i " << i;
      };
      if (m == ValveModel::kFirstOrder) {
        check(PlantDerivative(p, JoinState<5>(x, xv), 0.0));
      } else {
        check(PlantDerivative(p, JoinState<6>(x, xv), 0.0));
      }
    }
  }
}

TEST(ValvePlantTest, FourStatePlantIsTheStaticValveWhateverTheValveFields) {
  State x = EquilibriumState(DefaultPlant(), 0.03);
  x[kV] = -0.1;
  const State reference = PlantDerivative(DefaultPlant(), x, 2.5);
  for (ValveModel m : {ValveModel::kFirstOrder, ValveModel::kSecondOrder}) {
    const State dx = PlantDerivative(ValvedPlant(m, 80.0, 0.4), x, 2.5);
    for (int i = 0; i < 4; ++i) EXPECT_EQ(dx[i], reference[i]);
  }
}

TEST(ValvePlantTest, AutomaticDerivativesSeeTheValveConstants) {
  // d(dx/dt)/d(f_v, zeta_v) by Eigen::AutoDiffScalar through the one templated plant, against
  // central differences (the spool equation is polynomial in f_v, zeta_v: differences exact
  // to rounding).
  using Ad = Eigen::AutoDiffScalar<Eigen::Vector2d>;
  const PlantParams p = ValvedPlant(ValveModel::kSecondOrder, 150.0, 0.7);
  PlantParamsT<Ad> pa = CastParams<Ad>(p);
  pa.valve_bandwidth = Ad(p.valve_bandwidth, 2, 0);
  pa.valve_damping = Ad(p.valve_damping, 2, 1);
  PlantStateT<double, 6> x = JoinState<6>(EquilibriumState(p, 0.01), ValveState(0.2, 30.0));
  const PlantStateT<Ad, 6> xa = x.cast<Ad>();
  const PlantStateT<Ad, 6> f = PlantDerivative(pa, xa, Ad(3.0));
  const auto rate = [&](double fv, double zeta) {
    PlantParams q = p;
    q.valve_bandwidth = fv;
    q.valve_damping = zeta;
    return PlantDerivative(q, x, 3.0)[kXvRate];
  };
  const double hf = 1e-3, hz = 1e-6;
  EXPECT_NEAR(f[kXvRate].derivatives()[0], (rate(150 + hf, 0.7) - rate(150 - hf, 0.7)) / (2 * hf),
              1e-6 * std::abs(f[kXvRate].derivatives()[0]));
  EXPECT_NEAR(f[kXvRate].derivatives()[1], (rate(150, 0.7 + hz) - rate(150, 0.7 - hz)) / (2 * hz),
              1e-6 * std::abs(f[kXvRate].derivatives()[1]));
  EXPECT_EQ(f[kP1].derivatives()[0], 0.0);  // the flow depends on x_v, not on f_v directly
}

TEST(ValvePlantTest, ValidationNamesTheValveFields) {
  PlantParams p = DefaultPlant();
  p.valve_bandwidth = 0.0;
  try {
    Validate(p);
    FAIL() << "no exception";
  } catch (const std::invalid_argument& e) {
    EXPECT_STREQ(e.what(), "plant.valve_bandwidth: must be > 0 Hz (got 0)");
  }
  p = DefaultPlant();
  p.valve_damping = -0.5;
  EXPECT_THROW(Validate(p), std::invalid_argument);
  // The plant step must resolve the spool: 2 pi f_v h <= 0.5.
  Scenario s = DefaultScenario();
  s.plant = ValvedPlant(ValveModel::kFirstOrder, 300.0);
  s.simulation.plant_step = 5e-4;
  try {
    Validate(s);
    FAIL() << "no exception";
  } catch (const std::invalid_argument& e) {
    EXPECT_STREQ(e.what(),
                 "simulation.plant_step: must resolve the spool dynamics, 2 pi "
                 "plant.valve_bandwidth plant_step <= 0.5 (got 0.0005)");
  }
}

// The default program's first 3.5 s: the approach, S1 -> S2, 1.4 s of the force phase.
Scenario ShortScenario(const PlantParams& plant) {
  Scenario s = DefaultScenario();
  s.plant = plant;
  s.simulation.t_end = 3.5;
  return s;
}

TEST(ValveSimulationTest, AFastValveConvergesToTheStaticValve) {
  // A spool 6-25x faster than the 160 Hz force loop behaves as the static valve: the force
  // differences shrink with the spool lag (halving the lag about halves them), with the
  // static-valve laws (the plant alone changes) and with the valve-aware laws (whose lead
  // vanishes with the lag). The static-valve laws with either force law: the continuous-time one
  // and the sampled-data one (the default since issue 14). The valve-aware laws have no
  // sampled-data form (controllers.h: with spool dynamics in the model the continuous-time laws
  // with the lead apply), so their limit is the continuous-time static-valve run.
  for (bool sampled : {false, true}) {
    Scenario ref_case = ShortScenario(DefaultPlant());
    ref_case.controller.force.sampled_force_law = sampled;
    const SimulationResult ref = Simulate(ref_case);
    ASSERT_TRUE(ref.ok()) << ref.message;
    for (bool aware : {false, true}) {
      if (sampled && aware) continue;  // no valve-aware sampled-data law
      const std::string what = std::string(aware ? " aware" : " static laws") +
                               (sampled ? ", sampled-data force law" : ", continuous-time");
      double previous = INFINITY;
      for (double f : {1000.0, 2000.0, 4000.0}) {
        Scenario s = ShortScenario(ValvedPlant(ValveModel::kFirstOrder, f));
        s.controller.force.sampled_force_law = sampled;
        if (!aware) s.model = DefaultPlant();
        const SimulationResult r = Simulate(s);
        ASSERT_TRUE(r.ok()) << r.message;
        ASSERT_EQ(r.series.rows(), ref.series.rows());
        ASSERT_GE(r.series.IndexOf("x_v"), 0);
        EXPECT_EQ(ref.series.IndexOf("x_v"), -1);
        double dF = 0.0;
        const auto& F = r.series.column("F");
        const auto& F_ref = ref.series.column("F");
        for (std::size_t i = 0; i < F.size(); ++i) dF = std::max(dF, std::abs(F[i] - F_ref[i]));
        std::printf("f_v = %.0f Hz%s: max |F - F_static| %.4g N\n", f, what.c_str(), dF);
        EXPECT_LT(dF, 0.75 * previous) << "f_v = " << f << what;
        previous = dF;
      }
      // [N] at 4 kHz. The sampled-data law predicts the held period exactly, so an unmodelled
      // lag moves it more: 0.50 N at 4 kHz (the printed table), against 1 N here.
      EXPECT_LT(previous, aware ? 3.0 : (sampled ? 1.0 : 0.5)) << what;
    }
  }
}

TEST(ValveSimulationTest, SpoolStaysInsideItsStrokeAndIsLogged) {
  const SimulationResult r =
      Simulate(ShortScenario(ValvedPlant(ValveModel::kSecondOrder, 200.0, 0.7)));
  ASSERT_TRUE(r.ok()) << r.message;
  const auto& x_v = r.series.column("x_v");
  const auto& u = r.series.column("u");
  double max_xv = 0.0, max_lag = 0.0;
  for (std::size_t i = 0; i < x_v.size(); ++i) {
    max_xv = std::max(max_xv, std::abs(x_v[i]));
    max_lag = std::max(max_lag, std::abs(x_v[i] - u[i] / 10.0));
  }
  EXPECT_LT(max_xv, 1.05);   // overshoot of a zeta = 0.7 spool is 4.6 % at most
  EXPECT_GT(max_lag, 1e-4);  // and it lags the command
}

}  // namespace
}  // namespace bumpless
