// The verifier of the friction time-to-rest bound (issue 14, deliver 3: "Verify the bound
// numerically: Ipopt on boxes that include F_C and F_S"; friction.h point 4).
//
// The claim. For the residual motion of the dead zone with the friction known to the
// controllers (h_felt = h, friction.h point 1),
//   M x'' + b x' + k x = -h(x') + d(t),   |d| <= eps_F,   x(0) = y0, x'(0) = v0,
//   h(v) = [F_C + (F_S - F_C) exp(-|v| / v_s)] tanh(v / v_t),
// the bound T (TimeToRestBand, from x0 = (y0, v0)) claims
//   |x(tau)| <= X_b + eps_y  and  |x'(tau)| <= eps_v   for every tau >= T,  X_b = (F_S + eps_F) / k.
//
// The search. The violation V_{i,s} = s x_i(tau) - limit_i (i = position or velocity, s = +-1,
// limit_y = X_b + eps_y, limit_v = eps_v) is maximised over
//   p = (k [N/m], M [kg], zeta [1] (b = 2 zeta sqrt(k M)), F_C [N], F_S - F_C [N], y0 [m], v0 [m/s])
//   in the box, tau = T(p) + s_tau horizon (0 <= s_tau <= 1), and d = eps_F w_j on the j-th of N
//   equal intervals of [0, tau], -1 <= w_j <= 1,
// with x from classical RK4 of the equation above at a step of at most max_step (the friction's
// slope F_S / v_t at rest makes it stiff: the step must resolve M v_t / F_S). The problem is
// not smooth (the bound's closed form has kinks, the motion sticks and slips), so its gradient
// is by central differences on the scaled coordinates and Ipopt runs quasi-Newton
// (ipopt_adapter.h). Where Ipopt ends short of its tolerance (it does on every solve of the
// shipped test box: its line search stalls at the kinks), a derivative-free local search
// (NLopt's Subplex, which needs no gradient and is made for non-smooth objectives) continues
// from the best point Ipopt searched, on the same objective, until its step in every scaled
// coordinate is below polish_xtol or its objective changes by less than polish_ftol. That is a
// local search that ended on its own criterion: "converged" in the sense a falsification search
// can have on a non-smooth problem. Every violation found is re-simulated at a quarter of the step.
//
// Verdicts (as verifier.h, with its rounding tolerance of 1e-9 of the limit): kFalsified when
// the re-simulation confirms a violation above it; kHolds when every solve converged (by
// Ipopt, or by the polish after it) and no violation above it was found (the bound may be
// attained: the polish drives the frictionless corner of the test box to |x'(tau)| = eps_v
// within 1e-14 m/s);
// kInconclusive otherwise (an evaluation budget ran out: the margin is still reported).
//
// Deterministic for a seed; every solve takes the process-wide Ipopt mutex (ipopt_adapter.h).
#pragma once

#include <cstdint>
#include <functional>
#include <string>
#include <string_view>

#include "bumpless/core/friction.h"
#include "bumpless/core/residual.h"
#include "bumpless/optim/verifier.h"

namespace bumpless::optim {

/// A time-to-rest bound under test: T [s] for the friction analysis, x0 and (eps_y [m], eps_v
/// [m/s], eps_F [N]); +infinity claims no rest. Must be callable concurrently.
using FrictionRestBound = std::function<double(const FrictionAnalysis&, const ResidualState&,
                                               double eps_y, double eps_v, double eps_F)>;

/// TimeToRestBand (friction.h).
FrictionRestBound TimeToRestBandBound();

/// A mutation: `bound` times `factor` (e.g. 1 / 3: a deliberately weakened bound).
FrictionRestBound ScaledFrictionBound(FrictionRestBound bound, double factor);

/// The declared box.
struct FrictionBox {
  std::string name;
  Range k;                // [N/m], > 0
  Range M;                // [kg], > 0
  Range zeta;             // damping ratio [1], > 0: b = 2 zeta sqrt(k M)
  Range F_C;              // Coulomb level [N], >= 0
  Range static_excess;    // F_S - F_C [N], >= 0
  Range y0;               // [m]
  Range v0;               // [m/s]
  double v_s = 0.01;      // Stribeck velocity [m/s], > 0
  double v_t = 1e-3;      // tanh smoothing velocity [m/s], > 0
  double eps_F = 0.05;    // bound on |d| [N], >= 0
  double eps_y = 0.5e-3;  // [m], > 0
  double eps_v = 5e-3;    // [m/s], > 0 (above the creep inside the band, friction.h)
  double horizon = 1.0;   // tau in [T, T + horizon] [s], > 0
};

/// @throws std::invalid_argument naming the field ("box.k.lo: ...").
void Validate(const FrictionBox& box, std::string_view prefix = "box");

struct FrictionVerifierOptions {
  int starts = 4;                 // initial points, >= 1
  std::uint64_t seed = 1;         // std::mt19937_64 seed of the initial points
  int intervals = 16;             // N pieces of d over [0, tau], >= 1
  int max_iterations = 40;        // Ipopt max_iter per sub-problem, >= 1
  double max_step = 1e-4;         // RK4 step limit [s], > 0
  double max_cpu_time = 20.0;     // Ipopt max_cpu_time per sub-problem [s], > 0
  double difference_step = 1e-6;  // central-difference step on the scaled coordinates, > 0
  int polish_evaluations = 4000;  // Subplex budget after a solve Ipopt did not converge, >= 0
                                  // (0: no polish)
  double polish_xtol = 1e-4;      // Subplex step tolerance on the scaled coordinates [1], > 0
  double polish_ftol = 1e-6;      // Subplex tolerance on the relative violation [1], > 0
};

/// @throws std::invalid_argument naming the field.
void Validate(const FrictionVerifierOptions& options, std::string_view prefix = "options");

/// The worst point found.
struct FrictionPoint {
  double k = 0.0, M = 0.0, b = 0.0;  // [N/m], [kg], [N s/m]
  double F_C = 0.0, F_S = 0.0;       // [N]
  double y0 = 0.0, v0 = 0.0;         // [m], [m/s]
  double T_bound = 0.0;              // the bound there [s]
  double tau = 0.0;                  // the time attacked [s]
  ResidualComponent component = ResidualComponent::kPosition;
  double sign = 1.0;
};

struct FrictionVerification {
  Verdict verdict = Verdict::kInconclusive;
  std::string message = "VerifyFrictionRestBound was not called.";
  double margin_y = 0.0;            // min over the search of limit_y - |x(tau)| [m]
  double margin_v = 0.0;            // min of limit_v - |x'(tau)| [m/s]
  FrictionPoint worst;              // largest violation relative to its limit
  double resimulated_margin = 0.0;  // limit - |x_i(tau)| at `worst`, at a quarter step [m, m/s]
  int starts_total = 0;
  int solves = 0;
  int solves_converged = 0;         // by Ipopt or by the polish
  int solves_polished = 0;          // of them, by the derivative-free polish
  FrictionVerifierOptions options;  // echoed (seed included)
  bool ok() const { return verdict == Verdict::kHolds; }
};

/// Verifies `bound` on `box`. @throws std::invalid_argument on an invalid box or options.
FrictionVerification VerifyFrictionRestBound(const FrictionBox& box, const FrictionRestBound& bound,
                                             const FrictionVerifierOptions& options = {});

}  // namespace bumpless::optim
