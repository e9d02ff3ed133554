// The switching supervisor: walks the program, generates the references and sigma(t), and
// inserts a dead zone after every force segment whose width its policy decides.
//
// DESIGN.md section 5. Modes: S1 (position law) and S2 (force law).
//   S1 -> S2: at the start of a force segment (time-based), or optionally when |F - F0| first
//             exceeds a contact threshold after it.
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
#pragma once

#include <string>
#include <string_view>
#include <vector>

namespace bumpless {

/// sigma(t).
enum class Mode : int {
  kPosition = 1,  // S1
  kForce = 2,     // S2
};

enum class SwitchPolicy { kNaive, kHysteresis, kFixed, kAnalytic, kSupplied };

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

/// How S1 -> S2 is triggered.
enum class ForceEntry {
  kScheduled,       // at the start of the force segment
  kForceThreshold,  // at the first instant |F - F0| > entry_threshold after that start
};

struct SwitchingOptions {
  SwitchPolicy policy = SwitchPolicy::kAnalytic;
  ResidualModelKind residual_model = ResidualModelKind::kSampled;
  double F_tol = 1.0;           // admissible switch-back force peak [N]
  double eps_F = 0.01;          // bound on |F - F0| during the dead zone [N]
  double fixed_width = 0.5;     // dead-zone width of kFixed [s]
  std::vector<double> supplied_widths;  // kSupplied: one width per force phase [s]
  double max_dead_zone = 10.0;  // cap on any dead zone [s]
  HysteresisOptions hysteresis;
  ForceEntry entry = ForceEntry::kScheduled;
  double entry_threshold = 5.0;  // kForceThreshold level [N]
  double metrics_window = 0.2;   // window after each switch for the peak metrics [s]
};

/// Throws std::invalid_argument naming the field.
void Validate(const SwitchingOptions& o, std::string_view prefix = "switching");

/// Stable names used at the file boundary: "naive", "hysteresis", "fixed", "analytic",
/// "supplied"; "sampled", "paper"; "position", "force".
std::string_view ToString(SwitchPolicy p);
std::string_view ToString(ResidualModelKind k);
std::string_view ToString(Mode m);

}  // namespace bumpless
