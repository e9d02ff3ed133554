// Switching metrics: what each S1 <-> S2 transition did to the rig, and tracking per phase.
//
// DESIGN.md sections 5 and 11 ("Honest switching metrics"). Per switch, over a window after the
// switching instant t_s, as the rig feels it: the maxima are taken over EVERY plant sub-step
// (the RK4 steps of size h inside the control period), not only at the control instants:
//   peak force deviation  max |F - F_expected|, F_expected = F_d in force mode and, in position
//                         mode, the force the position reference implies, L(y_d, v_d) + M a_d
//   peak velocity         max |v|
//   acceleration jump     max |a - a_expected|, a_expected = a_d in position mode and
//                         (F_d - L(y, v)) / M in force mode (L of the controllers' model)
//   peak acceleration     max |a|
//   peak jerk             max |a(t_i) - a(t_{i-1})| / h over consecutive sub-steps
//   position error        y - y_d at t_s
//   hold-ripple floor     S1 -> S2 only: the ripple no command held over Ts removes
//                         (switch_floor.h, where it is derived), the max over the window's
//                         complete holds of min(M tan^2(w_h Ts / 4) max |a_expected|,
//                         (Kh Ts^2 / 16) |a_w|), a_w the hat-weighted mean of the plant's a over
//                         the hold's sub-steps, Kh and w_h^2 = Kh / M of the simulated plant at
//                         the load's position at the hold's sample, M its mass
//                         (HoldRippleGainsAt)
// Both directions are recorded (S1 -> S2 and S2 -> S1); both are judged against F_tol.
//
// The window is [t_s, t_s + window], or longer when the supervisor says the reference is still
// on a re-planned path (SupervisorOutput::settle_until: the window then covers the whole path and
// `window` beyond it); it ends early at the next switch. A switch whose window the run did not
// see to its end (a domain event, the end of the program) has window_complete = false: its
// peaks are partial and callers report them as unknown (null / "n/a"), never as a value.
//
// References between control instants. The supervisor gives the reference at t_k = k Ts; at a
// sub-step t = t_k + s, 0 <= s < Ts, the expected values are its first-order extension,
//   F_expected(t) = F_exp(t_k) + dF_exp(t_k) s,   a_d(t) = a_d(t_k) + j_d(t_k) s,
// which is what the C^1 force reference and the C^3 position reference do to O(s^2): for the
// default 50 N, 1 Hz sine the residual is A w^2 Ts^2 / 2 = 1e-3 N per period, against the
// O(A w Ts) = 0.3 N a held reference would add.
//
// Acceleration at a sub-step. a = dv/dt depends on the state only (not on u), so the simulator
// passes the velocity component of the first RK4 stage k1 = f(x_i) of each sub-step: the exact
// acceleration at x_i, at no extra cost.
//
// Jerk during the program's own moves. Over the sub-steps at which the position reference
// moves (v_d, a_d or j_d non-zero) outside any switch window, the recorder keeps the largest
// |jerk| with the same finite difference (move_peak_jerk), so that a switch's jerk can be
// compared with the program's at the same sampling.
//
// Per phase (a maximal interval of one mode): RMS and max of y - y_d (position) or F - F_d
// (force; the dead zone, F_d = F0, belongs to the force phase). The max of both modes is
// taken, as the rig sees it, over EVERY plant sub-step, against the reference evaluated at the
// sub-step's own time, not held at t_k: in a position phase y the plant's and y_d
// Supervisor::PositionAt (the program's move, the re-planned path or the hold as a function of
// time); in a force phase F = HydraulicForce(model, x) of the plant's state, as at the control
// instants, and F_d Supervisor::ForceAt (the program's sine through its start blend, F0 in the
// dead zone). The control instant is its period's first sub-step. The RMS (of both modes) is
// taken at the control instants.
//
// Cost: outside the windows and moves a sub-step costs one comparison and two stores, and a
// subtraction and a max for the tracking (position mode), a hydraulic force too (force mode),
// the simulator evaluating the current mode's reference (a 7th-order polynomial in a move or a
// re-planned path, y_sp in a hold; a sine and its envelope, F0 in the dead zone); inside an
// S1 -> S2 window the floor adds a multiply-add per sub-step and one square root and one tangent
// per control period (BM_SubStepMetricPerControlPeriod). No allocation per sample.
//
// Measured (CPU time, median; the commit before both sub-step maxima, 5a31064 = 1c5cbff^, the
// position max alone, 79f8aad = db45a9d^, and both, 1808d6b; one build directory each, 3
// alternating rounds at a load average of 9-12 on the 2 shared cores, so the walls say little):
//
//   cmake --build build/release --target core_benchmark bumpless
//   build/release/tests/benchmarks/core_benchmark --benchmark_repetitions=5
//       --benchmark_filter='BM_SubStepMetricPerControlPeriod|BM_SimulateDefaultProgram/0'
//       --benchmark_report_aggregates_only=true   (one line; the median of the 3 rounds' medians)
//   perf stat -r 5 -x, -e task-clock bumpless simulate  (the median of 3 sets' means)
//   /usr/bin/time -f '%e %U %S' bumpless compare        (user + sys, wall; median of 7 runs)
//
//                                                      5a31064    79f8aad    1808d6b
//   recorder, one control period, no window (Arg 0)    105 ns     311 ns     318 ns
//   the same in a switch back's window (Arg 1)         467 ns     511 ns     511 ns
//   in a switch to force's window (Arg 2, force mode)  664 ns     663 ns     738 ns
//   BM_SimulateDefaultProgram/0 (16.2 s at 10 us)      172 ms     173 ms     185 ms
//   bumpless simulate                                  191.6 ms   187.6 ms   200.2 ms
//   bumpless compare, CPU                              0.98 s     0.98 s     1.05 s
//   bumpless compare, wall                             5.38 s     5.08 s     5.51 s
//
// The position max costs the recorder about 2 ns a sub-step outside the windows (Arg 0: +206
// ns over 99 sub-steps), the force max about 0.75 ns (Arg 2: +75 ns), against the plant's
// RK4 step (README: about 81 ns). The benchmark passes a fixed reference; in the simulator the force
// max's whole cost is +12 ms (7 %) of the default program and +0.07 s of compare's CPU: over
// its 10.56 s in force mode (about 1.05 million sub-steps, simulate --json's phases) about 11
// ns a sub-step, of which the recorder's 0.75 ns, the rest (inferred, not measured alone)
// evaluating Supervisor::ForceAt (the sine with its rate, the start blend) at every sub-step.
// The position max's (5.5 s in position mode) is within the noise: +1 ms, and -4 ms for
// simulate.
#pragma once

#include <algorithm>
#include <cmath>
#include <optional>
#include <vector>

#include "bumpless/core/params.h"
#include "bumpless/core/plant.h"
#include "bumpless/core/supervisor.h"

namespace bumpless {

/// One S1 <-> S2 transition and what it did to the rig (maxima over every plant sub-step).
struct SwitchEvent {
  int index = 0;   // 0-based
  int phase = 0;   // force phase (0-based) the switch belongs to
  double t = 0.0;  // switching instant [s]
  Mode from = Mode::kPosition;
  Mode to = Mode::kForce;
  SwitchReason reason = SwitchReason::kForceSegmentStart;
  double dead_zone = 0.0;             // width of the dead zone before a switch back [s]
  double peak_force_deviation = 0.0;  // max |F - F_expected| over the window [N]
  double peak_velocity = 0.0;         // max |v| over the window [m/s]
  double acceleration_jump = 0.0;     // max |a - a_expected| over the window [m/s^2]
  double peak_acceleration = 0.0;     // max |a| over the window [m/s^2]
  double peak_jerk = 0.0;             // max |da/dt| over the window (sub-step differences) [m/s^3]
  double position_error = 0.0;        // y - y_d at the switch [m]
  // F_floor of a switch to force [N] (switch_floor.h): max over the window's complete holds of
  // min(tangent max |a_expected|, quadratic |a_w|), HoldRippleGainsAt the hold's y; 0 for a
  // switch back
  double hold_ripple_floor = 0.0;
  double window_end = 0.0;       // end of the window the peaks cover [s]
  bool window_complete = false;  // the run saw the whole window (else the peaks are partial)
};

/// The worst switch of one direction (maxima over the plant sub-steps, metrics.h).
struct SwitchPeaks {
  int count = 0;                   // switches of this direction
  double force_deviation = 0.0;    // max |F - F_expected| [N]
  double velocity = 0.0;           // max |v| [m/s]
  double acceleration_jump = 0.0;  // max |a - a_expected| [m/s^2]
  double acceleration = 0.0;       // max |a| [m/s^2]
  double jerk = 0.0;               // max |da/dt| [m/s^3]
};

/// The worst over `switches` of direction `to`, or nothing if a window is incomplete (the run
/// did not see it to its end: its peaks are unknown, never a value).
std::optional<SwitchPeaks> WorstSwitch(const std::vector<SwitchEvent>& switches, Mode to);

/// The switch back (S2 -> S1) of force phase `phase` (0-based): its peak |F - F_expected| [N]
/// (the largest if a relay switched back more than once), or nothing if the phase has no
/// switch back or a window is incomplete (unknown, never a value). The one definition of "the switch-back peak" that tests, tuner and reports use.
std::optional<double> SwitchBackPeak(const std::vector<SwitchEvent>& switches, int phase);

/// Tracking quality of one program phase (a maximal interval of one mode).
struct PhaseMetrics {
  int index = 0;
  Mode mode = Mode::kPosition;
  double t_begin = 0.0;    // [s]
  double t_end = 0.0;      // [s]
  double rms_error = 0.0;  // RMS of y - y_d [m] (position) or F - F_d [N] (force), at the
                           // control instants
  double max_error = 0.0;  // max |.| of the same [m] or [N], over every plant sub-step (y_d
                           // or F_d at the sub-step's time)
};

/// The reference a phase of out.mode tracks (PhaseMetrics): y_d = out.position.y [m] in
/// position mode, F_d = out.force.F [N] in force mode (RecordSubStep's `reference`).
inline double TrackedReference(const SupervisorOutput& out) {
  return out.mode == Mode::kPosition ? out.position.y : out.force.F;
}

/// Accumulates the metrics: Record once per control instant, then RecordSubStep for every
/// further plant sub-step of the period.
class MetricsRecorder {
 public:
  /// `model` is the controllers' model (F_expected and a_expected use it); `plant` the simulated
  /// plant and Ts [s] the control period (the hold-ripple floor's w_h and M); `window` [s].
  MetricsRecorder(const PlantParams& model, const PlantParams& plant, double Ts, double window,
                  std::size_t max_switches);

  /// Control instant t [s]: true state x, true acceleration a [m/s^2], the supervisor's output
  /// at t, the width of the last decided dead zone [s] and the force phase the instant belongs
  /// to. Also the sub-step metrics of the sample at t.
  void Record(double t, const State& x, double a, const SupervisorOutput& out, double dead_zone,
              int phase);
  /// Plant sub-step at t [s] inside the current control period: true state x, its true
  /// acceleration a [m/s^2] and the current mode's reference at t, `reference`: y_d [m]
  /// (Supervisor::PositionAt) in position mode, F_d [N] (Supervisor::ForceAt) in force mode,
  /// see the header and TrackedReference. Cheap when no window is open.
  void RecordSubStep(double t, const State& x, double a, double reference) {
    if (!phases_.empty()) {  // max |y - y_d| or |F - F_d| (see the header)
      const double error =   // y - y_d [m] or F - F_d [N]
          mode_ == Mode::kPosition ? x[kY] - reference : HydraulicForce(model_, x) - reference;
      PhaseMetrics& p = phases_.back();
      p.max_error = std::max(p.max_error, std::abs(error));
    }
    if (window_open_ || moving_) Accumulate(t, x, a);
    previous_a_ = a;
    previous_t_ = t;
  }
  /// Closes the last phase at t [s].
  void ClosePhase(double t);
  /// End of the run at t [s]: closes the last phase; an open window counts as complete only if
  /// the program ran to its end (`program_finished`), not after a domain event.
  void Close(double t, bool program_finished);

  const std::vector<SwitchEvent>& switches() const { return switches_; }
  const std::vector<PhaseMetrics>& phases() const { return phases_; }
  /// Largest |jerk| over the sub-steps of the program's own moves [m/s^3].
  double move_peak_jerk() const { return move_peak_jerk_; }
  std::vector<SwitchEvent> TakeSwitches() { return std::move(switches_); }
  std::vector<PhaseMetrics> TakePhases() { return std::move(phases_); }

 private:
  void Accumulate(double t, const State& x, double a);
  // Closes the current hold of an S1 -> S2 window: a complete one (it ran to the next control
  // instant) raises the window's floor to its F_hold (switch_floor.h); a cut one adds nothing.
  void CloseHold(bool complete);

  PlantParams model_;
  PlantParams plant_;  // the simulated plant (the hold-ripple floor)
  double Ts_;          // control period [s]
  double window_;
  std::vector<SwitchEvent> switches_;
  std::vector<PhaseMetrics> phases_;
  double sum_sq_ = 0.0;
  long samples_ = 0;
  // The reference of the current control period (see the header).
  double t_k_ = 0.0;  // [s]
  Mode mode_ = Mode::kPosition;
  double F_exp_ = 0.0;   // [N]
  double dF_exp_ = 0.0;  // [N/s]
  double a_d_ = 0.0;     // [m/s^2]
  double j_d_ = 0.0;     // [m/s^3]
  bool window_open_ = false;
  bool moving_ = false;          // the position reference moves in this period, no window open
  double previous_a_ = 0.0;      // [m/s^2]
  double previous_t_ = -1.0;     // [s]; < 0: no previous sub-step
  double move_peak_jerk_ = 0.0;  // [m/s^3]
  double last_t_ = 0.0;          // last time recorded [s]
  // The current hold of an S1 -> S2 window (the floor, switch_floor.h).
  bool hold_open_ = false;
  // HoldRippleGainsAt the load's position at the hold's sample (switch_floor.h) [kg]
  double hold_tangent_ = 0.0;
  double hold_quadratic_ = 0.0;
  double hold_expected_ = 0.0;  // max |a_expected| over its sub-steps [m/s^2]
  double hold_moment_ = 0.0;    // sum of w(s) a over its sub-steps, w = min(s, Ts - s) [m/s]
  double hold_weight_ = 0.0;    // sum of w(s) [s]
};

}  // namespace bumpless
