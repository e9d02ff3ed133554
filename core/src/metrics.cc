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
  p.max_error = std::max(p.max_error, std::abs(error));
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
  RecordSubStep(t, x, a);
}

void MetricsRecorder::Accumulate(double t, const State& x, double a) {
  last_t_ = t;
  const double jerk =
      previous_t_ >= 0.0 && t > previous_t_ ? std::abs(a - previous_a_) / (t - previous_t_) : 0.0;
  if (window_open_) {
    SwitchEvent& e = switches_.back();
    if (t > e.window_end) {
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
      if (e.to == Mode::kForce) {  // the floor at the load's position (switch_floor.h)
        e.hold_ripple_floor = std::max(e.hold_ripple_floor,
                                       std::abs(a_expected) * HoldRippleGain(plant_, Ts_, x[kY]));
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
