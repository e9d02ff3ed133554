#include "bumpless/core/switch_trace.h"

#include <algorithm>
#include <cmath>
#include <stdexcept>

#include "bumpless/core/validation.h"

namespace bumpless {

void Validate(const SwitchTraceOptions& o, std::string_view prefix) {
  if (!(o.before >= 0.0) || !std::isfinite(o.before)) {
    FailField(prefix, "before", "must be a finite number >= 0 s", o.before);
  }
  RequirePositive(prefix, "after", o.after, "s");
  if (o.max_traces < 1) FailField(prefix, "max_traces", "must be >= 1", o.max_traces);
}

SwitchTraceSink::SwitchTraceSink(const Scenario& scenario, const SwitchTraceOptions& options)
    : options_(options) {
  Validate(options);
  const double period = scenario.controller.Ts * scenario.simulation.decimation;
  // The rows of the last `before` seconds, and the switch row itself.
  ring_.resize(static_cast<std::size_t>(std::ceil(options.before / period - 1e-9)) + 1);
  window_rows_ = static_cast<std::size_t>(std::ceil(options.after / period - 1e-9)) + 1;
  traces_.reserve(static_cast<std::size_t>(options.max_traces));
}

void SwitchTraceSink::Headers(std::span<const std::string> headers) {
  const auto column = [&](const char* name) {
    const auto it = std::find(headers.begin(), headers.end(), name);
    if (it == headers.end()) {
      throw std::invalid_argument(std::string("SwitchTraceSink: the run logs no column \"") + name +
                                  "\"");
    }
    return static_cast<std::size_t>(it - headers.begin());
  };
  t_ = column("t [s]");
  v_ = column("v [m/s]");
  a_ = column("a [m/s^2]");
  F_ = column("F [N]");
  F_d_ = column("F_d [N]");
  mode_ = column("mode [-]");
}

void SwitchTraceSink::Keep(SwitchTrace& trace, const Row& r) const {
  trace.t.push_back(r.t);
  trace.force_deviation.push_back(r.force_deviation);
  trace.v.push_back(r.v);
  trace.a.push_back(r.a);
}

void SwitchTraceSink::Append(std::span<const double> row) {
  const Row r{row[t_], row[F_] - row[F_d_], row[v_], row[a_]};
  const double mode = row[mode_];
  if (last_mode_ >= 0.0 && mode != last_mode_) {
    if (static_cast<int>(traces_.size()) < options_.max_traces) {
      SwitchTrace trace;
      trace.index = switches_;
      trace.to = static_cast<Mode>(static_cast<int>(mode));
      trace.t_switch = r.t;
      trace.t_begin = r.t - options_.before;
      trace.t_end = r.t + options_.after;
      const std::size_t rows = ring_.size() + window_rows_;
      trace.t.reserve(rows);
      trace.force_deviation.reserve(rows);
      trace.v.reserve(rows);
      trace.a.reserve(rows);
      // The ring's rows inside the window, oldest first.
      const std::size_t n = ring_.size();
      for (std::size_t i = 0; i < ring_count_; ++i) {
        const Row& old = ring_[(ring_next_ + n - ring_count_ + i) % n];
        if (old.t >= trace.t_begin - 1e-12) Keep(trace, old);
      }
      traces_.push_back(std::move(trace));
    } else {
      ++omitted_;
    }
    ++switches_;
  }
  last_mode_ = mode;
  // Every open window takes the row (the new trace included).
  for (SwitchTrace& trace : traces_) {
    if (r.t >= trace.t_switch && r.t <= trace.t_end + 1e-12) Keep(trace, r);
  }
  ring_[ring_next_] = r;
  ring_next_ = (ring_next_ + 1) % ring_.size();
  ring_count_ = std::min(ring_count_ + 1, ring_.size());
}

void MatchTracesToSwitches(std::vector<SwitchTrace>& traces,
                           const std::vector<SwitchEvent>& switches, double period) {
  RequirePositive("traces", "period", period, "s");
  const double eps = 1e-9 * period;
  for (SwitchTrace& trace : traces) {
    trace.index = -1;
    for (const SwitchEvent& e : switches) {
      if (e.t > trace.t_switch + eps) break;
      if (e.to == trace.to && e.t >= trace.t_switch - period - eps) trace.index = e.index;
    }
  }
}

}  // namespace bumpless
