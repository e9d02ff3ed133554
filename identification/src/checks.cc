#include "checks.h"

#include <algorithm>
#include <cmath>

#include <boost/math/distributions/chi_squared.hpp>
#include <boost/math/distributions/normal.hpp>
#include <fmt/format.h>

namespace bumpless::identification::internal {
namespace {

template <typename T>
std::vector<T> Part(const std::vector<T>& x, std::size_t first, std::size_t last) {
  if (x.empty()) return {};
  return std::vector<T>(x.begin() + static_cast<long>(first), x.begin() + static_cast<long>(last));
}

std::string Join(const std::vector<std::string>& items, std::string_view sep = ", ") {
  std::string out;
  for (const std::string& s : items) out += (out.empty() ? "" : std::string(sep)) + s;
  return out;
}

constexpr double kZ95 = 1.959963984540054;

/// Window w's estimate of parameter j with its 95 % interval and its time span, e.g.
/// "-238.8 [-243.82, -233.79] at 30.75-61.5 s".
std::string WindowInterval(const WindowEstimate& e, std::size_t j) {
  const double x = e.value[j], half = kZ95 * e.robust_std_error[j];
  return fmt::format("{:.5g} [{:.5g}, {:.5g}] at {:.4g}-{:.4g} s", x, x - half, x + half, e.t_begin,
                     e.t_end);
}

/// The rule of estimation.h, "Intervals the windows contradict": the compared windows `used`
/// whose 95 % interval of parameter j is disjoint from [lo, hi], as "window 2's <interval>".
std::vector<std::string> Contradicting(const WindowCheck& check, std::size_t j,
                                       const std::vector<std::size_t>& used, double lo, double hi) {
  std::vector<std::string> out;
  for (std::size_t w : used) {
    const WindowEstimate& e = check.estimates[w];
    const double half = kZ95 * e.robust_std_error[j];
    if (e.value[j] + half < lo || e.value[j] - half > hi) {
      out.push_back(fmt::format("window {}'s {}", w + 1, WindowInterval(e, j)));
    }
  }
  return out;
}

/// Human name of a channel for the verdict.
std::string ChannelWord(const std::string& name) {
  if (name == "y") return "position";
  if (name == "F") return "force";
  if (name == "p1" || name == "p2") return "pressure " + name;
  return name;
}

}  // namespace

Log SliceLog(const Log& log, std::size_t first, std::size_t last) {
  Log out;
  out.source = log.source;
  out.t = Part(log.t, first, last);
  out.u = Part(log.u, first, last);
  out.y = Part(log.y, first, last);
  out.v = Part(log.v, first, last);
  out.p1 = Part(log.p1, first, last);
  out.p2 = Part(log.p2, first, last);
  out.F = Part(log.F, first, last);
  out.y_d = Part(log.y_d, first, last);
  out.line = Part(log.line, first, last);
  out.mat = log.mat;
  out.column_label = log.column_label;
  out.dt = log.dt;
  out.jitter = log.jitter;
  out.uniform_grid = log.uniform_grid;
  out.grid_deviation = log.grid_deviation;
  return out;
}

void CompareWindows(WindowCheck* check, IdentificationResult* result) {
  const std::size_t K = check->estimates.size(), n = check->names.size();
  check->q.assign(n, 0.0);
  check->q_limit.assign(n, 0.0);
  check->compared.assign(n, 0);
  check->consistent = true;
  std::vector<std::string> failed_windows, disagree, unchecked, skipped, outside;
  for (std::size_t w = 0; w < K; ++w) {
    const WindowEstimate& e = check->estimates[w];
    // A window whose estimate ends at a bound, or that does not resolve every parameter, still
    // has estimates to compare.
    if (e.status == IdentificationStatus::kFailed ||
        e.status == IdentificationStatus::kNoConvergence) {
      check->consistent = false;
      failed_windows.push_back(fmt::format("window {} ({:.4g}-{:.4g} s): {}", w + 1, e.t_begin,
                                           e.t_end, ToString(e.status)));
    }
  }
  for (std::size_t j = 0; j < n; ++j) {
    double sw = 0.0, swx = 0.0;
    std::vector<std::size_t> used, not_resolved;
    // The parameter's bounds, when the result has them (a closed-form estimate, the instrumental
    // variables', is not held inside them).
    ParameterEstimate* whole = nullptr;
    for (ParameterEstimate& p : result->parameters) {
      if (p.name == check->names[j]) whole = &p;
    }
    if (whole != nullptr) whole->ci_contradicted = whole->robust_ci_contradicted = "";
    for (std::size_t w = 0; w < K; ++w) {
      const WindowEstimate& e = check->estimates[w];
      if (e.status == IdentificationStatus::kFailed ||
          e.status == IdentificationStatus::kNoConvergence) {
        continue;
      }
      const double s = e.robust_std_error[j];
      if (!(s > 0.0) || !std::isfinite(s) || !std::isfinite(e.value[j])) {
        not_resolved.push_back(w + 1);
        continue;
      }
      // A window whose estimate lies outside the parameter's bounds has not identified it: its
      // interval is wide enough to agree with anything, so comparing it would let the check say
      // "agree" on no evidence. It makes the check inconclusive (not consistent).
      if (whole != nullptr && whole->bounds.upper > whole->bounds.lower) {
        const Bounds& b = whole->bounds;
        const double tol = 1e-9 * std::max({std::abs(b.lower), std::abs(b.upper), 1.0});
        if (e.value[j] < b.lower - tol || e.value[j] > b.upper + tol) {
          check->consistent = false;
          outside.push_back(fmt::format(
              "window {} ({:.4g}-{:.4g} s) puts {} at {:.4g}, outside "
              "its bounds [{:.4g}, {:.4g}]",
              w + 1, e.t_begin, e.t_end, check->names[j], e.value[j], b.lower, b.upper));
          continue;
        }
      }
      used.push_back(w);
      sw += 1.0 / (s * s);
      swx += e.value[j] / (s * s);
    }
    check->compared[j] = static_cast<int>(used.size());
    std::vector<std::string> numbers;
    for (std::size_t w : not_resolved) numbers.push_back(std::to_string(w));
    if (!not_resolved.empty()) {
      skipped.push_back(fmt::format("{} (window{} {})", check->names[j],
                                    not_resolved.size() > 1 ? "s" : "", Join(numbers)));
    }
    bool agree = true;
    if (used.size() < 2) {
      unchecked.push_back(check->names[j]);
    } else {
      const double mean = swx / sw;
      double q = 0.0;
      for (std::size_t w : used) {
        const WindowEstimate& e = check->estimates[w];
        const double z = (e.value[j] - mean) / e.robust_std_error[j];
        q += z * z;
      }
      const double limit =
          boost::math::quantile(boost::math::chi_squared(static_cast<double>(used.size() - 1)),
                                1.0 - 0.05 / static_cast<double>(n));
      check->q[j] = q;
      check->q_limit[j] = limit;
      agree = q <= limit;
      if (!agree) {
        check->consistent = false;
        disagree.push_back(fmt::format("{} (Q = {:.3g} > {:.3g})", check->names[j], q, limit));
      }
      // The whole record's interval must not be contradicted by the windows either: its
      // estimate against the windows' pooled one, |x - xbar| <= z sqrt(s^2 + 1 / sum_w s_w^-2)
      // (z at the same 1 - 0.05 / n_free; the two are positively correlated, so this errs
      // towards "agree"). A model that misses dynamics can give a whole-record estimate that no
      // window supports.
      if (agree && whole != nullptr && whole->has_robust()) {
        const double z =
            boost::math::quantile(boost::math::normal(), 1.0 - 0.025 / static_cast<double>(n));
        const double se = std::sqrt(whole->robust_std_error * whole->robust_std_error + 1.0 / sw);
        if (std::abs(whole->value - mean) > z * se) {
          agree = false;
          check->consistent = false;
          disagree.push_back(fmt::format(
              "{} (the whole record's {:.4g} against the windows' pooled {:.4g} +- {:.3g})",
              check->names[j], whole->value, mean, z * se));
        }
      }
    }
    if (whole == nullptr) continue;
    // And no compared window's 95 % interval may be disjoint from the whole record's robust one
    // (estimation.h, "Intervals the windows contradict").
    if (agree && whole->has_robust()) {
      const std::vector<std::string> against =
          Contradicting(*check, j, used, whole->robust_ci_lower, whole->robust_ci_upper);
      if (!against.empty()) {
        agree = false;
        check->consistent = false;
        disagree.push_back(fmt::format(
            "{} (the whole record's robust 95 % [{:.5g}, {:.5g}] is "
            "disjoint from {})",
            check->names[j], whole->robust_ci_lower, whole->robust_ci_upper, Join(against)));
      }
    }
    whole->windows_agree = agree;
    if (!agree) {
      std::vector<std::string> all;
      for (std::size_t w : used) all.push_back(WindowInterval(check->estimates[w], j));
      whole->robust_ci_contradicted = "windows disagree: " + Join(all);
      whole->ci_contradicted = whole->robust_ci_contradicted;
    } else if (whole->std_error > 0.0) {
      // The windows agree, but the covariance interval, shorter than the robust one where the
      // residuals are correlated, can still lie outside a window's.
      const std::vector<std::string> against =
          Contradicting(*check, j, used, whole->ci_lower, whole->ci_upper);
      if (!against.empty()) whole->ci_contradicted = "disjoint from " + Join(against);
    }
  }
  std::vector<std::string> parts;
  if (check->consistent) {
    parts.push_back(
        unchecked.size() == n
            ? fmt::format("no parameter resolved by 2 of the {} windows: not checked", K)
            : fmt::format("the {} windows agree within their robust intervals", K));
  } else {
    if (!disagree.empty()) parts.push_back("the windows disagree on " + Join(disagree));
    if (!failed_windows.empty()) parts.push_back(Join(failed_windows, "; "));
    if (!outside.empty()) parts.push_back("inconclusive: " + Join(outside, "; "));
  }
  if (!skipped.empty()) parts.push_back("not resolved (not compared): " + Join(skipped));
  if (!unchecked.empty() && unchecked.size() < n) {
    parts.push_back("not checked (fewer than 2 windows resolve it): " + Join(unchecked));
  }
  check->message = Join(parts, "; ");
}

Adequacy Assess(const IdentificationResult& r, const UncertaintyOptions& options) {
  Adequacy a;
  // Gravity: the load carries M g (g along the rod, extension upwards). A fitted F_offset that
  // cancels M g says the axis is horizontal (g = 0), one of +M g0 with g = 0 that it is vertical.
  // Only an M and an F_offset that the log resolves say so: an M at its bound or not resolved
  // (a log without motion) makes any F_offset "cancel" M g, and the cause is then elsewhere.
  const PlantParams& p = r.plant;
  const auto unresolved = [&](std::string_view name) {
    const auto in = [&](const std::vector<std::string>& names) {
      return std::find(names.begin(), names.end(), name) != names.end();
    };
    return in(r.not_identifiable) || in(r.at_bound);
  };
  for (const ParameterEstimate& e : r.parameters) {
    if (e.name != "F_offset" || !e.free || !(p.M > 0.0)) continue;
    if (unresolved("M") || unresolved("F_offset")) continue;
    const double se = std::max(e.has_robust() ? e.robust_std_error : e.std_error, 1e-12);
    constexpr double kG0 = 9.80665;
    if (p.g != 0.0) {
      const double Mg = p.M * p.g;
      if (std::abs(e.value + Mg) < 0.25 * std::abs(Mg) && std::abs(Mg) > 3.0 * se) {
        a.warnings.push_back(fmt::format(
            "F_offset = {:.4g} N cancels the gravity load M g = {:.4g} N (g = {:.4g} m/s^2 "
            "along the rod): the axis looks horizontal; fix g = 0 and refit",
            e.value, Mg, p.g));
      }
    } else {
      const double Mg0 = p.M * kG0;
      if (std::abs(std::abs(e.value) - Mg0) < 0.25 * Mg0 && Mg0 > 3.0 * se) {
        a.warnings.push_back(fmt::format(
            "F_offset = {:.4g} N is about {}M g0 = {:.4g} N with g = 0: the axis looks vertical; "
            "set g = {}9.81 m/s^2 and refit",
            e.value, e.value > 0 ? "+" : "-", Mg0, e.value > 0 ? "" : "-"));
      }
    }
  }

  std::vector<std::string> reasons;
  std::string hint;
  auto set_hint = [&](std::string h) {
    if (hint.empty()) hint = std::move(h);
  };
  if (!a.warnings.empty()) set_hint("wrong g / orientation: " + a.warnings.front());
  switch (r.status) {
    case IdentificationStatus::kFailed:
      reasons.push_back("the solver failed");
      break;
    case IdentificationStatus::kNoConvergence:
      reasons.push_back("the solver did not converge");
      break;
    default:
      break;
  }
  double worst_nrmse = 0.0;
  std::vector<std::string> correlated;
  for (const ChannelFit& c : r.channels) {
    worst_nrmse = std::max(worst_nrmse, c.nrmse);
    // A white residual is noise the model cannot predict, whatever its size relative to the
    // signal (a channel with little motion): the channel fails on NRMSE only when the part of
    // its residual that the residual's own past predicts is above the limit too, or when the
    // model does worse than the channel's mean (NRMSE > 1). Untested whiteness counts as
    // systematic.
    const double systematic = c.lags > 0 ? c.systematic_nrmse : c.nrmse;
    if (!(c.nrmse <= 1.0) ||
        (!(c.nrmse <= options.max_nrmse) && !(systematic <= options.max_nrmse))) {
      reasons.push_back(
          fmt::format("{} NRMSE {:.3g} (fit {:.3g} %, systematic part {:.3g}, limit NRMSE {:.3g})",
                      ChannelWord(c.name), c.nrmse, c.fit_percent, systematic, options.max_nrmse));
    }
    if (c.lags > 0 && !c.white) {
      correlated.push_back(fmt::format("{} (max |rho| {:.2g} at lags {}-{}, bound {:.2g})",
                                       ChannelWord(c.name), c.max_autocorrelation, c.first_lag,
                                       c.first_lag + c.lags - 1, c.autocorrelation_bound));
    }
  }
  if (worst_nrmse > 0.5) {
    set_hint(
        "the model does not follow the log at all (NRMSE > 0.5; above 1 it is worse than "
        "the log's mean): "
        "a wrong model class (another kind of drive, or u not the valve input), wrong "
        "units or sign of a channel, or a wrong g / orientation");
  }
  if (!r.not_identifiable.empty()) {
    reasons.push_back("the log cannot resolve " + Join(r.not_identifiable));
    set_hint("no excitation of " + Join(r.not_identifiable) +
             ": the motion does not separate their effects (a longer or richer excitation, or "
             "fix them)");
  }
  if (!r.at_bound.empty()) {
    reasons.push_back(Join(r.at_bound) + " at a bound (not identified)");
    set_hint(
        "an estimate at its bound: a wrong unit or start value, a model term this log "
        "does not support (fix it), or bounds too narrow for this load");
  }
  if (!r.discontinuities.empty() && !r.records_split) {
    // An estimator that did not split the log (both estimate over the records jointly today):
    // an estimate over a joint is not one of this log's records.
    std::vector<std::string> where;
    for (const Discontinuity& d : r.discontinuities) where.push_back(d.message);
    reasons.push_back(fmt::format("the log is not one continuous record ({} joint{}: {})",
                                  r.discontinuities.size(), r.discontinuities.size() > 1 ? "s" : "",
                                  Join(where, "; ")));
    const std::string why =
        "records joined in one log (concatenated files, a dropped buffer, a re-armed trigger, a "
        "restart, a gap re-stamped uniformly): the estimate was not split at the joints; cut the "
        "log at the joints";
    hint = hint.empty() ? why : why + "; or " + hint;
  }
  if (r.window_check.windows >= 2 && !r.window_check.consistent) {
    reasons.push_back(r.window_check.message);
    set_hint(
        "the record is not stationary, or the model lacks dynamics that change over it "
        "(hysteresis, friction or stiffness depending on amplitude or frequency, warming)");
  }
  if (r.filter_check.half_window > 0 && !r.filter_check.consistent) {
    reasons.push_back(r.filter_check.message);
    const std::string why =
        "the filtered equation is not consistent: sensor noise fed back through a closed loop "
        "(the smoothing window reaches samples that already answer the noise), a force sampled "
        "differently from the position (--zoh), noise in the filtered position, or dynamics "
        "the model lacks between the two filter bandwidths; multiple shooting (the default "
        "method) is the estimator for noisy closed-loop logs, or instrumental variables with "
        "the reference position y_d logged (--iv-reference)";
    // With another cause named already (the time windows disagree too), both are likely.
    hint = hint.empty() ? why : hint + "; or " + why;
  }
  if (r.sampling_check.run && !r.sampling_check.consistent) {
    reasons.push_back(r.sampling_check.message);
    const std::string why =
        "the force between samples is not the line between them: if u is held over each "
        "logged interval (a controller at the log's rate), the ZOH force average (--zoh) is "
        "the model; if the loop is faster than the log, the sample kernel is, and the check "
        "does not apply (EquationErrorOptions::sampling_check)";
    hint = hint.empty() ? why : hint + "; or " + why;
  }
  if (r.samples_used < 1000) {
    set_hint(fmt::format("too short a log ({} samples used)", r.samples_used));
  }
  if (!correlated.empty()) {
    set_hint("the model misses dynamics: the residuals are correlated, " + Join(correlated));
  }
  set_hint("the model misses part of the dynamics, or the noise is larger than assumed");
  a.fits = reasons.empty();
  if (a.fits) {
    a.verdict = "the model fits this log";
    if (!correlated.empty()) {
      a.verdict += "; its residuals are correlated (" + Join(correlated) +
                   "): the robust intervals allow for it";
    }
  } else {
    a.verdict = "the model does not fit this log: " + Join(reasons, "; ");
    a.hint = hint;
  }
  return a;
}

}  // namespace bumpless::identification::internal
