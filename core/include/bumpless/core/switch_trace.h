// Control-sample traces around the switches of a run, captured while it streams (issue 14,
// deliver 6: the report's zoom of F - F_expected, v and a around every switch, one trace per
// policy of the comparison).
//
// A SwitchTraceSink is a SampleSink (simulator.h): it sees each logged row once and keeps only
//   - the rows of the last `before` seconds (a ring buffer of ceil(before / (Ts decimation)) + 1
//     rows, allocated once), and
//   - for each switch (a change of the logged mode column), the rows of [t_s - before,
//     t_s + after], up to `max_traces` switches (later ones are counted, not kept),
// so its memory is bounded by (max_traces + 1) (before + after) / (Ts decimation) rows of four
// numbers, whatever the length of the run.
//
// What a trace is: the logged rows at the control instants (every decimation-th one), not the
// RK4 sub-steps. Per row:
//   force_deviation = F - F_d  [N]: the logged F = S (p1 - p2) (the measured pressures: with
//                     sensor noise, noisy) minus F_d, which at a control instant is the
//                     F_expected of metrics.h (F_d in force mode, L(y_d, v_d) + M a_d in
//                     position mode);
//   v [m/s] and a [m/s^2]: the true state's velocity and acceleration (the log's v and a).
// The switching metrics (SwitchEvent) take maxima over every sub-step; without sensor noise a
// trace's |force_deviation| over [t_s, window_end] is therefore <= the event's
// peak_force_deviation (the control instants are among the sub-steps), and the same for |v| and
// |a| against peak_velocity and peak_acceleration.
#pragma once

#include <cstddef>
#include <span>
#include <string>
#include <vector>

#include "bumpless/core/simulator.h"

namespace bumpless {

/// Which window around each switch a SwitchTraceSink keeps.
struct SwitchTraceOptions {
  double before = 0.05;  // kept before each switch [s], >= 0
  double after = 0.25;   // kept after each switch [s], > 0
  int max_traces = 32;   // switches kept per run, >= 1; later switches are counted only
};

/// Throws FieldError "<prefix>.before" / ".after" / ".max_traces" on invalid options.
void Validate(const SwitchTraceOptions& o, std::string_view prefix = "traces");

/// One switch's control-sample trace (see the header).
struct SwitchTrace {
  int index = 0;                        // the switch's 0-based index among the run's switches
                                        // (by count in the sink; MatchTracesToSwitches: by time)
  Mode to = Mode::kForce;               // mode switched to (kForce: S1 -> S2, kPosition: S2 -> S1)
  double t_switch = 0.0;                // first logged row in the new mode [s]
  double t_begin = 0.0;                 // window kept: t_switch - before [s]
  double t_end = 0.0;                   // t_switch + after [s]
  std::vector<double> t;                // logged control instants in [t_begin, t_end] [s]
  std::vector<double> force_deviation;  // F - F_d at them [N]
  std::vector<double> v;                // [m/s]
  std::vector<double> a;                // [m/s^2]
};

/// Streams a run (Simulate(scenario, sink)) keeping only the traces around its switches.
class SwitchTraceSink final : public SampleSink {
 public:
  /// `scenario` gives the logged-row period Ts decimation. @throws FieldError (Validate).
  SwitchTraceSink(const Scenario& scenario, const SwitchTraceOptions& options);

  /// @throws std::invalid_argument if a column the traces need is missing.
  void Headers(std::span<const std::string> headers) override;
  void Append(std::span<const double> row) override;

  /// The traces, in the order of the switches (each window as far as the run got).
  const std::vector<SwitchTrace>& traces() const { return traces_; }
  std::vector<SwitchTrace> TakeTraces() { return std::move(traces_); }
  /// Switches seen after max_traces were kept (counted, not traced).
  int omitted() const { return omitted_; }

 private:
  struct Row {
    double t, force_deviation, v, a;
  };
  void Keep(SwitchTrace& trace, const Row& r) const;

  SwitchTraceOptions options_;
  std::size_t t_ = 0, v_ = 0, a_ = 0, F_ = 0, F_d_ = 0, mode_ = 0;  // column indices
  std::vector<Row> ring_;      // the last ring_.size() rows, oldest at ring_next_ once full
  std::size_t ring_next_ = 0;  // where the next row goes
  std::size_t ring_count_ = 0;
  std::size_t window_rows_ = 0;  // rows of [t_s, t_s + after]
  double last_mode_ = -1.0;      // < 0: no row yet
  int switches_ = 0;
  int omitted_ = 0;
  std::vector<SwitchTrace> traces_;
};

/// Names each trace's switch by its instant, not by its order. The sink counts the mode changes
/// of the logged rows, and a run logged every decimation-th control instant can switch twice
/// within one logged period (S1 -> S2 -> S1, a chattering relay): the rows then show no change
/// and counting would name every later trace's switch wrong. The first logged row in the new
/// mode comes at most one logged period after the switch, so a trace's switch is the last of
/// `switches` in its direction with
///   t_switch - period <= e.t <= t_switch      (period = Ts decimation [s], to 1e-9 of it),
/// and SwitchTrace::index is set to its SwitchEvent::index; -1 where no switch matches (the
/// caller skips that trace). `switches` in time order, as SimulationResult::switches.
/// @throws std::invalid_argument if period is not finite and > 0.
void MatchTracesToSwitches(std::vector<SwitchTrace>& traces,
                           const std::vector<SwitchEvent>& switches, double period);

}  // namespace bumpless
