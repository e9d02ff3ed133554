// The verifier: tries to break the analytic bounds numerically with Ipopt (DESIGN.md section 7,
// "Verification"; the bounds are those of section 4).
//
// 1. Convergence time T_res. The claim of a bound T(p) on a box of parameters p is
//      |x_i(tau)| <= eps_i  for every tau >= T(p), every |e_F| <= eps_F, i in {y, v},
//    with x the residual state of dx/dt = A x + B e_F, A = [[0, 1], [-k/M, -b/M]],
//    B = (0, 1/M), x(0) = x0 = (y0, v0) (residual.h). The verifier maximises the violation
//      V_{i,s}(p, tau, w) = s x_i(tau) - eps_i,    s = +1 or -1 (|.| split into two smooth
//                                                   sub-problems), i = y or v,
//    over
//      p = (k [N/m], M [kg], b [N s/m] or zeta [1], y0 [m], v0 [m/s], eps_F [N]) in the box,
//      tau = T(p) + s_tau,  0 <= s_tau <= horizon [s],
//      e_F = eps_F w_j on the j-th of N equal intervals of [0, tau],  -1 <= w_j <= 1,
//    where x(tau) is the exact discretisation x_{j+1} = Phi(h) x_j + Gamma(h) e_j, h = tau / N,
//      Phi(h) = exp(A h) = e^{-sigma h} (C I + Sn (A + sigma I)),  Gamma(h) = int_0^h exp(A s) B ds
//    (the closed form of residual.h, written here on Eigen::AutoDiffScalar so that the
//    derivatives in k, M, b, y0, v0, eps_F and tau are exact; the derivatives in w come from
//    the adjoint lambda_j = Phi^T lambda_{j+1}, lambda_N = s e_i; dT/dp by central finite
//    differences of the bound, which is a black box). Ipopt works on coordinates scaled to
//    [0, 1] (box, s_tau) and on the violation relative to eps_i.
//
//    The Hessian is given too: V is linear in w, so it is the dense block of the 7 coordinates
//    (p, s_tau) -- second derivatives in q = (p, tau) by nested automatic differentiation,
//    chained through tau = T(p) + s_tau with d2T/dp2 by central differences of the bound --
//    and the block w x (p, s_tau), the adjoint differentiated in q. Each sub-problem is solved
//    by Newton's method (Ipopt, exact Hessian) for at most exact_hessian_iterations
//    iterations, then, if that did not converge (kinks of the bound, a bound attained along a
//    ridge), again from the same start with Ipopt's quasi-Newton approximation
//    (ipopt_adapter.h).
//
//    The weights are eliminated (WeightFormulation::kEliminated, the default; issue 15). With
//    mu_N = s e_i, mu_j = Phi^T mu_{j+1} (the adjoint) and g_j = e_i^T Phi^{N-1-j} Gamma,
//      V_{i,s}(p, tau, w) = s e_i^T Phi^N x0 + eps_F sum_j s g_j w_j - eps_i,
//    affine in w for fixed (p, tau), and eps_F >= 0: over the box [-1, 1]^N its maximum is at
//    the vertex w_j = sign(s g_j) (any w_j where g_j = 0), so
//      V*_{i,s}(p, tau) = max_w V = s e_i^T Phi^N x0 + eps_F sum_j |g_j| - eps_i,
//    and max over (p, tau, w) of V = max over (p, tau) of V*: the same optimum, attained at
//    w(p, tau) = sign(s g(p, tau)). Ipopt then sees 7 variables (p, s_tau) instead of 7 + N:
//    a 7 x 7 Hessian and KKT system per iteration instead of 7 N more entries, and no
//    barrier terms of N weights pushed to their bounds. V* is smooth except where a g_j changes sign, and
//    there it is the larger of the two adjacent smooth pieces V(p, tau, w), a kink
//    that only raises V*: a local maximiser of V* is a local maximiser of every piece that
//    attains it, hence a first-order point of the weights-as-variables problem too (whose
//    KKT conditions put w_j at sign(s g_j) wherever g_j != 0). Ipopt is given the gradient and
//    Hessian of the piece w(p, tau), the exact gradient of V* wherever it is differentiable
//    (Danskin). g is evaluated at eps_F = 1 for the signs, so they are defined (and the
//    one-sided derivative in eps_F is sum |g_j|) at eps_F = 0. kVariables keeps the weights
//    as Ipopt's variables (7 + N, started at the same bang-bang signs): the reference
//    formulation, for tests. Measured on the shipped boxes (closed form / 1.5, 4 starts,
//    verifier_test EliminatedAndVariableWeightsFindTheSameWorstCase): the same minimum margins
//    to 1e-6 but where the reference stops short.
//
//    A piecewise-constant e_F on N intervals is an inner approximation of the bang-bang worst
//    case of residual.h: every violation found is real (it is re-simulated), but the grid's
//    worst case is slightly below the continuous one. The report therefore also gives, at the
//    worst point, the continuous worst-case margin eps_i - WorstCaseEnvelope(p, tau).
//
// 2. Peak gains kappa. The claim is, for every t >= 0, y, v, e in the box,
//      |C exp(A_e t) (d_y y + d_v v + d_F e)| <= kappa_y |y| + kappa_v |v| + kappa_F |e|
//    (residual.h, PositionErrorSystem). The claim is homogeneous in (y, v, e), so the
//    verifier maximises the relative violation
//      C exp(A_e t) (d_y y + d_v v + d_F e) / (kappa_y |y| + kappa_v |v| + kappa_F |e|) - 1
//    over t in [0, 40 / min(c1, c2, c3)] and each of the 8 sign orthants of (y, v, e) (in an
//    orthant |.| is linear; the opposite sign of the output is the opposite orthant). The
//    plant stiffness k is drawn per start from its range, not optimised: kappa is a sup
//    computed by a grid search, not worth differentiating in k. The Hessian in (t, y, v, e)
//    is given (C A^2 exp(A_e t) e0 and the quotient rule, verifier_peak_gains.cc), so each
//    orthant is solved by Newton like the T_res sub-problems (issue 15: a third of the CPU
//    time of the quasi-Newton solve).
//
// Multi-start: `starts` initial points from std::mt19937_64(seed) (the seed is echoed); each
// start runs every sub-problem (4 for T_res: i x s; 8 orthants for kappa) from the same
// point. A start has converged when all of its sub-problems did (Ipopt Solve_Succeeded or
// Solved_To_Acceptable_Level). Every evaluation is tracked, so a non-converged solve can still
// produce a counterexample.
//
// Verdicts:
//   kFalsified    a point with violation > 0 whose plain re-simulation (SimulateResidual with
//                 the found e_F on a grid of resimulation_steps_per_interval steps per
//                 interval; for kappa, RK4 of the error system) confirms a violation > 0;
//                 the reported margin is the re-simulated one.
//   kHolds        every start converged and no violation was found: margin >= 0, or within
//                 rounding (1e-9 eps_i) of 0 where the bound is attained (tight).
//   kInconclusive otherwise: not every start converged, or Ipopt and the re-simulation
//                 disagree on a violation. A failed solve never yields kHolds.
// A bound that returns +infinity at a point ("no finite T_res exists", the safe side) makes no
// claim there; such a start counts as vacuous (converged, nothing to attack). A box where
// every start is vacuous gives kHolds with a message saying so.
//
// Units: margins in m (position), m/s (velocity), N (kappa). Validity: the linear residual
// model of section 4; the nonlinear loop is checked separately (simulation_check.h).
//
// Thread safety: every Ipopt solve takes one process-wide mutex (Ipopt 3.11 with MUMPS is not
// thread-safe), so concurrent calls are correct but serialised. The library never prints.
#pragma once

#include <cmath>
#include <cstdint>
#include <functional>
#include <optional>
#include <string>
#include <string_view>
#include <vector>

#include "bumpless/core/controllers.h"
#include "bumpless/core/params.h"
#include "bumpless/core/residual.h"
#include "bumpless/core/supervisor.h"

namespace bumpless::optim {

/// A T_res bound under test: the dead-zone width T [s] for (load, tolerances, x0), or
/// +infinity when it claims that no finite T_res exists. Must be callable concurrently.
using ConvergenceBound =
    std::function<double(const ResidualLoad&, const ResidualTolerances&, const ResidualState&)>;

/// The corrected closed form, through ComputeAnalyticDeadZone (dead_zone.h: the one function
/// every analytic width comes from) with the residual state taken as given (identity
/// projection, e_F0 = 0): ClosedFormConvergenceTime(load, tol, x0).T.
ConvergenceBound CorrectedClosedFormBound();

/// A mutation: the paper's case-1 formulas as printed (eqs. 40 and 41) for complex roots,
///   T_1 = -(1/|d|) ln | (eps_y - 2 eps_F / (M |d| |Gamma|)) / phi_1 |,
///   phi_1 = 2 eps_F / (M |d| |Gamma|) - 2 |y0| |lambda| / |Gamma| - 2 |v0| / |Gamma|,
///   T_2 = -(1/|d|) ln | (eps_v - 2 eps_F |lambda| / (M |d| |Gamma|)) / phi_2 |,
///   phi_2 = 2 |lambda| eps_F / (M |d| |Gamma|) - 2 lambda^2 |y0| / |Gamma| - 2 |lambda v0| / |Gamma|,
/// d = -sigma, |lambda| = wn, Gamma = 1 / (lambda_2 - lambda_1), |Gamma| = 1 / (2 wd),
/// T = max(0, T_1, T_2). The absolute value inside the log makes it finite where no finite
/// T_res exists (the paper's own tolerances). Other root cases: the corrected closed form.
ConvergenceBound PaperPrintedCaseOneBound();

/// A mutation: `bound` times `factor` (e.g. 1 / 1.5).
ConvergenceBound ScaledBound(ConvergenceBound bound, double factor);

/// A closed interval [lo, hi]; lo == hi fixes the coordinate.
struct Range {
  double lo = 0.0;
  double hi = 0.0;
};

/// How the box gives the damping.
enum class DampingCoordinate {
  kViscous,  // b [N s/m]
  kRatio,    // zeta [1], b = 2 zeta sqrt(k M) (zeta = 1 is the double root)
};

/// The declared box of a T_res verification. Tolerances eps_y, eps_v are fixed per box.
struct ResidualBox {
  std::string name;
  Range k;  // [N/m], > 0
  Range M;  // [kg], > 0
  DampingCoordinate damping = DampingCoordinate::kViscous;
  Range b;               // [N s/m] (kViscous) or [1] (kRatio), > 0
  Range y0;              // [m]
  Range v0;              // [m/s]
  Range eps_F;           // [N], >= 0
  double eps_y = 0.0;    // [m], > 0
  double eps_v = 0.0;    // [m/s], > 0
  double horizon = 0.0;  // tau in [T, T + horizon] [s]; 0: 10 slowest time constants
                         // (1 / |slowest root|, largest over the box corners)
};

/// @throws std::invalid_argument naming the field ("box.k.lo: ...").
void Validate(const ResidualBox& box, std::string_view prefix = "box");

/// The declared box of a peak-gain verification.
struct PeakGainBox {
  std::string name;
  PlantParams plant;    // M, b, S of the plant the position loop acts on
  PositionGains gains;  // c1, c2, c3 [1/s]
  Range k;              // plant stiffness [N/m], drawn per start
  Range y;              // y - y_sp [m]
  Range v;              // [m/s]
  Range e_F;            // [N]
};

/// @throws std::invalid_argument naming the field.
void Validate(const PeakGainBox& box, std::string_view prefix = "box");

/// The kappa bound under test (e.g. ComputePeakGains). Must be callable concurrently.
using PeakGainBound = std::function<PeakGains(const PlantParams&, const PositionGains&)>;

/// ComputePeakGains.
PeakGainBound ComputedPeakGainBound();

/// How a T_res sub-problem treats the force weights w (see 1. above).
enum class WeightFormulation {
  kEliminated,  // maximised in closed form, w = sign(s g(p, tau)): Ipopt sees (p, s_tau)
  kVariables,   // Ipopt's variables, -1 <= w_j <= 1, with (p, s_tau)
};

struct VerifierOptions {
  int starts = 8;                     // initial points (each runs every sub-problem), >= 1
  std::uint64_t seed = 1;             // std::mt19937_64 seed of the initial points
  int intervals = 64;                 // N: pieces of e_F over [0, tau], >= 1
  int max_iterations = 400;           // Ipopt max_iter per sub-problem (both solves), >= 1
  int exact_hessian_iterations = 60;  // of them, the exact-Hessian (Newton) solve's, >= 0;
                                      // 0: quasi-Newton only
  // Ipopt's stopping tests on the scaled problem (coordinates in [0, 1], objective
  // violation / eps_i): tol, or acceptable_tol held for acceptable_iterations iterations. A
  // first-order residual of 1e-3 there is 1e-3 eps_i per unit of the box: far below the
  // margins that decide a verdict, which are re-simulated anyway.
  double tolerance = 1e-6;                   // Ipopt tol
  double acceptable_tolerance = 1e-3;        // Ipopt acceptable_tol
  int acceptable_iterations = 5;             // Ipopt acceptable_iter
  double max_cpu_time = 30.0;                // Ipopt max_cpu_time per sub-problem [s]
  int resimulation_steps_per_interval = 16;  // re-simulation grid: dt = tau / (N * this)
  int vacuous_retries = 16;                  // draws per start until the bound claims a finite T
  // T_res: the force weights eliminated by their closed-form maximum (the default; 7
  // variables per sub-problem), or Ipopt's variables (7 + N; the reference formulation).
  WeightFormulation weights = WeightFormulation::kEliminated;
};

/// @throws std::invalid_argument naming the field.
void Validate(const VerifierOptions& options, std::string_view prefix = "options");

enum class Verdict { kHolds, kFalsified, kInconclusive };

/// Outcome of one Ipopt sub-problem, mapped from Ipopt's ApplicationReturnStatus.
enum class SolveStatus {
  kConverged,       // Solve_Succeeded
  kAcceptable,      // Solved_To_Acceptable_Level
  kIterationLimit,  // Maximum_Iterations_Exceeded
  kCpuTimeLimit,    // Maximum_CpuTime_Exceeded
  kStepFailure,     // Search_Direction_Becomes_Too_Small, Restoration_Failed,
                    // Error_In_Step_Computation
  kDiverging,       // Diverging_Iterates
  kInvalidNumber,   // Invalid_Number_Detected
  kSetupFailure,    // Invalid_Option, Invalid_Problem_Definition, Not_Enough_Degrees_Of_Freedom
  kInternalError,   // anything else
  kVacuous,         // not solved: the bound claims no finite T_res at every draw of the start
};

/// "holds", "falsified", "inconclusive"; "converged", "acceptable", "iteration_limit", ...
std::string_view ToString(Verdict v);
std::string_view ToString(SolveStatus s);
/// kConverged, kAcceptable and kVacuous.
bool IsConverged(SolveStatus s);

/// One sub-problem of one start.
struct SubProblemReport {
  int start = 0;        // 0-based start index
  int sub_problem = 0;  // T_res: 2 i + (s < 0); kappa: orthant bits (y, v, e)
  SolveStatus status = SolveStatus::kInternalError;
  std::string message;               // Ipopt's status name and meaning
  int iterations = 0;                // of both solves
  int exact_hessian_iterations = 0;  // of them, Newton's (exact Hessian)
  bool quasi_newton = false;         // the quasi-Newton solve ran (Newton did not converge)
  double violation = 0.0;            // best violation seen in this solve [m, m/s or N]
};

/// A point of the T_res search and what happens there.
struct ResidualPoint {
  ResidualLoad load;              // M [kg], b [N s/m], k [N/m]
  ResidualState x0;               // y0 [m], v0 [m/s]
  ResidualTolerances tolerances;  // eps_y [m], eps_v [m/s], eps_F [N]
  double T_bound = 0.0;           // the bound under test at this point [s]
  double tau = 0.0;               // the time attacked, >= T_bound [s]
  ResidualComponent component = ResidualComponent::kPosition;
  double sign = 1.0;           // s of the sub-problem
  PiecewiseConstantForce e_F;  // the force error found (N pieces on [0, tau]) [N]
};

/// A violation counts (is confirmed) only above this fraction of its limit eps_i: below it, the
/// state at a tight bound differs from the limit by rounding and integration error ("Verdicts").
inline constexpr double kConfirmRelative = 1e-9;

struct ConvergenceVerification {
  Verdict verdict = Verdict::kInconclusive;
  std::string message = "VerifyConvergenceBound was not called.";
  // Minimum margins over everything searched, eps_i - |x_i(tau)| (negative: violated).
  double margin_y = 0.0;  // [m]
  double margin_v = 0.0;  // [m/s]
  // The worst point (largest violation relative to eps_i) and its margins in its unit
  // (m for kPosition, m/s for kVelocity).
  ResidualPoint worst;
  double margin = 0.0;              // Ipopt's margin at `worst`
  double resimulated_margin = 0.0;  // eps_i - |x_i(tau)| by SimulateResidual at `worst`
  double envelope_margin = 0.0;     // eps_i - WorstCaseEnvelope at `worst` (continuous e_F)
  int starts_total = 0;
  int starts_converged = 0;  // including vacuous ones
  int starts_vacuous = 0;
  SolveStatus status = SolveStatus::kConverged;  // the first failure, or kConverged
  std::string status_message;                    // its message
  std::vector<SubProblemReport> sub_problems;
  int intervals = 0;        // N used for e_F on this box
  double horizon = 0.0;     // tau in [T, T + horizon] [s]
  VerifierOptions options;  // echoed (seed included)
  bool ok() const { return verdict == Verdict::kHolds; }
  /// The bound is attained at `worst`: its re-simulated margin is within kConfirmRelative of
  /// eps_i (eps_y for kPosition, eps_v for kVelocity), i.e. rounding.
  bool tight() const {
    const double eps = worst.component == ResidualComponent::kPosition ? worst.tolerances.eps_y
                                                                       : worst.tolerances.eps_v;
    return std::abs(resimulated_margin) <= kConfirmRelative * eps;
  }
};

/// Verifies `bound` on `box`. Deterministic for a given seed.
/// @throws std::invalid_argument on an invalid box or options.
ConvergenceVerification VerifyConvergenceBound(const ResidualBox& box,
                                               const ConvergenceBound& bound,
                                               const VerifierOptions& options = {});

/// A point of the kappa search.
struct PeakGainPoint {
  double k = 0.0;                      // plant stiffness [N/m]
  double t = 0.0;                      // time after the switch back [s]
  double y = 0.0, v = 0.0, e_F = 0.0;  // [m], [m/s], [N]
  PeakGains kappa;                     // the bound's gains at k
  double output = 0.0;                 // C exp(A_e t) (d_y y + d_v v + d_F e) [N]
  double bound = 0.0;                  // kappa_y |y| + kappa_v |v| + kappa_F |e| [N]
};

struct PeakGainVerification {
  Verdict verdict = Verdict::kInconclusive;
  std::string message = "VerifyPeakGains was not called.";
  PeakGainPoint worst;
  double margin = 0.0;              // bound - output at `worst` [N] (Ipopt)
  double resimulated_margin = 0.0;  // bound - |output| with the output from RK4 of the
                                    // error system [N]
  double relative_margin = 0.0;     // resimulated_margin / bound at `worst` [1] (the claim is
                                    // homogeneous: this is the scale-free margin)
  int starts_total = 0;
  int starts_converged = 0;
  SolveStatus status = SolveStatus::kConverged;
  std::string status_message;
  std::vector<SubProblemReport> sub_problems;
  VerifierOptions options;
  bool ok() const { return verdict == Verdict::kHolds; }
};

/// Verifies `bound` on `box`. Deterministic for a given seed.
/// @throws std::invalid_argument on an invalid box or options.
PeakGainVerification VerifyPeakGains(const PeakGainBox& box, const PeakGainBound& bound,
                                     const VerifierOptions& options = {});

namespace detail {

/// One T_res sub-problem's objective at a scaled point z (verifier.cc's coordinates: the box in
/// [0, 1]^6, s_tau in [0, 1], then the N force weights in [-1, 1]), with its gradient and its
/// dense Hessian (row-major, both triangles), as Ipopt is given them. For tests of the
/// derivatives; `sub_problem` as in SubProblemReport (2 i + (s < 0)).
/// options.weights chooses the formulation: kEliminated, z is the 7 head coordinates and the
/// weights are w(q) = sign(s g(q)); kVariables, z has the N weights after them.
struct SubProblemDerivatives {
  bool ok = false;               // false where f cannot be evaluated (no finite T)
  int intervals = 0;             // N
  double f = 0.0;                // -(s x_i(tau) - eps_i) / eps_i
  std::vector<double> gradient;  // size n = 7 (kEliminated) or 7 + N (kVariables)
  std::vector<double> hessian;   // n^2
  std::vector<double> weights;   // the N weights f was evaluated with (w(q), or z's)
};
/// @throws std::invalid_argument on an invalid box, options or sub_problem, or a z of the wrong
/// size (7, or 7 + the N that the box and options give; N = intervals of a
/// ConvergenceVerification).
SubProblemDerivatives EvaluateSubProblem(const ResidualBox& box, const ConvergenceBound& bound,
                                         const VerifierOptions& options, int sub_problem,
                                         const std::vector<double>& z);
/// N for the box, the bound and the options (as VerifyConvergenceBound chooses it).
int SubProblemIntervals(const ResidualBox& box, const ConvergenceBound& bound,
                        const VerifierOptions& options);

}  // namespace detail

// ---------------------------------------------------------------------------------------------
// Building boxes from a bench.

/// The grid points per coordinate of the boxes derived from a bench (ResidualLoadHull,
/// TolerancesOverStiffness, DeriveResidualBox): commissioning's and a box file's.
inline constexpr int kBoxGridSamples = 5;

/// The ranges of a residual model's (M, b) over a stiffness range: the hull of the values at
/// `samples` equally spaced stiffnesses of [k.lo, k.hi] (ends included) of `plant`. The sampled
/// model linearises the loop at y_sp [m] (AnalyseSampledForceLoop, plant = model: the spool
/// states of plant.valve included, the laws knowing the valve); the paper model is
/// (plant.M, plant.b) whatever k.
///
/// With `valve_bandwidth` [Hz] (issue 17: a box over the valve's bandwidth; plant.valve must
/// have spool dynamics), the hull is over the grid of `samples` stiffnesses times `samples`
/// equally spaced bandwidths of [lo, hi] (ends included), plant.valve_bandwidth set to each;
/// without it, at plant.valve_bandwidth. (A sampled hull: between the grid points M_eff, b_eff
/// are smooth in k and f_v on the boxes verified, but not proven monotone.)
struct LoadHull {
  Range M;  // [kg]
  Range b;  // [N s/m]
};

/// @throws std::invalid_argument naming the field: valve_bandwidth not finite, lo <= 0 or
///         hi < lo ("ResidualLoadHull.valve_bandwidth.lo: ..."), or given with a static valve;
///         from the sampled-model analysis.
LoadHull ResidualLoadHull(const PlantParams& plant, const ControllerOptions& controller,
                          ResidualModelKind kind, const Range& k, double y_sp,
                          int samples = kBoxGridSamples,
                          const std::optional<Range>& valve_bandwidth = std::nullopt);

/// Tolerances that keep the switch-back peak below F_tol [N] for every stiffness of the range:
/// the smallest eps_y, eps_v of the sound budget (residual.h, SwitchBackBudget; dead_zone.h
/// derives it) over `samples` stiffnesses of [k.lo, k.hi], each with the peak gains of `plant`
/// at that k and, for the sampled model, the force-error gain g of the sampled loop at y_sp [m]
/// (the paper model: g = 0). eps_F passed through. With `valve_bandwidth` [Hz], the smallest over
/// the stiffness x bandwidth grid as in ResidualLoadHull (same checks).
ResidualTolerances TolerancesOverStiffness(
    const PlantParams& plant, const ControllerOptions& controller, ResidualModelKind kind,
    const Range& k, double y_sp, double F_tol, double eps_F, int samples = kBoxGridSamples,
    const std::optional<Range>& valve_bandwidth = std::nullopt);

/// Which fields of a residual box DeriveResidualBox derives, and from what.
struct ResidualBoxDerivation {
  ResidualModelKind model = ResidualModelKind::kSampled;
  double y_sp = 0.0;            // static position of the sampled model's linearisation [m]
  bool load = true;             // M, b: the hull over k (ResidualLoadHull)
  bool tolerances = true;       // eps_y, eps_v: the smallest over k (TolerancesOverStiffness)
  double F_tol = 0.0;           // switch-back peak the tolerances keep below [N]
  double eps_F_reserved = 0.0;  // force error the tolerances leave room for [N]
  std::optional<Range> valve_bandwidth;  // [Hz]: over k x f_v; absent: plant.valve_bandwidth
  int samples = kBoxGridSamples;
};

/// The one derivation of a residual box's fields from the bench it is verified on (the boxes
/// around an identified bench, commissioning/boxes.h, and the fields a box file leaves out,
/// io/verification_boxes.h): sets box.M, box.b (d.load) and box.eps_y, box.eps_v
/// (d.tolerances) for box.k, the other fields as they are. @throws as ResidualLoadHull and
/// TolerancesOverStiffness.
void DeriveResidualBox(ResidualBox& box, const PlantParams& plant,
                       const ControllerOptions& controller, const ResidualBoxDerivation& d);

}  // namespace bumpless::optim
