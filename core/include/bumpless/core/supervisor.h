// The switching supervisor: walks the program, generates the references and sigma(t), and
// inserts a dead zone after every force segment whose width its policy decides.
//
// DESIGN.md section 5. Modes: S1 (position law) and S2 (force law).
//   S1 -> S2: at the start of a force segment (time-based), or optionally on contact: when the
//             force departs by a threshold from its value at the start of the position
//             segment that precedes the force segment (ForceEntry).
//   S2 -> S1: after the dead zone that follows the force segment (t_ZM = its end, F_d = F0).
// Dead-zone policies:
//   kNaive       width 0: switch back at t_ZM (the paper's Fig. 3 problem)
//   kHysteresis  relay: switch back at the first control instant after t_ZM at which the
//                monitored signal (|y - y_sp| or |F - F0|) is below `release`, the relay having
//                been armed by the signal exceeding `arm` during the phase (the authors'
//                earlier approach)
//   kFixed       a user-given width
//   kAnalytic    T_res from the measured (y(t_ZM) - y_sp, v(t_ZM)) and the residual model
//                (residual.h; sampled or paper)
//   kSupplied    one width per force phase, given by the caller (the tuner)
//   kReinitialised  the re-initialised switch back (issue 14; DESIGN.md section 11, "Bumpless
//                transfer"): a dead zone until the residual motion has nearly come to rest
//                (|v| <= min(rest_velocity, the budget's eps_v) by the frictionless
//                worst-case envelope of residual.h,
//                which dissipative friction only shortens, dead_zone.h), then the switch with
//                SwitchingOptions::reinitialise.
//
// Re-initialised switch back (SwitchingOptions::reinitialise, combines with every policy). At
// the switch instant t_s the position loop is re-initialised from the measured state x(t_s):
// the reference starts at y_d = y, v_d = v, a_d = (S dP - L(y, v)) / M (the law's own model
// acceleration, with the law's friction term), j_d = 0, so that the law's errors are
//   e1 = y - y_d = 0,  e2 = v - v_d + c1 e1 = 0,  e3 = dP - alpha1 = dP - (L + M a_d) / S = 0,
// and a 7th-order path (trajectory.h, RestingPath) takes the load to rest at the program's
// position y_sp. Rules that keep the metric honest (DESIGN.md section 11):
//   - the path is planned at t_s from the measured state only (Step's x);
//   - it is C^3 and its planned jerk is <= the program's moves' (ProgramPeakJerk, or
//     max_path_jerk): T = path_time_factor * T_min, T_min the shortest within that jerk;
//   - it ends at y_sp and the load rests there for metrics_window; a hold that follows is
//     extended to that rest's end, a move that follows starts there (the cycle-time cost,
//     reported), so that the program's next move is not in the switch's window;
//   - the switch's metrics window covers the whole path and metrics_window beyond it
//     (SupervisorOutput::settle_until), and F_expected is the force the path implies.
// A path that leaves the stroke, or needs longer than max_dead_zone, is not run: the switch is
// the plain one to the hold at y_sp and the dead zone is marked not feasible, with the reason.
//
// Bumpless start of a force phase (SwitchingOptions::force_start_periods > 0, combines with every
// policy; issue 14, the S1 -> S2 direction). At S1 -> S2 the force reference starts from the
// measured F, at the rate of the force the position reference implied (which the position loop
// was tracking; a backward difference of the measured F would carry the pressure noise divided
// by Ts into the plan), and fades the program's sine in over that many of its periods (at most
// half the segment; trajectory.h, ForceStartBlend). The switch's metrics window covers the
// whole blend and metrics_window after it (settle_until), and F_expected is the blended
// reference, planned at the switch from the measured F and the references known before it
// only. Its cost is the departure from the program's sine during the blend.
// On by default (kDefaultForceStartPeriods = 0.75 periods, with the sampled-data force law the
// configuration of the friction sweep, friction_sweep_test); off in the paper's configuration
// (kPaperForceStartPeriods: the program's sine from the switch on, as in the paper).
//
// Watching the residual motion (analytic and re-initialised policies). The width rests on the
// controllers' model; a plant whose friction the model lacks can make the sampled loop reverse
// it (friction.h), and the motion then never comes to rest. At the end of the dead zone (the
// envelopes are not tight inside it: the paper's configuration, M_eff ~ 30 kg, leaves them
// early without friction) the supervisor compares the measured state with the worst-case
// envelopes of the model
// (residual.h; |y - y_sp| <= E_y + X_b, |v| <= E_v + v_creep, dead_zone.h; v_creep the Tustin
// creep inside the model's band, friction.h CreepVelocityBound), with a guard of
// kEnvelopeGuard times the envelope plus the budget's eps_y, eps_v for the sensors. A state
// outside them says the motion is not the model's: the dead zone is then marked not feasible
// with the measured excursion and the likely cause, and no switch of that phase claims to be
// within F_tol.
#pragma once

#include <memory>
#include <string>
#include <string_view>
#include <vector>

#include "bumpless/core/controllers.h"
#include "bumpless/core/params.h"
#include "bumpless/core/plant.h"
#include "bumpless/core/program.h"
#include "bumpless/core/residual.h"
#include "bumpless/core/trajectory.h"

namespace bumpless {

/// sigma(t).
enum class Mode : int {
  kPosition = 1,  // S1
  kForce = 2,     // S2
};

enum class SwitchPolicy { kNaive, kHysteresis, kFixed, kAnalytic, kSupplied, kReinitialised };

/// How S1 -> S2 is triggered.
enum class ForceEntry {
  kScheduled,       // at the start of the force segment (time-based, as in the paper)
  kForceThreshold,  // contact detection: the approach (the position segments before a force
                    // segment) ends early once |F - F_start| > entry_threshold, F_start being
                    // the force at the approach's start; the force segment starts at once and
                    // y_sp is the position reference at that instant
};

/// Which residual model the analytic policy uses.
enum class ResidualModelKind {
  kSampled,  // M_eff, b_eff of the loop as it is sampled (default)
  kPaper,    // the paper's continuous model (M, b)
};

enum class HysteresisSignal { kPosition, kForce };

struct HysteresisOptions {
  HysteresisSignal signal = HysteresisSignal::kPosition;
  double release = 1e-3;  // switch back below this |y - y_sp| [m] or |F - F0| [N]
  double arm = 5e-3;      // the relay arms once the signal exceeded this [m] or [N]
};

/// SwitchingOptions::force_start_periods by default, and in the paper's configuration (its
/// switch to force takes the program's sine from the switch on) [1].
inline constexpr double kDefaultForceStartPeriods = 0.75;
inline constexpr double kPaperForceStartPeriods = 0.0;

struct SwitchingOptions {
  SwitchPolicy policy = SwitchPolicy::kAnalytic;
  ResidualModelKind residual_model = ResidualModelKind::kSampled;
  double F_tol = 1.0;                   // admissible switch-back force peak [N]
  double eps_F = 0.01;                  // bound on |F - F0| during the dead zone [N]
  double fixed_width = 0.5;             // dead-zone width of kFixed [s]
  std::vector<double> supplied_widths;  // kSupplied: one width per force phase [s]
  double max_dead_zone = 10.0;          // cap on any dead zone [s]
  HysteresisOptions hysteresis;
  ForceEntry entry = ForceEntry::kScheduled;
  double entry_threshold = 5.0;  // kForceThreshold level [N]
  double metrics_window = 0.2;   // window after each switch for the peak metrics [s]
  // The re-initialised switch back (see the header).
  bool reinitialise = false;      // re-initialise the position loop at every switch back
  double path_time_factor = 3.0;  // the path's duration over the shortest within the jerk [1]
  double max_path_jerk = 0.0;     // jerk limit of the path [m/s^3]; 0: the program's moves'
  double rest_velocity = 1e-3;    // kReinitialised: the dead zone ends once |v| <= this [m/s]
  // The bumpless start of a force phase (trajectory.h, ForceStartBlend): the force reference
  // starts from the measured force and rate at S1 -> S2 and blends into the program's over
  // this many periods of the segment's sine (at most half the segment) [1]; 0: the program's
  // reference from the switch on (the paper's switch, kPaperForceStartPeriods).
  double force_start_periods = kDefaultForceStartPeriods;
};

/// Throws std::invalid_argument naming the field.
void Validate(const SwitchingOptions& o, std::string_view prefix = "switching");

/// Why sigma(t) changed.
enum class SwitchReason {
  kForceSegmentStart,  // S1 -> S2, time-based, at the start of a force segment
  kDeadZoneElapsed,    // S2 -> S1 after a width-based dead zone (naive, fixed, analytic, supplied)
  kHysteresisRelease,  // S2 -> S1, the relay released
};

std::string_view ToString(SwitchReason r);

/// A dead zone as decided at t_ZM.
struct DeadZoneDecision {
  int phase = 0;         // force phase, 0-based
  double t_zm = 0.0;     // end of the force segment [s]
  double y_sp = 0.0;     // static position held by the phase [m]
  double y0 = 0.0;       // y(t_ZM) - y_sp [m]
  double v0 = 0.0;       // v(t_ZM) [m/s]
  double e_F0 = 0.0;     // F(t_ZM) - F0 [N]
  double width = 0.0;    // chosen width [s] (hysteresis: filled in at the release)
  bool feasible = true;  // false when the policy gave no finite width (max_dead_zone used),
                         // or a re-initialisation was asked for and could not be planned
  std::string detail;    // how the width was obtained
  // The re-initialised switch back (filled in at the switch).
  bool reinitialised = false;      // the path was planned and run
  double path_duration = 0.0;      // T [s]
  double path_min_duration = 0.0;  // T_min within the jerk limit [s]
  double path_jerk = 0.0;          // the path's planned peak jerk [m/s^3]
  double path_jerk_limit = 0.0;    // the program's (or max_path_jerk) [m/s^3]
  double path_start_y = 0.0;       // measured y, v, a at the switch [m], [m/s], [m/s^2]
  double path_start_v = 0.0;
  double path_start_a = 0.0;
  // Watching the residual motion (see the header).
  bool residual_as_predicted = true;  // the measured state stayed within the envelopes
  double residual_excursion_t = 0.0;  // when it was found outside them (the release) [s]
  double residual_excursion_y = 0.0;  // y - y_sp then [m]
  double residual_excursion_v = 0.0;  // v then [m/s]
};

/// What the supervisor tells the loop at one control instant.
struct SupervisorOutput {
  Mode mode = Mode::kPosition;
  PositionReference position;  // reference of S1; in S2, the held position y_sp
  ForceReference force;        // reference of S2; in S1, the force the position reference
                               // implies, L(y_d, v_d) + M a_d (for metrics and plots)
  bool switched = false;       // sigma changed at this instant
  SwitchReason reason = SwitchReason::kForceSegmentStart;
  bool finished = false;      // the program has ended
  double settle_until = 0.0;  // a re-planned reference runs until this time [s]: the switch's
                              // metrics window covers it (metrics.h); 0: none
};

struct AnalyticDeadZoneModel;  // dead_zone.h

/// Walks the program at the control instants t_k = k Ts and decides sigma(t) and the
/// references. Deterministic; no allocation per step except when a dead zone is decided.
class Supervisor {
 public:
  /// `model` is the controllers' model of the plant (F0 = L(y_sp, 0) uses it).
  Supervisor(const Program& program, const PlantParams& model, const ControllerOptions& controller,
             const SwitchingOptions& switching);

  /// The decision at control instant t [s] from the sampled state x.
  SupervisorOutput Step(double t, const State& x);

  /// The position reference of the current control period evaluated at t [s], t_k <= t <
  /// t_k + Ts after Step(t_k, .): the same function of time Step gave at t_k (the move, the
  /// re-planned path or the hold), not held at its t_k value; in force mode the held y_sp.
  /// Step uses it at t_k and the metrics at every plant sub-step (metrics.h).
  PositionReference PositionAt(double t) const;
  /// The force reference of the current control period evaluated at t [s], t_k <= t < t_k + Ts
  /// after Step(t_k, .), in force mode: the program's sine (through its start blend) or F0 in
  /// the dead zone and after the segment, as a function of time, not held at its t_k value; in
  /// position mode the force the position reference implies, L(y_d, v_d) + M a_d at t. Step
  /// uses it at t_k and the metrics at every plant sub-step (metrics.h).
  ForceReference ForceAt(double t) const;
  /// The mode sigma of the current control period (Step's last output.mode).
  Mode mode() const { return mode_; }
  /// True if Step(t, .) will decide a dead zone (a force segment ends at t).
  bool DeadZonePending(double t) const;
  /// The force phase currently running or last run (-1 before the first).
  int phase() const { return phase_; }
  /// Forces the width of the dead zone of `phase` (not decided yet) [s]; the tuner's hook.
  void OverrideDeadZoneWidth(int phase, double width);
  /// Sets switching.residual_model for the dead zones not decided yet (the current force
  /// phase's model is prepared again); the prefix of a run before its first dead zone does not
  /// depend on it, so a checkpoint there serves both models.
  void SetResidualModel(ResidualModelKind kind);

  /// Total duration of the program if every dead zone had width 0 [s].
  double NominalDuration() const;
  const std::vector<DeadZoneDecision>& dead_zones() const { return dead_zones_; }
  int force_phase_count() const { return force_phases_; }

 private:
  enum class Stage { kSegment, kDeadZone, kDone };

  void StartSegment(std::size_t index, double t);
  void PlanSwitchBackPath(double t, const State& x);
  void PlanForceStart(double t, const State& x);
  void WatchResidual(double t, const State& x);
  void EnterDeadZone(double t, const State& x);
  PositionReference HeldPosition() const { return {y_target_, 0.0, 0.0, 0.0}; }
  ForceReference ImpliedForce(const PositionReference& r) const;

  Program program_;
  PlantParams model_;
  ControllerOptions controller_;
  SwitchingOptions switching_;
  int force_phases_ = 0;

  Stage stage_ = Stage::kSegment;
  Mode mode_ = Mode::kPosition;
  std::size_t segment_ = 0;
  double segment_start_ = 0.0;  // [s]
  double segment_end_ = 0.0;    // [s]
  // Contact detection (ForceEntry::kForceThreshold).
  std::size_t next_force_segment_ = 0;  // index of the force segment ending the approach; 0: none
  bool approach_pending_ = false;       // the approach's reference force is still to measure
  double approach_force_ = 0.0;         // F at the approach's start [N]
  bool cut_short_ = false;              // the current segment was ended by the contact
  double y_target_ = 0.0;               // position the holds keep [m]
  RestToRestMove move_;
  ForceSine force_;
  ForceStartBlend force_blend_;  // of the current force phase
  double implied_rate_ = 0.0;    // dF of the position reference's implied force at the
                                 // previous control instant [N/s] (the force start's rate)
  int phase_ = -1;               // current force phase
  double switch_back_at_ = 0.0;  // [s]
  bool relay_armed_ = false;
  bool relay_active_ = false;  // the current dead zone ends on the relay
  std::vector<DeadZoneDecision> dead_zones_;
  std::vector<double> overrides_;  // per phase; negative: none [s]
  PeakGains kappa_;                // of the position loop, for the analytic policy
  std::shared_ptr<const AnalyticDeadZoneModel> analytic_;  // of the current force phase
  // The re-initialised switch back.
  double path_jerk_limit_ = 0.0;  // [m/s^3]
  RestingPath path_;
  bool path_active_ = false;
  double path_end_ = 0.0;   // [s]
  ResidualState watch_x0_;  // the slow-projected state of the watched dead zone
  int watch_phase_ = -1;
};

/// Stable names used at the file boundary: "naive", "hysteresis", "fixed", "analytic",
/// "supplied", "reinitialised"; "sampled", "paper"; "position", "force".
std::string_view ToString(SwitchPolicy p);
std::string_view ToString(ResidualModelKind k);
std::string_view ToString(Mode m);

}  // namespace bumpless
