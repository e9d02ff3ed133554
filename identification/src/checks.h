// Private: the window-consistency check and the adequacy verdict shared by both estimators
// (estimation.h, "Robust interval, window check, adequacy").
#pragma once

#include <algorithm>
#include <chrono>
#include <stdexcept>
#include <string_view>
#include <cstddef>
#include <string>
#include <utility>
#include <vector>

#include <fmt/format.h>

#include "bumpless/identification/estimation.h"
#include "bumpless/identification/log.h"
#include "uncertainty.h"

namespace bumpless::identification::internal {

/// Samples [first, last) of `log` as a log of its own (same source, dt, lines).
Log SliceLog(const Log& log, std::size_t first, std::size_t last);

/// Q statistics, limit and verdict of the window check from its window estimates (filled in
/// `check`), and windows_agree of the result's parameters.
void CompareWindows(WindowCheck* check, IdentificationResult* result);

/// The adequacy verdict of `result` (channels, identifiability, bounds, window check) and the
/// gravity warning, for the plant `plant` (with the estimates) and the free parameters.
Adequacy Assess(const IdentificationResult& result, const UncertaintyOptions& options);

/// The options of the window [first, last) of the log: per-sample options cut to it (the
/// equation error's reference, one position per log sample); the others as given.
/// The joints inside [first, last), as samples of the window.
inline std::vector<std::size_t> JointsInWindow(const std::vector<std::size_t>& joints,
                                               std::size_t first, std::size_t last) {
  std::vector<std::size_t> out;
  for (std::size_t j : joints) {
    if (j > first && j < last) out.push_back(j - first);
  }
  return out;
}
inline void CutToWindow(ShootingOptions& window, const ShootingOptions& full, std::size_t first,
                        std::size_t last) {
  window.joints = JointsInWindow(full.joints, first, last);
}
inline void CutToWindow(EquationErrorOptions& window, const EquationErrorOptions& full,
                        std::size_t first, std::size_t last) {
  window.joints = JointsInWindow(full.joints, first, last);
  if (full.reference.empty()) return;
  window.reference.assign(full.reference.begin() + static_cast<std::ptrdiff_t>(first),
                          full.reference.begin() + static_cast<std::ptrdiff_t>(last));
}

/// The options of a re-estimation of `result`'s free parameters (the window and the filter
/// checks): `options` started from the estimate, with the same bounds and no window check of
/// its own; the free parameters' names, in order, appended to `names`.
template <typename Options>
Options ReestimationOptions(const Options& options, const IdentificationResult& result,
                            std::vector<std::string>* names) {
  Options o = options;
  o.uncertainty.windows = 0;
  o.initial = result.plant;
  o.bounds.clear();
  for (const ParameterEstimate& p : result.parameters) {
    if (!p.free) continue;
    o.bounds[p.name] = p.bounds;
    names->push_back(p.name);
  }
  return o;
}

/// The estimate of each of K disjoint windows with the same options, started from the full
/// estimate (same bounds, no window check of their own), compared (CompareWindows); then the
/// verdict. `solve(log, options)` is the estimator without the checks.
template <typename Options, typename Solve>
void AddChecks(const Log& log, const Options& options, const Solve& solve,
               IdentificationResult* result) {
  const UncertaintyOptions& u = options.uncertainty;
  WindowCheck& check = result->window_check;
  check = WindowCheck{};
  const bool usable = result->status == IdentificationStatus::kConverged ||
                      result->status == IdentificationStatus::kAtBound;
  if (u.windows >= 2 && usable) {
    const std::size_t K = static_cast<std::size_t>(u.windows);
    Options o = ReestimationOptions(options, *result, &check.names);
    check.windows = u.windows;
    try {
      for (std::size_t w = 0; w < K; ++w) {
        if (options.stop.stop_requested()) return;
        const std::size_t first = w * log.size() / K, last = (w + 1) * log.size() / K;
        const Log part = SliceLog(log, first, last);
        CutToWindow(o, options, first, last);
        const IdentificationResult r = solve(part, o);
        WindowEstimate e;
        e.first = first;
        e.last = last;
        e.t_begin = log.t[first];
        e.t_end = log.t[last - 1];
        e.status = r.status;
        for (const std::string& name : check.names) {
          const ParameterEstimate& p = r.Parameter(name);
          e.value.push_back(p.value);
          e.robust_std_error.push_back(p.has_robust() ? p.robust_std_error : p.std_error);
        }
        check.estimates.push_back(std::move(e));
      }
      CompareWindows(&check, result);
    } catch (const LogError& e) {
      // A window too short for the estimator: no check.
      check = WindowCheck{};
      check.message = std::string("window check not run: ") + e.what();
    }
  }
  result->adequacy = Assess(*result, u);
}

/// Validates the options (FieldError "<prefix>.<field>: ..."), runs `solve`, then
/// the checks; solve_time covers all of it.
template <typename Options, typename Solve>
IdentificationResult EstimateWithChecks(const Log& log, const Options& options,
                                        std::string_view prefix, const Solve& solve) {
  const auto start = std::chrono::steady_clock::now();
  Validate(options, prefix);
  // The joints (log.h, "Discontinuities"): found and given, merged; the solve and the windows
  // take them through the options.
  // Without detection, the time column's joints (gaps, time going back) only.
  std::vector<Discontinuity> found = FindDiscontinuities(log, options.discontinuities);
  Options o = options;
  for (const Discontinuity& d : found) o.joints.push_back(d.sample);
  for (std::size_t j : options.joints) {
    if (j == 0 || j >= log.size()) {
      throw std::invalid_argument(
          fmt::format("{}.joints: sample {} is not inside the log ({} "
                      "samples, {})",
                      prefix, j, log.size(), log.source));
    }
    if (std::none_of(found.begin(), found.end(),
                     [&](const Discontinuity& d) { return d.sample == j; })) {
      Discontinuity d;
      d.sample = j;
      d.t = log.t[j];
      d.channel = "given";
      d.message = fmt::format("{}: a joint given at t = {:.6g} s", log.Where(j), log.t[j]);
      found.push_back(std::move(d));
    }
  }
  std::sort(o.joints.begin(), o.joints.end());
  o.joints.erase(std::unique(o.joints.begin(), o.joints.end()), o.joints.end());
  std::sort(found.begin(), found.end(),
            [](const Discontinuity& a, const Discontinuity& b) { return a.sample < b.sample; });
  IdentificationResult result = solve(log, o);
  result.discontinuities = std::move(found);
  if (result.records.empty()) result.records = Records(log, o.joints);
  if (!options.stop.stop_requested()) AddChecks(log, o, solve, &result);
  if (options.stop.stop_requested()) result = Cancelled();
  result.solve_time =
      std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
  return result;
}

}  // namespace bumpless::identification::internal
