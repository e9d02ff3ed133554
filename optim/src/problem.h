// The tuning problem as the solver sees it: decision vector -> objective and constraints, with
// the scenario simulations on a thread pool and the dead-zone checkpoints. Private to optim.
#pragma once

#include <cstddef>
#include <memory>
#include <span>
#include <string>
#include <optional>
#include <vector>

#include "bumpless/optim/tuner.h"
#include "bumpless/core/model_margin.h"
#include "bumpless/core/sampled_model.h"
#include "bumpless/core/thread_pool.h"

namespace bumpless::optim {

/// Constraints per scenario, in this order.
enum ConstraintKind : int {
  kPeak = 0,
  kValve = 1,
  kDomain = 2,
  kStability = 3,
  kConstraintsPerScenario = 4,
};

/// One model-margin constraint (tuner.h, `margin`): a scenario's model, its program's force
/// cycles and one parameter whose plant / model ratio is not 1. The constraints follow the
/// scenarios' in Outcome::constraints, in this order.
struct MarginTarget {
  MarginConstraintReport report;  // scenario, stiffness, parameter, plant, model, ratio, required
  PlantParams model;              // the scenario's model (its plant where it has none)
  ModelMarginOptions options;     // cycles and parameter; the rest ModelMarginOptions' defaults
};

/// The model-margin targets of `base` and `grid` (tuner.h, `margin`): every scenario (the base,
/// index -1, then the grid's in order) with force cycles, every parameter of b, k, M whose plant
/// and model values differ; a target whose model, cycles, parameter and ratio equal an earlier
/// one's is left out (the same margin). `safety` >= 1 sets `required`.
std::vector<MarginTarget> MarginTargets(const Scenario& base, const std::vector<Scenario>& grid,
                                        double safety);

/// How the dead zones of a candidate are set.
struct WidthPlan {
  enum class Kind { kPolicy, kSupplied, kAnalyticScale };
  Kind kind = Kind::kPolicy;
  std::vector<double> widths;  // kSupplied: one per force phase [s]
  double scale = 1.0;          // kAnalyticScale [-]
};

/// A candidate decoded from x.
struct Candidate {
  ControllerOptions controller;
  WidthPlan plan;
};

/// Everything one evaluation produced.
struct Outcome {
  double objective = 0.0;           // [s]
  std::vector<double> constraints;  // kConstraintsPerScenario per scenario, <= 0 satisfied
  double max_violation = 0.0;       // max(0, max constraint)
  bool feasible = false;
  std::vector<ScenarioReport> scenarios;
  std::vector<std::vector<double>> widths;       // [scenario][phase] decided widths [s]
  std::vector<std::vector<int>> switch_indices;  // [scenario][phase], -1 if not reached
  std::vector<DeadZoneReport> searched;          // search_widths: the minimal widths at these gains
  /// Per MarginTarget: the margin at these gains (covered, lower, upper, message set; best_*
  /// not), its constraint the last margins.size() entries of `constraints`.
  std::vector<MarginConstraintReport> margins;
};

/// The sink of every run the tuner makes from a checkpoint (issue 15): the rows are not held,
/// so that a checkpoint copy (a trial, a resumed run) copies no time series; it keeps the
/// largest |u| [V] of the rows logged while `target` points at a run's running maximum
/// (the one column the tuner reads from a run), and discards the rows otherwise (the trials
/// of TrialPeak). Not thread-safe while a target is set: set one only on the scenario's own
/// thread.
class PeakCommandSink final : public SampleSink {
 public:
  void Headers(std::span<const std::string> headers) override;
  void Append(std::span<const double> row) override;
  /// Rows go into max(*target, |u|) from now on; nullptr: discarded.
  void set_target(double* target) { target_ = target; }

 private:
  std::size_t u_ = 0;  // column of "u [V]" (Headers)
  bool have_u_ = false;
  double* target_ = nullptr;
};

class TuningProblem {
 public:
  /// `options` must be valid (Validate).
  explicit TuningProblem(const TuneOptions& options);

  std::size_t scenario_count() const { return scenarios_.size(); }
  int phase_count() const { return phases_; }
  const std::vector<GridPoint>& grid() const { return grid_; }
  const std::vector<Scenario>& scenarios() const { return scenarios_; }
  int simulations() const;
  const std::vector<MarginTarget>& margin_targets() const { return margin_targets_; }
  double model_margin_safety() const { return options_.constraints.model_margin_safety; }
  /// kConstraintsPerScenario per scenario, then one per margin target.
  std::size_t constraint_count() const {
    return scenarios_.size() * kConstraintsPerScenario + margin_targets_.size();
  }

  /// The start gains: the base's, with the gain variables' initial values.
  ControllerOptions StartController() const;
  /// Decodes x (in the variables' units, one entry per variable).
  Candidate Decode(const std::vector<double>& x) const;
  /// Runs every scenario (in parallel) and reduces in scenario order.
  Outcome Evaluate(const Candidate& c);

  /// The minimal-width search at `controller` on every scenario.
  DeadZoneSearchResult SearchMinimalWidths(const ControllerOptions& controller);

 private:
  struct Checkpoint {
    std::vector<double> widths_before;  // widths of the phases before this one [s]
    Simulation sim;                     // streaming to its ScenarioCache's sink
    double peak_u = 0.0;                // max |u| over the rows logged before it [V]
  };
  struct ScenarioCache {
    bool valid = false;
    PositionGains position;
    ForceGains force;
    Scenario scenario;
    double spectral_radius = 0.0;
    std::vector<std::optional<Checkpoint>> at_phase;
    // The rows of this scenario's runs; a unique_ptr so that the Simulations' pointer to it
    // survives moves of the cache.
    std::unique_ptr<PeakCommandSink> sink = std::make_unique<PeakCommandSink>();
  };

  struct Run {
    SimulationResult result;           // its series empty (the rows went to the cache's sink)
    double peak_u = 0.0;               // max |u| over the run's logged rows [V]
    std::vector<double> settle_peaks;  // per phase: max peak over the widths checked above [N]
  };
  Run RunScenario(std::size_t s, const Candidate& c);
  /// Switch-back peak of `phase` when its dead zone, decided at the checkpoint, is `width` [N].
  double TrialPeak(const Simulation& checkpoint, int phase, double width) const;
  double PlanWidth(const WidthPlan& plan, const Scenario& sc, int phase,
                   const Simulation& sim) const;
  double SpectralRadius(const Scenario& sc) const;
  void ScoreScenario(std::size_t s, const Run& run, ScenarioReport& rep, std::vector<double>& g,
                     std::vector<double>& widths, std::vector<int>& switch_indices) const;

  TuneOptions options_;
  std::vector<GridPoint> grid_;
  std::vector<Scenario> scenarios_;
  std::vector<double> y_sp_;       // static position of every force phase [m]
  double nominal_duration_ = 0.0;  // program length with zero dead zones [s]
  int phases_ = 0;
  std::vector<ScenarioCache> caches_;
  std::vector<int> simulations_;  // per scenario (each written by its own task)
  std::vector<MarginTarget> margin_targets_;
  ThreadPool pool_;
};

}  // namespace bumpless::optim
