// The tuning problem as the solver sees it: decision vector -> objective and constraints, with
// the scenario simulations on a thread pool and the dead-zone checkpoints. Private to optim.
#pragma once

#include <cstddef>
#include <optional>
#include <vector>

#include "bumpless/optim/tuner.h"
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
    Simulation sim;
  };
  struct ScenarioCache {
    bool valid = false;
    PositionGains position;
    ForceGains force;
    Scenario scenario;
    double spectral_radius = 0.0;
    std::vector<std::optional<Checkpoint>> at_phase;
  };

  struct Run {
    SimulationResult result;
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
  ThreadPool pool_;
};

}  // namespace bumpless::optim
