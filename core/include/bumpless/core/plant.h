// The 4th-order plant: double-rod cylinder, servo-valve and flexible load.
//
// DESIGN.md section 1. State x = (y, v, p1, p2): position [m] (extension positive, 0 at
// mid-stroke), velocity [m/s], chamber pressures [Pa]. Input u [V] (spool position).
//
//   M dv/dt = S (p1 - p2) - L(y, v)
//   dp1/dt  = beta / V1 (Q1 - S v)
//   dp2/dt  = beta / V2 (Q2 + S v)
//
// with the load force (everything the piston pushes against)
//
//   L(y, v) = M g + b v + k y + h(v) + F_offset
//   h(v)    = [F_C + (F_S - F_C) exp(-|v| / v_s)] tanh(v / v_t)      (Tustin/Stribeck)
//
// and the valve flows of hydraulics.h. The hydraulic force is F = S (p1 - p2).
// Physical domain: |y| <= l/2 and pT < p1, p2 < pP; leaving it is an event (DomainViolation).
// Equilibrium at rest: S dP = L(y, 0), p1 + p2 = pP + pT.
//
// All functions are templates on the scalar (double, ceres::Jet, Eigen::AutoDiffScalar).
#pragma once

#include <cmath>
#include <optional>
#include <string>
#include <type_traits>

#include <Eigen/Core>

#include "bumpless/core/hydraulics.h"
#include "bumpless/core/params.h"

namespace bumpless {

/// Plant state (y [m], v [m/s], p1 [Pa], p2 [Pa]).
template <typename T>
using StateT = Eigen::Matrix<T, 4, 1>;
using State = StateT<double>;

/// Indices into a State.
enum StateIndex : int { kY = 0, kV = 1, kP1 = 2, kP2 = 3 };

/// Tustin/Stribeck friction force h(v) [N].
template <typename T>
T FrictionForce(const PlantParamsT<T>& p, const T& v) {
  using std::abs;
  using std::exp;
  using std::tanh;
  // Friction off (the default) costs nothing in the simulator's inner loop. Only for plain
  // doubles: a dual number at F_C = F_S = 0 still carries the derivative with respect to them.
  if constexpr (std::is_same_v<T, double>) {
    if (p.F_C == 0.0 && p.F_S == 0.0) return 0.0;
  }
  return (p.F_C + (p.F_S - p.F_C) * exp(-abs(v) / p.v_s)) * tanh(v / p.v_t);
}

/// dh/dv [N s/m], used by the position law's derivative of the load force.
template <typename T>
T FrictionSlope(const PlantParamsT<T>& p, const T& v) {
  using std::abs;
  using std::exp;
  using std::tanh;
  const T level = p.F_C + (p.F_S - p.F_C) * exp(-abs(v) / p.v_s);
  const T sgn = v >= T(0) ? T(1) : T(-1);
  const T d_level = -(p.F_S - p.F_C) * exp(-abs(v) / p.v_s) * sgn / p.v_s;
  const T th = tanh(v / p.v_t);
  return d_level * th + level * (T(1) - th * th) / p.v_t;
}

/// Load force L(y, v) = M g + b v + k y + h(v) + F_offset [N].
template <typename T>
T LoadForce(const PlantParamsT<T>& p, const T& y, const T& v) {
  return p.M * p.g + p.b * v + p.k * y + FrictionForce(p, v) + p.F_offset;
}

/// dL/dt along a motion with velocity v and acceleration a [N/s].
template <typename T>
T LoadForceRate(const PlantParamsT<T>& p, const T& v, const T& a) {
  return p.k * v + (p.b + FrictionSlope(p, v)) * a;
}

/// Hydraulic force F = S (p1 - p2) [N].
template <typename T>
T HydraulicForce(const PlantParamsT<T>& p, const StateT<T>& x) {
  return p.S * (x[kP1] - x[kP2]);
}

/// Model acceleration a = (S dP - L(y, v)) / M [m/s^2].
template <typename T>
T Acceleration(const PlantParamsT<T>& p, const StateT<T>& x) {
  return (HydraulicForce(p, x) - LoadForce(p, x[kY], x[kV])) / p.M;
}

/// dx/dt for input u [V] (not saturated here: the caller applies the valve limit).
template <typename T>
StateT<T> PlantDerivative(const PlantParamsT<T>& p, const StateT<T>& x, const T& u) {
  const ChamberVolumes<T> V = Volumes(p, x[kY]);
  const ValveFlows<T> Q = ValveFlow(p, u, x[kP1], x[kP2]);
  StateT<T> dx;
  dx[kY] = x[kV];
  dx[kV] = Acceleration(p, x);
  // beta / V1 and beta / V2 with a single division (this is the simulator's inner loop).
  const T beta_over_V1V2 = p.beta / (V.V1 * V.V2);
  dx[kP1] = beta_over_V1V2 * V.V2 * (Q.Q1 - p.S * x[kV]);
  dx[kP2] = beta_over_V1V2 * V.V1 * (Q.Q2 + p.S * x[kV]);
  return dx;
}

/// The state at rest at position y: dP = L(y, 0) / S, p1 + p2 = pP + pT.
template <typename T>
StateT<T> EquilibriumState(const PlantParamsT<T>& p, const T& y) {
  const T dP = LoadForce(p, y, T(0)) / p.S;
  const T mean = (p.pP + p.pT) / T(2);
  StateT<T> x;
  x << y, T(0), mean + dP / T(2), mean - dP / T(2);
  return x;
}

/// Linearised hydraulic natural frequency at position y, valve closed [Hz]:
/// omega_h^2 = (k + beta S^2 (1/V1 + 1/V2)) / M.
double HydraulicNaturalFrequency(const PlantParams& p, double y = 0.0);

/// Why a state is outside the physical domain.
enum class DomainViolation {
  kNone,
  kEndOfStroke,       // |y| > l/2
  kPressureLow,       // p1 or p2 <= pT
  kPressureHigh,      // p1 or p2 >= pP
  kNotFinite,         // a NaN or an infinity in the state
};

/// Checks |y| <= l/2 and pT < p1, p2 < pP.
DomainViolation CheckDomain(const PlantParams& p, const State& x);

/// Human-readable description, e.g. "end of stroke: y = 0.1702 m, |y| > 0.165 m".
std::string DescribeViolation(const PlantParams& p, const State& x, DomainViolation why);

}  // namespace bumpless
