// Sampled-data residual model: the force loop as it runs at Ts with a zero-order hold,
// linearised at the static-phase operating point, and the effective load it leaves.
//
// DESIGN.md section 3 ("Sampling matters: the apparent added mass"). The continuous residual
// model of the paper, M dv/dt = -k (y - y_sp) - b v + e_F with e_F decaying at K_f, ignores
// that the velocity feed-forward beta S (1/V1 + 1/V2) v is held for a sample while the mass
// accelerates. Sampled, the loop leaves e_F ~ -(Kh Ts / (2 K_f)) a: the load sees an added
// mass m_a ~ Kh Ts / (2 K_f) (Kh = beta S^2 (1/V1 + 1/V2)).
//
// Construction (nothing is re-derived by hand: the derivatives come from automatic
// differentiation, Eigen::AutoDiffScalar, of PlantDerivative, ForceLawNumerator, InvertValve):
//
//   operating point  x_op = EquilibriumState(plant, y_sp) = (y_sp, 0, p1, p2),
//                    F_d = F0 = LoadForce(plant, y_sp, 0), dF_d = 0, u_op = 0
//   plant            J = df/dx (4x4), Bu = df/du at u = 0 on the u >= 0 side   (plant params)
//   controller       K = du/dx (1x4) of u = InvertValve(num_F(x)), num_F >= 0 side
//                    (model params; the loop dF/dt = S num_F - Kh v is the same on both sides)
//   ZOH              exp([[J, Bu], [0, 0]] Ts) = [[Ad, Bd], [0, 1]]   (exact discretisation;
//                    the augmented matrix is diagonally balanced first, its entries span
//                    1 .. 1e10 in SI units)
//   closed loop      x[n+1] = Phi x[n],  Phi = Ad + Bd K   (the command computed from x[n] is
//                    held over [n Ts, (n+1) Ts))
//
// Reduction to (y, v, F). Change coordinates to z = P x = (y, v, F = S (p1 - p2),
// Sigma = p1 + p2). At the operating point u = 0 and v = 0, so
//   - every valve-flow derivative d(ra u psi)/dp_j = ra u dpsi/dp_j vanishes, and the chamber
//     terms d(beta/V_i)/dy (Q_i -+ S v) vanish: the plant's Jacobian has no column along
//     Sigma (dx/dSigma = (0, 0, 1/2, 1/2): the force S (p1 - p2) / M does not see it);
//   - num_F depends on p1, p2 only through F (in e_F and in the predicted acceleration), and
//     du/dp_j = (dnum/dp_j) / G at num = 0 (the derivative of 1/G is multiplied by num = 0),
//     so K has no component along Sigma either.
// Hence P J P^-1 and P Phi P^-1 are block lower-triangular: (y, v, F) evolve on their own and
// drive the sum mode, which is a pure integrator (eigenvalue z = 1, J's Sigma column is zero)
// of no consequence for y, v, F. The 3x3 (y, v, F) block of P Phi P^-1 is the exact reduced
// model, not an approximation; `reduction_error` checks it (the 3x3 block keeps three of the
// four eigenvalues of Phi, the fourth is the sum mode).
//
// Effective load. The reduced model has three poles z_i; s_i = log(z_i) / Ts (principal
// complex log) are their continuous equivalents. The two slowest (smallest |s|) are the
// mechanical pair of M_eff s^2 + b_eff s + k, so
//   M_eff = k / (s1 s2),   b_eff = -(s1 + s2) M_eff,
// the third is the force pole (about -K_f). As Ts -> 0 with the law of DESIGN.md section 3 the
// force error decouples (de_F/dt = -K_f e_F) and (M_eff, b_eff) -> (M, b).
//
// Symbols and units: y [m], v [m/s], p1, p2 [Pa], F [N], u [V], Ts [s], s_i [1/s], z_i [1],
// M_eff [kg], b_eff [N s/m], k [N/m].
//
// Validity: small motions about a rest point inside the physical domain with the valve away
// from saturation. With a controller model different from the plant the law's output at the
// plant's rest point, u_op, need not vanish; the linearisation is then taken at the same point
// (and u_op is reported) but is only approximate.
//
// Spool dynamics (issue 17). With a first- or second-order valve (params.h ValveModel) the plant
// state carries x_v (and dx_v/dt): N = 5 or 6 states, and the same construction applies with
// J (N x N) and Bu (N) of the N-state PlantDerivative. At rest the spool is at 0, so u_flow = 0
// and the flow derivatives d/dp_j still vanish: in z = (y, v, F, x_v[, dx_v/dt], Sigma) the sum
// mode decouples as before and the reduced model is the (N - 1) x (N - 1) block of (y, v, F and
// the valve states). The laws see (y, v, p1, p2) only (K is zero on the valve columns); a law
// that knows of the valve does so through the model's constants (controllers.h).
// Mechanical pair. With N - 1 > 3 poles the two slowest need not be a pair: the mechanical pair
// is the slowest pole with its conjugate, or, if it is real, with the next real pole by |s|.
// Initial valve state for the dead zone (a derivation; DESIGN.md is silent): at t_ZM the spool is
// not measured. The force segment's signals are slow against the spool (1 Hz against 50-300
// Hz), so the spool sits at its quasi-static value x_v = u / u_max, dx_v/dt = 0, with u the law's
// (linearised) output at the measured (y, v, F). The slow projection maps (y0, v0, e_F0) through
// that completion onto the mechanical pair (dead_zone.h).
//
// The same construction gives the sampled position loop (y_d = y_sp held, v_d = a_d = j_d = 0):
// AnalyseSampledLoop with SampledLoop::kPosition. This is the one sampled-loop analysis of the
// toolkit; the tuner's stability constraint is its spectral radius.
//
// Conditioning (issue 14). The poles are eigenvalues of Phi_r, and s = ln(z) / Ts has digits
// only as far as z has them relative to its distance from 1 and from 0: an error dz in z gives
//   |ds| / |s| = |dz| / (|z| |ln z|),
// which is unbounded both as z -> 1 (a slow mode: at b = 1e12 N s/m on the default bench z = 1 -
// 1e-12, and rounding Phi_r against I alone leaves |dz| ~ 1e-16, a relative 1e-4; Eigen's
// exponential of the stiff augmented matrix left 3.7e-9, the pole -3.7e-6 1/s against the true
// -1.0e-9) and as z -> 0 (a mode that decays within a period: the load's fast pole, beyond the
// hold's Nyquist rate from b ~ 3e4 N s/m, z = -7.9e-25 at b = 1e12, -7.9e-49 at b = 1e20).
// Hence the construction:
//   - exp and exp - I of the augmented matrix by one scaling and squaring (E(2t) = E(t)^2 +
//     2 E(t) for E = exp - I, as the sampled law, controllers.h), so that both Phi = Ad + Bd K
//     (the small entries) and Phi - I = (Ad - I) + Bd K (the entries against I) keep their
//     digits; their reductions are Phi_r and Phi_r_minus_I;
//   - each pole from the matrix that keeps its digits: w = z - 1 from Phi_r - I where |w| <= |z|
//     (s = log1p(w) / Ts), z from Phi_r otherwise (s = log(z) / Ts);
//   - each eigenvalue's error, to first order, |y_i|^T dA |x_i| / |y_i^H x_i| (x_i, y_i its right
//     and left eigenvectors, the componentwise condition number) with the entry errors dA =
//     kEntryErrorUnits eps |P| (|A| + |Bd| |K|) |P^-1| (A = Ad or Ad - I: forming the sum, the
//     reduction, 8 rounding units for the exponential) plus the eigensolver's N eps |A|;
//   - the poles taken from Phi_r checked against its determinant, since their entries' error is
//     not that bound's when the rounding of the exponential dominates (b = 1e20: Phi_r's
//     eigenvalue is -5.9e-37, 12 orders above the true -7.9e-49): their product against det(Phi)
//     / (z_sum x the other poles), with det(Phi) = det(Ad) + K adj(Ad) Bd (Bd K has rank one),
//     det(Ad) = exp(tr(J) Ts), adj(Ad) = exp(tr(J Ts) I - J Ts) (its diagonal summed without
//     the cancellation); the relative discrepancy plus the dot product's rounding (eps |K|
//     |adj| |Bd| against det) is each such pole's relative error in z.
// AnalyseSampledForceLoop refuses (FieldError naming the plant) a loop with a pole whose
// estimated relative error in s exceeds kSampledPoleTolerance; AnalyseSampledLoop (the
// stability check of the tuner and of model_margin.h) reports the estimates, poles_s_error, and
// refuses only a pole z = 0. On the default bench (SampledModelTest.ConditioningSweep..., the
// reference in 100 decimal digits) the worst pole holds 1e-13 relative from b = 1 to 1e6 N s/m,
// 5e-9 at 1e12 (the estimate 4.6e-8), 1.6e-8 at 1e14 (3e-6), 7.2e-7 at 1e15 (2.7e-5); from 1e16
// the fast pole's estimate exceeds 1e-4 (at 1e18 and 1e20 it has no digits) and the analysis
// throws. What it still cannot represent is the continuous load of a
// loop whose fast pole is aliased: from b ~ 3e4 N s/m the mechanical pair (see "Mechanical
// pair") is the slow pole with the force pole (about -K_f), so M_eff ~ b / K_f (1.0e9 kg at b =
// 1e12, the exact sampled figure), not the plant's M.
//
// Cost (issue 14, condsampled). AnalyseSampledForceLoop on the default bench at y_sp = 0.05 m,
// CPU time, the medians of 9 repetitions in five rounds interleaved with main's build, on the
// shared 2-core machine at a load average of 5 to 10 (`residual_benchmark
// --benchmark_filter=AnalyseSampledForceLoop --benchmark_repetitions=9
// --benchmark_report_aggregates_only=true`): 7.2 to 7.5 us (paper controller, defaults:0) and
// 17.3 to 17.6 us (default controller, defaults:1), against main's (1808d6b: Eigen's exp, the
// eigenvalues of Phi_r only) 4.4 to 4.5 and 14.5 to 14.9 us: +2.9 us a call (x1.65, x1.19).
// The added work: the series exponential and its squarings of both exp and exp - I, two
// eigendecompositions with eigenvectors and their inverses (the error estimates), and the
// determinant check (a third exponential) when a pole is taken from Phi_r. It does not matter
// to the callers: a tuner evaluation with new gains makes 4 AnalyseSampledLoop calls per
// valve-gain factor (SpectralRadius: the force and position loops at each of the 2 force
// phases) and each simulation 1 AnalyseSampledForceLoop per force phase (the supervisor's
// analytic dead zone), against a simulation of about 0.2 s CPU (`bumpless simulate --out sim.csv`: 0.19 s
// user); a robustness sample likewise; CheckModelMargin's b margin on the
// repro of model_margin.h (83 predictions of one cycle, 1 + 21 analyses each) 83 x 22 x 2.9 us
// = 5.3 ms (computed from the figures above, not timed).
//
// Model error (issue 14). With plant != model the loop at rest stays stable well beyond the
// damping error at which a force program loses it: along the force cycle the loop turns the
// error into e_F ~ c (b - b_model) v, the excursion grows, the valve saturates and the cycle
// reaches the stroke's end, where the hydraulic mode is unstable at 1 kHz. model_margin.h
// derives and measures this and gives the margin along the cycle (Bd, below, is its input).
#pragma once

#include <complex>
#include <string_view>

#include <Eigen/Core>

#include "bumpless/core/controllers.h"
#include "bumpless/core/params.h"
#include "bumpless/core/plant.h"
#include "bumpless/core/residual.h"

namespace bumpless {

/// Fixed-capacity storage for the N <= 6 plant states (no heap allocation).
using SampledMatrix = Eigen::Matrix<double, Eigen::Dynamic, Eigen::Dynamic, 0, 6, 6>;
using SampledVector = Eigen::Matrix<double, Eigen::Dynamic, 1, 0, 6, 1>;
using SampledComplexVector = Eigen::Matrix<std::complex<double>, Eigen::Dynamic, 1, 0, 6, 1>;

/// Jacobians of the N-state PlantDerivative (N = PlantStateSize(plant.valve)) at (x, valve, u)
/// by automatic differentiation; the u >= 0 branch of the valve is used at u = 0.
struct PlantLinearisation {
  SampledMatrix J;   // df/dx, N x N, rows/cols (y, v, p1, p2[, x_v[, dx_v/dt]]) [SI per entry]
  SampledVector Bu;  // df/du, N [(m/s, m/s^2, Pa/s, Pa/s[, 1/s[, 1/s^2]]) per V]
};

PlantLinearisation LinearisePlant(const PlantParams& plant, const State& x, double u,
                                  const ValveState& valve = ValveState::Zero());

/// du/dx of the force law u = InvertValve(model, x, ForceLawNumerator(model, options, x, r))
/// [V per SI unit of x]. When |num_F(x)| is at rounding level (the rest point), the num >= 0
/// branch is used. `u` receives the law's output at x [V] (unsaturated), if not null.
Eigen::RowVector4d LineariseForceLaw(const PlantParams& model, const ControllerOptions& options,
                                     const State& x, const ForceReference& r, double* u = nullptr);

/// The same for the position law u = InvertValve(model, x, PositionLawNumerator(...)).
Eigen::RowVector4d LinearisePositionLaw(const PlantParams& model, const ControllerOptions& options,
                                        const State& x, const PositionReference& r,
                                        double* u = nullptr);

/// Which sampled loop: the force law holding F0 (a dead zone) or the position law holding y_sp.
enum class SampledLoop { kForce, kPosition };
/// "force", "position".
std::string_view ToString(SampledLoop loop);

/// A sampled loop linearised at rest at y_sp and discretised exactly (ZOH).
struct SampledLoopModel {
  SampledLoop loop = SampledLoop::kForce;
  double Ts = 0.0;             // control period [s]
  int plant_states = 4;        // N = 4 + valve states of the plant
  State x_op = State::Zero();  // operating point (y_sp, 0, p1, p2) [m, m/s, Pa, Pa]; spool at 0
  double F0 = 0.0;             // force at the operating point L(y_sp, 0) [N]
  double u_op = 0.0;           // the law's output at x_op (0 when model == plant) [V]
  PlantLinearisation plant_jacobian;                  // J, Bu at x_op
  Eigen::RowVector4d K = Eigen::RowVector4d::Zero();  // du/dx of the law at x_op (measured x)
  SampledMatrix Phi;                // Ad + Bd K, N x N, in (y, v, p1, p2[, valve])
  SampledVector Bd;                 // the held command's effect over a period, N [SI per V]
  SampledMatrix Phi_r;              // reduced (y, v, F[, valve]) transition, N - 1 square
  SampledMatrix Phi_r_minus_I;      // Phi_r - I without the cancellation against I (see the
                                    // header, "Conditioning")
  SampledComplexVector poles_z;     // discrete poles of Phi_r, slowest (smallest |s|) first [1]
                                    // (a pole within eps of 1 rounds to 1: see poles_w)
  SampledComplexVector poles_w;     // z_i - 1 with its digits where |z_i - 1| <= |z_i| [1]
  SampledComplexVector poles_s;     // log(z_i) / Ts, same order [1/s]
  SampledVector poles_s_error;      // estimated relative error of each s_i (see the header,
                                    // "Conditioning") [1]
  std::complex<double> sum_mode_z;  // eigenvalue of the decoupled sum mode (1 in theory) [1]
  double reduction_error = 0.0;     // max distance of a reduced pole to the nearest eigenvalue
                                    // of the full Phi (rounding level when exact) [1]
  double spectral_radius = 0.0;     // max |z_i| of the reduced poles [1]
  bool stable = false;              // every Re s_i < 0 (|z_i| < 1, decided on s where z_i
                                    // rounds to 1)
};

/// The relative accuracy in each pole s_i that AnalyseSampledForceLoop guarantees (see the
/// header, "Conditioning") [1].
inline constexpr double kSampledPoleTolerance = 1e-4;

/// Linearises and discretises the sampled loop at the static phase y_sp [m]. `plant` is the
/// simulated plant (its valve states included), `model` the controller's model of it.
/// @throws std::invalid_argument naming the field: invalid plant, model or controller,
///   |y_sp| >= stroke / 2; FieldError "plant: must give a sampled loop whose matrix Phi (or
///   Phi_r) has an eigen-decomposition (...)" when the fields, each valid, make a loop matrix
///   that is not finite or on which Eigen's QR iteration fails; FieldError "plant: must give a
///   sampled loop whose poles are finite (...)" when a mode decays within one period below
///   double precision (a z pole 0: b = 1e50 N s/m on 5.9 kg at Ts = 1 ms).
SampledLoopModel AnalyseSampledLoop(const PlantParams& plant, const PlantParams& model,
                                    const ControllerOptions& controller, double y_sp,
                                    SampledLoop loop);

/// The simulation check of a sampled loop: the nonlinear plant (spool states included) under the
/// law, holding rest at y_sp (force loop: F0 = L(y_sp, 0); position loop: y_sp) from a 0.5 N
/// force offset, RK4 with plant_step inside the zero-order hold.
struct LoopGrowth {
  double per_period = 0.0;   // ln(envelope at the end / envelope after the transient) per control
                             // period [1]; compare with ln(spectral_radius)
  double initial = 0.0;      // error envelope over periods [skip, skip + 50) [N] or [m]
  double final = 0.0;        // error envelope over the last 50 periods [N] or [m]
  bool left_domain = false;  // the motion left the physical domain (per_period = +inf)
};

/// Runs `periods` control periods (>= skip + 100) and measures the growth of |F - F0| (force
/// loop) or |y - y_sp| (position loop); `skip` periods let the fast modes' transient pass.
/// @throws std::invalid_argument naming the field on invalid input.
LoopGrowth SimulatedLoopGrowth(const PlantParams& plant, const PlantParams& model,
                               const ControllerOptions& controller, double y_sp, SampledLoop loop,
                               int periods, int skip = 300, double plant_step = 1e-5);

/// The sampled-data residual model of the force loop and its diagnostics.
struct SampledResidualModel : SampledLoopModel {
  ResidualLoad load;             // (M_eff [kg], b_eff [N s/m], k [N/m]) for the T_res formulas
  double added_mass = 0.0;       // M_eff - M [kg]
  bool mechanical_pair = false;  // a mechanical pair was found (see the header); load is
                                 // meaningful only with it and `stable`
  int pair[2] = {0, 1};          // indices of the mechanical pair in poles_z / poles_s
  Eigen::Matrix<double, 2, 3> slow_projection = Eigen::Matrix<double, 2, 3>::Zero();
  // (y0, v0, e_F0) -> (y0_eff, v0_eff) on the mechanical pair,
  // spool completed quasi-statically (dead_zone.h)
  ForceErrorGain force_gain;  // e_F = g (y - y_sp, v) on the pair's subspace (dead_zone.h)
  FastModes fast;             // the other poles and their part of the state (dead_zone.h)
};

/// Linearises and discretises the force loop at the static phase y_sp [m] (DESIGN.md
/// section 3). `plant` is the simulated plant, `model` the controller's model of it.
/// @throws std::invalid_argument naming the field: invalid plant, model or controller,
///   plant.k <= 0 (no rest point to return to), |y_sp| >= stroke / 2; FieldError "plant: ..."
///   when the loop matrix cannot be decomposed (as AnalyseSampledLoop); FieldError "plant: must
///   give a sampled loop whose poles are finite and resolved to 0.0001 relative in s ..." when a
///   pole's estimated relative error exceeds kSampledPoleTolerance (see the header,
///   "Conditioning": from b = 1e16 N s/m on the default bench, where the load's fast pole, z ~
///   -8e-37, decays within one period to the rounding of Phi_r).
SampledResidualModel AnalyseSampledForceLoop(const PlantParams& plant, const PlantParams& model,
                                             const ControllerOptions& controller, double y_sp);

/// The paper's continuous residual model (M, b, k) of the plant.
ResidualLoad PaperResidualLoad(const PlantParams& plant);

}  // namespace bumpless
