#include "bumpless/core/metrics.h"

#include <algorithm>
#include <cmath>

#include "bumpless/core/switch_floor.h"

namespace bumpless {

MetricsRecorder::MetricsRecorder(const PlantParams& model, const PlantParams& plant, double Ts,
                                 double window, std::size_t max_switches)
    : model_(model), plant_(plant), Ts_(Ts), window_(window) {
  switches_.reserve(max_switches);
  phases_.reserve(max_switches + 1);
}

void MetricsRecorder::Record(double t, const State& x, double a, const SupervisorOutput& out,
                             double dead_zone, int phase) {
  CloseHold(/*complete=*/true);  // the previous control period's hold ran to this instant
  if (out.switched || phases_.empty()) {
    ClosePhase(t);
    phases_.push_back(PhaseMetrics{static_cast<int>(phases_.size()), out.mode, t, t, 0.0, 0.0});
    sum_sq_ = 0.0;
    samples_ = 0;
  }
  if (out.switched) {
    if (window_open_) {  // the previous window ends at this switch, seen to its (early) end
      switches_.back().window_end = t;
      switches_.back().window_complete = true;
    }
    SwitchEvent e;
    e.index = static_cast<int>(switches_.size());
    e.phase = phase;
    e.t = t;
    e.from = out.mode == Mode::kForce ? Mode::kPosition : Mode::kForce;
    e.to = out.mode;
    e.reason = out.reason;
    e.dead_zone = out.mode == Mode::kPosition ? dead_zone : 0.0;
    e.position_error = x[kY] - out.position.y;
    e.window_end = t + window_;
    switches_.push_back(e);
    window_open_ = true;
  }
  if (window_open_) {
    SwitchEvent& e = switches_.back();
    e.window_end = std::max(e.window_end, out.settle_until + window_);
  }
  const double F = HydraulicForce(model_, x);
  const double error = out.mode == Mode::kPosition ? x[kY] - out.position.y : F - out.force.F;
  sum_sq_ += error * error;
  ++samples_;
  PhaseMetrics& p = phases_.back();
  p.t_end = t;
  // The phase's max is RecordSubStep's, over every sub-step (this instant's below).
  p.rms_error = std::sqrt(sum_sq_ / static_cast<double>(samples_));

  // The reference of this control period, extended to its sub-steps (see the header).
  t_k_ = t;
  mode_ = out.mode;
  F_exp_ = out.force.F;
  dF_exp_ = out.force.dF;
  a_d_ = out.position.a;
  j_d_ = out.position.j;
  moving_ = out.mode == Mode::kPosition &&
            (out.position.v != 0.0 || out.position.a != 0.0 || out.position.j != 0.0);
  if (window_open_ && switches_.back().to == Mode::kForce) {  // this period's hold
    const HoldRippleGains g = HoldRippleGainsAt(plant_, Ts_, x[kY]);
    hold_open_ = true;
    hold_tangent_ = g.tangent;
    hold_quadratic_ = g.quadratic;
    hold_expected_ = hold_moment_ = hold_weight_ = 0.0;
  }
  RecordSubStep(t, x, a, TrackedReference(out));
}

void MetricsRecorder::CloseHold(bool complete) {
  if (!hold_open_) return;
  hold_open_ = false;
  if (!complete || !window_open_ || hold_weight_ <= 0.0) return;
  // F_hold = min(frozen-a_ref floor, the motion's), switch_floor.h.
  const double reference = hold_tangent_ * hold_expected_;
  const double motion = hold_quadratic_ * std::abs(hold_moment_ / hold_weight_);
  SwitchEvent& e = switches_.back();
  e.hold_ripple_floor = std::max(e.hold_ripple_floor, std::min(reference, motion));
}

void MetricsRecorder::Accumulate(double t, const State& x, double a) {
  last_t_ = t;
  const double jerk =
      previous_t_ >= 0.0 && t > previous_t_ ? std::abs(a - previous_a_) / (t - previous_t_) : 0.0;
  if (window_open_) {
    SwitchEvent& e = switches_.back();
    if (t > e.window_end) {
      CloseHold(/*complete=*/false);  // the window cuts this hold
      window_open_ = false;
      e.window_complete = true;
    } else {
      const double s = t - t_k_;
      const double F_expected = F_exp_ + dF_exp_ * s;
      const double a_expected = mode_ == Mode::kPosition
                                    ? a_d_ + j_d_ * s
                                    : (F_expected - LoadForce(model_, x[kY], x[kV])) / model_.M;
      e.peak_force_deviation =
          std::max(e.peak_force_deviation, std::abs(HydraulicForce(model_, x) - F_expected));
      e.peak_velocity = std::max(e.peak_velocity, std::abs(x[kV]));
      e.acceleration_jump = std::max(e.acceleration_jump, std::abs(a - a_expected));
      e.peak_acceleration = std::max(e.peak_acceleration, std::abs(a));
      e.peak_jerk = std::max(e.peak_jerk, jerk);
      if (hold_open_) {  // the hold's floor (switch_floor.h): max |a_expected|, sum w a, sum w
        const double w = std::max(0.0, std::min(s, Ts_ - s));  // hat weight [s]
        hold_expected_ = std::max(hold_expected_, std::abs(a_expected));
        hold_moment_ += w * a;
        hold_weight_ += w;
      }
      return;
    }
  }
  if (moving_) move_peak_jerk_ = std::max(move_peak_jerk_, jerk);
}

void MetricsRecorder::ClosePhase(double t) {
  if (!phases_.empty()) phases_.back().t_end = t;
}

void MetricsRecorder::Close(double t, bool program_finished) {
  CloseHold(/*complete=*/false);  // the run's end cuts the last hold
  ClosePhase(t);
  if (window_open_ && program_finished) {  // the program's end cut the window: all was seen
    switches_.back().window_end = std::min(switches_.back().window_end, t);
    switches_.back().window_complete = true;
  }
  window_open_ = false;
}

std::optional<SwitchPeaks> WorstSwitch(const std::vector<SwitchEvent>& switches, Mode to) {
  SwitchPeaks p;
  for (const SwitchEvent& e : switches) {
    if (e.to != to) continue;
    if (!e.window_complete) return std::nullopt;
    ++p.count;
    p.force_deviation = std::max(p.force_deviation, e.peak_force_deviation);
    p.velocity = std::max(p.velocity, e.peak_velocity);
    p.acceleration_jump = std::max(p.acceleration_jump, e.acceleration_jump);
    p.acceleration = std::max(p.acceleration, e.peak_acceleration);
    p.jerk = std::max(p.jerk, e.peak_jerk);
  }
  return p;
}

std::optional<double> SwitchBackPeak(const std::vector<SwitchEvent>& switches, int phase) {
  std::optional<double> peak;
  for (const SwitchEvent& e : switches) {
    if (e.phase != phase || e.to != Mode::kPosition) continue;
    if (!e.window_complete) return std::nullopt;
    peak = std::max(peak.value_or(0.0), e.peak_force_deviation);
  }
  return peak;
}

}  // namespace bumpless
