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
#pragma once

#include "bumpless/core/controllers.h"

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
  double t0 = 0.0;            // start [s]
  double F0 = 0.0;            // static force [N]
  double amplitude = 0.0;     // A [N]
  double frequency = 1.0;     // f [Hz], > 0
  double periods = 1.0;       // n, > 0
  double ramp_periods = 0.0;  // r, 0 <= r <= n / 2
  double duration() const { return periods / frequency; }  // [s]
  ForceReference Evaluate(double t) const;
};

}  // namespace bumpless
