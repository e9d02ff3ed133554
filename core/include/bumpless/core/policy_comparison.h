// The same scenario under every switching policy, with the same metrics (DESIGN.md section 5):
// naive, hysteresis relay, fixed width, analytic with the paper's residual model, analytic with
// the sampled residual model, the re-initialised switch back (supervisor.h), and optionally
// widths supplied by the tuner.
#pragma once

#include <optional>
#include <stop_token>
#include <string>
#include <vector>

#include "bumpless/core/friction.h"
#include "bumpless/core/model_margin.h"
#include "bumpless/core/simulator.h"
#include "bumpless/core/switch_floor.h"
#include "bumpless/core/switch_trace.h"

namespace bumpless {

/// One policy's run. A run that did not complete has no peaks and no feasibility (nullopt):
/// reported as null / "n/a", never as a number.
struct PolicyRun {
  std::string name;            // "naive", "hysteresis", "fixed", "analytic-paper",
                               // "analytic", "reinitialised", "tuned", "robust"
  SwitchingOptions switching;  // as run
  SimulationStatus status = SimulationStatus::kCompleted;
  std::string message;
  std::optional<SwitchPeaks> switch_back;      // S2 -> S1
  std::optional<SwitchPeaks> switch_to_force;  // S1 -> S2
  /// S1 -> S2 against its hold-ripple floor (switch_floor.h), at the switch that rises most
  /// above it: that switch's F_floor [N] and the largest peak - F_floor over the run's S1 -> S2
  /// switches [N]; nullopt when not completed.
  std::optional<double> switch_to_force_floor;
  std::optional<double> switch_to_force_excess;
  /// That switch (the largest excess): its SwitchEvent::index and its own peak |F - F_expected|
  /// [N], so that peak - floor = excess (switch_to_force holds the run's largest peak, which may
  /// be another switch's); nullopt when not completed or without a switch to force.
  std::optional<int> switch_to_force_excess_index;
  std::optional<double> switch_to_force_excess_peak;
  double dead_zone = 0.0;            // total dead-zone time decided [s]
  double cycle_time = 0.0;           // duration of the whole program as run [s]
  std::optional<bool> all_feasible;  // every dead zone had a finite width
  bool residual_rests = true;        // the friction analysis of every force phase says the
                                     // residual motion comes to rest (friction.h), and every
                                     // watched dead zone stayed within the model's envelopes
  bool model_within_margin = true;   // the controllers' model lies inside the force loop's
                                     // model-error margin (CheckModelMargin, model_margin.h)
  double move_peak_jerk = 0.0;       // the load's largest |jerk| during the moves [m/s^3]
  std::vector<SwitchEvent> switches;
  /// With PolicyComparisonOptions::traces: the control-sample trace of each switch of this
  /// run (switch_trace.h), traces[i].index naming its switch in `switches`; empty otherwise.
  std::vector<SwitchTrace> traces;
  int traces_omitted = 0;  // switches beyond SwitchTraceOptions::max_traces (not traced)
  /// The worst force peak over both directions [N]; nullopt when not completed.
  std::optional<double> peak_force_deviation() const;
  /// Both directions measured and judged against F_tol [N] (switch_floor.h): every switch
  /// back's peak <= F_tol, every position-to-force switch's excess over its hold-ripple floor
  /// <= F_tol; and the residual motion comes to rest (residual_rests: no claim over a limit
  /// cycle or creep); and the model lies inside the force loop's margin (model_within_margin:
  /// no claim where the force loop is predicted unstable or saturated). False when not
  /// completed.
  bool WithinTolerance(double F_tol) const;
};

struct PolicyComparisonOptions {
  std::optional<std::vector<double>> tuned_widths;  // adds a "tuned" row [s], one per phase
  /// Adds a "robust" row [s], one per phase: the robust dead zone (optim/robustness.h) where
  /// commissioning uses it (policy supplied, the rest of base.switching kept).
  std::optional<std::vector<double>> robust_widths;
  /// Policies simulated at once (thread_pool.h), 0 <= threads <= MaxThreads(); 0: all cores.
  /// The runs are the same for any value.
  int threads = 1;
  /// A stop request ends the runs still going with status kCancelled (Simulate).
  std::stop_token stop{};
  /// Also keep, from the same runs, the control-sample trace around every switch
  /// (SwitchTraceSink: bounded memory). The runs stream their rows either way: no run holds
  /// its whole series.
  std::optional<SwitchTraceOptions> traces;
};

/// The friction analysis (friction.h) of one force phase of a scenario.
struct PhaseFriction {
  int phase = 0;              // force phase, 0-based
  double y_sp = 0.0;          // its position [m]
  FrictionAnalysis analysis;  // the plant against the controllers' model
};

/// AnalyseResidualFriction at every force phase of `s` (the plant, the controllers' model,
/// eps_F of s.switching). @throws std::invalid_argument on invalid input.
std::vector<PhaseFriction> AnalysePhaseFriction(const Scenario& s);

/// @throws FieldError "compare.threads" (outside [0, MaxThreads()]), "compare.traces.<field>",
/// "compare.tuned_widths" and "compare.robust_widths" (not one width per force phase of `base`),
/// "compare.tuned_widths[i]", "compare.robust_widths[i]" (a width not finite and >= 0 s).
void Validate(const PolicyComparisonOptions& options, const Scenario& base);

/// Runs `base` once per policy (base.switching supplies F_tol, eps_F, the fixed width, the
/// hysteresis bands, the metrics window). Runs that fail keep their status and message. The
/// policies run in parallel on options.threads threads; the runs are in the order above.
/// @throws std::invalid_argument on invalid input (FieldError: Validate(Scenario) and
///         Validate(PolicyComparisonOptions)).
/// Before the runs, CheckModelMargin(base) (model_margin.h) sets every run's
/// model_within_margin; where `margin` is not null it receives that check.
std::vector<PolicyRun> ComparePolicies(const Scenario& base,
                                       const PolicyComparisonOptions& options = {},
                                       ModelMarginCheck* margin = nullptr);

}  // namespace bumpless
