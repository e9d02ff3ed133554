// Residual dynamics of the force loop and the convergence time T_res that sets the dead zone.
//
// DESIGN.md section 4 (it corrects the paper's eqs. 33-47). In the dead zone the force loop
// holds F_d = F0 and the uncontrolled mechanical part obeys, with x = (y - y_sp, v),
//
//   dx/dt = A x + B e_F,  A = [[0, 1], [-k/M, -b/M]],  B = (0, 1/M),  |e_F(t)| <= eps_F.
//
// (M, b) are the mechanical constants (the "paper" residual model) or (M_eff, b_eff) of the
// sampled force loop (the "sampled" model, sampled_model.h).
//
// Symbols and units
//
//   M [kg], b [N s/m], k [N/m]     residual load (ResidualLoad), all > 0
//   sigma = b / (2 M)   [1/s]      decay rate of the envelope
//   wn^2  = k / M       [1/s^2]    undamped natural frequency squared
//   mu    = sigma^2 - wn^2 [1/s^2] = (b^2 - 4 k M) / (4 M^2), sign of the discriminant
//   wd    = sqrt(-mu)   [1/s]      damped frequency (complex roots, mu < 0)
//   r     = sqrt(mu)    [1/s]      half the root spread (real roots, mu > 0)
//   ls = -sigma + r = -wn^2 / (sigma + r),  lf = -sigma - r  [1/s]   slow and fast real roots
//   x0 = (y0 [m], v0 [m/s])        residual state at t_ZM (ResidualState)
//   eps_y [m], eps_v [m/s], eps_F [N]   tolerances (ResidualTolerances)
//   G_y [m/N], G_v [m s^-1 N^-1]   L1 norms of the impulse responses (ImpulseGains)
//   delta_i = eps_i - eps_F G_i(inf)    margin left for the free response [m], [m/s]
//
// One formula for all three root cases
//
//   N = A + sigma I = [[sigma, 1], [-wn^2, -sigma]] satisfies N^2 = mu I, hence
//
//     exp(A t) = exp(-sigma t) (C(t) I + Sn(t) N),
//     (C, Sn) = (cos(wd t), sin(wd t) / wd)      mu < 0
//               (1, t)                           mu = 0
//               (cosh(r t), sinh(r t) / r)       mu > 0
//
//   with C' = mu Sn, Sn' = C. So the free response is
//     y(t) = e^{-sigma t} (C y0 + Sn (sigma y0 + v0)),
//     v(t) = e^{-sigma t} (C v0 - Sn (wn^2 y0 + sigma v0)),
//   the impulse response exp(A s) B = (h_y, h_v) = e^{-sigma s} (Sn, C - sigma Sn) / M, and
//   its primitives are F_y(t) = (1 - e^{-sigma t} (C + sigma Sn)) / k and h_y itself.
//   The code evaluates e^{-sigma t} cosh(r t) as (e^{ls t} + e^{lf t}) / 2 so nothing overflows.
//
// Impulse-response L1 norms (DESIGN.md table; derived from the zeros of h_i: h_y vanishes at
// n pi / wd, h_v at t0 + n pi / wd, and each lobe is q times the previous one):
//
//   q  = exp(-pi sigma / wd) (complex), 0 otherwise
//   t0 = atan2(wd, sigma) / wd | 1 / sigma | atanh(r / sigma) / r   (first zero of h_v)
//   G_y(inf) = (1/k) (1 + q) / (1 - q)                          (= 1/k for real/double roots)
//   G_v(inf) = 2 h_y(t0) / (1 - q) = 2 exp(-sigma t0) / (M wn (1 - q))    (all three cases:
//              h_y(t0) = e^{-sigma t0} / (M wn) because Sn(t0) = 1 / wn in every case)
//
//   These are one continuous function of b: t0 -> 1/sigma and q -> 0 at the double root.
//   The finite-horizon G_i(tau) = int_0^tau |h_i(s)| ds sums the complete lobes as a geometric
//   series and adds the partial last lobe from the primitives.
//
// Exact worst case. |x_i(tau)| <= E_i(tau) = |(exp(A tau) x0)_i| + eps_F G_i(tau) and the
// bang-bang e_F(s) = eps_F sign((exp(A tau) x0)_i) sign(h_i(tau - s)), 0 <= s <= tau, attains it
// at tau. So T*_i = sup{tau : E_i(tau) > eps_i}, finite iff delta_i > 0.
//
// Closed-form bounds T_i >= T*_i. Since G_i(tau) <= G_i(inf), |x_i(tau)| <= eps_i as soon as
// the free-response envelope is <= delta_i. Several envelopes are used, the smallest time kept:
//
//   (a) DESIGN.md's case formulas (levels delta below: delta_i, or the refined level):
//       complex  |x_i| <= R_i e^{-sigma t},  R1 = sqrt(y0^2 + ((sigma y0 + v0)/wd)^2),
//                R2 = sqrt(v0^2 + ((wn^2 y0 + sigma v0)/wd)^2)   (Cauchy-Schwarz),
//                T_i = max(0, ln(R_i / delta_i) / sigma);
//       real     |x_i| <= a_i e^{ls t},  a1 = (|lf| |y0| + |v0|)/(ls - lf),
//                a2 = (wn^2 |y0| + |lf| |v0|)/(ls - lf),  T_i = max(0, ln(a_i / delta_i) / |ls|).
//       Both blow up at the double root (1/wd, 1/(ls - lf) -> infinity): used literally they
//       make T jump to +infinity across b = 2 sqrt(k M).
//   (b) The double-root (Lambert W) form, generalised so that it is valid on BOTH sides:
//       |cos| <= 1, |sin(wd t)/wd| <= t, cosh(r t) <= e^{r t}, sinh(r t)/r <= t e^{r t}, hence
//         |x_i(t)| <= e^{-lambda t} (a_i + c_i t),   lambda = sigma - r (= |ls|) if mu > 0,
//                                                    lambda = sigma            if mu <= 0,
//         a1 = |y0|, c1 = |sigma y0 + v0|,  a2 = |v0|, c2 = |wn^2 y0 + sigma v0|
//       (c_i are the exact coefficients of (N x0)_i; DESIGN.md's sigma |y0| + |v0| and
//       sigma |v0| + sigma^2 |y0| are their triangle-inequality relaxations, also valid but
//       looser). The last crossing of e^{-lambda t} (a + c t) = delta is
//         T = -W_{-1}(-(lambda delta / c) e^{-lambda a / c}) / lambda - a / c
//       (substitute u = a + c t: u e^{-lambda u / c} = delta e^{-lambda a / c}; the last,
//       i.e. largest, u is on the W_{-1} branch; W_0 gives the first crossing). T = 0 when the
//       envelope's maximum over t >= 0 is <= delta.
//
//   (c) real side only, continuity: (b) with the slow rate sigma - r loses a factor e^{r t}
//       against the true e^{-sigma t} cosh(r t), i.e. O(sqrt(b - 2 sqrt(kM))) in T. With
//       sinh(x)/x <= cosh(x), |x_i(t)| <= e^{-sigma t} cosh(r t) (a_i + c_i t); on
//       [0, T_hi], T_hi = (b)'s time, cosh(r t) <= K = cosh(r T_hi), so
//         T_i^(c) = min(T_hi, last crossing of e^{-sigma t}(a_i + c_i t) = delta_i / K)
//       (beyond T_hi (b) holds). K - 1 = O(mu), so T^(c) is smooth across the double root.
//   (d) real roots, mode-separated: x_i = A_i e^{ls t} + B_i e^{lf t} with
//       y: A = (v0 - lf y0)/(ls - lf), B = (ls y0 - v0)/(ls - lf); v: A ls, B lf. With a share
//       theta of delta_i for the slow term, T = max(ln(|A|/(theta delta))/|ls|,
//       ln(|B|/((1 - theta) delta))/|lf|), theta in {0.5, 0.9, 0.99, 0.999}. DESIGN.md's (a)
//       puts the fast mode's amplitude on the slow rate: loose when the fast mode carries
//       most of x0 (heavily damped loads).
//
//   T_i = min of the bounds valid for the case: (b) (complex, double) or (b), (c) (real side),
//   plus (a) outside the double-root band |b^2 - 4kM| <= rel_tol 4kM (where (a) is
//   ill-conditioned), plus (d) for real roots. Each is a valid bound and continuous in b; (a)
//   and (d) grow like ln(1/|wd|), ln(1/r) towards the band, so the min is continuous across
//   the double root.
//
//   Refinement with the accumulated forced part: G_i(tau) <= G_i(T) for tau <= T, so if the
//   free-response envelope is <= eps_i - eps_F G_i(T_n) beyond T_{n+1} and the bound already
//   holds beyond T_n, it holds beyond T_{n+1}. Three such steps (each a G_i(T_n) and a new set
//   of crossings with that level) tighten the bound where T* is short against the slow
//   time constant. The result is still >= T*_i.

// Tolerances from an admissible switching peak (DESIGN.md section 4): with the triangular error
// system of the position law (controllers.h), A_e = [[-c1, 1, 0], [0, -c2, S/M], [0, 0, -c3]],
// C = (k - M c1 c2 - c1 (b - M (c1 + c2)), b - M (c1 + c2), S), and the initial errors produced
// by a unit residual d_y = (1, c1, (M c1 c2 - k)/S), d_v = (0, 1, (M (c1 + c2) - b)/S),
// d_F = (0, 0, 1/S), the force transient after the switch back is bounded by
// kappa_y |y - y_sp| + kappa_v |v| + kappa_F |e_F|, kappa_* = sup_{t >= 0} |C exp(A_e t) d_*|.
// eps_y = F_tol / (3 kappa_y), eps_v = F_tol / (3 kappa_v).
//
// Errors: invalid input (M, b, k <= 0, negative or NaN tolerances, NaN state) throws
// std::invalid_argument naming the field. An infeasible tolerance set (delta_i <= 0) is a
// result, not an exception: ConvergenceTime::status == kInfeasible with a message.
#pragma once

#include <array>
#include <complex>
#include <functional>
#include <string>
#include <string_view>
#include <vector>

#include <Eigen/Core>

#include "bumpless/core/controllers.h"
#include "bumpless/core/params.h"

namespace bumpless {

/// The second-order residual load [kg], [N s/m], [N/m]; requires M, b, k > 0.
struct ResidualLoad {
  double M = 0.0;  // (effective) mass [kg]
  double b = 0.0;  // (effective) viscous coefficient [N s/m]
  double k = 0.0;  // stiffness [N/m]
};

/// Convergence tolerances: |y - y_sp| <= eps_y [m], |v| <= eps_v [m/s], force bound eps_F [N].
struct ResidualTolerances {
  double eps_y = 0.0;  // [m]
  double eps_v = 0.0;  // [m/s]
  double eps_F = 0.0;  // [N]
};

/// Residual state at the start of the dead zone: y0 = y(t_ZM) - y_sp [m], v0 = v(t_ZM) [m/s].
struct ResidualState {
  double y0 = 0.0;  // [m]
  double v0 = 0.0;  // [m/s]
};

/// Relative band on the discriminant inside which the roots count as double (see the header).
inline constexpr double kDoubleRootRelTol = 1e-6;

/// Throws std::invalid_argument naming the field: M, b, k must be finite and > 0.
void Validate(const ResidualLoad& load, std::string_view prefix = "load");
/// Throws std::invalid_argument naming the field: eps_* must be finite and >= 0.
void Validate(const ResidualTolerances& tol, std::string_view prefix = "tolerances");
/// Throws std::invalid_argument naming the field: y0, v0 must be finite.
void Validate(const ResidualState& x0, std::string_view prefix = "x0");

enum class RootCase { kComplex, kDouble, kReal };

/// Root case of M s^2 + b s + k: kDouble when |b^2 - 4kM| <= rel_tol * 4kM.
/// @throws std::invalid_argument on an invalid load or rel_tol < 0.
RootCase ClassifyRoots(const ResidualLoad& load, double rel_tol = kDoubleRootRelTol);

/// The two components of the residual state.
enum class ResidualComponent : int { kPosition = 0, kVelocity = 1 };

/// L1 norms of the impulse responses exp(A s) B, over [0, tau] or [0, inf).
struct ImpulseGains {
  double G_y = 0.0;  // int |h_y| [m/N]
  double G_v = 0.0;  // int |h_v| [m s^-1 N^-1]
};

/// G_y(inf), G_v(inf) (DESIGN.md section 4 table). @throws std::invalid_argument.
ImpulseGains ImpulseResponseL1(const ResidualLoad& load);
/// G_y(tau), G_v(tau) for tau >= 0 [s]. @throws std::invalid_argument (also tau < 0 or NaN).
ImpulseGains ImpulseResponseL1(const ResidualLoad& load, double tau);

/// Free response exp(A tau) x0 = (y [m], v [m/s]) at tau >= 0 [s].
Eigen::Vector2d FreeResponse(const ResidualLoad& load, const ResidualState& x0, double tau);
/// Impulse response exp(A s) B = (h_y [m/(N s)], h_v [m/(N s^2)]) at s >= 0 [s].
Eigen::Vector2d ImpulseResponse(const ResidualLoad& load, double s);

/// Worst-case envelope E_i(tau) = |(exp(A tau) x0)_i| + eps_F G_i(tau): the largest |x_i(tau)|
/// any |e_F| <= eps_F can produce ([m] for kPosition, [m/s] for kVelocity).
double WorstCaseEnvelope(const ResidualLoad& load, double eps_F, const ResidualState& x0,
                         ResidualComponent component, double tau);

/// Last crossing of the envelope exp(-lambda t) (a + c t) with the level delta: the largest
/// t >= 0 with exp(-lambda t)(a + c t) = delta, through W_{-1}; 0 if the envelope is <= delta
/// for all t >= 0. Requires a, c >= 0, lambda, delta > 0 (units: a, delta in the unit of the
/// component, c in that unit per second, lambda [1/s]; result [s]).
double LambertWLastCrossing(double a, double c, double lambda, double delta);

enum class ConvergenceStatus {
  kFeasible,    // T, T_y, T_v are finite convergence times
  kInfeasible,  // delta_i <= 0 for some component: no finite T_res exists (see message)
};

/// Result of a convergence-time computation. Times are relative to t_ZM: T is the dead-zone
/// width. An infeasible component has T_i = +infinity (a dead zone that never ends, the safe
/// side), and T = +infinity; never read T without checking ok().
struct ConvergenceTime {
  ConvergenceStatus status = ConvergenceStatus::kInfeasible;
  double T = 0.0;                                             // max(T_y, T_v) [s]
  double T_y = 0.0;                                           // position component [s]
  double T_v = 0.0;                                           // velocity component [s]
  ResidualComponent dominant = ResidualComponent::kPosition;  // argmax of (T_y, T_v)
  RootCase root_case = RootCase::kComplex;
  double delta_y = 0.0;  // eps_y - eps_F G_y(inf) [m]
  double delta_v = 0.0;  // eps_v - eps_F G_v(inf) [m/s]
  std::string message;   // empty when feasible; names the component and numbers otherwise
  bool ok() const { return status == ConvergenceStatus::kFeasible; }
};

/// Closed-form bound T_i >= T*_i (see the header). Real-time: no allocation when feasible.
/// @throws std::invalid_argument on invalid input.
ConvergenceTime ClosedFormConvergenceTime(const ResidualLoad& load, const ResidualTolerances& tol,
                                          const ResidualState& x0,
                                          double rel_tol = kDoubleRootRelTol);

/// Options of the exact 1-D search.
struct ExactSearchOptions {
  double time_tolerance = 1e-9;    // bisection stops when the bracket is shorter [s]
  int points_per_time_scale = 64;  // grid points per min(pi / wd, 1 / lambda) [1]
  // The scan covers [0, horizon_factor * T_closed + horizon_decay / lambda] so that the
  // exact search checks the closed form instead of trusting it.
  double horizon_factor = 2.0;  // [1]
  double horizon_decay = 20.0;  // [1] (time constants)
};

/// Exact worst case T*_i = sup{tau : E_i(tau) > eps_i} by scan + local-maximum refinement +
/// bisection of the last crossing (to options.time_tolerance; the upper end is returned).
/// @throws std::invalid_argument on invalid input.
ConvergenceTime ExactConvergenceTime(const ResidualLoad& load, const ResidualTolerances& tol,
                                     const ResidualState& x0,
                                     const ExactSearchOptions& options = {});

/// A piecewise-constant force error: value[j] on [t[j], t[j+1]), value.back() for t >= t.back().
struct PiecewiseConstantForce {
  std::vector<double> t;              // breakpoints, t[0] = 0, strictly increasing [s]
  std::vector<double> value;          // force error on each piece [N]
  double operator()(double s) const;  // e_F(s) [N]; 0 before t[0] or when empty
};

/// The bang-bang force error that makes |x_i(tau)| = E_i(tau) (the worst case at tau):
/// e_F(s) = eps_F sign((exp(A tau) x0)_i) sign(h_i(tau - s)) on [0, tau], 0 afterwards.
/// Breakpoints are at tau - z for the zeros z of h_i in (0, tau).
PiecewiseConstantForce WorstCaseForceError(const ResidualLoad& load, double eps_F,
                                           const ResidualState& x0, ResidualComponent component,
                                           double tau);

/// Samples of the residual model.
struct ResidualTrajectory {
  std::vector<double> t;           // [s]
  std::vector<Eigen::Vector2d> x;  // (y - y_sp [m], v [m/s])
};

/// Largest number of samples t_end / dt a SimulateResidual stores (1e8: 2.4 GB) [-].
inline constexpr double kMaxResidualSamples = 1e8;

/// Exact simulation of dx/dt = A x + B e_F under a piecewise-constant e_F (closed-form step
/// x <- exp(A h) x + Gamma(h) e, residual_step.h, split at every breakpoint), sampled every dt
/// [s] on [0, t_end]. @throws std::invalid_argument on invalid input, dt <= 0, t_end < 0 or
/// t_end / dt > kMaxResidualSamples ("simulate.dt").
ResidualTrajectory SimulateResidual(const ResidualLoad& load, const ResidualState& x0,
                                    const PiecewiseConstantForce& e_F, double t_end, double dt);

/// The same under an arbitrary e_F(t) [N], held at its mid-step value e_F(t + dt/2) over each
/// step of length dt (exact for inputs constant on the grid, O(dt^2) otherwise).
ResidualTrajectory SimulateResidual(const ResidualLoad& load, const ResidualState& x0,
                                    const std::function<double(double)>& e_F, double t_end,
                                    double dt);

/// The error system of the position law after the switch back (DESIGN.md section 4).
struct PositionErrorSystem {
  Eigen::Matrix3d A_e;   // [[-c1, 1, 0], [0, -c2, S/M], [0, 0, -c3]] (units per entry)
  Eigen::RowVector3d C;  // force output row [N/m, N s/m, m^2]
  Eigen::Vector3d d_y;   // errors per unit y - y_sp [1, 1/s, Pa/m]
  Eigen::Vector3d d_v;   // errors per unit v [s, 1, Pa s/m]
  Eigen::Vector3d d_F;   // errors per unit e_F [0, 0, 1/m^2]
};

/// Builds A_e, C, d_* from M, b, k, S of `plant` and c1, c2, c3.
/// @throws std::invalid_argument on an invalid plant or non-positive gains.
PositionErrorSystem BuildPositionErrorSystem(const PlantParams& plant, const PositionGains& gains);

/// sup_{t >= 0} |C exp(A_e t) d| [unit of C d]: dense grid over 40 slowest time constants,
/// then golden-section refinement around the best grid point. `t_peak` receives the argmax.
double PeakGain(const PositionErrorSystem& system, const Eigen::Vector3d& d,
                double* t_peak = nullptr);

/// The three peak gains and where they are attained.
struct PeakGains {
  double kappa_y = 0.0;  // [N/m]
  double kappa_v = 0.0;  // [N s/m]
  double kappa_F = 0.0;  // [1], >= 1 since C d_F = 1
  double t_y = 0.0;      // argmax [s]
  double t_v = 0.0;      // [s]
  double t_F = 0.0;      // [s]
};

PeakGains ComputePeakGains(const PlantParams& plant, const PositionGains& gains);

/// eps_y = F_tol / (3 kappa_y) [m], eps_v = F_tol / (3 kappa_v) [m/s], eps_F passed through [N].
/// @throws std::invalid_argument if F_tol <= 0, eps_F < 0 or a kappa is not > 0.
ResidualTolerances TolerancesFromPeak(const PeakGains& kappas, double F_tol, double eps_F);

/// The force error the residual motion carries: on the slow (mechanical) subspace of the
/// sampled force loop, e_F = g_y (y - y_sp) + g_v v (dead_zone.h derives it).
struct ForceErrorGain {
  double g_y = 0.0;  // [N/m]
  double g_v = 0.0;  // [N s/m]
};

/// The sampled loop's poles other than the mechanical pair (the force pole, the spool's) and
/// their part of the state: mode i maps the completed (y0, v0, e_F0) at t_ZM to its (y, v, e_F)
/// contribution V_i W_i x[0] at n = 0, which decays as z_i^n (sampled_model.h builds them).
struct FastModes {
  static constexpr int kMax = 4;
  int count = 0;
  std::array<double, kMax> rate{};           // |z_i| [1], < 1 for a stable loop
  std::array<Eigen::Matrix3cd, kMax> map{};  // (y0 [m], v0 [m/s], e_F0 [N]) -> (y, v, e_F)
  /// sum_i kappa_y |y_i| + kappa_v |v_i| + kappa_F |e_F,i| at n = 0 [N].
  double Transient(const PeakGains& kappa, const Eigen::Vector3d& x0) const;
  double SlowestRate() const;  // max_i |z_i| [1] (0 without modes)
};

/// The sound switch-back budget (issue 14; dead_zone.h derives it). At the switch back the
/// transient is bounded by kappa_y |y| + kappa_v |v| + kappa_F |e_F| with e_F = g_y y + g_v v + d,
/// |d| <= eps_F the force error the residual model does not carry, so it is <= F_tol whenever
///   |y| <= eps_y = (F_tol - 2 kappa_F eps_F) / (3 (kappa_y + kappa_F |g_y|)),
///   |v| <= eps_v = (F_tol - 2 kappa_F eps_F) / (3 (kappa_v + kappa_F |g_v|)),
/// (one share of eps_F for d, one for the decaying force pole, one third of the rest for each of
/// y and v and one third left for the sampling between the switch and its effect). With g = 0 and
/// eps_F = 0 it is TolerancesFromPeak. A budget with nothing left (F_tol <= 2 kappa_F eps_F)
/// gives eps_y = eps_v = 0: the convergence time is then infeasible, which is reported as such.
/// @throws std::invalid_argument if F_tol <= 0, eps_F < 0, a kappa is not > 0 or g is not finite.
ResidualTolerances SwitchBackBudget(const PeakGains& kappas, double F_tol, double eps_F,
                                    const ForceErrorGain& g);

}  // namespace bumpless
