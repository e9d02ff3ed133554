#include "bumpless/identification/log.h"

#include <algorithm>
#include <array>
#include <cmath>
#include <utility>

#include <fmt/format.h>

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
  auto label = [&](Channel c) -> std::string {
    const std::string& l = log.column_label[static_cast<std::size_t>(Index(c))];
    return l.empty() ? fmt::format("column ({})", ChannelName(c)) : l;
  };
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
      if (!std::isfinite(x[i])) {
        throw LogError(fmt::format("{}: {}: non-finite value '{}'", log.Where(i), label(c), x[i]));
      }
    }
  }
  if (log.p1.empty() != log.p2.empty()) {
    throw LogError(fmt::format("{}: missing required column '{}' (p1 and p2 go together)",
                               log.source, log.p1.empty() ? "p1" : "p2"));
  }
  if (n < static_cast<std::size_t>(min_samples)) {
    RequireSamples(log, static_cast<std::size_t>(min_samples), "a log (min_samples)");
  }
  for (std::size_t i = 1; i < n; ++i) {
    if (!(log.t[i] > log.t[i - 1])) {
      throw LogError(fmt::format("{}: {}: time {} s is not after the previous sample's {} s",
                                 log.Where(i), label(Channel::kT), log.t[i], log.t[i - 1]));
    }
  }
  std::vector<double> dts(n - 1);
  for (std::size_t i = 1; i < n; ++i) dts[i - 1] = log.t[i] - log.t[i - 1];
  std::vector<double> sorted = dts;
  std::nth_element(sorted.begin(), sorted.begin() + static_cast<long>(sorted.size() / 2),
                   sorted.end());
  const double dt = sorted[sorted.size() / 2];
  double jitter = 0.0;
  std::size_t worst = 0;
  for (std::size_t i = 0; i < dts.size(); ++i) {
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

void PutOnUniformGrid(Log& log, double dt) {
  if (!(dt > 0.0) || !std::isfinite(dt)) {
    throw std::invalid_argument(
        fmt::format("PutOnUniformGrid: dt must be a finite number > 0 s "
                    "(got {})",
                    dt));
  }
  const std::size_t n = log.y.size();
  const double t0 = log.t.empty() ? 0.0 : log.t.front();
  double deviation = 0.0;
  const bool logged = log.t.size() == n && n > 0;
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
