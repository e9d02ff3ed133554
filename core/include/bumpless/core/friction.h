// Friction-aware residual analysis: what the load feels of the dry friction while the sampled
// force loop holds F0 (the dead zone), whether the residual motion comes to rest, where, and a
// bound on the time to enter a tolerance set around the rest band.
//
// DESIGN.md section 11 ("Residual motion with Coulomb friction", "The sampled force loop
// changes the friction the load feels"); issue 14. A derivation, DESIGN.md being silent on it.
//
// 1. The friction the load feels. The force law's velocity feed-forward uses the predicted
//    velocity v_ff = v + H a_m (controllers.h; H = Ts/2, + valve_lead tau_v with a valve model)
//    with the model's acceleration a_m = (F - L_model(y, v)) / M. At an equilibrium of the
//    sampled loop (v = 0, no valve flow) the law's numerator vanishes:
//      0 = (Kh / S) H a_m - K_f e_F / S   =>   e_F = (Kh H / K_f) a_m.
//    A constant load force f_p on the plant (its friction while v keeps a sign) and f_m in the
//    controllers' model give F = L_plant(y, 0) + ... = M g + k y + f_p, a_m = (f_p - f_m) / M, so
//      e_F = c (f_p - f_m),   c = Kh H / (K_f M)   (c = 0 without the prediction),
//    and the load's balance k (y - y_sp) = e_F - f_p = -[(1 - c) f_p + c f_m]: it feels
//      h_felt(v) = (1 - c) h_plant(v) + c h_model(v).
//    The force pole (~K_f) is fast against the residual motion, so this quasi-static value holds
//    along it (checked against the closed loop, friction_test.cc). With the friction in the model
//    (h_model = h_plant, as after identification) h_felt = h_plant; without it, and c > 1 (1.35
//    at y_sp on the default bench, Kh = 1.59e7 N/m, Ts = 1 ms, K_f = 1000 1/s), h_felt =
//    (1 - c) h_plant < 0: the loop reverses the friction.
// 2. Rest condition. With h_felt dissipative (v h_felt(v) >= 0, both felt levels
//      phi_C = (1 - c) F_C,p + c F_C,m >= 0,  phi_S = (1 - c) F_S,p + c F_S,m >= 0)
//    the residual motion M_eff x'' + b_eff x' + k x = -h_felt(x') + d, |d| <= eps_F, comes to
//    rest in the band |k x| <= phi_S + eps_F (X_b = (phi_S + eps_F) / k): under-damped it stops
//    at a turning point (kStops; each half cycle lasts pi / w_d and the turning-point amplitudes
//    obey A_{n+1} = q A_n - (1 + q) phi / k), at and above critical damping it creeps towards
//    the band's edge and reaches it only asymptotically (kCreeps).
// 3. No rest. With h_felt < 0 the equivalent damping of the describing function,
//      b_eff V + N(V) = 0,   N(V) = (2 / pi) int_0^pi h_felt(V sin th) sin th dth,
//    has a root V* > 0 (N(V) / V -> -phi'(0) < 0 as V -> 0 and b_eff V dominates as V grows):
//    a limit cycle (under-damped: kLimitCycle) of velocity amplitude V*, position amplitude
//    X* = V* / w_n, force swing c max|h_plant| (the e_F of point 1 switching with sign v), or,
//    at and above critical damping, a relaxation oscillation between the band edges
//    (kRelaxation). Either way the residual motion never comes to rest: no dead zone ends in a
//    bumpless switch, and the supervisor says so. The root exists only if the damping loses at
//    small amplitude: for the Tustin/Stribeck shape (F_S >= F_C) |h_felt(v)| <= |h_felt'(0)| |v|,
//    h_felt'(0) = (1 - c) F_S,p / v_t,p + c F_S,m / v_t,m, so with b_eff + h_felt'(0) > 0 the
//    energy E = M x'^2 / 2 + k x^2 / 2 has dE/dt <= -(b_eff + h_felt'(0)) x'^2 < 0 (LaSalle):
//    the motion comes to rest at y_sp (kStops / kCreeps, band eps_F / k) although the loop
//    reverses the friction. Its time is then estimated (not bounded) by the linear motion
//    with the net damping b_eff + h_felt'(0).
// 4. Time to enter the tolerance set. With E_y, E_v the frictionless worst-case envelopes of
//    residual.h under |d| <= eps_F (from the slow-projected state at t_ZM), dissipative friction
//    only takes energy out of each half cycle (A_{n+1} <= q A_n; above critical damping the
//    approach to the shifted centre phi / k is the linear one from a smaller distance), so
//      |x(t)| <= E_y(t) + X_b,   |v(t)| <= E_v(t),
//    and the set {|x| <= X_b + eps_y, |v| <= eps_v} is entered, for good, after the
//    frictionless T_res for (eps_y, eps_v): TimeToRestBand. Inside the band the Tustin model's
//    tanh(v / v_t) lets the load creep at |v| ~ v_t atanh(k |x| / phi_S) (a real seal sticks),
//    so eps_v must exceed that creep (a few v_t) for the set to be invariant. The creep speed
//    at a spring force f = k |x| (+ eps_F) solves b v + h(v) = f; h(v) >= F_C tanh(v / v_t)
//    for v >= 0 when F_S >= F_C, so the root v_c of b v + F_C tanh(v / v_t) = f (monotone in
//    v, one root) bounds it: CreepVelocityBound. Without dry friction in the model it is
//    f / b, the linear motion's, which the envelope already carries: 0 is returned then.
// 5. The sampled-data force law (controllers.h, ForceGains::sampled_force_law). It has no
//    velocity feed-forward to mis-time: it predicts the held period with the model's linear
//    period, z = (y, v, F), dz/dt = A z + d + e_F c_u, A = [[0, 1, 0], [-k/M, -b/M, 1/M],
//    [0, -Kh, 0]], d = (0, -(L_0 + h_a) / M, 0), and chooses the held rate c_u from
//      w1 E(Ts) + wh E(Ts/2) = w0 e_k,   w1 = (3 + phi) / 4, wh = (1 - phi) / 2,
//      w0 = (1 + 3 phi) / 4,  phi = exp(-K_f Ts),   w1 + wh - w0 = 1 - phi.
//    A force f_p on the plant (its friction) that the model does not predict (its h_a = f_m)
//    makes the model's acceleration a_m = a + (f_p - f_m) / M. Since exp(A tau) z0 - z0 =
//    int_0^tau exp(A s) ds A z0, the predicted period differs from the load's by the response
//    to that extra acceleration, held over the period:
//      E_pred(tau) = E(tau) + (a_m - a) Gamma(tau),   Gamma(tau) = e_F^T int_0^tau exp(A s) ds e_v
//    (Gamma = -Kh tau^2 / 2 (1 + O((w_h tau)^2)), [N s^2/m]). At the loop's equilibrium the
//    load's force is steady, E(0) = E(Ts/2) = E(Ts) = e_F (a load at rest, or sliding at a steady
//    v whose compression flow Kh v the prediction carries), so the law's equation gives
//      (1 - phi) e_F = -(w1 Gamma(Ts) + wh Gamma(Ts/2)) (f_p - f_m) / M:
//      e_F = c (f_p - f_m),   c = -(w1 Gamma(Ts) + wh Gamma(Ts/2)) / ((1 - phi) M)
//                               ~ Kh Ts^2 (7 + phi) / (16 (1 - phi) M)   (leading order),
//    the structure of point 1 with this c. 1.58 at y_sp = 50 mm on the default bench (K_f =
//    1000 1/s; the leading order says 1.96: w_h Ts ~ 2 is not small), 4.0 at the paper's K_f =
//    300 1/s; as Ts -> 0 it tends to point 1's Kh Ts / (2 K_f M), the same half-sample error.
//    velocity_prediction does not enter: the sampled law predicts the hold in every
//    configuration. c falls with K_f towards -(3 Gamma(Ts) / 4 + Gamma(Ts/2) / 2) / M (0.96 on
//    the default bench; 1.01 at K_f = 3000 1/s, 11 at 100 1/s) and grows with Kh away from
//    mid-stroke (1.47 at y = 0, 2.0 at +-0.1 m). Hence:
//    - friction known (h_m = h_p: the law's held h_a is the plant's stiction at rest, its
//      nonlinear period the plant's friction when sliding): h_felt = h_p, e_F = 0, and points 2
//      and 4 hold unchanged (kStops / kCreeps, band X_b, TimeToRestBand). e_F = 0 needs the law
//      to solve its equation on the nonlinear period (controllers.h: the secant step): a load
//      held or creeping on the friction's steep slope takes the commanded force without moving,
//      and the frictionless gain G(tau) alone left e_F = (1 - G / tau)-share of the correction
//      standing (a creep with 40 to 100 N of e_F that broke away after 1.2 s, the one violation
//      of 1013 cases in friction_bound_test before the secant);
//    - friction unknown (h_m = 0): h_felt = (1 - c) h_p reversed (c > 1), point 3's limit cycle
//      or relaxation, in the paper's configuration too (which the continuous law's c = 0 spared).
//      A stuck load is no rest either: stuck, f_p = e_F - k x, so de_F/dt ~ -K_f ((1 - c) e_F +
//      c k x) grows for c > 1 until f_p passes the stiction, whatever F_S (c < 1, e.g. M = 30 kg,
//      it is the equilibrium e_F = c f_p);
//    - the rest condition, the band and the time-to-rest bound are points 2-4 with this c and
//      with (M_eff, b_eff) of the sampled law's own loop: the sampled residual model
//      (sampled_model.h) linearises ForceLawNumerator, which is the sampled law when it is on.
//    c is probed from the law's code (AnalyseResidualFriction) on the model without its friction:
//    with it, the laws' friction term reads a probe inside the band as held stiction (f_m = f) and
//    the sampled law's nonlinear period reads the Tustin creep; neither is the reaction to an
//    unpredicted force. H is then reported as the equivalent horizon c K_f M / Kh.
//    Checked against the closed loop in sampled_law_friction_test.cc (c against the stuck load
//    and Gamma, the limit cycle, the rest with known friction, the residual model's motion) and
//    friction_bound_test.cc (the time-to-rest bound under the sampled law).
//
// Symbols: c [1], H [s], Kh [N/m], K_f [1/s], M, M_eff [kg], b_eff [N s/m], k [N/m], phi_C,
// phi_S, eps_F [N], X_b, eps_y [m], V*, eps_v [m/s], w_n = sqrt(k / M_eff) [1/s].
#pragma once

#include <string>
#include <string_view>

#include "bumpless/core/controllers.h"
#include "bumpless/core/params.h"
#include "bumpless/core/residual.h"

namespace bumpless {

/// How the residual motion ends (see the header).
enum class ResidualRest {
  kNoFriction,  // no dry friction felt: the linear residual analysis applies (to y_sp)
  kStops,       // dissipative, under-damped: stops in the band in finite time
  kCreeps,      // dissipative, at or above critical damping: creeps to the band's edge
  kLimitCycle,  // the loop reverses the friction, under-damped: never rests
  kRelaxation,  // the loop reverses the friction, over-damped: creeps back and forth
};
std::string_view ToString(ResidualRest r);
/// True for kNoFriction, kStops, kCreeps: the motion enters the tolerance set.
bool ComesToRest(ResidualRest r);

struct FrictionAnalysis {
  double c = 0.0;               // the loop's friction reaction, e_F = c (f_p - f_m) [1]
  double horizon = 0.0;         // H of the force law's prediction (sampled law: the equivalent
                                // horizon c K_f M / Kh, point 5) [s]
  double felt_coulomb = 0.0;    // phi_C [N]
  double felt_static = 0.0;     // phi_S [N]
  ResidualLoad load;            // the frictionless sampled residual load (M_eff, b_eff, k)
  double band = 0.0;            // X_b = (phi_S + eps_F) / k [m] (dissipative cases)
  double damping_margin = 0.0;  // b_eff + h_felt'(0) when the loop reverses it [N s/m]
  ResidualRest rest = ResidualRest::kNoFriction;
  double cycle_velocity = 0.0;  // V* [m/s] (kLimitCycle, kRelaxation)
  double cycle_position = 0.0;  // X* = V* / w_n [m]
  double cycle_force = 0.0;     // c max |h_plant| [N], the swing of e_F
  std::string message;          // the verdict in words, with the cause
};

/// The analysis at the static phase y_sp [m]: `plant` is the simulated plant, `model` the
/// controllers' model of it (their friction decides c's effect), eps_F [N] the force error the
/// linear model does not carry. @throws std::invalid_argument naming the field.
FrictionAnalysis AnalyseResidualFriction(const PlantParams& plant, const PlantParams& model,
                                         const ControllerOptions& controller, double y_sp,
                                         double eps_F);

/// The time [s] after which |x| <= X_b + eps_y and |v| <= eps_v hold for good (point 4 of the
/// header), from the residual state x0 at t_ZM (slow-projected: dead_zone.h). +infinity when
/// the motion does not come to rest or the tolerances are infeasible.
double TimeToRestBand(const FrictionAnalysis& a, const ResidualState& x0, double eps_y,
                      double eps_v, double eps_F);

/// The largest creep speed [m/s] of the load inside the model's friction band at the spring
/// force f [N] (point 4 of the header): the root of b v + F_C tanh(v / v_t) = f, 0 when f <= 0
/// or the model has no dry friction (F_C = F_S = 0).
double CreepVelocityBound(const PlantParams& model, double f);

}  // namespace bumpless
