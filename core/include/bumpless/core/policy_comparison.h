// The same scenario under every switching policy, with the same metrics (DESIGN.md section 5):
// naive, hysteresis relay, fixed width, analytic with the paper's residual model, analytic with
// the sampled residual model, and optionally widths supplied by the tuner.
#pragma once

#include <optional>
#include <string>
#include <vector>

#include "bumpless/core/simulator.h"

namespace bumpless {

/// One policy's run.
struct PolicyRun {
  std::string name;                   // "naive", "hysteresis", "fixed", "analytic-paper",
                                      // "analytic", "tuned"
  SwitchingOptions switching;         // as run
  SimulationStatus status = SimulationStatus::kCompleted;
  std::string message;
  double peak_force_deviation = 0.0;  // max over the switch-backs of max |F - F_expected| [N]
  double peak_velocity = 0.0;         // max over the switch-backs of max |v| [m/s]
  double acceleration_jump = 0.0;     // max over the switch-backs of max |a - a_expected| [m/s^2]
  double dead_zone = 0.0;             // total dead-zone time [s]
  double cycle_time = 0.0;            // duration of the whole program [s]
  bool all_feasible = true;           // every dead zone had a finite width
  std::vector<SwitchEvent> switches;
};

struct PolicyComparisonOptions {
  std::optional<std::vector<double>> tuned_widths;  // adds a "tuned" row [s], one per phase
};

/// Runs `base` once per policy (base.switching supplies F_tol, eps_F, the fixed width, the
/// hysteresis bands, the metrics window). Runs that fail keep their status and message.
/// @throws std::invalid_argument on invalid input.
std::vector<PolicyRun> ComparePolicies(const Scenario& base,
                                       const PolicyComparisonOptions& options = {});

}  // namespace bumpless
