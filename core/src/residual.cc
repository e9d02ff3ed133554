#include "bumpless/core/residual.h"

#include <algorithm>
#include <cmath>
#include <limits>
#include <numbers>
#include <sstream>
#include <string>
#include <stdexcept>

#include <boost/math/special_functions/lambert_w.hpp>
#include <unsupported/Eigen/MatrixFunctions>

#include "bumpless/core/residual_step.h"
#include "bumpless/core/validation.h"

namespace bumpless {
namespace {

constexpr double kInf = std::numeric_limits<double>::infinity();
constexpr double kPi = std::numbers::pi;

void RequireNonNegative(std::string_view prefix, std::string_view field, double value,
                        std::string_view unit) {
  if (!(value >= 0.0) || !std::isfinite(value)) {
    FailField(prefix, field, std::string("must be a finite number >= 0 ") + std::string(unit),
              value);
  }
}

void RequireFinite(std::string_view prefix, std::string_view field, double value,
                   std::string_view unit) {
  if (!std::isfinite(value)) {
    FailField(prefix, field, std::string("must be a finite number [") + std::string(unit) + "]",
              value);
  }
}

// Everything about A = [[0, 1], [-k/M, -b/M]] the formulas of the header need.
struct Modal {
  double M = 0.0, k = 0.0;    // [kg], [N/m]
  double b = 0.0;             // [N s/m]
  double sigma = 0.0;         // b / (2M) [1/s]
  double wn2 = 0.0;           // k / M [1/s^2]
  double wn = 0.0;            // [1/s]
  double w = 0.0;             // sqrt(|mu|): wd (complex) or r (real) [1/s]
  int sign = 0;               // sign of mu = sign of b^2 - 4kM (exact, not banded)
  double ls = 0.0, lf = 0.0;  // slow and fast real roots; -sigma otherwise [1/s]
  double lambda = 0.0;        // decay rate of the slowest mode, -ls or sigma [1/s]
  double q = 0.0;             // lobe ratio exp(-pi sigma / wd), 0 unless complex [1]
  double one_minus_q = 1.0;   // 1 - q, computed without cancellation [1]
  double t0 = 0.0;            // first zero of h_v [s]
  double P = 0.0;             // h_y(t0) = exp(-sigma t0) / (M wn) [m/(N s)]
};

Modal MakeModal(const ResidualLoad& load) {
  Modal m;
  m.M = load.M;
  m.k = load.k;
  m.b = load.b;
  m.sigma = load.b / (2.0 * load.M);
  m.wn2 = load.k / load.M;
  m.wn = std::sqrt(m.wn2);
  const double disc = load.b * load.b - 4.0 * load.k * load.M;  // [N^2 s^2 / m^2]
  const double mu = disc / (4.0 * load.M * load.M);
  m.sign = disc > 0.0 ? 1 : (disc < 0.0 ? -1 : 0);
  m.w = std::sqrt(std::abs(mu));
  if (m.sign > 0) {
    m.ls = -m.wn2 / (m.sigma + m.w);  // = -sigma + r without cancellation
    m.lf = -m.sigma - m.w;
    m.lambda = -m.ls;
    const double x = m.w / m.sigma;
    m.t0 = x < 0.5 ? std::atanh(x) / m.w : std::log((m.sigma + m.w) / m.wn) / m.w;
  } else {
    m.ls = m.lf = -m.sigma;
    m.lambda = m.sigma;
    m.t0 = m.sign < 0 ? std::atan2(m.w, m.sigma) / m.w : 1.0 / m.sigma;
  }
  if (m.sign < 0) {
    const double x = -kPi * m.sigma / m.w;
    m.q = std::exp(x);
    m.one_minus_q = -std::expm1(x);
  }
  m.P = std::exp(-m.sigma * m.t0) / (m.M * m.wn);
  return m;
}

// e^{-sigma t} times C, Sn, C - sigma Sn and C + sigma Sn.
struct Damped {
  double c = 0.0;      // e^{-sigma t} C(t) [1]
  double s = 0.0;      // e^{-sigma t} Sn(t) [s]
  double minus = 0.0;  // e^{-sigma t} (C - sigma Sn) [1]
  double plus = 0.0;   // e^{-sigma t} (C + sigma Sn) [1]
  double fy = 0.0;     // F_y(t) = int_0^t h_y = (1 - plus) / k [m/N]
};

// From the one exact step of the residual model (residual_step.h).
Damped Evaluate(const Modal& m, double t) {
  const ResidualStep<double> step = ExactResidualStep(m.k, m.b, m.M, t);
  Damped d;
  d.plus = step.phi[0][0];
  d.s = step.phi[0][1];
  d.minus = step.phi[1][1];
  d.c = 0.5 * (d.plus + d.minus);
  d.fy = step.gamma[0];
  return d;
}

Eigen::Vector2d Free(const Modal& m, const ResidualState& x0, double t) {
  const Damped d = Evaluate(m, t);
  return {d.c * x0.y0 + d.s * (m.sigma * x0.y0 + x0.v0),
          d.c * x0.v0 - d.s * (m.wn2 * x0.y0 + m.sigma * x0.v0)};
}

ImpulseGains GainsInf(const Modal& m) {
  return {(1.0 + m.q) / (m.one_minus_q * m.k), 2.0 * m.P / m.one_minus_q};
}

ImpulseGains GainsFinite(const Modal& m, double tau) {
  const Damped d = Evaluate(m, tau);
  const double hy = d.s / m.M;
  const double Fy = d.fy;
  ImpulseGains g;
  if (m.sign < 0) {
    // h_y vanishes at n pi / wd; F_y(n pi / wd) = (1 - (-q)^n) / k.
    const double n = std::floor(m.w * tau / kPi);
    const double qn = std::exp(-n * kPi * m.sigma / m.w);
    const double Fy_n = (1.0 - (std::fmod(n, 2.0) == 0.0 ? qn : -qn)) / m.k;
    g.G_y = (1.0 + m.q) * (1.0 - qn) / (m.one_minus_q * m.k) + std::abs(Fy - Fy_n);
  } else {
    g.G_y = std::max(Fy, 0.0);  // h_y >= 0: G_y is the step response
  }
  if (tau <= m.t0) {
    g.G_v = std::abs(hy);  // h_v > 0 before its first zero, and int h_v = h_y
  } else if (m.sign < 0) {
    // h_v vanishes at t0 + j pi / wd, where h_y = (-q)^j P.
    const double j = std::floor((tau - m.t0) * m.w / kPi);
    const double qj = std::exp(-j * kPi * m.sigma / m.w);
    const double hy_j = (std::fmod(j, 2.0) == 0.0 ? qj : -qj) * m.P;
    g.G_v = m.P * (1.0 + (1.0 + m.q) * (1.0 - qj) / m.one_minus_q) + std::abs(hy - hy_j);
  } else {
    g.G_v = 2.0 * m.P - hy;  // one zero: up to P, then back down to h_y(tau)
  }
  return g;
}

double Component(const Eigen::Vector2d& x, ResidualComponent c) {
  return x[static_cast<int>(c)];
}

double Envelope(const Modal& m, double eps_F, const ResidualState& x0, ResidualComponent c,
                double tau) {
  const ImpulseGains g = GainsFinite(m, tau);
  const double G = c == ResidualComponent::kPosition ? g.G_y : g.G_v;
  return std::abs(Component(Free(m, x0, tau), c)) + eps_F * G;
}

RootCase Classify(const ResidualLoad& load, double rel_tol) {
  const double four_kM = 4.0 * load.k * load.M;
  const double disc = load.b * load.b - four_kM;
  if (std::abs(disc) <= rel_tol * four_kM) return RootCase::kDouble;
  return disc < 0.0 ? RootCase::kComplex : RootCase::kReal;
}

// W_{-1} of -exp(l), l <= -1, also where exp(l) underflows: Newton on w + ln(-w) = l.
double LambertWm1OfMinusExp(double l) {
  l = std::min(l, -1.0);
  if (l > -700.0) return boost::math::lambert_wm1(-std::exp(l));
  double w = l - std::log(-l);
  for (int i = 0; i < 20; ++i) {
    const double step = (w + std::log(-w) - l) / (1.0 + 1.0 / w);
    w -= step;
    if (std::abs(step) <= 1e-15 * std::abs(w)) break;
  }
  return w;
}

// The closed-form bound of one component (see the header): the smallest of the valid bounds
// available for the root case.
double ClosedFormComponent(const Modal& m, RootCase root_case, ResidualComponent c,
                           const ResidualState& x0, double delta) {
  // Splits of delta between the slow and the fast mode tried by the mode-separated bound.
  constexpr double kSlowShares[] = {0.5, 0.9, 0.99, 0.999};
  const double y0 = x0.y0, v0 = x0.v0;
  const bool pos = c == ResidualComponent::kPosition;
  const double a = pos ? std::abs(y0) : std::abs(v0);
  const double cc = pos ? std::abs(m.sigma * y0 + v0) : std::abs(m.wn2 * y0 + m.sigma * v0);
  double T = 0.0;
  if (m.sign > 0) {
    // (b) with the slow rate, then (c): cosh(r t) <= cosh(r T_hi) on [0, T_hi].
    const double T_hi = LambertWLastCrossing(a, cc, m.lambda, delta);
    if (T_hi == 0.0) return 0.0;
    const double K = std::cosh(m.w * T_hi);  // overflows far from the double root: skip (c)
    T = std::isfinite(K) ? std::min(T_hi, LambertWLastCrossing(a, cc, m.sigma, delta / K)) : T_hi;
  } else {
    T = LambertWLastCrossing(a, cc, m.sigma, delta);
  }
  if (root_case == RootCase::kComplex && m.sign < 0) {
    const double R = pos ? std::hypot(y0, (m.sigma * y0 + v0) / m.w)
                         : std::hypot(v0, (m.wn2 * y0 + m.sigma * v0) / m.w);
    T = std::min(T, R > delta ? std::log(R / delta) / m.sigma : 0.0);
  } else if (root_case == RootCase::kReal && m.sign > 0) {
    const double spread = m.ls - m.lf;  // = 2 r
    const double amp = pos ? (std::abs(m.lf) * std::abs(y0) + std::abs(v0)) / spread
                           : (m.wn2 * std::abs(y0) + std::abs(m.lf) * std::abs(v0)) / spread;
    T = std::min(T, amp > delta ? std::log(amp / delta) / m.lambda : 0.0);
    // (d) mode-separated: x_i = A e^{ls t} + B e^{lf t}; each term below its share of delta.
    const double alpha = (v0 - m.lf * y0) / spread, beta = (m.ls * y0 - v0) / spread;
    const double A = pos ? std::abs(alpha) : std::abs(alpha * m.ls);
    const double B = pos ? std::abs(beta) : std::abs(beta * m.lf);
    for (double share : kSlowShares) {
      const double T_slow = A > share * delta ? std::log(A / (share * delta)) / -m.ls : 0.0;
      const double rest = (1.0 - share) * delta;
      const double T_fast = B > rest ? std::log(B / rest) / -m.lf : 0.0;
      T = std::min(T, std::max(T_slow, T_fast));
    }
  }
  return T;
}

// The bound for the level delta_inf = eps - eps_F G(inf), then tightened with the forced
// part actually accumulated: if |free(tau)| <= eps - eps_F G(T_n) for tau >= T_{n+1} and the
// bound already holds beyond T_n, it holds beyond T_{n+1} since G is non-decreasing.
double RefinedClosedForm(const Modal& m, RootCase root_case, ResidualComponent c,
                         const ResidualState& x0, double eps, double eps_F, double delta_inf) {
  constexpr int kRefinements = 3;  // each one a G(tau) and a new set of envelope crossings
  double T = ClosedFormComponent(m, root_case, c, x0, delta_inf);
  for (int i = 0; i < kRefinements && T > 0.0 && eps_F > 0.0; ++i) {
    const ImpulseGains g = GainsFinite(m, T);
    const double level = eps - eps_F * (c == ResidualComponent::kPosition ? g.G_y : g.G_v);
    const double next = ClosedFormComponent(m, root_case, c, x0, level);
    if (!(next < T)) break;
    T = next;
  }
  return T;
}

void CheckInputs(const ResidualLoad& load, const ResidualTolerances& tol, const ResidualState& x0) {
  Validate(load);
  Validate(tol);
  Validate(x0);
}

// Shared part of both results: root case, margins, feasibility and its message.
ConvergenceTime Prepare(const ResidualLoad& load, const ResidualTolerances& tol,
                        const ImpulseGains& g, double rel_tol) {
  ConvergenceTime r;
  r.root_case = Classify(load, rel_tol);
  r.delta_y = tol.eps_y - tol.eps_F * g.G_y;
  r.delta_v = tol.eps_v - tol.eps_F * g.G_v;
  const bool y_ok = r.delta_y > 0.0, v_ok = r.delta_v > 0.0;
  r.T_y = y_ok ? 0.0 : kInf;
  r.T_v = v_ok ? 0.0 : kInf;
  if (y_ok && v_ok) {
    r.status = ConvergenceStatus::kFeasible;
    return r;
  }
  r.status = ConvergenceStatus::kInfeasible;
  r.T = kInf;
  std::ostringstream msg;
  msg.precision(6);
  msg << "infeasible tolerances, no finite T_res exists:";
  if (!y_ok) {
    msg << " position: eps_F * G_y(inf) = " << tol.eps_F << " N * " << g.G_y
        << " m/N = " << tol.eps_F * g.G_y << " m >= eps_y = " << tol.eps_y << " m;";
  }
  if (!v_ok) {
    msg << " velocity: eps_F * G_v(inf) = " << tol.eps_F << " N * " << g.G_v
        << " m s^-1 N^-1 = " << tol.eps_F * g.G_v << " m/s >= eps_v = " << tol.eps_v << " m/s;";
  }
  msg << " reduce eps_F or widen eps_y, eps_v";
  r.message = msg.str();
  return r;
}

void Finish(ConvergenceTime& r) {
  r.T = std::max(r.T_y, r.T_v);
  r.dominant = r.T_v > r.T_y ? ResidualComponent::kVelocity : ResidualComponent::kPosition;
}

// Golden-section maximisation of f on [l, r]; returns (argmax, max).
template <typename F>
std::pair<double, double> GoldenMax(const F& f, double l, double r, int iterations = 60) {
  constexpr double kInvPhi = 0.6180339887498949;
  double x1 = r - kInvPhi * (r - l), x2 = l + kInvPhi * (r - l);
  double f1 = f(x1), f2 = f(x2);
  for (int i = 0; i < iterations; ++i) {
    if (f1 < f2) {
      l = x1;
      x1 = x2;
      f1 = f2;
      x2 = l + kInvPhi * (r - l);
      f2 = f(x2);
    } else {
      r = x2;
      x2 = x1;
      f2 = f1;
      x1 = r - kInvPhi * (r - l);
      f1 = f(x1);
    }
  }
  return f1 > f2 ? std::pair{x1, f1} : std::pair{x2, f2};
}

// Last crossing of E_i with eps_i by scanning [0, horizon], refining near-miss local maxima
// and bisecting the last bracket.
double ExactComponent(const Modal& m, double eps_F, const ResidualState& x0, ResidualComponent c,
                      double eps, double T_closed, const ExactSearchOptions& o) {
  // A grid point near a maximum underestimates it by about (pi / (2 n))^2 / 2 relative
  // (3e-4 at n = 64 points per time scale): maxima within 1 % below eps are refined.
  constexpr double kNearMiss = 0.99;
  constexpr double kGrowth = 0.05;  // geometric step growth near t = 0, h <= 5 % of t
  const auto E = [&](double t) { return Envelope(m, eps_F, x0, c, t); };
  const double n = static_cast<double>(o.points_per_time_scale);
  const double fastest = m.sign > 0 ? m.sigma + m.w : std::max(m.wn, m.sigma);
  const double slow_scale = m.sign < 0 ? std::min(kPi / m.w, 1.0 / m.lambda) : 1.0 / m.lambda;
  const double h_slow = slow_scale / n;
  const double h_fast = std::min(h_slow, 1.0 / (n * fastest));
  const double horizon = o.horizon_factor * T_closed + o.horizon_decay / m.lambda;

  double t0 = 0.0, E0 = E(0.0);
  double t1 = t0, E1 = E0;
  double a = -1.0, b = -1.0;  // bracket of the last crossing, E(a) > eps >= E(b)
  bool pending = false;
  if (E0 > eps) {
    a = 0.0;
    pending = true;
  }
  while (t1 < horizon) {
    const double h = std::clamp(kGrowth * t1, h_fast, h_slow);
    const double t2 = std::min(t1 + h, horizon);
    const double E2 = E(t2);
    if (E2 > eps) {
      a = t2;
      pending = true;
    } else {
      if (pending) {
        b = t2;
        pending = false;
      }
      if (t1 > t0 && E1 >= E0 && E1 >= E2 && E1 <= eps && E1 > kNearMiss * eps) {
        const auto [tm, Em] = GoldenMax(E, t0, t2);
        if (Em > eps) {
          a = tm;
          b = t2;
        }
      }
    }
    t0 = t1;
    E0 = E1;
    t1 = t2;
    E1 = E2;
  }
  if (a < 0.0) return 0.0;
  if (pending) return horizon;  // still above at the horizon: only if the bound were wrong
  while (b - a > std::max(o.time_tolerance, 4.0 * std::numeric_limits<double>::epsilon() * b)) {
    const double mid = 0.5 * (a + b);
    (E(mid) > eps ? a : b) = mid;
  }
  return b;
}

// Zeros of h_i in (0, tau), ascending.
std::vector<double> ImpulseZeros(const Modal& m, ResidualComponent c, double tau) {
  std::vector<double> z;
  const bool pos = c == ResidualComponent::kPosition;
  if (m.sign < 0) {
    const double first = pos ? kPi / m.w : m.t0;
    for (double j = 0.0;; j += 1.0) {
      const double zj = first + j * kPi / m.w;
      if (!(zj < tau)) break;
      z.push_back(zj);
    }
  } else if (!pos && m.t0 < tau) {
    z.push_back(m.t0);
  }
  return z;
}

// x <- exp(A h) x + Gamma(h) e.
Eigen::Vector2d Step(const Modal& m, const Eigen::Vector2d& x, double h, double e) {
  const ResidualStep<double> s = ExactResidualStep(m.k, m.b, m.M, h);
  return {s.phi[0][0] * x[0] + s.phi[0][1] * x[1] + s.gamma[0] * e,
          s.phi[1][0] * x[0] + s.phi[1][1] * x[1] + s.gamma[1] * e};
}

void CheckGrid(double t_end, double dt) {
  RequireNonNegative("simulate", "t_end", t_end, "s");
  RequirePositive("simulate", "dt", dt, "s");
  // The samples are stored: an absurd t_end / dt is bad input, not an overflow of the count.
  if (!(t_end / dt <= kMaxResidualSamples)) {
    FailField(
        "simulate", "dt",
        "gives more than 1e8 samples over t_end = " + std::to_string(t_end) + " s (t_end / dt)",
        t_end / dt);
  }
}

size_t StepCount(double t_end, double dt) {
  // Steps of dt, the last one possibly shorter; a relative slack keeps t_end = n dt exact.
  return static_cast<size_t>(std::ceil(t_end / dt * (1.0 - 1e-12)));
}

}  // namespace

void Validate(const ResidualLoad& load, std::string_view prefix) {
  RequirePositive(prefix, "M", load.M, "kg");
  RequirePositive(prefix, "b", load.b, "N s/m");
  RequirePositive(prefix, "k", load.k, "N/m");
}

void Validate(const ResidualTolerances& tol, std::string_view prefix) {
  RequireNonNegative(prefix, "eps_y", tol.eps_y, "m");
  RequireNonNegative(prefix, "eps_v", tol.eps_v, "m/s");
  RequireNonNegative(prefix, "eps_F", tol.eps_F, "N");
}

void Validate(const ResidualState& x0, std::string_view prefix) {
  RequireFinite(prefix, "y0", x0.y0, "m");
  RequireFinite(prefix, "v0", x0.v0, "m/s");
}

RootCase ClassifyRoots(const ResidualLoad& load, double rel_tol) {
  Validate(load);
  RequireNonNegative("ClassifyRoots", "rel_tol", rel_tol, "");
  return Classify(load, rel_tol);
}

ImpulseGains ImpulseResponseL1(const ResidualLoad& load) {
  Validate(load);
  return GainsInf(MakeModal(load));
}

ImpulseGains ImpulseResponseL1(const ResidualLoad& load, double tau) {
  Validate(load);
  RequireNonNegative("ImpulseResponseL1", "tau", tau, "s");
  return GainsFinite(MakeModal(load), tau);
}

Eigen::Vector2d FreeResponse(const ResidualLoad& load, const ResidualState& x0, double tau) {
  Validate(load);
  Validate(x0);
  RequireNonNegative("FreeResponse", "tau", tau, "s");
  return Free(MakeModal(load), x0, tau);
}

Eigen::Vector2d ImpulseResponse(const ResidualLoad& load, double s) {
  Validate(load);
  RequireNonNegative("ImpulseResponse", "s", s, "s");
  const Modal m = MakeModal(load);
  const Damped d = Evaluate(m, s);
  return {d.s / m.M, d.minus / m.M};
}

double WorstCaseEnvelope(const ResidualLoad& load, double eps_F, const ResidualState& x0,
                         ResidualComponent component, double tau) {
  Validate(load);
  Validate(x0);
  RequireNonNegative("WorstCaseEnvelope", "eps_F", eps_F, "N");
  RequireNonNegative("WorstCaseEnvelope", "tau", tau, "s");
  return Envelope(MakeModal(load), eps_F, x0, component, tau);
}

double LambertWLastCrossing(double a, double c, double lambda, double delta) {
  // Above this lambda a / c the envelope is a e^{-lambda t} (1 + O(c / (lambda a))), the
  // W_{-1} argument underflows and -W/lambda - a/c would cancel: iterate the log form instead.
  constexpr double kLogFormRatio = 50.0;
  if (!(delta > 0.0)) return kInf;  // no level left above zero: the envelope never gets there
  if (a <= 0.0 && c <= 0.0) return 0.0;
  if (c <= 0.0) return a > delta ? std::log(a / delta) / lambda : 0.0;
  const double ratio = lambda * a / c;  // the maximum is at t_m = (1 - ratio) / lambda
  const double peak = ratio >= 1.0 ? a : c / lambda * std::exp(ratio - 1.0);
  if (peak <= delta) return 0.0;
  if (ratio > kLogFormRatio) {
    // t = (ln(a / delta) + ln(1 + c t / a)) / lambda is a contraction with rate <= 1 / ratio
    // from t = ln(a / delta) / lambda upwards (a > delta here, since peak = a).
    double t = std::log(a / delta) / lambda;
    for (int i = 0; i < 60; ++i) {
      const double next = (std::log(a / delta) + std::log1p(c * t / a)) / lambda;
      const bool converged = std::abs(next - t) <= 1e-15 * next;
      t = next;
      if (converged) break;
    }
    return t;
  }
  const double w = LambertWm1OfMinusExp(std::log(lambda * delta / c) - ratio);
  return std::max(0.0, -w / lambda - a / c);
}

ConvergenceTime ClosedFormConvergenceTime(const ResidualLoad& load, const ResidualTolerances& tol,
                                          const ResidualState& x0, double rel_tol) {
  CheckInputs(load, tol, x0);
  RequireNonNegative("ClosedFormConvergenceTime", "rel_tol", rel_tol, "");
  const Modal m = MakeModal(load);
  ConvergenceTime r = Prepare(load, tol, GainsInf(m), rel_tol);
  if (r.delta_y > 0.0) {
    r.T_y = RefinedClosedForm(m, r.root_case, ResidualComponent::kPosition, x0, tol.eps_y,
                              tol.eps_F, r.delta_y);
  }
  if (r.delta_v > 0.0) {
    r.T_v = RefinedClosedForm(m, r.root_case, ResidualComponent::kVelocity, x0, tol.eps_v,
                              tol.eps_F, r.delta_v);
  }
  Finish(r);
  return r;
}

ConvergenceTime ExactConvergenceTime(const ResidualLoad& load, const ResidualTolerances& tol,
                                     const ResidualState& x0, const ExactSearchOptions& options) {
  CheckInputs(load, tol, x0);
  RequirePositive("options", "time_tolerance", options.time_tolerance, "s");
  if (options.points_per_time_scale < 4) {
    FailField("options", "points_per_time_scale", "must be >= 4",
              static_cast<double>(options.points_per_time_scale));
  }
  RequireNonNegative("options", "horizon_factor", options.horizon_factor, "");
  RequirePositive("options", "horizon_decay", options.horizon_decay, "");
  const ConvergenceTime closed = ClosedFormConvergenceTime(load, tol, x0);
  ConvergenceTime r = closed;
  if (r.delta_y > 0.0) {
    r.T_y = ExactComponent(MakeModal(load), tol.eps_F, x0, ResidualComponent::kPosition, tol.eps_y,
                           closed.T_y, options);
  }
  if (r.delta_v > 0.0) {
    r.T_v = ExactComponent(MakeModal(load), tol.eps_F, x0, ResidualComponent::kVelocity, tol.eps_v,
                           closed.T_v, options);
  }
  Finish(r);
  return r;
}

double PiecewiseConstantForce::operator()(double s) const {
  if (t.empty() || s < t.front()) return 0.0;
  const auto it = std::upper_bound(t.begin(), t.end(), s);
  return value[static_cast<size_t>(it - t.begin()) - 1];
}

PiecewiseConstantForce WorstCaseForceError(const ResidualLoad& load, double eps_F,
                                           const ResidualState& x0, ResidualComponent component,
                                           double tau) {
  Validate(load);
  Validate(x0);
  RequireNonNegative("WorstCaseForceError", "eps_F", eps_F, "N");
  RequireNonNegative("WorstCaseForceError", "tau", tau, "s");
  const Modal m = MakeModal(load);
  const double sign_x = Component(Free(m, x0, tau), component) >= 0.0 ? 1.0 : -1.0;
  const std::vector<double> zeros = ImpulseZeros(m, component, tau);
  PiecewiseConstantForce f;
  f.t.reserve(zeros.size() + 2);
  f.t.push_back(0.0);
  for (auto it = zeros.rbegin(); it != zeros.rend(); ++it) f.t.push_back(tau - *it);
  if (tau > 0.0) f.t.push_back(tau);
  f.value.resize(f.t.size(), 0.0);
  for (size_t j = 0; j + 1 < f.t.size(); ++j) {
    const double s_mid = 0.5 * (f.t[j] + f.t[j + 1]);
    const Damped d = Evaluate(m, tau - s_mid);
    const double h = component == ResidualComponent::kPosition ? d.s : d.minus;
    f.value[j] = eps_F * sign_x * (h >= 0.0 ? 1.0 : -1.0);
  }
  return f;  // the last piece, [tau, inf), holds 0
}

ResidualTrajectory SimulateResidual(const ResidualLoad& load, const ResidualState& x0,
                                    const PiecewiseConstantForce& e_F, double t_end, double dt) {
  Validate(load);
  Validate(x0);
  CheckGrid(t_end, dt);
  if (e_F.t.size() != e_F.value.size()) {
    FailField("e_F", "value", "must have one value per breakpoint, size",
              static_cast<double>(e_F.value.size()));
  }
  const Modal m = MakeModal(load);
  const size_t n = StepCount(t_end, dt);
  ResidualTrajectory out;
  out.t.reserve(n + 1);
  out.x.reserve(n + 1);
  Eigen::Vector2d x(x0.y0, x0.v0);
  double t = 0.0;
  out.t.push_back(t);
  out.x.push_back(x);
  // piece = index of the piece holding at t (-1 before the first breakpoint: e_F = 0).
  std::ptrdiff_t piece = -1;
  const auto n_pieces = static_cast<std::ptrdiff_t>(e_F.t.size());
  while (piece + 1 < n_pieces && e_F.t[static_cast<size_t>(piece + 1)] <= t) ++piece;
  for (size_t i = 1; i <= n; ++i) {
    const double t_out = std::min(static_cast<double>(i) * dt, t_end);
    while (piece + 1 < n_pieces && e_F.t[static_cast<size_t>(piece + 1)] < t_out) {
      const double t_break = e_F.t[static_cast<size_t>(piece + 1)];
      const double e = piece >= 0 ? e_F.value[static_cast<size_t>(piece)] : 0.0;
      x = Step(m, x, t_break - t, e);
      t = t_break;
      ++piece;
    }
    const double e = piece >= 0 ? e_F.value[static_cast<size_t>(piece)] : 0.0;
    x = Step(m, x, t_out - t, e);
    t = t_out;
    out.t.push_back(t);
    out.x.push_back(x);
  }
  return out;
}

ResidualTrajectory SimulateResidual(const ResidualLoad& load, const ResidualState& x0,
                                    const std::function<double(double)>& e_F, double t_end,
                                    double dt) {
  Validate(load);
  Validate(x0);
  CheckGrid(t_end, dt);
  const Modal m = MakeModal(load);
  const size_t n = StepCount(t_end, dt);
  ResidualTrajectory out;
  out.t.reserve(n + 1);
  out.x.reserve(n + 1);
  Eigen::Vector2d x(x0.y0, x0.v0);
  double t = 0.0;
  out.t.push_back(t);
  out.x.push_back(x);
  for (size_t i = 1; i <= n; ++i) {
    const double t_next = std::min(static_cast<double>(i) * dt, t_end);
    x = Step(m, x, t_next - t, e_F(0.5 * (t + t_next)));
    t = t_next;
    out.t.push_back(t);
    out.x.push_back(x);
  }
  return out;
}

PositionErrorSystem BuildPositionErrorSystem(const PlantParams& plant, const PositionGains& gains) {
  Validate(plant);
  RequirePositive("gains", "c1", gains.c1, "1/s");
  RequirePositive("gains", "c2", gains.c2, "1/s");
  RequirePositive("gains", "c3", gains.c3, "1/s");
  const double M = plant.M, b = plant.b, k = plant.k, S = plant.S;
  const double c1 = gains.c1, c2 = gains.c2, c3 = gains.c3;
  PositionErrorSystem sys;
  sys.A_e << -c1, 1.0, 0.0,  //
      0.0, -c2, S / M,       //
      0.0, 0.0, -c3;
  sys.C << k - M * c1 * c2 - c1 * (b - M * (c1 + c2)), b - M * (c1 + c2), S;
  sys.d_y << 1.0, c1, (M * c1 * c2 - k) / S;
  sys.d_v << 0.0, 1.0, (M * (c1 + c2) - b) / S;
  sys.d_F << 0.0, 0.0, 1.0 / S;
  return sys;
}

double PeakGain(const PositionErrorSystem& system, const Eigen::Vector3d& d, double* t_peak) {
  // The modes are t^j exp(-c t) (j <= 2 for a triple pole): after 40 slowest time constants
  // they are below 40^2 e^{-40} ~ 7e-15 of their initial size. The grid resolves the fastest
  // pole with 20 points per time constant.
  constexpr double kTimeConstants = 40.0;
  constexpr double kPointsPerFastTimeConstant = 20.0;
  constexpr double kMinPoints = 4000.0, kMaxPoints = 400000.0;
  const Eigen::Vector3d rates = -system.A_e.diagonal();
  if (!(rates.minCoeff() > 0.0) || !system.A_e.allFinite() || !system.C.allFinite() ||
      !d.allFinite()) {
    FailField("PeakGain", "A_e", "must be finite with a negative diagonal, min rate",
              rates.minCoeff());
  }
  const double horizon = kTimeConstants / rates.minCoeff();
  const double points = std::clamp(
      std::ceil(horizon * rates.maxCoeff() * kPointsPerFastTimeConstant), kMinPoints, kMaxPoints);
  const auto n = static_cast<int>(points);
  const double h = horizon / points;
  const Eigen::Matrix3d step = (system.A_e * h).exp();
  Eigen::Vector3d e = d;
  double best = std::abs(system.C * e);
  int best_i = 0;
  for (int i = 1; i <= n; ++i) {
    e = step * e;
    const double value = std::abs(system.C * e);
    if (value > best) {
      best = value;
      best_i = i;
    }
  }
  const auto output = [&](double t) { return std::abs(system.C * ((system.A_e * t).exp() * d)); };
  const double l = std::max(0.0, (best_i - 1) * h), r = (best_i + 1) * h;
  auto [t_best, refined] = GoldenMax(output, l, r);
  if (refined < best) {  // the grid point itself (e.g. t = 0 at the boundary)
    refined = best;
    t_best = best_i * h;
  }
  if (t_peak != nullptr) *t_peak = t_best;
  return refined;
}

PeakGains ComputePeakGains(const PlantParams& plant, const PositionGains& gains) {
  const PositionErrorSystem sys = BuildPositionErrorSystem(plant, gains);
  PeakGains g;
  g.kappa_y = PeakGain(sys, sys.d_y, &g.t_y);
  g.kappa_v = PeakGain(sys, sys.d_v, &g.t_v);
  g.kappa_F = PeakGain(sys, sys.d_F, &g.t_F);
  return g;
}

ResidualTolerances TolerancesFromPeak(const PeakGains& kappas, double F_tol, double eps_F) {
  RequirePositive("kappas", "kappa_y", kappas.kappa_y, "N/m");
  RequirePositive("kappas", "kappa_v", kappas.kappa_v, "N s/m");
  RequirePositive("TolerancesFromPeak", "F_tol", F_tol, "N");
  RequireNonNegative("TolerancesFromPeak", "eps_F", eps_F, "N");
  return {F_tol / (3.0 * kappas.kappa_y), F_tol / (3.0 * kappas.kappa_v), eps_F};
}

double FastModes::Transient(const PeakGains& kappa, const Eigen::Vector3d& x0) const {
  double sum = 0.0;
  for (int i = 0; i < count; ++i) {
    const Eigen::Vector3cd c = map[static_cast<std::size_t>(i)] * x0.cast<std::complex<double>>();
    sum += kappa.kappa_y * std::abs(c[0]) + kappa.kappa_v * std::abs(c[1]) +
           kappa.kappa_F * std::abs(c[2]);
  }
  return sum;
}

double FastModes::SlowestRate() const {
  double r = 0.0;
  for (int i = 0; i < count; ++i) r = std::max(r, rate[static_cast<std::size_t>(i)]);
  return r;
}

ResidualTolerances SwitchBackBudget(const PeakGains& kappas, double F_tol, double eps_F,
                                    const ForceErrorGain& g) {
  RequirePositive("kappas", "kappa_y", kappas.kappa_y, "N/m");
  RequirePositive("kappas", "kappa_v", kappas.kappa_v, "N s/m");
  RequirePositive("SwitchBackBudget", "F_tol", F_tol, "N");
  RequireNonNegative("SwitchBackBudget", "eps_F", eps_F, "N");
  RequireFinite("SwitchBackBudget", "g.g_y", g.g_y, "N/m");
  RequireFinite("SwitchBackBudget", "g.g_v", g.g_v, "N s/m");
  const double left = std::max(0.0, F_tol - 2.0 * kappas.kappa_F * eps_F);
  return {left / (3.0 * (kappas.kappa_y + kappas.kappa_F * std::abs(g.g_y))),
          left / (3.0 * (kappas.kappa_v + kappas.kappa_F * std::abs(g.g_v))), eps_F};
}

}  // namespace bumpless
