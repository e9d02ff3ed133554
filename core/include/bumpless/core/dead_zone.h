// The analytic dead zone: the width T_res - t_ZM that the force-trajectory generator inserts
// after a force segment, from the residual state measured at t_ZM.
//
// DESIGN.md sections 3-5. One function, ComputeAnalyticDeadZone, decides every analytic
// width; the supervisor calls it at t_ZM and the verifier attacks the same function.
//
// Preparation (before the force phase, not in the control period): PrepareAnalyticDeadZone
//   - residual load: the sampled model (M_eff, b_eff, k) of AnalyseSampledForceLoop at y_sp,
//     or the paper's continuous (M, b, k);
//   - tolerances: kappa_y, kappa_v, kappa_F of the position loop that takes over at the switch
//     back (ComputePeakGains), eps_y = F_tol / (3 kappa_y), eps_v = F_tol / (3 kappa_v), and
//     eps_F (SwitchingOptions.eps_F) the bound on |F - F0| once the force transient of t_ZM
//     has decayed;
//   - for the sampled model, the projection onto its slow (mechanical) subspace, below.
//
// Initial force error (a derivation; DESIGN.md is silent on it). At t_ZM the force error
// e_F0 = F(t_ZM) - F0 is not within eps_F: it is whatever tracking error the force segment
// left (a few newtons with the default controller, tens of newtons in the paper's
// configuration). In the sampled closed loop x[n+1] = Phi_r x[n], x = (y - y_sp, v, e_F), write
// Phi_r = V diag(z_1, z_2, z_f) V^-1 with z_1, z_2 the slow (mechanical) pair and z_f the force
// pole. Then
//   x[n] = V_s diag(z_1^n, z_2^n) W_s x[0] + v_f z_f^n w_f x[0],
// where V_s (3x2) are the slow eigenvectors and W_s (2x3) the matching rows of V^-1. The
// second term dies at the force pole (|z_f| ~ 0.15 per sample with the defaults): after a few
// samples the state lies in the slow subspace, on the trajectory that starts at
//   x_eff = W_s-projection of x[0],   (y0_eff, v0_eff) = first two components of V_s W_s x[0].
// So the residual state given to T_res is (y0_eff, v0_eff): the measured (y0, v0) plus the
// motion the decaying force error will still cause. (With e_F0 = 0 and an x[0] already in
// the slow subspace, x_eff = x[0].) The paper model has no force state: it uses (y0, v0) as
// measured, as the paper does.
//
// With spool dynamics in the model the sampled loop has more states than (y, v, e_F); the
// projection then completes the unmeasured spool quasi-statically (sampled_model.h), and the
// matrix is still 2x3. A sampled loop that is unstable, or leaves no positive M_eff, b_eff,
// gives no dead zone: ComputeAnalyticDeadZone reports it infeasible with the reason (the
// supervisor then holds the force for max_dead_zone, and says so).
//
// The force error at the switch back (issue 14, a derivation; DESIGN.md section 4 assumed an
// independent |e_F| <= eps_F). On the slow subspace the force error is not free: a state
// x = V_s c of the slow subspace has (y, v) = B c and e_F = b_F c, with B the (y, v) rows and
// b_F the e_F row of a real basis V_s of the subspace (Re and Im of the eigenvector of a
// complex pair, or the two real eigenvectors), so
//   e_F = g (y - y_sp, v),   g = (g_y, g_v) = b_F B^-1   [N/m, N s/m],
// and the sampled loop's e_F follows the residual motion (of the order of k |y - y_sp| at
// stiff loads: the case k = 1e5 N/m, b = 2 sqrt(k M) of the paper's configuration had
// e_F = -1.26 N at the switch against eps_F = 0.01 N). The switch-back transient is then
//   P = kappa_y |y| + kappa_v |v| + kappa_F |e_F|
//     <= (kappa_y + kappa_F |g_y|) |y| + (kappa_v + kappa_F |g_v|) |v| + kappa_F (|d| + |e_f|),
// with d the force error the linear model does not carry (|d| <= eps_F, as before) and e_f the
// part of the other poles (the force pole, and the spool's with valve dynamics), each mode i
// contributing V_i W_i x[0] z_i^n; its (y, v, e_F) entries are folded in with the kappas:
// phi_f(n) <= sum_i kappa . |V_i W_i x[0]| max_i |z_i|^n (sampled_model.h). Budget (residual.h,
// SwitchBackBudget): kappa_F eps_F for d, kappa_F eps_F for the force pole (the width is at
// least T_f = Ts ln(phi_f(0) / (kappa_F eps_F)) / ln(1 / max|z_i|), the level kappa_F eps_F floored
// at 1e-3 N), and a third of the rest for each of y and v:
//   eps_y = (F_tol - 2 kappa_F eps_F) / (3 (kappa_y + kappa_F |g_y|)),
//   eps_v = (F_tol - 2 kappa_F eps_F) / (3 (kappa_v + kappa_F |g_v|)).
// The remaining third is the margin for what the continuous kappa bound does not see (the
// position law sampled at Ts, the plant between samples). T_res bounds |y| <= eps_y and
// |v| <= eps_v for every t >= T_res under |d| <= eps_F, so P <= F_tol at any switch after
// max(T_res, T_f). The paper model keeps g = 0 and no force pole (it has no force state).
//
// Dry friction (issue 14). The sampled model is linearised with the friction removed from the
// plant and the model: h(v) = level tanh(v / v_t) has the slope F_S / v_t at v = 0 (20 N s/m per
// 0.02 N of F_S at v_t = 1 mm/s), a damper the residual motion does not feel once |v| >> v_t;
// linearised, it shortened the dead zone (0.09 N of identified friction made b_eff 232 instead
// of 140 N s/m). With the friction in the controllers' model, the load feels it as it is
// (friction.h: the sampled loop's prediction cancels the reaction it would otherwise add), a
// force opposing the motion of magnitude <= F_S. Such a force only takes energy out of each
// half cycle (the turning-point amplitudes obey A_{n+1} = q A_n - (1 + q) F / k <= q A_n, the
// Den Hartog recurrence with viscous damping; above critical damping the approach to the
// shifted centre F / k is the linear one from a smaller distance), and the load comes to rest in
// the band |k (y - y_sp)| <= F_S. Hence, with E_i the frictionless worst-case envelopes,
//   |y - y_sp| <= E_y(t) + X_b,   |v| <= E_v(t),   X_b = F_S / k  (friction_band),
// and the switch-back budget holds after the frictionless T_res computed with eps_y - X_b in
// place of eps_y. When the band does not fit (X_b >= eps_y) no dead zone alone is within F_tol:
// that is reported infeasible, and the re-initialised switch-back (supervisor.h) takes the
// offset instead. (The tanh regularisation lets a load "at rest" creep at |v| of the order of
// v_t inside the band; a real seal sticks. friction.h bounds the time to enter a tolerance set
// around the band and recognises the loops where the friction the load feels is negative.)
#pragma once

#include <string>

#include <Eigen/Core>

#include "bumpless/core/controllers.h"
#include "bumpless/core/params.h"
#include "bumpless/core/residual.h"
#include "bumpless/core/supervisor.h"

namespace bumpless {

/// What the analytic policy needs for one force phase.
struct AnalyticDeadZoneModel {
  ResidualModelKind kind = ResidualModelKind::kSampled;
  double y_sp = 0.0;              // static-phase position [m]
  double F0 = 0.0;                // static force L(y_sp, 0) [N]
  ResidualLoad load;              // (M_eff, b_eff, k) or (M, b, k)
  PeakGains kappa;                // peak gains of the position loop at the switch back
  ResidualTolerances tolerances;  // eps_y [m], eps_v [m/s], eps_F [N]
  Eigen::Matrix<double, 2, 3> slow_projection = Eigen::Matrix<double, 2, 3>::Zero();
  // (y0, v0, e_F0) -> (y0_eff, v0_eff); paper: [I 0]
  std::string unusable;        // non-empty: the sampled loop gives no residual model
                               // (unstable, or no positive M_eff, b_eff); why. Every
                               // width is then infeasible.
  ForceErrorGain force_gain;   // e_F = g (y - y_sp, v) on the slow subspace; paper: 0
  FastModes fast;              // the other poles' part of the transient; paper: none
  double Ts = 0.0;             // control period [s]
  double friction_band = 0.0;  // X_b = F_S / k of the model: where the load rests [m]
};

/// @throws std::invalid_argument on invalid input (field named).
AnalyticDeadZoneModel PrepareAnalyticDeadZone(const PlantParams& model,
                                              const ControllerOptions& controller,
                                              const SwitchingOptions& switching, double y_sp,
                                              const PeakGains& kappa);
/// The same, computing the peak gains (about 0.1 ms).
AnalyticDeadZoneModel PrepareAnalyticDeadZone(const PlantParams& model,
                                              const ControllerOptions& controller,
                                              const SwitchingOptions& switching, double y_sp);

/// The analytic dead-zone width.
struct AnalyticDeadZone {
  double width = 0.0;  // max(T_res, T_f) - t_ZM [s]; +inf when infeasible
  bool feasible = false;
  ResidualState x_eff;     // the residual state the bound was computed from
  double fast_time = 0.0;  // T_f: the other poles' part of the transient is <= kappa_F eps_F [s]
  ConvergenceTime convergence;  // the closed form's details (T_y, T_v, root case, message)
};

/// Real-time: a 2x3 product and the closed-form bound. y0 = y(t_ZM) - y_sp [m],
/// v0 = v(t_ZM) [m/s], e_F0 = F(t_ZM) - F0 [N].
AnalyticDeadZone ComputeAnalyticDeadZone(const AnalyticDeadZoneModel& m, double y0, double v0,
                                         double e_F0);

/// The dead zone of the re-initialised switch back (supervisor.h): until the residual motion has
/// nearly come to rest, |v| <= min(rest_velocity, eps_v) [m/s] for all later t by the
/// frictionless worst-case envelope (the position anywhere: the path takes it; eps_v the
/// budget's velocity share, kappa_v eps_v <= F_tol / 3, which the path does not absorb: a load
/// still moving at the switch makes the path carry its velocity and acceleration out and back,
/// 2.8 N at k = 1e5 N/m, b = 2 sqrt(k M) with 1 mm/s, 0.85 N with eps_v = 0.44 mm/s), and the
/// other poles' part decayed. Friction in the model dissipates and only shortens it (see the
/// header).
AnalyticDeadZone ComputeRestDeadZone(const AnalyticDeadZoneModel& m, double y0, double v0,
                                     double e_F0, double rest_velocity);

/// A short description, e.g. "analytic (sampled: M_eff = 6.37 kg, b_eff = 99.8 N s/m)".
std::string Describe(const AnalyticDeadZoneModel& m);

}  // namespace bumpless
