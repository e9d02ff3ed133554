// Reference trajectories: 7th-order rest-to-rest position moves and force sine segments.
//
// Rest-to-rest move from y0 to y1 over T, tau = (t - t0) / T in [0, 1]:
//   s(tau) = 35 tau^4 - 84 tau^5 + 70 tau^6 - 20 tau^7
//   y_d = y0 + (y1 - y0) s,  v_d = (y1 - y0) s' / T,  a_d = ... s'' / T^2,  j_d = ... s''' / T^3
// s and its first three derivatives vanish at both ends except s(1) = 1: zero velocity,
// acceleration and jerk at both ends, as the position law (C^3 reference) needs.
//
// Force sine segment from t0, with F0 = L(y_sp, 0) the static force of the position phase:
//   F_d = F0 + A w(t) sin(2 pi f (t - t0)),  over n periods,
// where w is a 7th-order smooth-step envelope rising over the first r periods and falling over
// the last r (r = ramp_periods; r = 0 gives the paper's plain sine, w = 1). With r > 0 the
// segment joins F0 with a continuous derivative at both ends (DESIGN.md section 5).
//
// Re-initialised path (issue 14, the bumpless switch back): the 7th-order move class from a
// non-zero state. Over T from (y0, v0, a0, j0) to rest at y1, tau = (t - t0) / T,
//   p(tau) = sum_{i=0..7} c_i tau^i,  c0 = y0, c1 = v0 T, c2 = a0 T^2 / 2, c3 = j0 T^3 / 6,
// and c4..c7 from p(1) = y1, p'(1) = p''(1) = p'''(1) = 0:
//   [ 1  1   1   1 ] [c4]   [ y1 - (c0 + c1 + c2 + c3) ]
//   [ 4  5   6   7 ] [c5] = [ -(c1 + 2 c2 + 3 c3)      ]
//   [12 20  30  42 ] [c6]   [ -(2 c2 + 6 c3)           ]
//   [24 60 120 210 ] [c7]   [ -6 c3                    ]
// (the unique degree-7 polynomial with these eight conditions; with v0 = a0 = j0 = 0 it is the
// rest-to-rest move above). y_d = p, v_d = p' / T, a_d = p'' / T^2, j_d = p''' / T^3: C^3, and
// C^3-continuous with the hold at y1 that follows. PlanRestingPath picks T: the shortest T_min
// whose planned peak jerk max |j_d| is <= j_max (found by doubling, then bisection on a grid of
// the jerk over tau), times `time_factor` >= 1 (slower paths stop more gently), and rejects a
// path that leaves |y| <= y_limit.
//
// Bumpless start of a force phase (issue 14, the S1 -> S2 direction): the force law's bumpless
// transfer. At the switch t0 the reference starts from the measured force F_m = F(t0) at a rate
// dF_m consistent with the motion (the supervisor's: the rate of the force the position
// reference implied, which the position loop was tracking), and blends into
// the program's F_p (F_p - F0 = A sin(...) for the sine) over T:
//   F_d(t) = F0 + (F_p(t) - F0) s(tau) + (F_m - F0 + dF_m (t - t0)) (1 - s(tau)),
//   tau = (t - t0) / T,
// s the 7th-order smooth step above (its first three derivatives vanish at 0 and 1), so
// F_d(t0) = F_m, dF_d(t0) = dF_m, and F_d = F_p from t0 + T on, C^3 across both ends. The
// program's sine is faded in (an envelope, not a catch-up), so the reference deviates from the
// program by at most |F_p - F0| + |F_m - F0| + |dF_m| T during the blend. It is planned at t0,
// from data known then only.
#pragma once

#include <string>

#include "bumpless/core/controllers.h"
#include "bumpless/core/program.h"

namespace bumpless {

/// s(tau) and its derivatives d^n s / dtau^n for n = 0..3, clamped outside [0, 1].
struct SmoothStep {
  double s = 0.0;
  double ds = 0.0;
  double dds = 0.0;
  double ddds = 0.0;
};
SmoothStep SmoothStep7(double tau);

/// 7th-order rest-to-rest move.
struct RestToRestMove {
  double t0 = 0.0;        // start [s]
  double duration = 1.0;  // [s], > 0
  double y0 = 0.0;        // start position [m]
  double y1 = 0.0;        // end position [m]
  PositionReference Evaluate(double t) const;
};

/// Force sine segment with an optional smooth envelope.
struct ForceSine {
  double t0 = 0.0;                                         // start [s]
  double F0 = 0.0;                                         // static force [N]
  double amplitude = 0.0;                                  // A [N]
  double frequency = 1.0;                                  // f [Hz], > 0
  double periods = 1.0;                                    // n, > 0
  double ramp_periods = 0.0;                               // r, 0 <= r <= n / 2
  double duration() const { return periods / frequency; }  // [s]
  ForceReference Evaluate(double t) const;
};

/// Bumpless start of a force phase (see the header): from t0 [s] over T [s], the reference
/// goes from the measured force F_m [N], at the rate dF_m [N/s], to the program's, C^3 in t.
struct ForceStartBlend {
  double t0 = 0.0;        // the switch [s]
  double duration = 0.0;  // T [s]; 0: no blend
  double F0 = 0.0;        // the program's static force L(y_sp, 0) [N]
  double F_m = 0.0;       // measured F at t0 [N]
  double dF_m = 0.0;      // the start's rate dF/dt at t0 [N/s]
  /// The reference at t [s] given the program's there.
  ForceReference Apply(double t, const ForceReference& program) const;
};

/// A 7th-order path from a non-zero state to rest (see the header).
struct RestingPath {
  double t0 = 0.0;                             // start [s]
  double duration = 0.0;                       // T [s], > 0
  double c[8] = {};                            // coefficients of p(tau) [m]
  PositionReference Evaluate(double t) const;  // the hold at p(1) after t0 + T
  double PeakJerk() const;          // max |j_d| over the path (dense grid in tau) [m/s^3]
  double PeakVelocity() const;      // max |v_d| [m/s]
  double PeakPosition() const;      // max |y_d| [m]
  double PeakAcceleration() const;  // max |a_d| [m/s^2]
};

/// The path from (y0 [m], v0 [m/s], a0 [m/s^2], j0 [m/s^3]) at t0 [s] to rest at y1 [m] over T [s].
RestingPath MakeRestingPath(double t0, double T, double y0, double v0, double a0, double j0,
                            double y1);

/// What PlanRestingPath decided.
struct PathPlan {
  bool feasible = false;
  RestingPath path;
  double min_duration = 0.0;  // T_min: shortest T with peak jerk <= j_max [s]
  double peak_jerk = 0.0;     // of the chosen path [m/s^3]
  std::string message;        // why not, when infeasible
};

/// Plans the path at t0 [s] from the measured state to rest at y1 (see the header). j_max > 0
/// [m/s^3], time_factor >= 1, y_limit > 0 [m] (|y_d| must stay within it), max_duration [s] the
/// longest path accepted. Never throws on a valid state; infeasibility is a result.
PathPlan PlanRestingPath(double t0, double y0, double v0, double a0, double y1, double j_max,
                         double time_factor, double y_limit, double max_duration);

/// The largest planned jerk of the program's moves, max |y1 - y0| max|s'''| / T^3 [m/s^3]
/// (0 when the program has no move).
double ProgramPeakJerk(const Program& program);

}  // namespace bumpless
