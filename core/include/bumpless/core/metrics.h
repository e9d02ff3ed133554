// Switching metrics: what each S1 <-> S2 transition did to the rig, and tracking per phase.
//
// DESIGN.md section 5. Per switch, over a window W after the switching instant t_s:
//   peak force deviation  max |F - F_expected|, F_expected = F_d in force mode and, in position
//                         mode, the force the position reference implies, L(y_d, v_d) + M a_d
//   peak velocity         max |v|
//   acceleration jump     max |a - a_expected|, a_expected = a_d in position mode and
//                         (F_d - L(y, v)) / M in force mode
//   position error        y - y_d at t_s
// Per phase (a maximal interval of one mode): RMS and max of y - y_d (position) or F - F_d
// (force; the dead zone, F_d = F0, belongs to the force phase).
// Sampled at the control instants. No allocation per sample.
#pragma once

#include <vector>

#include "bumpless/core/params.h"
#include "bumpless/core/plant.h"
#include "bumpless/core/supervisor.h"

namespace bumpless {

/// One S1 <-> S2 transition and what it did to the rig.
struct SwitchEvent {
  int index = 0;              // 0-based
  int phase = 0;              // force phase (0-based) the switch belongs to
  double t = 0.0;             // switching instant [s]
  Mode from = Mode::kPosition;
  Mode to = Mode::kForce;
  SwitchReason reason = SwitchReason::kForceSegmentStart;
  double dead_zone = 0.0;     // width of the dead zone before a switch back [s]
  double peak_force_deviation = 0.0;  // max |F - F_expected| over the window [N]
  double peak_velocity = 0.0;         // max |v| over the window [m/s]
  double acceleration_jump = 0.0;     // max |a - a_expected| over the window [m/s^2]
  double position_error = 0.0;        // y - y_d at the switch [m]
};

/// Tracking quality of one program phase (a maximal interval of one mode).
struct PhaseMetrics {
  int index = 0;
  Mode mode = Mode::kPosition;
  double t_begin = 0.0;     // [s]
  double t_end = 0.0;       // [s]
  double rms_error = 0.0;   // RMS of y - y_d [m] (position) or F - F_d [N] (force)
  double max_error = 0.0;   // max |.| of the same [m] or [N]
};

/// Accumulates the metrics, one call per control instant.
class MetricsRecorder {
 public:
  MetricsRecorder(const PlantParams& model, double window, std::size_t max_switches);

  /// t [s], true state x, true acceleration a [m/s^2], the supervisor's output at t, the width
  /// of the last decided dead zone [s] and the force phase the instant belongs to.
  void Record(double t, const State& x, double a, const SupervisorOutput& out, double dead_zone,
              int phase);
  void ClosePhase(double t);

  const std::vector<SwitchEvent>& switches() const { return switches_; }
  const std::vector<PhaseMetrics>& phases() const { return phases_; }
  std::vector<SwitchEvent> TakeSwitches() { return std::move(switches_); }
  std::vector<PhaseMetrics> TakePhases() { return std::move(phases_); }

 private:
  PlantParams model_;
  double window_;
  std::vector<SwitchEvent> switches_;
  std::vector<PhaseMetrics> phases_;
  double sum_sq_ = 0.0;
  long samples_ = 0;
};

}  // namespace bumpless
