#include "bumpless/identification/log.h"

#include <algorithm>
#include <array>
#include <cmath>
#include <limits>
#include <utility>

#include <fmt/format.h>

#include "bumpless/core/validation.h"

namespace bumpless::identification {
namespace {

constexpr std::array<std::string_view, kNumChannels> kNames = {"t",  "u",  "y", "v",
                                                               "p1", "p2", "F", "y_d"};
constexpr std::array<std::string_view, kNumChannels> kSiUnits = {"s",  "V",  "m", "m/s",
                                                                 "Pa", "Pa", "N", "m"};

int Index(Channel c) {
  return static_cast<int>(c);
}

std::string PercentString(double x) {
  return fmt::format("{:.3g} %", 100.0 * x);
}

// The median of x (reordered).
double MedianOf(std::vector<double>& x) {
  const auto mid = x.begin() + static_cast<std::ptrdiff_t>(x.size() / 2);
  std::nth_element(x.begin(), mid, x.end());
  return *mid;
}

// (median, robust scale) of x: 1.4826 MAD, or 1.2533 mean |x - median| when the MAD is 0
// (a quantised channel mostly at rest); 0 for a constant x.
std::pair<double, double> RobustLocationScale(const std::vector<double>& x) {
  std::vector<double> w = x;
  const double median = MedianOf(w);
  double sum = 0.0;
  for (std::size_t i = 0; i < x.size(); ++i) {
    w[i] = std::abs(x[i] - median);
    sum += w[i];
  }
  const double mad = MedianOf(w);
  if (mad > 0.0) return {median, 1.4826 * mad};
  return {median, x.empty() ? 0.0 : 1.2533 * sum / static_cast<double>(x.size())};
}

// A value of channel `c` with a readable unit: "38.6 um", "0.21 bar".
std::string Amount(Channel c, double x) {
  switch (c) {
    case Channel::kY:
      return std::abs(x) < 1e-3 ? fmt::format("{:.3g} um", x * 1e6)
                                : fmt::format("{:.3g} mm", x * 1e3);
    case Channel::kV:
      return fmt::format("{:.3g} mm/s", x * 1e3);
    case Channel::kP1:
    case Channel::kP2:
      return fmt::format("{:.3g} bar", x * 1e-5);
    case Channel::kF:
      return fmt::format("{:.4g} N", x);
    default:
      return fmt::format("{:.4g} {}", x, ChannelUnit(c));
  }
}

std::string_view ChannelWord(Channel c) {
  switch (c) {
    case Channel::kY:
      return "position";
    case Channel::kV:
      return "velocity";
    case Channel::kP1:
      return "pressure p1";
    case Channel::kP2:
      return "pressure p2";
    case Channel::kF:
      return "force";
    default:
      return ChannelName(c);
  }
}

// The label of channel c in messages: "column 1 (t)", or "column (t)" for a log built in memory.
std::string Label(const Log& log, Channel c) {
  const std::string& l = log.column_label[static_cast<std::size_t>(Index(c))];
  return l.empty() ? fmt::format("column ({})", ChannelName(c)) : l;
}

// Sample i's time repeats sample i - 1's: two samples at one instant, which no record has (log.h;
// ValidateLog and FindDiscontinuities say it alike).
std::string RepeatedTime(const Log& log, std::size_t i) {
  return fmt::format("{}: {}: time {} s is not after the previous sample's {} s", log.Where(i),
                     Label(log, Channel::kT), log.t[i], log.t[i - 1]);
}

// The readers' rule for one value, x = channel c's sample i (log.h, ValidateLog): finite and
// |x| <= kMaxLogMagnitude. The message that refuses it ("<file>:<line>: <column>: ..."), or
// empty for a good value; ValidateLog and FindDiscontinuities (a log built in memory) say it
// alike.
std::string BadValue(const Log& log, Channel c, std::size_t i) {
  const double x = log.data(c)[i];
  if (!std::isfinite(x)) {
    return fmt::format("{}: {}: non-finite value '{}'", log.Where(i), Label(log, c), x);
  }
  if (std::abs(x) > kMaxLogMagnitude) {
    return fmt::format(
        "{}: {}: value {:.6g} {} is out of range (|value| > {:g} {}, in SI units): an "
        "instrument's overload or not-a-number marker (SCPI instruments write 9.9e37), or a "
        "wrong unit",
        log.Where(i), Label(log, c), x, ChannelUnit(c), kMaxLogMagnitude, ChannelUnit(c));
  }
  return {};
}

// The sampling interval of a log from its time steps t_i - t_{i-1}: the median of the steps
// forward (a step back is a joint between two records, log.h, not a sampling interval); 0 when
// time never steps forward. The one median step of ValidateLog and FindDiscontinuities.
double MedianForwardStep(const std::vector<double>& steps) {
  std::vector<double> forward;
  forward.reserve(steps.size());
  for (const double d : steps) {
    if (d > 0.0) forward.push_back(d);
  }
  return forward.empty() ? 0.0 : MedianOf(forward);
}

}  // namespace

std::string_view ChannelName(Channel c) {
  return kNames[static_cast<std::size_t>(c)];
}
std::string_view ChannelUnit(Channel c) {
  return kSiUnits[static_cast<std::size_t>(c)];
}

std::optional<Channel> ChannelFromName(std::string_view name) {
  for (int i = 0; i < kNumChannels; ++i) {
    if (kNames[static_cast<std::size_t>(i)] == name) return static_cast<Channel>(i);
  }
  return std::nullopt;
}

const UnitDef* ChannelUnitDef(Channel channel, std::string_view unit) {
  const std::string_view si = ChannelUnit(channel);
  return FindUnit(unit.empty() ? si : unit, si);
}

std::vector<double>& Log::data(Channel c) {
  return const_cast<std::vector<double>&>(std::as_const(*this).data(c));
}

const std::vector<double>& Log::data(Channel c) const {
  switch (c) {
    case Channel::kT:
      return t;
    case Channel::kU:
      return u;
    case Channel::kY:
      return y;
    case Channel::kV:
      return v;
    case Channel::kP1:
      return p1;
    case Channel::kP2:
      return p2;
    case Channel::kF:
      return F;
    case Channel::kYd:
      return y_d;
  }
  return t;
}

std::string Log::Where(std::size_t i) const {
  const int l = i < line.size() ? line[i] : static_cast<int>(i) + 1;
  if (mat) return fmt::format("{}, element {}", source, l);
  return fmt::format("{}:{}", source, l);
}

void ValidateLog(Log& log, double sampling_tolerance, int min_samples) {
  const std::size_t n = log.t.size();
  if (log.line.size() != n) {
    log.line.resize(n);
    for (std::size_t i = 0; i < n; ++i) log.line[i] = static_cast<int>(i) + 1;
  }
  auto label = [&](Channel c) { return Label(log, c); };
  for (int ci = 0; ci < kNumChannels; ++ci) {
    const Channel c = static_cast<Channel>(ci);
    const std::vector<double>& x = log.data(c);
    const bool required = c == Channel::kT || c == Channel::kY;
    if (x.empty() && !required) continue;
    if (x.size() != n) {
      throw LogError(
          fmt::format("{}: {}: {} values, but t has {}", log.source, label(c), x.size(), n));
    }
    for (std::size_t i = 0; i < n; ++i) {
      if (std::string bad = BadValue(log, c, i); !bad.empty()) throw LogError(std::move(bad));
    }
  }
  if (log.p1.empty() != log.p2.empty()) {
    throw LogError(fmt::format("{}: missing required column '{}' (p1 and p2 go together)",
                               log.source, log.p1.empty() ? "p1" : "p2"));
  }
  if (n < static_cast<std::size_t>(min_samples)) {
    RequireSamples(log, static_cast<std::size_t>(min_samples), "a log (min_samples)");
  }
  // Time going back (records concatenated, a re-armed trigger) is a joint between two records
  // (log.h); a time repeated is two samples at one instant, which no record has.
  for (std::size_t i = 1; i < n; ++i) {
    if (log.t[i] == log.t[i - 1]) throw LogError(RepeatedTime(log, i));
  }
  std::vector<double> dts(n - 1);
  for (std::size_t i = 1; i < n; ++i) dts[i - 1] = log.t[i] - log.t[i - 1];
  const double dt = MedianForwardStep(dts);
  if (!(dt > 0.0)) {
    throw LogError(
        fmt::format("{}: {}: time never steps forward ({:.6g} s ... {:.6g} s): no sampling "
                    "interval",
                    log.source, label(Channel::kT), log.t.front(), log.t.back()));
  }
  // A step over time_gap x the median (DiscontinuityOptions' default) is a time gap, samples not
  // logged (a pause of the DAQ, a dropped buffer), and a step back a concatenation: joints
  // between two records, which FindDiscontinuities reports and the estimators split at (log.h),
  // not jitter.
  const double gap = DiscontinuityOptions{}.time_gap * dt;
  double jitter = 0.0;
  std::size_t worst = 0;
  for (std::size_t i = 0; i < dts.size(); ++i) {
    if (dts[i] > gap || dts[i] < 0.0) continue;
    const double d = std::abs(dts[i] - dt);
    if (d > jitter) {
      jitter = d;
      worst = i + 1;
    }
  }
  if (jitter > sampling_tolerance * dt) {
    throw LogError(
        fmt::format("{}: {}: sampling interval {:.6g} s deviates from the median "
                    "{:.6g} s by {} (tolerance {}); jitter max |dt - dt_median| = "
                    "{:.6g} s",
                    log.Where(worst), label(Channel::kT), dts[worst - 1], dt,
                    PercentString(jitter / dt), PercentString(sampling_tolerance), jitter));
  }
  log.dt = dt;
  log.jitter = jitter;
}

void PutOnUniformGrid(Log& log, double dt, double tolerance) {
  if (!(dt > 0.0) || !std::isfinite(dt)) {
    throw std::invalid_argument(
        fmt::format("PutOnUniformGrid: dt must be a finite number > 0 s "
                    "(got {})",
                    dt));
  }
  if (!(tolerance >= 0.0) || !std::isfinite(tolerance)) {
    throw std::invalid_argument(fmt::format(
        "PutOnUniformGrid: tolerance must be a finite number >= 0 (got {})", tolerance));
  }
  const std::size_t n = log.y.size();
  const double t0 = log.t.empty() ? 0.0 : log.t.front();
  double deviation = 0.0;
  const bool logged = log.t.size() == n && n > 0;
  if (logged && n > 2) {
    // A time gap in the logged t (a step over time_gap x its median step): a grid through it
    // would join the records before and after it as one, the gap's samples unaccounted for.
    std::vector<double> steps(n - 1);
    for (std::size_t i = 1; i < n; ++i) steps[i - 1] = log.t[i] - log.t[i - 1];
    std::vector<double> sorted = steps;
    const double median = MedianOf(sorted);
    const double limit = DiscontinuityOptions{}.time_gap * median;
    for (std::size_t i = 1; i < n && median > 0.0; ++i) {
      const std::string& l = log.column_label[static_cast<std::size_t>(Index(Channel::kT))];
      if (steps[i - 1] < 0.0) {
        // Time going back: records concatenated, which a grid would run together.
        throw LogError(fmt::format(
            "{}: {}: time goes back from {:.6g} s to {:.6g} s (records joined): a uniform grid "
            "(dt = {} s) cannot run across it; read the log with its own time column (no dt): "
            "the step back is then a joint between two records, and the estimators split there",
            log.Where(i), l.empty() ? std::string("column (t)") : l, log.t[i - 1], log.t[i], dt));
      }
      if (!(steps[i - 1] > limit)) continue;
      throw LogError(fmt::format(
          "{}: {}: a time gap of {:.4g} s after t = {:.6g} s (about {:.0f} samples missing at "
          "the median step {:.3g} s): a uniform grid (dt = {} s) cannot run across it; read "
          "the log with its own time column (no dt): the gap is then a joint between two "
          "records, and the estimators split there",
          log.Where(i), l.empty() ? std::string("column (t)") : l, steps[i - 1], log.t[i - 1],
          steps[i - 1] / median - 1.0, median, dt));
    }
  }
  if (logged && n > 2) {
    // A dt that the logged time stamps contradict: the grid would stretch or compress the
    // record (a dt of 2 ms over a 1 ms log halves every rate the estimators see). Rounded time
    // stamps (what the grid is for) move the mean step over the whole log by at most a
    // rounding step / (n - 1), so the mean step is compared, not each step.
    const double mean = (log.t[n - 1] - log.t[0]) / static_cast<double>(n - 1);
    const std::string& l = log.column_label[static_cast<std::size_t>(Index(Channel::kT))];
    if (!(mean > 0.0)) {
      throw LogError(fmt::format(
          "{}: {}: the logged time stamps do not increase over the log (t = {:.6g} ... {:.6g} "
          "s): they cannot be put on a uniform grid (dt = {} s); drop the time column and give "
          "dt alone",
          log.Where(n - 1), l.empty() ? std::string("column (t)") : l, log.t[0], log.t[n - 1], dt));
    }
    if (!(std::abs(mean - dt) <= tolerance * mean)) {
      throw LogError(fmt::format(
          "{}: {}: the logged time stamps step by {:.6g} s on average (t = {:.6g} ... {:.6g} s "
          "over {} samples), but the sampling interval given is dt = {} s ({} apart, tolerance "
          "{}): a uniform grid with this dt would rescale the record's time by {:.4g}; give the "
          "log's own interval (dt = {:.6g} s) or read the log with its own time column (no dt)",
          log.Where(n - 1), l.empty() ? std::string("column (t)") : l, mean, log.t[0], log.t[n - 1],
          n, dt, PercentString(std::abs(mean - dt) / mean), PercentString(tolerance), dt / mean,
          mean));
    }
  }
  if (!logged) log.t.assign(n, 0.0);
  for (std::size_t i = 0; i < n; ++i) {
    const double t = t0 + static_cast<double>(i) * dt;
    if (logged) deviation = std::max(deviation, std::abs(log.t[i] - t));
    log.t[i] = t;
  }
  log.uniform_grid = true;
  log.grid_deviation = deviation;
  if (log.column_label[static_cast<std::size_t>(Index(Channel::kT))].empty() || !logged) {
    log.column_label[static_cast<std::size_t>(Index(Channel::kT))] =
        fmt::format("uniform grid (dt = {} s)", dt);
  }
}

void Validate(const DiscontinuityOptions& o, std::string_view prefix) {
  const auto check = [&](std::string_view name, double x, double above, std::string_view what) {
    if (!(x > above) || !std::isfinite(x)) {
      throw FieldError(fmt::format("{}.{}", prefix, name), std::string(what), fmt::format("{}", x));
    }
  };
  check("jump_threshold", o.jump_threshold, 0.0, "must be a finite number > 0");
  check("kinematic_threshold", o.kinematic_threshold, 0.0, "must be a finite number > 0");
  check("time_gap", o.time_gap, 1.0, "must be a finite number > 1");
}

void ValidateJoints(const std::vector<std::size_t>& joints, std::string_view field) {
  for (std::size_t k = 0; k < joints.size(); ++k) {
    if (joints[k] == 0 || (k > 0 && joints[k] <= joints[k - 1])) {
      throw FieldError(fmt::format("{}[{}]", field, k),
                       "first samples of records after the first: > 0 and increasing",
                       std::to_string(joints[k]));
    }
  }
}

std::vector<Discontinuity> FindDiscontinuities(const Log& log,
                                               const DiscontinuityOptions& options) {
  Validate(options);
  std::vector<Discontinuity> found;
  const std::size_t n = log.size();
  if (n < 5 || log.y.size() != n) return found;
  // A log built in memory need not have passed ValidateLog: a value not finite or out of range
  // (in any channel of the log's length, the ones searched below) and a time repeated are
  // invalid input, not joints (log.h), and are refused as ValidateLog refuses them, with the
  // sample.
  for (int ci = 0; ci < kNumChannels; ++ci) {
    const Channel c = static_cast<Channel>(ci);
    if (log.data(c).size() != n) continue;
    for (std::size_t i = 0; i < n; ++i) {
      if (std::string bad = BadValue(log, c, i); !bad.empty()) {
        throw LogError(fmt::format("{} (sample {}, from 0)", bad, i));
      }
    }
  }
  for (std::size_t i = 1; i < n; ++i) {
    if (log.t[i] == log.t[i - 1]) {
      throw LogError(fmt::format(
          "{} (sample {}, from 0): a time repeated is two samples at one instant, not a joint",
          RepeatedTime(log, i), i));
    }
  }
  // Time: steps back or gaps, against the median step forward (ValidateLog's).
  std::vector<double> steps(n - 1);
  for (std::size_t i = 1; i < n; ++i) steps[i - 1] = log.t[i] - log.t[i - 1];
  const double dt = MedianForwardStep(steps);
  for (std::size_t j = 1; j < n; ++j) {
    const double step = steps[j - 1];
    Discontinuity d;
    d.sample = j;
    d.t = log.t[j];
    d.channel = "t";
    d.jump = step;
    d.z = dt > 0.0 ? step / dt : 0.0;
    if (step < 0.0) {
      d.message = fmt::format(
          "{}: the log has a discontinuity at t = {:.6g} s: time goes back from {:.6g} s (a "
          "step of {:.3g} s, median {:.3g} s): records joined",
          log.Where(j), log.t[j], log.t[j - 1], step, dt);
    } else if (dt > 0.0 && step > options.time_gap * dt) {
      d.message = fmt::format(
          "{}: the log has a discontinuity at t = {:.6g} s: a time gap of {:.4g} s after "
          "t = {:.6g} s (about {:.0f} samples missing at the median step {:.3g} s)",
          log.Where(j), log.t[j], step, log.t[j - 1], step / dt - 1.0, dt);
    } else {
      continue;
    }
    found.push_back(std::move(d));
  }
  // Without detection, the time column's joints only (log.h).
  if (!options.detect) return found;
  // Jumps in the state channels (the statistic T_j of log.h).
  std::vector<double> d2;
  for (Channel c : {Channel::kY, Channel::kV, Channel::kP1, Channel::kP2, Channel::kF}) {
    const std::vector<double>& x = log.data(c);
    if (x.size() != n) continue;
    d2.resize(n - 2);  // d2[i] is centred at sample i + 1
    for (std::size_t i = 0; i + 2 < n; ++i) d2[i] = x[i + 2] - 2.0 * x[i + 1] + x[i];
    const double s = RobustLocationScale(d2).second;
    if (!(s > 0.0)) continue;
    // K at joint j (between j - 1 and j), j = 2 ... n - 2: d2[j - 2] and -d2[j - 1].
    const auto K = [&](std::size_t j) -> double {
      if (j < 2 || j + 2 > n) return 0.0;
      const double a = d2[j - 2], b = -d2[j - 1];
      if ((a > 0.0) != (b > 0.0) || a == 0.0 || b == 0.0) return 0.0;
      return std::copysign(std::min(std::abs(a), std::abs(b)), a);
    };
    for (std::size_t j = 2; j + 2 <= n; ++j) {
      const double k = K(j);
      if (std::abs(k) <= options.jump_threshold * s) continue;
      const double t = std::abs(k) - std::max(std::abs(K(j - 1)), std::abs(K(j + 1)));
      const double z = t / s;
      if (z <= options.jump_threshold) continue;
      Discontinuity d;
      d.sample = j;
      d.t = log.t[j];
      d.channel = std::string(ChannelName(c));
      d.jump = k;
      d.z = z;
      d.message = fmt::format(
          "{}: the log has a discontinuity at t = {:.6g} s: {} jumps {} in one sample ({:.3g} "
          "sigma of the log's own second differences, threshold {:.3g})",
          log.Where(j), log.t[j], ChannelWord(c), Amount(c, k), z, options.jump_threshold);
      found.push_back(std::move(d));
    }
  }
  // Kinematics: the position step that the logged velocity does not account for.
  if (log.v.size() == n) {
    std::vector<double> e(n - 1);
    for (std::size_t j = 1; j < n; ++j) {
      e[j - 1] = (log.y[j] - log.y[j - 1]) - steps[j - 1] * 0.5 * (log.v[j] + log.v[j - 1]);
    }
    // Plain variables, not a structured binding: the lambda below captures median, which
    // clang before 16 refuses for a binding (the fuzz build).
    const std::pair<double, double> location_scale = RobustLocationScale(e);
    const double median = location_scale.first;
    const double s = location_scale.second;
    if (s > 0.0) {
      for (std::size_t j = 1; j < n; ++j) {
        const double z = std::abs(e[j - 1] - median) / s;
        if (!(z > options.kinematic_threshold)) continue;
        // A single outlier in y moves it out and back: e_j and e_{j+1} (or e_{j-1}) of
        // opposite signs and comparable size. Not a joint: the record goes on.
        const double ej = e[j - 1] - median;
        const auto back = [&](std::size_t i) {
          if (i < 1 || i >= n) return false;
          const double ei = e[i - 1] - median;
          return (ei > 0.0) != (ej > 0.0) && std::abs(ei) > 0.5 * std::abs(ej);
        };
        if (back(j + 1) || back(j - 1)) continue;
        Discontinuity d;
        d.sample = j;
        d.t = log.t[j];
        d.channel = "y, v";
        d.jump = ej;
        d.z = z;
        d.message = fmt::format(
            "{}: the log has a discontinuity at t = {:.6g} s: position moves {} in one sample "
            "where the logged velocity ({}) accounts for {} ({:.3g} sigma of the log's own "
            "kinematic residual, threshold {:.3g})",
            log.Where(j), log.t[j], Amount(Channel::kY, log.y[j] - log.y[j - 1]),
            Amount(Channel::kV, 0.5 * (log.v[j] + log.v[j - 1])),
            Amount(Channel::kY, steps[j - 1] * 0.5 * (log.v[j] + log.v[j - 1])), z,
            options.kinematic_threshold);
        found.push_back(std::move(d));
      }
    }
  }
  // One joint per cluster (within 2 samples): a time joint first, else the strongest z
  // relative to its threshold.
  const auto strength = [&](const Discontinuity& d) {
    if (d.channel == "t") return std::numeric_limits<double>::infinity();
    return d.z / (d.channel == "y, v" ? options.kinematic_threshold : options.jump_threshold);
  };
  std::stable_sort(found.begin(), found.end(), [](const Discontinuity& a, const Discontinuity& b) {
    return a.sample < b.sample;
  });
  std::vector<Discontinuity> joints;
  for (Discontinuity& d : found) {
    if (!joints.empty() && d.sample <= joints.back().sample + 2) {
      if (strength(d) > strength(joints.back())) joints.back() = std::move(d);
      continue;
    }
    joints.push_back(std::move(d));
  }
  return joints;
}

std::vector<LogRecord> Records(const Log& log, const std::vector<std::size_t>& joints) {
  std::vector<LogRecord> out;
  const std::size_t n = log.size();
  std::size_t first = 0;
  for (std::size_t k = 0; k <= joints.size(); ++k) {
    const std::size_t last = k < joints.size() ? joints[k] : n;
    if (last <= first || last > n) continue;
    LogRecord r;
    r.first = first;
    r.last = last;
    r.t_begin = log.t[first];
    r.t_end = log.t[last - 1];
    out.push_back(r);
    first = last;
  }
  return out;
}

void RequireChannel(const Log& log, Channel c, std::string_view what) {
  const std::vector<double>& x = log.data(c);
  if (x.size() == log.size() && !x.empty()) return;
  throw LogError(fmt::format("{}: missing required column '{}' (needed by {})", log.source,
                             ChannelName(c), what));
}

void RequireSamples(const Log& log, std::size_t required, std::string_view what) {
  if (log.size() >= required) return;
  const int first = log.line.empty() ? 1 : log.line.front();
  const int last = log.line.empty() ? 0 : log.line.back();
  throw LogError(fmt::format("{}: {} {}-{}: {} samples, but at least {} are required for {}",
                             log.source, log.mat ? "elements" : "lines", first, last, log.size(),
                             required, what));
}

}  // namespace bumpless::identification
