// The plant: double-rod cylinder, servo-valve and flexible load; 4th order with a static
// valve, 5th or 6th with spool dynamics.
//
// DESIGN.md section 1. State x = (y, v, p1, p2): position [m] (extension positive, 0 at
// mid-stroke), velocity [m/s], chamber pressures [Pa]. Input u [V] (valve command).
//
// Spool dynamics (DESIGN.md section 11; params.h ValveModel). The valve states follow the
// hydraulic ones: x = (y, v, p1, p2, x_v) for a first-order valve, (y, v, p1, p2, x_v, dx_v/dt)
// for a second-order one, x_v [1] the normalised spool position, dx_v/dt [1/s]:
//
//   first order    dx_v/dt   = w_v (u / u_max - x_v)
//   second order   d2x_v/dt2 = w_v^2 (u / u_max - x_v) - 2 zeta_v w_v dx_v/dt,  w_v = 2 pi f_v
//
// and the valve flows see the opening u_flow = u_max sat(x_v) [V], sat = clamp to [-1, 1]
// (the metering edge is fully open at the end of the spool's stroke), in place of u. With a
// static valve u_flow = u: the 4-state plant is today's, operation for operation.
//
// State representation (why a template on the state size, not one 6-vector): the simulator's
// inner loop is this function inside RK4, about 90 ns a step on the 4-state plant. A fixed
// 6-vector would carry two dead states through every RK4 stage (six lanes instead of four, and
// a branch on the valve model in every evaluation). Instead PlantDerivative is a template on the
// state size N = 4 + ValveStateCount(valve): the valve terms are `if constexpr` on N, the static
// instantiation is the 4-state code unchanged, and the simulator chooses N once per control
// period (simulator.cc). The one formula serves double, ceres::Jet and Eigen::AutoDiffScalar
// for every N. A 4-state call ignores the valve model (the static valve): callers that
// integrate a plant with spool dynamics use the matching N (PlantStateSize).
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
#include <numbers>
#include <optional>
#include <string>
#include <type_traits>

#include <Eigen/Core>

#include "bumpless/core/hydraulics.h"
#include "bumpless/core/params.h"

namespace bumpless {

/// Plant state with N = 4 + ValveStateCount(valve) components: (y, v, p1, p2[, x_v[, dx_v/dt]]).
template <typename T, int N>
using PlantStateT = Eigen::Matrix<T, N, 1>;

/// The hydraulic-mechanical state, what the sensors see: (y [m], v [m/s], p1 [Pa], p2 [Pa]).
template <typename T>
using StateT = PlantStateT<T, 4>;
using State = StateT<double>;

/// Indices into a plant state.
enum StateIndex : int { kY = 0, kV = 1, kP1 = 2, kP2 = 3, kXv = 4, kXvRate = 5 };

/// Size of the plant state for a valve model.
constexpr int PlantStateSize(ValveModel m) {
  return 4 + ValveStateCount(m);
}

/// The valve states (x_v [1], dx_v/dt [1/s]); unused entries are 0.
using ValveState = Eigen::Vector2d;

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
template <typename T, int N>
T HydraulicForce(const PlantParamsT<T>& p, const PlantStateT<T, N>& x) {
  return p.S * (x[kP1] - x[kP2]);
}

/// Model acceleration a = (S dP - L(y, v)) / M [m/s^2].
template <typename T, int N>
T Acceleration(const PlantParamsT<T>& p, const PlantStateT<T, N>& x) {
  return (HydraulicForce(p, x) - LoadForce(p, x[kY], x[kV])) / p.M;
}

/// Spool natural (first order: corner) frequency w_v = 2 pi f_v [rad/s].
template <typename T>
T ValveAngularFrequency(const PlantParamsT<T>& p) {
  return T(2.0 * std::numbers::pi) * p.valve_bandwidth;
}

/// Flow opening sat(x_v) = clamp(x_v, -1, 1) [1].
template <typename T>
T SpoolOpening(const T& x_v) {
  if (x_v > T(1)) return T(1);
  if (x_v < T(-1)) return T(-1);
  return x_v;
}

/// dx/dt for input u [V] (not saturated here: the caller applies the valve limit). N = 4:
/// static valve; N = 5: first-order spool; N = 6: second-order spool (see the header).
template <typename T, int N>
PlantStateT<T, N> PlantDerivative(const PlantParamsT<T>& p, const PlantStateT<T, N>& x,
                                  const T& u) {
  static_assert(N >= 4 && N <= 6, "4 hydraulic-mechanical states and 0 to 2 valve states");
  PlantStateT<T, N> dx;
  T u_flow;  // the command the metering edges see [V]
  if constexpr (N == 4) {
    u_flow = u;
  } else {
    u_flow = p.u_max * SpoolOpening(x[kXv]);
    const T w = ValveAngularFrequency(p);
    const T drive = u / p.u_max - x[kXv];
    if constexpr (N == 5) {
      dx[kXv] = w * drive;
    } else {
      dx[kXv] = x[kXvRate];
      dx[kXvRate] = w * (w * drive - T(2) * p.valve_damping * x[kXvRate]);
    }
  }
  const ChamberVolumes<T> V = Volumes(p, x[kY]);
  const ValveFlows<T> Q = ValveFlow(p, u_flow, x[kP1], x[kP2]);
  dx[kY] = x[kV];
  dx[kV] = Acceleration(p, x);
  // beta / V1 and beta / V2 with a single division (this is the simulator's inner loop).
  const T beta_over_V1V2 = p.beta / (V.V1 * V.V2);
  dx[kP1] = beta_over_V1V2 * V.V2 * (Q.Q1 - p.S * x[kV]);
  dx[kP2] = beta_over_V1V2 * V.V1 * (Q.Q2 + p.S * x[kV]);
  return dx;
}

/// The plant state of size N at hydraulic-mechanical state x and valve states xv.
template <int N>
PlantStateT<double, N> JoinState(const State& x, const ValveState& xv) {
  PlantStateT<double, N> out;
  out.template head<4>() = x;
  if constexpr (N > 4) out.template tail<N - 4>() = xv.head<N - 4>();
  return out;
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
  kEndOfStroke,   // |y| > l/2
  kPressureLow,   // p1 or p2 <= pT
  kPressureHigh,  // p1 or p2 >= pP
  kNotFinite,     // a NaN or an infinity in the state
};

/// Checks |y| <= l/2 and pT < p1, p2 < pP.
DomainViolation CheckDomain(const PlantParams& p, const State& x);
/// The same for a plant state with valve states (which must be finite too).
template <int N>
DomainViolation CheckDomain(const PlantParams& p, const PlantStateT<double, N>& x) {
  if constexpr (N == 4) {
    return CheckDomain(p, State(x));
  } else {
    if (!x.template tail<N - 4>().allFinite()) return DomainViolation::kNotFinite;
    return CheckDomain(p, State(x.template head<4>()));
  }
}

/// Human-readable description, e.g. "end of stroke: y = 0.1702 m, |y| > 0.165 m".
std::string DescribeViolation(const PlantParams& p, const State& x, DomainViolation why);

}  // namespace bumpless
