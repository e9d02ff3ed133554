// The verifier of the friction time-to-rest bound (verifier_friction.h).
#include "bumpless/optim/verifier_friction.h"

#include <algorithm>
#include <array>
#include <cmath>
#include <random>
#include <sstream>
#include <utility>
#include <vector>

#include <nlopt.hpp>

#include "bumpless/core/plant.h"
#include "bumpless/core/validation.h"
#include "verifier_common.h"

namespace bumpless::optim {
namespace {

using detail::kInf;

// The box's 7 coordinates and s_tau come first, in [0, 1]; then the N weights of d in [-1, 1].
constexpr int kBoxCoordinates = 8;
constexpr int kVacuousRetries = 16;

struct Point {
  double k = 0.0, M = 0.0, zeta = 0.0, b = 0.0, F_C = 0.0, F_S = 0.0, y0 = 0.0, v0 = 0.0;
  double s_tau = 0.0;
};

double Lerp(const Range& r, double z) {
  return r.lo + (r.hi - r.lo) * std::clamp(z, 0.0, 1.0);
}

Point Decode(const FrictionBox& box, const double* z) {
  Point p;
  p.k = Lerp(box.k, z[0]);
  p.M = Lerp(box.M, z[1]);
  p.zeta = Lerp(box.zeta, z[2]);
  p.b = 2.0 * p.zeta * std::sqrt(p.k * p.M);
  p.F_C = Lerp(box.F_C, z[3]);
  p.F_S = p.F_C + Lerp(box.static_excess, z[4]);
  p.y0 = Lerp(box.y0, z[5]);
  p.v0 = Lerp(box.v0, z[6]);
  p.s_tau = std::clamp(z[7], 0.0, 1.0);
  return p;
}

// The analysis with the friction known to the controllers (friction.h point 1: h_felt = h).
FrictionAnalysis AnalysisAt(const Point& p, double eps_F) {
  FrictionAnalysis a;
  a.load = ResidualLoad{p.M, p.b, p.k};
  a.felt_coulomb = p.F_C;
  a.felt_static = p.F_S;
  a.band = (p.F_S + eps_F) / p.k;
  a.rest = p.F_S > 0.0 ? (p.zeta < 1.0 ? ResidualRest::kStops : ResidualRest::kCreeps)
                       : ResidualRest::kNoFriction;
  return a;
}

// x(tau), x'(tau) of M x'' + b x' + k x = -h(x') + eps_F w_j (classical RK4, step <= max_step).
std::array<double, 2> Motion(const FrictionBox& box, const Point& p, double tau, const double* w,
                             int N, double max_step) {
  PlantParams friction;  // h(v) of plant.h: the one friction law
  friction.F_C = p.F_C;
  friction.F_S = p.F_S;
  friction.v_s = box.v_s;
  friction.v_t = box.v_t;
  double x = p.y0, v = p.v0;
  const double h_j = tau / N;
  const int n = std::max(1, static_cast<int>(std::ceil(h_j / max_step)));
  const double dt = h_j / n;
  for (int j = 0; j < N; ++j) {
    const double d = box.eps_F * std::clamp(w[j], -1.0, 1.0);
    const auto a = [&](double xs, double vs) {
      return (d - p.b * vs - p.k * xs - FrictionForce(friction, vs)) / p.M;
    };
    for (int i = 0; i < n; ++i) {
      const double k1x = v, k1v = a(x, v);
      const double k2x = v + 0.5 * dt * k1v, k2v = a(x + 0.5 * dt * k1x, k2x);
      const double k3x = v + 0.5 * dt * k2v, k3v = a(x + 0.5 * dt * k2x, k3x);
      const double k4x = v + dt * k3v, k4v = a(x + dt * k3x, k4x);
      x += dt / 6.0 * (k1x + 2.0 * k2x + 2.0 * k3x + k4x);
      v += dt / 6.0 * (k1v + 2.0 * k2v + 2.0 * k3v + k4v);
    }
  }
  return {x, v};
}

struct Evaluation {
  bool ok = false;
  double T = 0.0, tau = 0.0;
  double limit = 0.0;  // limit_i [m] or [m/s]
  double value = 0.0;  // s x_i(tau)
};

class FrictionProblem : public detail::SmoothBoxProblem {
 public:
  FrictionProblem(const FrictionBox& box, const FrictionRestBound& bound,
                  const FrictionVerifierOptions& o, int component, double sign)
      : box_(box), bound_(bound), o_(o), component_(component), sign_(sign) {}

  int Dimension() const override { return kBoxCoordinates + o_.intervals; }
  void Bounds(std::vector<double>& lo, std::vector<double>& hi) const override {
    lo.assign(static_cast<std::size_t>(Dimension()), 0.0);
    hi.assign(static_cast<std::size_t>(Dimension()), 1.0);
    for (int j = 0; j < o_.intervals; ++j) lo[static_cast<std::size_t>(kBoxCoordinates + j)] = -1.0;
  }

  Evaluation At(const double* z, double max_step) const {
    Evaluation e;
    const Point p = Decode(box_, z);
    const FrictionAnalysis a = AnalysisAt(p, box_.eps_F);
    e.T = bound_(a, ResidualState{p.y0, p.v0}, box_.eps_y, box_.eps_v, box_.eps_F);
    if (!std::isfinite(e.T) || e.T < 0.0) return e;
    e.tau = e.T + p.s_tau * box_.horizon;
    const std::array<double, 2> x =
        Motion(box_, p, e.tau, z + kBoxCoordinates, o_.intervals, max_step);
    e.limit = component_ == 0 ? a.band + box_.eps_y : box_.eps_v;
    e.value = sign_ * x[static_cast<std::size_t>(component_)];
    e.ok = true;
    return e;
  }

  bool Evaluate(const double* z, double& f, double* gradient) override {
    const Evaluation e = At(z, o_.max_step);
    if (!e.ok) return false;
    Track(z, e);
    f = -(e.value - e.limit) / e.limit;
    if (gradient == nullptr) return true;
    std::vector<double> zz(z, z + Dimension());
    std::vector<double> lo, hi;
    Bounds(lo, hi);
    for (int i = 0; i < Dimension(); ++i) {
      const auto u = static_cast<std::size_t>(i);
      const double up = std::min(hi[u], z[i] + o_.difference_step);
      const double down = std::max(lo[u], z[i] - o_.difference_step);
      zz[u] = up;
      const Evaluation eu = At(zz.data(), o_.max_step);
      zz[u] = down;
      const Evaluation ed = At(zz.data(), o_.max_step);
      zz[u] = z[i];
      if (!eu.ok || !ed.ok || !(up > down)) {
        gradient[i] = 0.0;
        continue;
      }
      Track(zz.data(), eu);  // the difference points are searched points too
      Track(zz.data(), ed);
      gradient[i] = -((eu.value - eu.limit) - (ed.value - ed.limit)) / (e.limit * (up - down));
    }
    return true;
  }

  double best_relative() const { return best_relative_; }
  const std::vector<double>& best_z() const { return best_z_; }
  double min_margin() const { return min_margin_; }

 private:
  void Track(const double* z, const Evaluation& e) {
    min_margin_ = std::min(min_margin_, e.limit - e.value);
    const double relative = (e.value - e.limit) / e.limit;
    if (relative > best_relative_) {
      best_relative_ = relative;
      best_z_.assign(z, z + Dimension());
    }
  }

  const FrictionBox& box_;
  const FrictionRestBound& bound_;
  const FrictionVerifierOptions& o_;
  int component_;
  double sign_;
  double best_relative_ = -kInf;
  std::vector<double> best_z_;
  double min_margin_ = kInf;
};

// The derivative-free polish of a solve (header, "The search"): Subplex from the better of
// Ipopt's final point and the best point it searched, on the same objective (every point it
// evaluates is tracked, as Ipopt's are). True when it stops on its own tolerance (xtol or
// ftol), not on its evaluation budget.
bool PolishConverged(FrictionProblem& problem, std::vector<double> z,
                     const FrictionVerifierOptions& o) {
  const auto n = static_cast<unsigned>(problem.Dimension());
  std::vector<double> lo, hi;
  problem.Bounds(lo, hi);
  for (std::size_t i = 0; i < z.size(); ++i) z[i] = std::clamp(z[i], lo[i], hi[i]);
  nlopt::opt opt(nlopt::LN_SBPLX, n);
  opt.set_lower_bounds(lo);
  opt.set_upper_bounds(hi);
  opt.set_min_objective(
      [](unsigned, const double* x, double*, void* data) {
        double f = 0.0;
        // An evaluation outside the bound's domain (T infinite) is no candidate.
        return static_cast<FrictionProblem*>(data)->Evaluate(x, f, nullptr) ? f : 1e30;
      },
      &problem);
  opt.set_xtol_abs(o.polish_xtol);
  opt.set_ftol_abs(o.polish_ftol);
  opt.set_initial_step(0.05);
  opt.set_maxeval(o.polish_evaluations);
  double f = 0.0;
  try {
    const nlopt::result code = opt.optimize(z, f);
    return code == nlopt::XTOL_REACHED || code == nlopt::FTOL_REACHED;
  } catch (const nlopt::roundoff_limited&) {
    return false;
  }
}

}  // namespace

FrictionRestBound TimeToRestBandBound() {
  return [](const FrictionAnalysis& a, const ResidualState& x0, double eps_y, double eps_v,
            double eps_F) { return TimeToRestBand(a, x0, eps_y, eps_v, eps_F); };
}

FrictionRestBound ScaledFrictionBound(FrictionRestBound bound, double factor) {
  return [bound = std::move(bound), factor](const FrictionAnalysis& a, const ResidualState& x0,
                                            double eps_y, double eps_v, double eps_F) {
    return bound(a, x0, eps_y, eps_v, eps_F) * factor;
  };
}

void Validate(const FrictionBox& box, std::string_view prefix) {
  detail::RequireRange(prefix, "k", box.k, 0.0, true, "N/m");
  detail::RequireRange(prefix, "M", box.M, 0.0, true, "kg");
  detail::RequireRange(prefix, "zeta", box.zeta, 0.0, true, "(damping ratio)");
  detail::RequireRange(prefix, "F_C", box.F_C, 0.0, false, "N");
  detail::RequireRange(prefix, "static_excess", box.static_excess, 0.0, false, "N");
  detail::RequireRange(prefix, "y0", box.y0, -kInf, false, "m");
  detail::RequireRange(prefix, "v0", box.v0, -kInf, false, "m/s");
  RequirePositive(prefix, "v_s", box.v_s, "m/s");
  RequirePositive(prefix, "v_t", box.v_t, "m/s");
  if (!(box.eps_F >= 0.0) || !std::isfinite(box.eps_F)) {
    FailField(prefix, "eps_F", "must be a finite number >= 0 N", box.eps_F);
  }
  RequirePositive(prefix, "eps_y", box.eps_y, "m");
  RequirePositive(prefix, "eps_v", box.eps_v, "m/s");
  RequirePositive(prefix, "horizon", box.horizon, "s");
}

void Validate(const FrictionVerifierOptions& o, std::string_view prefix) {
  detail::RequireAtLeast(prefix, "starts", o.starts, 1);
  detail::RequireAtLeast(prefix, "intervals", o.intervals, 1);
  detail::RequireAtLeast(prefix, "max_iterations", o.max_iterations, 1);
  RequirePositive(prefix, "max_step", o.max_step, "s");
  RequirePositive(prefix, "max_cpu_time", o.max_cpu_time, "s");
  RequirePositive(prefix, "difference_step", o.difference_step, "");
  detail::RequireAtLeast(prefix, "polish_evaluations", o.polish_evaluations, 0);
  RequirePositive(prefix, "polish_xtol", o.polish_xtol, "");
  RequirePositive(prefix, "polish_ftol", o.polish_ftol, "");
}

FrictionVerification VerifyFrictionRestBound(const FrictionBox& box, const FrictionRestBound& bound,
                                             const FrictionVerifierOptions& options) {
  Validate(box);
  Validate(options);
  FrictionVerification out;
  out.options = options;
  out.margin_y = out.margin_v = kInf;
  std::mt19937_64 rng(options.seed);
  std::uniform_real_distribution<double> unit(0.0, 1.0);
  detail::IpoptSettings settings;
  settings.max_iterations = options.max_iterations;
  settings.exact_hessian_iterations = 0;  // quasi-Newton: the problem is not smooth (header)
  settings.max_cpu_time = options.max_cpu_time;
  const int dimension = kBoxCoordinates + options.intervals;
  double worst_relative = -kInf;
  std::vector<double> worst_z;
  int worst_component = 0;
  double worst_sign = 1.0;
  bool all_converged = true;
  for (int s = 0; s < options.starts; ++s) {
    std::vector<double> z(static_cast<std::size_t>(dimension));
    bool finite = false;
    for (int retry = 0; retry < kVacuousRetries && !finite; ++retry) {
      for (int i = 0; i < kBoxCoordinates; ++i) z[static_cast<std::size_t>(i)] = unit(rng);
      for (int j = 0; j < options.intervals; ++j) {
        z[static_cast<std::size_t>(kBoxCoordinates + j)] = unit(rng) < 0.5 ? -1.0 : 1.0;
      }
      const Point p = Decode(box, z.data());
      finite = std::isfinite(
          bound(AnalysisAt(p, box.eps_F), {p.y0, p.v0}, box.eps_y, box.eps_v, box.eps_F));
    }
    ++out.starts_total;
    if (!finite) continue;  // vacuous: the bound claims no rest at every draw
    for (int sub = 0; sub < 4; ++sub) {
      const int component = sub / 2;
      const double sign = sub % 2 == 0 ? 1.0 : -1.0;
      FrictionProblem problem(box, bound, options, component, sign);
      const detail::IpoptSolveResult solve = detail::SolveWithIpopt(problem, z, settings);
      ++out.solves;
      bool converged = solve.converged();
      if (!converged && options.polish_evaluations > 0) {
        const bool best_searched = !problem.best_z().empty();
        converged = PolishConverged(problem, best_searched ? problem.best_z() : solve.z, options);
        if (converged) ++out.solves_polished;
      }
      if (converged) ++out.solves_converged;
      all_converged = all_converged && converged;
      double& margin = component == 0 ? out.margin_y : out.margin_v;
      margin = std::min(margin, problem.min_margin());
      if (problem.best_relative() > worst_relative && !problem.best_z().empty()) {
        worst_relative = problem.best_relative();
        worst_z = problem.best_z();
        worst_component = component;
        worst_sign = sign;
      }
    }
  }
  if (worst_z.empty()) {
    out.verdict = Verdict::kHolds;
    out.message = "holds: the bound claims no rest anywhere in the box (vacuous)";
    return out;
  }
  // The worst point, re-simulated at a quarter of the step.
  FrictionProblem replay(box, bound, options, worst_component, worst_sign);
  const Evaluation fine = replay.At(worst_z.data(), 0.25 * options.max_step);
  const Point p = Decode(box, worst_z.data());
  out.worst = FrictionPoint{
      p.k,       p.M,
      p.b,       p.F_C,
      p.F_S,     p.y0,
      p.v0,      fine.T,
      fine.tau,  worst_component == 0 ? ResidualComponent::kPosition : ResidualComponent::kVelocity,
      worst_sign};
  out.resimulated_margin = fine.limit - fine.value;
  const std::string margin_unit = worst_component == 0 ? " m" : " m/s";
  std::ostringstream msg;
  const double tolerance = detail::kConfirmRelative * fine.limit;
  if (out.resimulated_margin < -tolerance) {
    out.verdict = Verdict::kFalsified;
    msg << "falsified: at k = " << detail::Format(p.k) << " N/m, M = " << detail::Format(p.M)
        << " kg, b = " << detail::Format(p.b) << " N s/m, F_C = " << detail::Format(p.F_C)
        << " N, F_S = " << detail::Format(p.F_S) << " N, x0 = (" << detail::Format(p.y0) << " m, "
        << detail::Format(p.v0) << " m/s), tau = " << detail::Format(fine.tau)
        << " s >= T = " << detail::Format(fine.T) << " s, the "
        << (worst_component == 0 ? "position" : "velocity") << " exceeds its limit by "
        << detail::Format(-out.resimulated_margin) << margin_unit;
  } else if (all_converged && worst_relative <= detail::kConfirmRelative) {
    out.verdict = Verdict::kHolds;
    msg << "holds: minimum margins " << detail::Format(out.margin_y) << " m, "
        << detail::Format(out.margin_v) << " m/s (" << out.solves_converged << "/" << out.solves
        << " solves converged, " << out.solves_polished
        << " of them by the derivative-free polish)";
  } else {
    out.verdict = Verdict::kInconclusive;
    msg << "inconclusive: no violation confirmed (minimum margins " << detail::Format(out.margin_y)
        << " m, " << detail::Format(out.margin_v) << " m/s), " << out.solves_converged << "/"
        << out.solves << " solves converged";
  }
  out.message = msg.str();
  return out;
}

}  // namespace bumpless::optim
