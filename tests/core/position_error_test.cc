// The position error system of the residual analysis (A_e, C, d_y, d_v, d_F of
// BuildPositionErrorSystem, DESIGN.md section 4) tied to the position law it describes
// (controllers.h) and to the plant (plant.h), not to its own derivation:
//
//  1. Linearisation. With the continuous law u(x) (no velocity prediction) inverting a static
//     valve, the closed loop is dx/dt = f(x) = PlantDerivative(x, u(x)) on x = (y, v, p1, p2).
//     Backstepping makes the errors e = E(x) = (e1, e2, e3) (PositionLawErrors) obey
//     de/dt = A_e e, so at the rest point x* the Jacobians, taken by automatic differentiation
//     of the law and the plant themselves, satisfy
//        J_e A_x = A_e J_e          (J_e = dE/dx, A_x = df/dx, 3 x 4),
//        C J_e   = dF/dx            (F = S (p1 - p2), the force output),
//     and the switch-back state (y - y_sp, v, e_F) maps onto e through the columns of J_e:
//        d_y = J_e e_y,  d_v = J_e e_v,  d_F = J_e e_p1 / S   (a pressure step of e_F / S).
//  2. Peak gains. kappa_y, kappa_v, kappa_F (ComputePeakGains) are the suprema of
//     |F(t) - F0| per unit initial offset of the *nonlinear* closed loop, simulated here by RK4
//     of the law and the plant from a small offset of the rest point.
//
// A wrong entry of the hand-derived system fails both: with C's first entry off by 1 % of k
// (residual.cc), both tests fail while residual_test's PeakGainsMatchABruteForceSimulation,
// which checks the supremum on the same system, passes (checked when this test was written). The models here have
// no dry friction: with friction the law compensates F_fr(v) and the output carries its slope at
// v = 0, which the linear system does not (issue 14, the friction-aware analysis).
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <vector>

#include <Eigen/Core>
#include <unsupported/Eigen/AutoDiff>

#include "bumpless/core/controllers.h"
#include "bumpless/core/integrator.h"
#include "bumpless/core/params.h"
#include "bumpless/core/plant.h"
#include "bumpless/core/residual.h"

namespace bumpless {
namespace {

using Jet = Eigen::AutoDiffScalar<Eigen::Vector4d>;

PlantParams FrictionFree() {
  PlantParams p = DefaultPlant();
  p.F_C = 0.0;
  p.F_S = 0.0;
  return p;
}

ControllerOptions ContinuousLaw(const PositionGains& gains) {
  ControllerOptions o;
  o.velocity_prediction = false;  // the continuous law the error system describes
  o.position = gains;
  return o;
}

// u(x) of the position law holding y_sp, on any scalar type.
template <typename T>
StateT<T> ClosedLoop(const PlantParamsT<T>& p, const ControllerOptions& o, const StateT<T>& x,
                     double y_sp) {
  const PositionReference r{y_sp, 0.0, 0.0, 0.0};
  const T u = InvertValve(p, x, PositionLawNumerator(p, o, x, r));
  return PlantDerivative<T, 4>(p, x, u);
}

template <typename T>
Eigen::Matrix<T, 3, 1> Errors(const PlantParamsT<T>& p, const PositionGains& g, const StateT<T>& x,
                              double y_sp) {
  const PositionErrorsT<T> e = PositionLawErrors(p, g, x, PositionReference{y_sp, 0.0, 0.0, 0.0});
  return {e.e1, e.e2, e.e3};
}

struct Linearisation {
  Eigen::Matrix<double, 3, 4> J_e;  // dE/dx
  Eigen::Matrix4d A_x;              // df/dx of the closed loop
  Eigen::RowVector4d dF;            // dF/dx
};

Linearisation Linearise(const PlantParams& plant, const PositionGains& gains, double y_sp) {
  const PlantParamsT<Jet> p = CastParams<Jet>(plant);
  const State x_star = EquilibriumState(plant, y_sp);
  StateT<Jet> x;
  for (int i = 0; i < 4; ++i) x[i] = Jet(x_star[i], 4, i);
  Linearisation lin;
  const Eigen::Matrix<Jet, 3, 1> e = Errors(p, gains, x, y_sp);
  for (int i = 0; i < 3; ++i) lin.J_e.row(i) = e[i].derivatives().transpose();
  const StateT<Jet> f = ClosedLoop(p, ContinuousLaw(gains), x, y_sp);
  for (int i = 0; i < 4; ++i) {
    // Pressure rates of ~1e-7 Pa/s: the rounding of p1, p2 ~ 1e7 Pa.
    EXPECT_NEAR(f[i].value(), 0.0, 1e-6) << "x* is not a rest point of the closed loop";
    lin.A_x.row(i) = f[i].derivatives().transpose();
  }
  lin.dF = HydraulicForce(p, x).derivatives().transpose();
  return lin;
}

// max_ij |a_ij - b_ij| / m_ij: the difference of two evaluations of one linear map, entry by
// entry relative to m = the sum of the magnitudes of the terms that make the entry (the
// entries have mixed units, and some are exact cancellations: C J_e of v is b - b = 0).
template <typename A, typename B, typename Mag>
double RelativeError(const A& a, const B& b, const Mag& m) {
  return ((a - b).cwiseAbs().array() / m.array().max(1e-300)).maxCoeff();
}
template <typename A, typename B>
double RelativeError(const A& a, const B& b) {
  return RelativeError(a, b, b.cwiseAbs());
}

const std::vector<PositionGains>& Gains() {
  static const std::vector<PositionGains> g = {PositionGains{}, PositionGains{20.0, 80.0, 250.0},
                                               PositionGains{60.0, 60.0, 60.0}};
  return g;
}

TEST(PositionErrorSystemTest, IsTheLinearisationOfTheLawAndThePlant) {
  const PlantParams plant = FrictionFree();
  for (const PositionGains& gains : Gains()) {
    for (const double y_sp : {0.0, 0.05, -0.08}) {
      SCOPED_TRACE(testing::Message() << "c = (" << gains.c1 << ", " << gains.c2 << ", " << gains.c3
                                      << ") 1/s, y_sp = " << y_sp << " m");
      const PositionErrorSystem sys = BuildPositionErrorSystem(plant, gains);
      const Linearisation lin = Linearise(plant, gains, y_sp);
      // Row by row: each error's rate in its own unit.
      for (int i = 0; i < 3; ++i) {
        const Eigen::RowVector4d lhs = lin.J_e.row(i) * lin.A_x;
        const Eigen::RowVector4d rhs = sys.A_e.row(i) * lin.J_e;
        const Eigen::RowVector4d mag = lin.J_e.row(i).cwiseAbs() * lin.A_x.cwiseAbs() +
                                       sys.A_e.row(i).cwiseAbs() * lin.J_e.cwiseAbs();
        EXPECT_LT(RelativeError(lhs, rhs, mag), 1e-9) << "row " << i << " of J_e A_x = A_e J_e:\n"
                                                      << lhs << "\nvs\n"
                                                      << rhs;
      }
      const Eigen::RowVector4d CJ = sys.C * lin.J_e;
      const Eigen::RowVector4d mag = sys.C.cwiseAbs() * lin.J_e.cwiseAbs();
      EXPECT_LT(RelativeError(CJ, lin.dF, mag), 1e-12)
          << "C J_e = dF/dx: " << CJ << " vs " << lin.dF;
      EXPECT_LT(RelativeError(sys.d_y, Eigen::Vector3d(lin.J_e.col(kY))), 1e-12);
      EXPECT_LT(RelativeError(sys.d_v, Eigen::Vector3d(lin.J_e.col(kV))), 1e-12);
      EXPECT_LT(RelativeError(sys.d_F, Eigen::Vector3d(lin.J_e.col(kP1) / plant.S)), 1e-12);
    }
  }
}

// sup_t |F(t) - F0| / scale of the nonlinear closed loop from x0 (RK4, step h, 40 slowest
// time constants).
double ClosedLoopPeak(const PlantParams& plant, const PositionGains& gains, double y_sp,
                      const State& x0, double scale) {
  const ControllerOptions o = ContinuousLaw(gains);
  const double F0 = HydraulicForce(plant, EquilibriumState(plant, y_sp));
  const double horizon = 40.0 / std::min({gains.c1, gains.c2, gains.c3});
  constexpr double kStep = 1e-5;  // [s]
  const auto f = [&](const State& x) { return ClosedLoop(plant, o, x, y_sp); };
  State x = x0;
  double peak = std::abs(HydraulicForce(plant, x) - F0);
  for (double t = 0.0; t < horizon; t += kStep) {
    x = Rk4Step(f, x, kStep);
    peak = std::max(peak, std::abs(HydraulicForce(plant, x) - F0));
  }
  return peak / scale;
}

TEST(PositionErrorSystemTest, PeakGainsAreThoseOfTheNonlinearClosedLoop) {
  // Offsets small enough for the loop to be linear to ~1e-5 relative; the sampled peak misses
  // the sup by O((c3 kStep)^2). Compared at 1e-3.
  constexpr double kRelTol = 1e-3;
  constexpr double y0 = 1e-6, v0 = 1e-5, e_F = 1e-3;  // [m], [m/s], [N]
  const PlantParams plant = FrictionFree();
  const double y_sp = 0.05;
  for (const PositionGains& gains : Gains()) {
    SCOPED_TRACE(testing::Message()
                 << "c = (" << gains.c1 << ", " << gains.c2 << ", " << gains.c3 << ") 1/s");
    const PeakGains kappa = ComputePeakGains(plant, gains);
    const State x_star = EquilibriumState(plant, y_sp);
    State x = x_star;
    x[kY] += y0;
    EXPECT_NEAR(ClosedLoopPeak(plant, gains, y_sp, x, y0), kappa.kappa_y, kRelTol * kappa.kappa_y);
    x = x_star;
    x[kV] += v0;
    EXPECT_NEAR(ClosedLoopPeak(plant, gains, y_sp, x, v0), kappa.kappa_v, kRelTol * kappa.kappa_v);
    x = x_star;
    x[kP1] += e_F / plant.S;
    EXPECT_NEAR(ClosedLoopPeak(plant, gains, y_sp, x, e_F), kappa.kappa_F, kRelTol * kappa.kappa_F);
  }
}

}  // namespace
}  // namespace bumpless
