// The two control laws of the hybrid controller: backstepping position law (subsystem S1)
// and Lyapunov force law (subsystem S2).
//
// DESIGN.md sections 2 and 3 (they correct the paper's eqs. 12-22 and 24-32).
//
// Position law, reference y_d in C^3 (y_d, v_d, a_d, j_d):
//   e1 = y - y_d
//   e2 = v - v_d + c1 e1
//   S alpha1  = L(y, v) + M a_d - M (c1 + c2)(v - v_d) - M c1 c2 e1
//   e3 = dP - alpha1
//   a  = (S dP - L(y, v)) / M                                  (model acceleration)
//   S dalpha1 = dL/dt(v, a) + M j_d - M (c1 + c2)(a - a_d) - M c1 c2 (v - v_d)
//   num_p = beta S (1/V1 + 1/V2) v_ff + dalpha1 - c3 e3                       [Pa/s]
// In continuous time the errors obey de/dt = A_e e,
//   A_e = [[-c1, 1, 0], [0, -c2, S/M], [0, 0, -c3]].
//
// Force law, reference F_d in C^1 (F_d, dF_d), e_F = F - F_d:
//   num_F = beta S (1/V1 + 1/V2) v_ff + (dF_d - K_f e_F) / S                  [Pa/s]
// so that de_F/dt = -K_f e_F in continuous time.
//
// Friction compensation at the reference velocity (issue 14). The position law's load force is
//   L_p(y, v; v_d) = L(y, v) - h(v) + h(v_d)   (PositionLawLoad; h of plant.h)
// in alpha1, and its rate dL_p/dt = k v + b a + h'(v_d) a_d in dalpha1; the model acceleration a
// (and so the prediction v_ff, the (a - a_d) term and e3) keeps the friction at the measured v.
// Derivation. With the plant M dv/dt = S dP - L(y, v) and S dP = S (e3 + alpha1),
//   M (dv/dt - a_d) = S e3 - M (c1 + c2)(v - v_d) - M c1 c2 e1 + d,   d = h(v_d) - h(v),
// so the errors obey de/dt = A_e e + (0, d / M, 0): the continuous-time error system of the
// header plus a disturbance in e2 that vanishes when v = v_d (e3's equation is unchanged: S
// dalpha1 is the exact rate of S alpha1 along the motion, a being the plant's acceleration when
// the model is exact). h is non-decreasing, so d (v - v_d) <= 0: the disturbance is
// dissipative in the velocity error, and |d| <= 2 max|h| bounds it otherwise. Why not h(v):
// (1) in the sampled loop the friction's slope at rest, F_S / v_t (5e4 N s/m at 50 N and v_t =
// 1 mm/s), relaxes the load's velocity within 0.1 ms, far inside one control period: a law
// that compensates h at the measured v re-supplies whatever velocity the load has, and a
// velocity error near rest decays only by M (c1 + c2) / (F_S / v_t) per period (85 ms at 50 N)
// instead of at c1, c2; with h(v_d) the load is pushed to the reference velocity in one period.
// (2) At v_d = 0 the term does not switch on the sign of a noisy measured velocity (point 5
// of issue 14: no chattering at rest; the model acceleration's friction, below, is the other
// half of it). Without friction in the model (F_C = F_S = 0) the law is unchanged; at the
// re-initialised switch (supervisor.h) v_d = v, so L_p = L there and e3 = 0 still holds with
// a_d = (S dP - L(y, v)) / M.
//
// No switching at rest: the model acceleration's friction (issue 14, point 5). Both laws use
// the model acceleration a_m = (S dP - L_0(y, v) - h_a) / M (L_0 = L - h, the load without its
// friction) in the prediction v_ff, and the position law in its (a - a_d) and b a terms. With
// h_a = h(v) at the measured v, a velocity noise of the order of v_t (1 mm/s: a differentiated
// encoder) makes h_a = +-F_S tanh(v / v_t) a sign of the noise, and the prediction alone turns
// it into Kh (Ts / 2) 2 F_S / M of force per control period (about 2.5 F_S on the default
// bench, K_h = 1.5e7 N/m: 50 N at 20 N of friction; friction_rest_test measures 25 N for one
// sign), whatever v_d is. LawFriction gives instead
//   h_a = sat(S dP - L_0(y, v), +-F_S)               for |v| <= v_r   (the stiction that holds)
//   h_a = h(v)                                       for |v| >= 2 v_r
//   h_a = held + w (h(v) - held), w = s^2 (3 - 2 s), s = |v| / v_r - 1, in between (C^1 in v),
//   v_r = F_S Ts / M                                                                 [m/s]
// (F_S >= F_C, so F_S = max |h|). Why it keeps the law exact where it matters: a load held by
// its stiction has a = 0 and a friction S dP - L_0 within +-F_S, which is h_a; a load sliding
// at |v| >= 2 v_r has h = h(v), which is h_a. Only a load sliding below 2 v_r is
// mis-estimated, by at most 2 F_S / M in acceleration, and not for long: v_r is the velocity
// the friction alone takes out of the load within one control period, so such a load stops
// (or leaves the band) within about two periods. Keeping the held friction in a_m (rather
// than dropping the friction from it) matters: a_m = (S dP - L_0) / M on a stuck load would be
// the held force over M, which the prediction turns into an e3 (or e_F) of c times that force
// (c = Kh Ts / (2 c3 M) ~ 4 for the position law, 1.35 for the force law, friction.h): the
// sampled loop would reverse the stiction and hunt. The noise now enters the friction only
// continuously, with the slope F_S / v_r instead of F_S / v_t (M / Ts = 5.9e3 N s/m on the
// default bench against F_S / v_t = 2e4 N s/m at 20 N), and not at all while |v| <= v_r
// (3.4 mm/s at 20 N). Without friction in the model v_r = 0 and a_m is the plain model
// acceleration, operation for operation.
//
// Both: u = num / G(sign(num)) (hydraulics.h), then saturated at +-u_max. L is the load force
// of plant.h, evaluated with the controller's *model* parameters (which may differ from the
// simulated plant).
//
// Velocity feed-forward: v_ff = v, or v + a Ts / 2 with the half-sample velocity prediction
// (DESIGN.md section 3): the command is held for one period Ts while the mass accelerates, and
// the prediction uses the velocity at the middle of the hold. It removes most of the apparent
// added mass m_a ~ Kh Ts / (2 K_f) that the sampled force loop otherwise shows.
//
// Valve-aware laws (issue 17; DESIGN.md section 11). With spool dynamics in the model (params.h
// ValveModel) the flow follows the command through the spool's transfer function x_v = H(s) c,
// c = u / u_max:
//   first order   H = 1 / (1 + s / w_v),                        1 / H = 1 + tau_v s
//   second order  H = 1 / (1 + 2 zeta_v s / w_v + s^2 / w_v^2), 1 / H = 1 + tau_v s + s^2 / w_v^2
//   tau_v = 1 / w_v (first order), 2 zeta_v / w_v (second order)                    [s]
// The feed-forward Kh v_ff cancels the compression flow S v of a moving piston; passed through
// H it arrives late: for slow signals H = 1 - tau_v s + O(s^2), and the force loop is left with
//   e_F ~ -(Kh tau_v / K_f) a,   an added mass m_a ~ Kh tau_v / K_f
// (Kh = beta S^2 (1/V1 + 1/V2); 23 kg for a 100 Hz first-order valve with K_f = 1000 1/s), as
// the zero-order hold does with Ts / 2. Derivation of the compensation. 1 / H is a polynomial
// for both models, so the feed-forward can be inverted exactly in continuous time: command
// (1 / H)(d/dt) v instead of v,
//   v_ff = [v + a Ts / 2] + lambda (tau_v a_ref + j_ref / w_v^2),   (the j_ref term: 2nd order)
//   a_ref = (F_ref - L(y, v)) / M,   j_ref = (dF_ref/dt - dL/dt(v, a_ref)) / M,
// lambda = PositionGains::valve_lead or ForceGains::valve_lead, per law (1: the whole inversion;
// 0: the static-valve law). The derivatives of v are those of the motion the law itself is
// producing: F_ref = F_d, dF_ref/dt = dF_d/dt for the force law, S alpha1 and S dalpha1 for the
// position law (its virtual control). The measured acceleration (F - L) / M in their place would
// feed the force error back positively with the gain Kh lambda tau_v / M [1/s] (4e3 1/s at
// 150 Hz, four times K_f), and the sampled loop loses its residual mode. The curvature term
// matters at stiff loads: without it the s^2 / w_v^2 left of 1 / H acts on the residual mode
// (frequency w = sqrt(k / M)) as the damping -Kh w^2 / (w_v^2 K_f) (about -300 N s/m at 150 Hz
// and k = 1e5 N/m: unstable). The half-sample part keeps the measured acceleration, as the
// static-valve law does, so a static model gives the static laws operation for operation. What
// the laws cannot invert is the lag of the force-error term -K_f e_F itself: with a slow
// second-order valve and a high K_f the loop e_F' = -K_f H(s) e_F has too little phase margin
// (the fast mode near 276 Hz at 100 Hz and K_f = 1000 1/s); the sampled-loop analysis
// (sampled_model.h) says so, with the spool states exactly, and the tuner lowers K_f.
//
// Sampled-data force law (ForceGains::sampled_force_law, on by default, off in the paper's
// configuration PaperControllerOptions; issue 14, the position-to-force switches). The law above cancels the compression flow of the velocity at the
// middle of the hold; it leaves e_F ~ -2.5 to -3 N per m/s^2 of load acceleration on the default
// bench (the hydraulic mode, w_h Ts = 1.6 to 2.1 rad, is not slow against the 1 kHz hold). The
// sampled law predicts the period instead. Over one hold, with the command held and the valve
// gain, Kh and the law's friction h_a (LawFriction) frozen at the sample,
//   d/dt (y, v, F) = A (y, v, F) + (0, -(L_0 + h_a) / M, c),
//   A = [[0, 1, 0], [-k/M, -b/M, 1/M], [0, -Kh, 0]],   L_0 = M g + F_offset,   c = S G u [N/s],
// so F(t_k + tau) = P(tau) + G(tau) c exactly (ZOH), P and G from exp(A tau) by scaling and
// squaring (a Taylor series of kSampledLawTerms terms on a step with |A tau_0| <= 1/2; exact for
// any b Ts / M or w_h Ts, where |A Ts| ~ w_h Ts <= 2.1 on the default bench). The expected force over
// the hold is the metrics' first-order extension F_d + dF_d tau (metrics.h), E(tau) = F(tau) -
// F_d - dF_d tau. Within a hold F bulges from its chord by R (Kh a Ts^2 / 8 to leading order in
// w_h Ts: the piston's velocity changes while the valve's flow is held, and the hydraulic mode
// rings within the hold), which no held command removes; the
// law centres it: with e_k = E(0) and R = E(Ts/2) - (e_k + E(Ts)) / 2, it chooses c so that
//   E(Ts) + R / 2 = phi (e_k + R / 2),   phi = exp(-K_f Ts),
// i.e. the centred error decays as the continuous law's e_F (exp(-K_f t) at the samples), and in
// steady tracking E(0) = E(Ts) = -R / 2, E(Ts/2) = R / 2: the smallest max |E| over the hold a
// held command can give. Linear in c:
//   (3/4 + phi/4) E(Ts) + ((1 - phi)/2) E(Ts/2) = (1/4 + 3 phi/4) e_k.
// The linear model freezes what changes within the hold, so the law's equation is then solved on
// the model's own nonlinear period, for every model (issue 14): PlantDerivative, RK4 with
// h (b + F_S / v_t) / M <= 1 and at least kSampledLawSteps steps, by a Newton step with the
// linear gain from the linear solution's command, then a secant step through both nonlinear
// periods. What the linear model misses: the valve's gain (the metering edges' sqrt(pressure
// drop) as F moves: k v Ts ~ 40 N per hold at k = 1e5 N/m with the k-scaled program, which left
// its switches to force up to 1.33 N above their floor, now 0.46 N: friction_sweep_test) and, with
// friction, the friction (a reversal or a load that sticks changes it by up to 2 F_C within
// |v| < v_t; the compression flow of the velocity lost then misses Kh v Ts / 2 of force). The
// secant matters at a load held or creeping on the friction's steep slope: the command's force
// does not accelerate it, the gain on c is about tau, not G(tau); the Newton step alone left 40
// to 100 N of force error at a creeping load (56 N of stiction, M = 3 kg, k = 4e4 N/m: friction.h
// point 5). Cost: 1.9 us per period against 0.16 us for the linear solution alone (CPU time,
// BM_ForceLaw/0). The floor no held command removes is switch_floor.h's kHoldRippleFloorFormula:
// max over the window's complete holds of min(M tan^2(w_h Ts / 4) max |a_expected| (half the
// bulge, w_h^2 = Kh / M), (Kh Ts^2 / 16) |a_w|) (SwitchEvent::hold_ripple_floor). ctest -R
// FrictionSweep -V (slow): the sweep's position-to-force peaks are 1.00023 to 1.09 times it;
// at k = 1e3 N/m (its 2 Hz phase near the load's 2.07 Hz resonance) 3.227 N on 3.226 N (b = 100
// N s/m), 2.219 on 2.218 N (b = 153.6 N s/m). Static valve only (see above).
//
// The laws are templates on the scalar so that the sampled-data residual model linearises the
// very code that runs (residual.h); the controller classes are the double-valued front ends.
#pragma once

#include <algorithm>
#include <array>
#include <cmath>
#include <string_view>

#include "bumpless/core/hydraulics.h"
#include "bumpless/core/integrator.h"
#include "bumpless/core/params.h"
#include "bumpless/core/plant.h"
#include "bumpless/core/scalar.h"

namespace bumpless {

/// Backstepping gains, poles -c1, -c2, -c3 of the error system [1/s].
struct PositionGains {
  double c1 = 50.0;         // [1/s]
  double c2 = 50.0;         // [1/s]
  double c3 = 300.0;        // [1/s]
  double valve_lead = 1.0;  // lambda of the position law: fraction of the model's spool lag
                            // tau_v added to its prediction horizon; 0 = static-valve law [1]
};

/// Force-loop gain: e_F decays as exp(-K_f t) [1/s].
struct ForceGains {
  double K_f = 1000.0;            // [1/s]
  bool sampled_force_law = true;  // the exact-ZOH force law (see the header; static valve)
  double valve_lead = 1.0;        // lambda of the force law (see PositionGains::valve_lead) [1]
};

/// Both laws and how they are sampled.
struct ControllerOptions {
  double Ts = 1e-3;                 // control period, zero-order hold [s]
  bool velocity_prediction = true;  // v_ff = v + a Ts/2 (true) or v (false)
  PositionGains position;
  ForceGains force;
};

/// The paper's configuration: 1 kHz, no velocity prediction, K_f = 300 1/s, the continuous-time
/// force law (sampled_force_law = false).
ControllerOptions PaperControllerOptions();

/// Throws std::invalid_argument naming the field, e.g. "controller.position.c1: must be > 0".
void Validate(const ControllerOptions& o, std::string_view prefix = "controller");

/// Terms of the Taylor series of the sampled force law's transition on its scaled step
/// (|A tau_0|_inf <= 1/2, scaling and squaring: the 15th term is 0.5^15 / 15! ~ 2e-17).
inline constexpr int kSampledLawTerms = 15;
/// Fewest RK4 steps of the sampled force law's nonlinear period prediction (every model; more
/// where the friction's slope at rest F_S / v_t needs them).
inline constexpr int kSampledLawSteps = 10;
/// Most RK4 steps of one half of that period. A model whose damping or friction slope asks for
/// more (h (b + F_S / v_t) / M <= 1: b + F_S / v_t above 2.5e5 Ts^-1 M, 1.5e6 N s/m for the
/// default 5.9 kg at 1 ms) keeps the linear solution, so the law's cost per period is bounded
/// (2 x 2 x 250 RK4 steps at most) whatever the model; b = 1e12 N s/m asked for 8.5e7.
inline constexpr int kSampledLawMaxHalfSteps = 250;

/// Position reference y_d [m], v_d [m/s], a_d [m/s^2], j_d [m/s^3].
struct PositionReference {
  double y = 0.0;
  double v = 0.0;
  double a = 0.0;
  double j = 0.0;
};

/// Force reference F_d [N], dF_d/dt [N/s].
struct ForceReference {
  double F = 0.0;
  double dF = 0.0;
};

/// The model's spool lag tau_v [s]: 0 (static), 1 / w_v (first order), 2 zeta_v / w_v (second).
template <typename T>
T ValveLag(const PlantParamsT<T>& model) {
  switch (model.valve) {
    case ValveModel::kStatic:
      return T(0);
    case ValveModel::kFirstOrder:
      return T(1) / ValveAngularFrequency(model);
    case ValveModel::kSecondOrder:
      return T(2) * model.valve_damping / ValveAngularFrequency(model);
  }
  return T(0);
}

/// The friction in the laws' model acceleration h_a [N] and the weight w of h(v) in it [1]
/// (see the header, "No switching at rest"); Ts is the control period [s].
template <typename T>
struct LawFrictionT {
  T force;
  T weight;
};

template <typename T>
LawFrictionT<T> LawFriction(const PlantParamsT<T>& model, const StateT<T>& x, double Ts) {
  const T h = FrictionForce(model, x[kV]);
  const T v_r = model.F_S * T(Ts) / model.M;  // [m/s]
  if (!(ValueOf(v_r) > 0.0)) return {h, T(1)};
  const T speed = x[kV] >= T(0) ? x[kV] : T(-x[kV]);
  if (speed >= T(2) * v_r) return {h, T(1)};
  // The stiction that holds the load: what the rest of the load leaves, within +-F_S.
  T held = HydraulicForce(model, x) - (LoadForce(model, x[kY], x[kV]) - h);
  if (held > model.F_S) held = model.F_S;
  if (held < -model.F_S) held = -model.F_S;
  if (speed <= v_r) return {held, T(0)};
  const T s = speed / v_r - T(1);
  const T w = s * s * (T(3) - T(2) * s);
  return {held + w * (h - held), w};
}

/// The laws' model acceleration a_m = (S dP - L_0(y, v) - h_a) / M [m/s^2] (see the header).
template <typename T>
T LawAcceleration(const PlantParamsT<T>& model, const StateT<T>& x, double Ts) {
  const LawFrictionT<T> f = LawFriction(model, x, Ts);
  if (ValueOf(f.weight) == 1.0) return Acceleration(model, x);
  return (HydraulicForce(model, x) - LoadForce(model, x[kY], x[kV]) + FrictionForce(model, x[kV]) -
          f.force) /
         model.M;
}

/// Velocity used in the feed-forward term beta S (1/V1 + 1/V2) v_ff [m/s]; `force_ref` is the
/// force the law is producing (F_d, or S alpha1) [N] and `force_ref_rate` its rate [N/s], which
/// give the motion over the valve's lag (see the header); `lead` is lambda [1].
template <typename T>
T FeedForwardVelocity(const PlantParamsT<T>& model, const ControllerOptions& o, const StateT<T>& x,
                      const T& force_ref, const T& force_ref_rate, double lead) {
  T v_ff = x[kV];
  if (o.velocity_prediction) v_ff = x[kV] + LawAcceleration(model, x, o.Ts) * T(0.5 * o.Ts);
  if (model.valve != ValveModel::kStatic && lead != 0.0) {
    // The load with the law's friction h_a (see the header, "No switching at rest").
    const LawFrictionT<T> f = LawFriction(model, x, o.Ts);
    const T load = LoadForce(model, x[kY], x[kV]) - FrictionForce(model, x[kV]) + f.force;
    const T a_ref = (force_ref - load) / model.M;
    T ahead = a_ref * ValveLag(model);  // tau_v a_ref
    if (model.valve == ValveModel::kSecondOrder) {
      const T w = ValveAngularFrequency(model);
      const T load_rate = LoadForceRate(model, x[kV], a_ref) -
                          (T(1) - f.weight) * FrictionSlope(model, x[kV]) * a_ref;
      const T jerk_ref = (force_ref_rate - load_rate) / model.M;
      ahead = ahead + jerk_ref / (w * w);  // + j_ref / w_v^2
    }
    v_ff = v_ff + ahead * T(lead);
  }
  return v_ff;
}

/// The position law's load force [N]: L(y, v) with the friction at the reference velocity,
/// L(y, v) - h(v) + h(v_d) (see the header, "Friction compensation at the reference velocity").
template <typename T>
T PositionLawLoad(const PlantParamsT<T>& model, const StateT<T>& x, const PositionReference& r) {
  return LoadForce(model, x[kY], x[kV]) - FrictionForce(model, x[kV]) +
         FrictionForce(model, T(r.v));
}

/// Its rate along the motion [N/s]: dL/dt(v, a) - h'(v) a + h'(v_d) a_d, with the model
/// acceleration a [m/s^2].
template <typename T>
T PositionLawLoadRate(const PlantParamsT<T>& model, const StateT<T>& x, const PositionReference& r,
                      const T& a) {
  return LoadForceRate(model, x[kV], a) - FrictionSlope(model, x[kV]) * a +
         FrictionSlope(model, T(r.v)) * T(r.a);
}

/// Backstepping errors e1 [m], e2 [m/s], e3 [Pa].
template <typename T>
struct PositionErrorsT {
  T e1;
  T e2;
  T e3;
};

template <typename T>
PositionErrorsT<T> PositionLawErrors(const PlantParamsT<T>& model, const PositionGains& g,
                                     const StateT<T>& x, const PositionReference& r) {
  const T c1(g.c1), c2(g.c2);
  const T e1 = x[kY] - T(r.y);
  const T dv = x[kV] - T(r.v);
  const T e2 = dv + c1 * e1;
  const T alpha1 = (PositionLawLoad(model, x, r) + model.M * T(r.a) - model.M * (c1 + c2) * dv -
                    model.M * c1 * c2 * e1) /
                   model.S;
  return {e1, e2, x[kP1] - x[kP2] - alpha1};
}

/// num_p of the position law [Pa/s].
template <typename T>
T PositionLawNumerator(const PlantParamsT<T>& model, const ControllerOptions& o, const StateT<T>& x,
                       const PositionReference& r) {
  const T c1(o.position.c1), c2(o.position.c2), c3(o.position.c3);
  const PositionErrorsT<T> e = PositionLawErrors(model, o.position, x, r);
  const T a = LawAcceleration(model, x, o.Ts);  // see the header, "No switching at rest"
  const T dv = x[kV] - T(r.v);
  const T dalpha1 = (PositionLawLoadRate(model, x, r, a) + model.M * T(r.j) -
                     model.M * (c1 + c2) * (a - T(r.a)) - model.M * c1 * c2 * dv) /
                    model.S;
  const T S_alpha1 = HydraulicForce(model, x) - model.S * e.e3;  // the law's virtual control [N]
  const T v_ff =
      FeedForwardVelocity(model, o, x, S_alpha1, T(model.S * dalpha1), o.position.valve_lead);
  return VelocityPressureGain(model, x[kY]) * v_ff + dalpha1 - c3 * e.e3;
}

/// The weights of the sampled force law's hold equation w1 E(Ts) + wh E(Ts/2) = w0 e_k:
/// (3/4 + phi/4) E(Ts) + ((1 - phi)/2) E(Ts/2) = (1/4 + 3 phi/4) e_k, phi = exp(-K_f Ts).
struct SampledLawWeightSet {
  double w1, wh, w0;  // [1]
};
inline SampledLawWeightSet SampledLawWeights(double K_f, double Ts) {
  const double phi = std::exp(-K_f * Ts);
  return {0.75 + 0.25 * phi, 0.5 * (1.0 - phi), 0.25 + 0.75 * phi};
}

/// The sampled force law's linear solution: the rate c of the valve's force [N/s] that meets the
/// law's hold equation on the period's linear model (Kh, the valve gain and the load's rest held),
/// and that model's gain den = w1 G(Ts) + wh G(Ts/2) [s] on c.
template <typename T>
struct SampledForceLawLinearT {
  T c;    // [N/s]
  T den;  // [s]
};

/// The linear solution of the sampled force law (see the header, "Sampled-data force law"); the
/// start of the nonlinear solution, and the law itself where SampledLawHalfSteps is 0.
template <typename T>
SampledForceLawLinearT<T> SampledForceLawLinear(const PlantParamsT<T>& model,
                                                const ControllerOptions& o, const StateT<T>& x,
                                                const ForceReference& r) {
  const double Ts = o.Ts;
  const T Kh = VelocityPressureGain(model, x[kY]) * model.S;  // [N/m]
  const T F = HydraulicForce(model, x);
  const T h_a = LawFriction(model, x, Ts).force;
  // The load's constant part (M g + F_offset) and the law's friction, held over the period.
  const T rest = LoadForce(model, x[kY], x[kV]) - FrictionForce(model, x[kV]) - model.k * x[kY] -
                 model.b * x[kV] + h_a;
  // The period's linear model d/dt z = A z + D (1, c), z = (y, v, F), A = [[0, 1, 0],
  // [-k/M, -b/M, 1/M], [0, -Kh, 0]]; D's columns: the load's rest (0, -rest/M, 0) and the
  // valve's rate c = dF/dt [N/s] on F, (0, 0, 1). Its exact ZOH transition over tau, with
  // Em = exp(A tau) - I and Gam = int_0^tau exp(A s) ds D, by scaling and squaring: the Taylor
  // series on tau_0 = (Ts/2) / 2^q with |A tau_0|_inf <= 1/2 (kSampledLawTerms terms: 0.5^15 /
  // 15! ~ 2e-17), then q doublings to Ts/2, Em(2t) = Em(t)^2 + 2 Em(t), Gam(2t) = Em(t) Gam(t)
  // + 2 Gam(t), and one more to Ts. exp - I, not exp: P = F + Em z + Gam d keeps F's digits
  // where the period moves F little (Ts = 1e-5 s: the law's numerator at rest is then zero to
  // its rounding, LineariseForceLaw). Exact whatever b Ts / M or w_h Ts (a series on Ts itself
  // lost every digit past |A Ts| ~ 10: b = 1e5 N s/m on 5.9 kg at 1 ms), at q + 1 doublings.
  using Mat3 = Eigen::Matrix<T, 3, 3>;
  using Mat32 = Eigen::Matrix<T, 3, 2>;
  Mat3 A;
  A << T(0), T(1), T(0), -model.k / model.M, -model.b / model.M, T(1) / model.M, T(0), -Kh, T(0);
  Mat32 D;
  D << T(0), T(0), -rest / model.M, T(0), T(0), T(1);
  double norm = 0.0;  // |A|_inf [1/s]
  for (int i = 0; i < 3; ++i) {
    double row_sum = 0.0;
    for (int j = 0; j < 3; ++j) row_sum += std::abs(ValueOf(A(i, j)));
    norm = std::max(norm, row_sum);
  }
  // min: a finite bound on the doublings (q <= 1000 for any finite |A|).
  const double half_norm = std::min(0.5 * Ts * norm, 1e300);
  const int q = half_norm > 0.5 ? static_cast<int>(std::ceil(std::log2(half_norm / 0.5))) : 0;
  const double tau0 = std::ldexp(0.5 * Ts, -q);  // [s]
  Mat3 term = Mat3::Identity(), Em = Mat3::Zero();
  Mat32 Gam = D * T(tau0);
  for (int n = 1; n < kSampledLawTerms; ++n) {
    term = (term * A * T(tau0 / n)).eval();  // (A tau0)^n / n!
    Em += term;
    Gam += term * D * T(tau0 / (n + 1));
  }
  const auto twice = [](Mat3& E, Mat32& G) {
    G = (E * G + T(2) * G).eval();
    E = (E * E + T(2) * E).eval();
  };
  for (int i = 0; i < q; ++i) twice(Em, Gam);
  const Eigen::Matrix<T, 3, 1> z(x[kY], x[kV], F);
  const T P_half = F + (Em.row(2).dot(z) + Gam(2, 0)), G_half = Gam(2, 1);
  twice(Em, Gam);
  const T P_one = F + (Em.row(2).dot(z) + Gam(2, 0)), G_one = Gam(2, 1);
  const T e_k = F - T(r.F);
  const T E_half = P_half - T(r.F + r.dF * 0.5 * Ts), E_one = P_one - T(r.F + r.dF * Ts);
  // w1 E(Ts) + wh E(Ts/2) = w0 e_k, with E = P + G c.
  const auto [w1, wh, w0] = SampledLawWeights(o.force.K_f, Ts);
  const T den = T(w1) * G_one + T(wh) * G_half;
  return {(T(w0) * e_k - T(w1) * E_one - T(wh) * E_half) / den, den};
}

/// RK4 steps per half period of the sampled force law's nonlinear period for this model at Ts,
/// or 0 where the model asks for more than kSampledLawMaxHalfSteps (the law then keeps its linear
/// solution, so its cost per period is bounded whatever the model).
/// Steps: h (b + F_S / v_t) / M <= 1 (RK4 is stable to 2.78 on the friction's slope at rest;
/// without friction h b / M <= 1), and at least kSampledLawSteps per period (h w_h <= 0.21 on the
/// default bench, where the friction's slope does not set it).
template <typename T>
int SampledLawHalfSteps(const PlantParamsT<T>& model, double Ts) {
  const double slope = ValueOf((model.b + model.F_S / model.v_t) / model.M);  // [1/s]
  const double wanted = std::ceil(0.5 * Ts * slope);  // RK4 steps per half period
  if (!(wanted <= kSampledLawMaxHalfSteps)) return 0;
  return std::max(kSampledLawSteps / 2, static_cast<int>(wanted));
}

/// num_F of the exact-ZOH force law [Pa/s] (see the header, "Sampled-data force law").
template <typename T>
T SampledForceLawNumerator(const PlantParamsT<T>& model, const ControllerOptions& o,
                           const StateT<T>& x, const ForceReference& r) {
  const double Ts = o.Ts;
  const SampledForceLawLinearT<T> linear = SampledForceLawLinear(model, o, x, r);
  const int half = SampledLawHalfSteps(model, Ts);
  if (half == 0) return linear.c / model.S;
  const T F = HydraulicForce(model, x);
  const T e_k = F - T(r.F);
  // Plain variables, not a structured binding: the lambda below captures them (clang 14).
  const SampledLawWeightSet w = SampledLawWeights(o.force.K_f, Ts);
  const double w1 = w.w1, wh = w.wh, w0 = w.w0;
  const T den = linear.den;
  T c = linear.c;
  // What the linear model freezes over the period changes within it: the valve's gain (the
  // metering edges' sqrt(pressure drop) as F moves) and, with friction in the model, the
  // friction (a reversal flips it by 2 F_C within |v| < v_t, far inside one period). So the
  // law's equation is solved on the model's own nonlinear period (RK4, the command held), with
  // the linear solution as its start (see the header), for every model.
  // The law's equation's residual w1 E(Ts) + wh E(Ts/2) - w0 e_k [N] over the model's
  // nonlinear period with the rate c held.
  // The return type is T, not deduced: with T an Eigen::AutoDiffScalar (LineariseForceLaw) the
  // sum below is an expression object that references the derivatives of the lambda's locals
  // and temporaries (F_half, the forces), dead once it returns.
  const auto residual = [&](const T& rate) -> T {
    const T u0 = rate / model.S / ValveInputGain(model, x[kY], x[kP1], x[kP2], rate >= T(0));
    const auto f = [&](const StateT<T>& z) { return PlantDerivative<T, 4>(model, z, u0); };
    StateT<T> z = x;
    T F_half = F;
    for (int i = 0; i < 2 * half; ++i) {
      z = Rk4Step(f, z, Ts / (2 * half));
      if (i + 1 == half) F_half = HydraulicForce(model, z);
    }
    return T(w1) * (HydraulicForce(model, z) - T(r.F + r.dF * Ts)) +
           T(wh) * (F_half - T(r.F + r.dF * 0.5 * Ts)) - T(w0) * e_k;
  };
  // A Newton step with the linear gain den from the linear solution, then a secant step
  // through both nonlinear periods: the linear gain is the frictionless load's, which a load
  // held or creeping on the friction's steep slope does not have (the command's force then
  // does not accelerate it: the gain is about Ts, not den), and a Newton step alone left the
  // fixed point off by (1 - den / gain) of the correction (friction.h, point 5: 40 to 100 N of
  // persistent force error at a creeping load, friction_bound_test under the sampled law).
  const T c_a = c, R_a = residual(c_a);
  const T c_b = c_a - R_a / den, R_b = residual(c_b);
  c = c_b;
  const T dR = R_b - R_a, dc = c_b - c_a;
  if (ValueOf(dc) != 0.0 && ValueOf(dR / dc) > 0.0) c = c_b - R_b * dc / dR;
  return c / model.S;
}

/// num_F of the force law [Pa/s].
template <typename T>
T ForceLawNumerator(const PlantParamsT<T>& model, const ControllerOptions& o, const StateT<T>& x,
                    const ForceReference& r) {
  if (o.force.sampled_force_law && model.valve == ValveModel::kStatic) {
    return SampledForceLawNumerator(model, o, x, r);
  }
  const T e_F = HydraulicForce(model, x) - T(r.F);
  const T v_ff = FeedForwardVelocity(model, o, x, T(r.F), T(r.dF), o.force.valve_lead);
  return VelocityPressureGain(model, x[kY]) * v_ff + (T(r.dF) - T(o.force.K_f) * e_F) / model.S;
}

/// u = num / G(sign(num)): the valve input that makes dP/dt + beta S (1/V1+1/V2) v = num [V].
template <typename T>
T InvertValve(const PlantParamsT<T>& model, const StateT<T>& x, const T& num) {
  return num / ValveInputGain(model, x[kY], x[kP1], x[kP2], num >= T(0));
}

/// A saturated valve command.
struct Command {
  double u = 0.0;         // command sent to the valve, |u| <= u_max [V]
  double u_demand = 0.0;  // the law's unsaturated output [V]
  bool saturated = false;
};

/// Applies the valve limit.
Command Saturate(const PlantParams& model, double u_demand);

/// Backstepping position controller (subsystem S1). Stateless: Compute is a pure function of
/// the sampled state and the reference.
class PositionController {
 public:
  PositionController(const PlantParams& model, const ControllerOptions& options);
  Command Compute(const State& x, const PositionReference& r) const;
  PositionErrorsT<double> Errors(const State& x, const PositionReference& r) const;
  /// The paper's Lyapunov function (eq. 21), V1 = (c1 e1^2 + c2 e2^2 + c3 (S e3 / M)^2) / 2,
  /// with e3 expressed as an acceleration; a diagnostic (it mixes units, as the paper's does).
  double Lyapunov(const State& x, const PositionReference& r) const;
  const ControllerOptions& options() const { return options_; }

 private:
  PlantParams model_;
  ControllerOptions options_;
};

/// Lyapunov force controller (subsystem S2).
class ForceController {
 public:
  ForceController(const PlantParams& model, const ControllerOptions& options);
  Command Compute(const State& x, const ForceReference& r) const;
  /// V2 = e_F^2 / 2 [N^2].
  double Lyapunov(const State& x, const ForceReference& r) const;
  const ControllerOptions& options() const { return options_; }

 private:
  PlantParams model_;
  ControllerOptions options_;
};

}  // namespace bumpless
