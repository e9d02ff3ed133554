#include "bumpless/core/trajectory.h"

#include <algorithm>
#include <cmath>
#include <numbers>
#include <sstream>
#include <variant>

#include <Eigen/Dense>

namespace bumpless {

SmoothStep SmoothStep7(double tau) {
  if (tau <= 0.0) return {0.0, 0.0, 0.0, 0.0};
  if (tau >= 1.0) return {1.0, 0.0, 0.0, 0.0};
  const double t2 = tau * tau, t3 = t2 * tau, t4 = t3 * tau, t5 = t4 * tau, t6 = t5 * tau,
               t7 = t6 * tau;
  return {35.0 * t4 - 84.0 * t5 + 70.0 * t6 - 20.0 * t7,
          140.0 * t3 - 420.0 * t4 + 420.0 * t5 - 140.0 * t6,
          420.0 * t2 - 1680.0 * t3 + 2100.0 * t4 - 840.0 * t5,
          840.0 * tau - 5040.0 * t2 + 8400.0 * t3 - 4200.0 * t4};
}

PositionReference RestToRestMove::Evaluate(double t) const {
  const double T = duration;
  const SmoothStep s = SmoothStep7((t - t0) / T);
  const double d = y1 - y0;
  return {y0 + d * s.s, d * s.ds / T, d * s.dds / (T * T), d * s.ddds / (T * T * T)};
}

ForceReference ForceSine::Evaluate(double t) const {
  const double tau = t - t0;
  const double T = duration();
  // At tau = 0 the segment is already running: dF_d = A w there (DESIGN.md section 5), not 0.
  if (tau < 0.0 || tau >= T) return {F0, 0.0};
  const double w = 2.0 * std::numbers::pi * frequency;
  double env = 1.0, denv = 0.0;
  if (ramp_periods > 0.0) {
    // Product of a rising and a falling smooth step; each is 1 outside its own ramp, so the
    // product is C^3 and equals 1 in the middle of the segment.
    const double Tr = ramp_periods / frequency;
    const SmoothStep rise = SmoothStep7(tau / Tr);
    const SmoothStep fall = SmoothStep7((T - tau) / Tr);
    env = rise.s * fall.s;
    denv = (rise.ds * fall.s - rise.s * fall.ds) / Tr;
  }
  const double s = std::sin(w * tau), c = std::cos(w * tau);
  return {F0 + amplitude * env * s, amplitude * (denv * s + env * w * c)};
}

ForceReference ForceStartBlend::Apply(double t, const ForceReference& program) const {
  const double dt = t - t0;
  if (!(duration > 0.0) || dt < 0.0 || dt >= duration) return program;
  const SmoothStep s = SmoothStep7(dt / duration);
  const double start = F_m - F0 + dF_m * dt;  // the measured start, extended at its rate [N]
  const double wave = program.F - F0;         // the program's [N]
  return {F0 + wave * s.s + start * (1.0 - s.s),
          program.dF * s.s + dF_m * (1.0 - s.s) + (wave - start) * s.ds / duration};
}

namespace {

// Grid of the path's derivatives over tau for the peak searches: the jerk is a 4th-degree
// polynomial in tau, so 256 intervals resolve its extrema to < 1e-4 relative.
constexpr int kPeakGrid = 256;

// d^n p / dtau^n at tau for the coefficients c.
double Derivative(const double (&c)[8], int n, double tau) {
  double sum = 0.0;
  for (int i = 7; i >= n; --i) {
    double f = 1.0;
    for (int m = 0; m < n; ++m) f *= static_cast<double>(i - m);
    sum = sum * tau + f * c[i];
  }
  return sum;
}

double PeakOf(const RestingPath& p, int n) {
  double peak = 0.0;
  for (int i = 0; i <= kPeakGrid; ++i) {
    const double tau = static_cast<double>(i) / kPeakGrid;
    const double value =
        n == 0 ? Derivative(p.c, 0, tau) : Derivative(p.c, n, tau) / std::pow(p.duration, n);
    peak = std::max(peak, std::abs(value));
  }
  return peak;
}

}  // namespace

RestingPath MakeRestingPath(double t0, double T, double y0, double v0, double a0, double j0,
                            double y1) {
  RestingPath p;
  p.t0 = t0;
  p.duration = T;
  p.c[0] = y0;
  p.c[1] = v0 * T;
  p.c[2] = 0.5 * a0 * T * T;
  p.c[3] = j0 * T * T * T / 6.0;
  static const Eigen::Matrix4d kInverse =
      (Eigen::Matrix4d() << 1, 1, 1, 1, 4, 5, 6, 7, 12, 20, 30, 42, 24, 60, 120, 210)
          .finished()
          .inverse();
  const Eigen::Vector4d rhs(y1 - (p.c[0] + p.c[1] + p.c[2] + p.c[3]),
                            -(p.c[1] + 2.0 * p.c[2] + 3.0 * p.c[3]), -(2.0 * p.c[2] + 6.0 * p.c[3]),
                            -6.0 * p.c[3]);
  const Eigen::Vector4d tail = kInverse * rhs;
  for (int i = 0; i < 4; ++i) p.c[4 + i] = tail[i];
  return p;
}

PositionReference RestingPath::Evaluate(double t) const {
  const double tau = std::clamp((t - t0) / duration, 0.0, 1.0);
  if (tau >= 1.0) return {Derivative(c, 0, 1.0), 0.0, 0.0, 0.0};
  const double T = duration;
  return {Derivative(c, 0, tau), Derivative(c, 1, tau) / T, Derivative(c, 2, tau) / (T * T),
          Derivative(c, 3, tau) / (T * T * T)};
}

double RestingPath::PeakJerk() const {
  return PeakOf(*this, 3);
}
double RestingPath::PeakVelocity() const {
  return PeakOf(*this, 1);
}
double RestingPath::PeakPosition() const {
  return PeakOf(*this, 0);
}
double RestingPath::PeakAcceleration() const {
  return PeakOf(*this, 2);
}

PathPlan PlanRestingPath(double t0, double y0, double v0, double a0, double y1, double j_max,
                         double time_factor, double y_limit, double max_duration) {
  PathPlan plan;
  const auto jerk_at = [&](double T) {
    return MakeRestingPath(t0, T, y0, v0, a0, 0.0, y1).PeakJerk();
  };
  if (!(j_max > 0.0) || !std::isfinite(j_max)) {
    plan.message = "no jerk limit (the program has no move and switching.max_path_jerk is 0)";
    return plan;
  }
  // Doubling to a T whose jerk is within j_max, then bisection (the peak jerk falls with T:
  // its terms scale as T^-3, T^-2 and T^-1 for the distance, v0 and a0).
  double hi = 1e-3;
  while (jerk_at(hi) > j_max) {
    hi *= 2.0;
    if (hi > max_duration) {
      std::ostringstream msg;
      msg << "no path within the program's jerk " << j_max << " m/s^3 shorter than " << max_duration
          << " s from y = " << y0 << " m, v = " << v0 << " m/s, a = " << a0 << " m/s^2";
      plan.message = msg.str();
      return plan;
    }
  }
  double lo = hi / 2.0;
  for (int i = 0; i < 40; ++i) {
    const double mid = 0.5 * (lo + hi);
    (jerk_at(mid) > j_max ? lo : hi) = mid;
  }
  plan.min_duration = hi;
  const double T = hi * std::max(1.0, time_factor);
  plan.path = MakeRestingPath(t0, T, y0, v0, a0, 0.0, y1);
  plan.peak_jerk = plan.path.PeakJerk();
  if (T > max_duration) {
    std::ostringstream msg;
    msg << "the path needs " << T << " s, more than " << max_duration << " s";
    plan.message = msg.str();
    return plan;
  }
  if (plan.path.PeakPosition() > y_limit) {
    std::ostringstream msg;
    msg << "the path from y = " << y0 << " m, v = " << v0 << " m/s leaves the stroke (|y_d| up to "
        << plan.path.PeakPosition() << " m > " << y_limit << " m)";
    plan.message = msg.str();
    return plan;
  }
  plan.feasible = true;
  return plan;
}

double ProgramPeakJerk(const Program& program) {
  double y = program.y_start, peak = 0.0;
  for (const Segment& s : program.segments) {
    if (const auto* m = std::get_if<MoveSegment>(&s)) {
      // From rest, the resting path is the rest-to-rest move of the same length.
      peak =
          std::max(peak, MakeRestingPath(0.0, m->duration, y, 0.0, 0.0, 0.0, m->target).PeakJerk());
      y = m->target;
    }
  }
  return peak;
}

}  // namespace bumpless
