#include "bumpless/core/metrics.h"

#include <algorithm>
#include <cmath>

namespace bumpless {

MetricsRecorder::MetricsRecorder(const PlantParams& model, double window,
                                 std::size_t max_switches)
    : model_(model), window_(window) {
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
    SwitchEvent e;
    e.index = static_cast<int>(switches_.size());
    e.phase = phase;
    e.t = t;
    e.from = out.mode == Mode::kForce ? Mode::kPosition : Mode::kForce;
    e.to = out.mode;
    e.reason = out.reason;
    e.dead_zone = out.mode == Mode::kPosition ? dead_zone : 0.0;
    e.position_error = x[kY] - out.position.y;
    switches_.push_back(e);
  }
  const double F = HydraulicForce(model_, x);
  const double error = out.mode == Mode::kPosition ? x[kY] - out.position.y : F - out.force.F;
  sum_sq_ += error * error;
  ++samples_;
  PhaseMetrics& p = phases_.back();
  p.t_end = t;
  p.max_error = std::max(p.max_error, std::abs(error));
  p.rms_error = std::sqrt(sum_sq_ / static_cast<double>(samples_));

  if (!switches_.empty() && t <= switches_.back().t + window_) {
    SwitchEvent& e = switches_.back();
    const double a_expected = out.mode == Mode::kPosition
                                  ? out.position.a
                                  : (out.force.F - LoadForce(model_, x[kY], x[kV])) / model_.M;
    e.peak_force_deviation = std::max(e.peak_force_deviation, std::abs(F - out.force.F));
    e.peak_velocity = std::max(e.peak_velocity, std::abs(x[kV]));
    e.acceleration_jump = std::max(e.acceleration_jump, std::abs(a - a_expected));
  }
}

void MetricsRecorder::ClosePhase(double t) {
  if (!phases_.empty()) phases_.back().t_end = t;
}

}  // namespace bumpless
