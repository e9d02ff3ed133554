// The tuner: gains and dead-zone widths of the hybrid controller chosen by a derivative-free,
// constrained NLopt search over a grid of scenarios (DESIGN.md section 7, issue 5).
//
//   TuneOptions options = DefaultTuneOptions(DefaultScenario());
//   options.grid.stiffness = {1000.0, 3000.0, 10000.0};
//   TuneResult r = Tune(options);                 // Options -> Solve -> Result
//   if (r.ok()) ... r.gains_after, r.dead_zones ...   r.BriefReport()
//
// Decision vector x: any subset of c1, c2, c3 [1/s] (position law, section 2), K_f [1/s] (force
// law, section 3), position_valve_lead and force_valve_lead [-] (the laws' compensation of the
// spool lag, controllers.h; with spool dynamics in the model), dead-zone widths [s] (one per force phase, or one for all), or a
// scale [-] on the analytic width (section 4). Each variable has bounds and is seen by NLopt as
// z in [0, 1]: z = (x - lower) / (upper - lower), or z = ln(x / lower) / ln(upper / lower) with
// log_scale (gains spanning decades).
//
// Scenario grid: every combination load stiffness k [N/m] x force-frequency scale [-] x
// force-amplitude scale [-] applied to a base Scenario (k-major order, then frequency, then
// amplitude). The scales multiply the frequency / amplitude of every force segment of the base
// program.
//
// Objective [s]: the mean over the scenarios of
//   J_s = w_dz * sum_p width_p + w_y * sum_{position phases} RMS(y - y_d)
//                              + w_F * sum_{force phases}    RMS(F - F_d)
// Constraints, on every scenario s (normalised so that <= 0 is satisfied):
//   peak:      ln(max over switch-backs of peak |F - F_expected| / F_tol) <= 0   (metrics.h:
//              maxima over the plant sub-steps), the peak taken at the width used and at the
//              settle-check widths above it (ScenarioReport::settle_peaks). The S1 -> S2 peaks
//              are measured and reported (ScenarioReport::entry_peaks) but not constrained:
//              no dead-zone width changes them, and with a plain-sine force segment at 1 kHz
//              they sit on the zero-order-hold floor of the force loop tracking the sine's
//              start (metrics_test.cc), above F_tol on the default bench; each is judged, as
//              compare and commission judge it, by its excess over the hold-ripple floor
//              (bumpless/core/switch_floor.h: DeadZoneReport::entry_within)
//   valve:     ln(max |u| over the logged samples / ((1 - u_margin) u_max)) <= 0
//   domain:    the simulation completed (no end of stroke, pressure event or divergence):
//              -1, else 1 + the fraction of the program not run
//   stability: (rho - max_spectral_radius) / 0.01 <= 0, rho = the spectral radius of both
//              sampled loops (ZOH at Ts), linearised at rest at the static position of every
//              force phase (and for each of constraints.valve_gain_factors)
// and, only where a plant differs from its model in b, k or M (issue 14):
//   margin:    for the base scenario and every grid scenario (its model: the base's with the
//              grid's k; each distinct model and program once), per parameter p of b, k, M with
//              r = plant / model != 1: the force loop's model-error margin [lower, upper] about
//              that model at the candidate's gains (ForceLoopModelMargin along the program's
//              force cycles, the defaults of ModelMarginOptions, as CheckModelMargin) must cover
//              r pushed away from 1 by the safety factor s = constraints.model_margin_safety:
//              ln(r s / upper) <= 0 for r > 1, ln(lower s / r) <= 0 for r < 1 (the model itself
//              failing: lower = upper = 1). Reported per target in TuneResult::margins, with the
//              best bound any evaluated point reached. Only r's side is scanned, and only to
//              1.5 x the requirement (ModelMarginOptions::upper_reach / lower_reach: the answer
//              "covered" is the whole scan's; a bound short of the reach is the whole scan's).
//              A matched model adds no constraint, so the search is then the one without it, bit
//              for bit. Cost: one such scan per target and evaluation, on the thread pool.
// The stability check is core's sampled-loop analysis (sampled_model.h, AnalyseSampledLoop):
// the laws of controllers.h and the plant with its spool states linearised by automatic
// differentiation, discretised exactly (ZOH at Ts), the decoupled mean-pressure mode removed.
//
// Speed: scenarios run in parallel on a small thread pool (each result in its own slot,
// reductions in scenario order, so results do not depend on the thread count); a candidate that
// changes only dead-zone widths re-simulates from the checkpoint (a Simulation copy) at t_ZM of
// the first phase whose width changed; the width search runs each trial from its checkpoint
// only until the switch-back window has passed; the tuner simulates with a coarser plant step
// (default 100 us: the switch-back peaks of the default scenario agree with 10 us to 1e-4 N).
//
// Errors: invalid options throw std::invalid_argument naming the field
// ("tune.variables[1].lower: must be <= upper ..."); every outcome of a valid problem, an
// infeasible one included, is a TuneStatus with a message. No exception crosses NLopt's C
// callback: the callback catches, stores and stops NLopt with nlopt_force_stop.
#pragma once

#include <cstdint>
#include <functional>
#include <optional>
#include <string>
#include <string_view>
#include <vector>

#include "bumpless/core/controllers.h"
#include "bumpless/core/model_margin.h"
#include "bumpless/core/simulator.h"
#include "bumpless/core/thread_pool.h"

namespace bumpless::optim {

/// What a decision variable sets.
enum class TunedParameter {
  kC1,                 // position law gain c1 [1/s]
  kC2,                 // position law gain c2 [1/s]
  kC3,                 // position law gain c3 [1/s]
  kKf,                 // force law gain K_f [1/s]
  kPositionValveLead,  // fraction of the model's spool lag in the position law's horizon [-]
                       // (controllers.h)
  kForceValveLead,     // the same for the force law [-]
  kDeadZoneWidth,      // dead-zone width [s] of one force phase, or of all of them
  kAnalyticScale,      // width = scale * analytic width (ComputeAnalyticDeadZone) [-]
};

/// "c1", "c2", "c3", "K_f", "position_valve_lead", "force_valve_lead", "width",
/// "analytic_scale".
std::string_view ToString(TunedParameter p);
/// "1/s", "s" or "-".
std::string_view UnitOf(TunedParameter p);

/// One component of the decision vector.
struct DecisionVariable {
  TunedParameter parameter = TunedParameter::kC1;
  int phase = -1;      // kDeadZoneWidth only: force phase (0-based) it sets; -1: every phase
  double lower = 0.0;  // lower bound, in the parameter's unit
  double upper = 0.0;  // upper bound; lower == upper fixes the variable
  /// Start value. Default: the base scenario's gain; for a width, the largest minimal width
  /// (FindMinimalDeadZones at the start gains) over the scenarios and the phases it sets,
  /// clamped to the bounds; for the analytic scale, 1.
  std::optional<double> initial;
  bool log_scale = false;  // NLopt sees ln(x); requires lower > 0
};

/// Name with the phase, e.g. "c1", "width[0]", "width".
std::string VariableName(const DecisionVariable& v);

/// The scenarios the constraints must hold on: every combination of the three lists.
struct ScenarioGrid {
  std::vector<double> stiffness;             // load stiffness k [N/m] (plant, and model if set)
  std::vector<double> frequency_scale{1.0};  // multiplies every force segment's frequency [-]
  std::vector<double> amplitude_scale{1.0};  // multiplies every force segment's amplitude [-]
};

/// One grid point.
struct GridPoint {
  double stiffness = 0.0;        // [N/m]
  double frequency_scale = 1.0;  // [-]
  double amplitude_scale = 1.0;  // [-]
};

/// The grid points in order (k-major) and the scenarios built from `base`.
std::vector<GridPoint> GridPoints(const ScenarioGrid& grid);
std::vector<Scenario> BuildScenarioGrid(const Scenario& base, const ScenarioGrid& grid);

/// The model's check against the force loop's margin (CheckModelMargin,
/// bumpless/core/model_margin.h) on one grid scenario.
struct GridMarginCheck {
  int index = 0;  // in GridPoints order
  GridPoint grid;
  /// "grid scenario 1 (k = 997.83 N/m, frequency x1, amplitude x1.3)" (numbers as %g).
  std::string name;
  ModelMarginCheck check;  // CheckModelMargin of BuildScenarioGrid's scenario `index`
};

/// Whether a tuning rests on predictions the model can vouch for (issue 14): the margin depends
/// on the gains, and the tuned gains serve every grid scenario, each with its own model (its
/// stiffness the plant's and the model's, BuildScenarioGrid) and its own margin. What
/// `bumpless tune` reports after its search (text "checked ...", JSON "model_margin": {"tuned",
/// "grid"}, "trustworthy").
struct TunedMarginCheck {
  ModelMarginCheck tuned;             // CheckModelMargin(tuned): the scenario itself
  std::vector<GridMarginCheck> grid;  // every grid scenario, in GridPoints order
  bool trustworthy = true;            // tuned.inside and every grid check inside
  /// The first scenario outside its margin: nullopt when trustworthy; -1 the tuned scenario
  /// (checked first); else the grid index.
  std::optional<int> first_outside;
  /// That scenario named: "the tuned scenario", or the grid check's `name`; empty when
  /// trustworthy.
  std::string outside;
  /// The verdict in words: where the tuned scenario is outside, its check's message (it names
  /// the parameter, its ratio and its margin); where a grid scenario is, "<its name>: <its
  /// check's message>"; "inside the force loop's model-error margin on the tuned scenario and
  /// on every grid scenario (N)" otherwise.
  std::string message;
};

/// CheckModelMargin on `tuned` (the scenario with the gains to judge: Tune's gains_after) and
/// on every scenario of BuildScenarioGrid(tuned, grid); the first outside decides. Cost: one
/// CheckModelMargin per scenario (model_margin.h: a margin per parameter whose plant and model
/// differ, nothing more for an exact model).
/// @throws FieldError naming the field: "tune.grid.stiffness[0]: must be > 0 N/m (got 0)", or
///   what CheckModelMargin throws for an invalid scenario.
TunedMarginCheck CheckTunedModelMargin(const Scenario& tuned, const ScenarioGrid& grid);

/// Weights of the objective [s per unit of each term].
struct ObjectiveWeights {
  double dead_zone = 1.0;           // on the total dead-zone time [s/s]
  double position_tracking = 10.0;  // on the sum of position-phase RMS errors [s/m]
  double force_tracking = 0.05;     // on the sum of force-phase RMS errors [s/N]
};

/// Constraint limits (F_tol is the base scenario's switching.F_tol).
struct ConstraintOptions {
  double u_margin = 0.1;  // max |u| <= (1 - u_margin) u_max [-], in [0, 1)
  /// Sampled-loop poles |z| <= this [-], in (0, 1]. The residual mechanical mode of the default
  /// bench sits at |z| = 0.992 per 1 ms; K_f near the sampling limit pushes a pole to -1.
  double max_spectral_radius = 0.999;
  /// Robust stability: the stability constraint holds with the plant's valve gain ra multiplied
  /// by each factor f, the controllers keeping their model. Caution: with the laws of sections
  /// 2-3, f > 1 leaves (f - 1) Kh / K_f of negative damping from the velocity feed-forward, so
  /// the force loop loses stability near f = 1 + b K_f / Kh: measured between 1.006 and 1.01 at
  /// K_f = 1000 1/s (predicted 1.007), between 1.015 and 1.025 at 2800 1/s; the position loop
  /// near 1.013. Factors > 1 % above 1 make the default problem infeasible.
  std::vector<double> valve_gain_factors{1.0};
  double tolerance = 1e-4;  // NLopt's tolerance on the normalised constraints [-]
  /// The model-margin constraint's safety factor s >= 1 [1] (issue 14, see the header's
  /// `margin` constraint): the force loop's model-error margin at the candidate's gains must
  /// cover the plant / model ratio r pushed away from 1 by s, r s above 1 and r / s below. 1
  /// asks for what `bumpless tune`'s check after the search asks (CheckModelMargin's
  /// MarginCovers at r): the margin's own allowance for the error of its linear prediction is
  /// its command headroom (0.8 u_max, model_margin.h, step 4), and a factor above 1 adds to it.
  double model_margin_safety = 1.0;
};

/// The 1-D minimal-width search (FindMinimalDeadZones).
///
/// For fixed gains, phase after phase (each from its checkpoint at t_ZM, earlier phases at their
/// minimal width), the switch-back peak P(w) as a function of the width w is not monotone (the
/// residual oscillation). The search:
///  1. bracket: P(0), then w = initial_width * 2^i until P(w) <= F_tol (or max_width: no width);
///  2. scan the grid w_j = j * grid_step upward from 0 for the first j such that every grid width
///     in [w_j, w_j + margin(w_j)] is feasible, margin(w) = max(settle_abs, settle_rel * w);
///  3. bisect between w_{j-1} (infeasible) and w_j on the control grid (widths are multiples of
///     Ts, the instant the switch really happens), giving w_min feasible and w_min - Ts not;
///  4. check `checks` extra widths spread over [w_min, w_min + margin(w_min)] off the grid; if
///     one fails, resume the scan above it.
/// Guarantee: w_min is feasible, w_min - Ts is infeasible, no grid width below w_min starts a
/// feasible run of length margin, and every tested width in [w_min, w_min + margin] is
/// feasible. A feasible window narrower than grid_step below w_min may be missed, and widths in
/// [w_min, w_min + margin] between the tested ones are not guaranteed.
struct WidthSearchOptions {
  double initial_width = 0.025;  // first bracket width [s]
  double grid_step = 0.025;      // scan step [s], >= Ts
  double settle_abs = 0.1;       // margin(w) = max(settle_abs, settle_rel * w) [s]
  double settle_rel = 0.5;       // [-]
  int checks = 4;                // extra widths checked in [w_min, w_min + margin]
  /// Largest width searched [s]; 0: the base scenario's switching.max_dead_zone.
  double max_width = 0.0;
};

/// NLopt configuration.
enum class TuneAlgorithm {
  kCobyla,        // LN_COBYLA, constraints native
  kAuglagBobyqa,  // AUGLAG (inequalities by augmented Lagrangian) around LN_BOBYQA
  kAuglagSbplx,   // AUGLAG around LN_SBPLX
};
std::string_view ToString(TuneAlgorithm a);

struct SolverOptions {
  TuneAlgorithm algorithm = TuneAlgorithm::kCobyla;
  int max_evaluations = 150;   // over all starts (distinct points evaluated)
  double max_time = 0.0;       // wall-clock limit [s]; 0: none
  double xtol_rel = 1e-3;      // NLopt relative tolerance on z [-]
  double ftol_rel = 1e-5;      // NLopt relative tolerance on the objective [-]
  double initial_step = 0.05;  // NLopt's first step, fraction of each z range (0, 1]
  int starts = 1;              // 1: from the initial point; n > 1 adds n - 1 seeded random starts
  std::uint64_t seed = 1;      // nlopt::srand(seed) and the multi-start generator; echoed
};

/// Called after every evaluation (from the thread that called Tune). Returning false stops the
/// search with status kCancelled.
struct TuneProgress {
  int evaluations = 0;          // distinct points evaluated so far
  double best_objective = 0.0;  // best feasible objective, or the least infeasible one's [s]
  bool feasible = false;        // a feasible point exists
  double elapsed = 0.0;         // since Tune started [s]
};
using ProgressCallback = std::function<bool(const TuneProgress&)>;

struct TuneOptions {
  Scenario base;                            // plant, model, gains, program, switching, F_tol
  ScenarioGrid grid;                        // must not be empty
  std::vector<DecisionVariable> variables;  // may be empty (evaluate / search only)
  ObjectiveWeights weights;
  ConstraintOptions constraints;
  WidthSearchOptions width_search;
  SolverOptions solver;
  /// Bilevel dead zones: at every candidate, the minimal width of every phase on every scenario
  /// (FindMinimalDeadZones at the candidate's gains), the largest over the scenarios applied to
  /// all of them. NLopt then only sees the gains. Excludes width and analytic_scale variables.
  /// Each evaluation costs a width search (about 90 short runs per scenario) more.
  bool search_widths = false;
  /// RK4 step of the tuner's simulations [s]; 0: the base's. On the default scenario the
  /// switch-back peaks at 100 us agree with 10 us to 1e-4 N (at 200 us: 3e-4 N).
  double plant_step = 100e-6;
  int decimation = 1;         // log decimation; the valve constraint sees the logged u only
  int threads = 0;            // simulation threads, 0 <= threads <= MaxThreads(); 0: all cores
  ProgressCallback progress;  // optional
};

/// Threads per core allowed in TuneOptions::threads, and their most (core/thread_pool.h, whose
/// pool runs the grid simulations).
using bumpless::kMaxThreadsPerCore;
using bumpless::MaxThreads;

/// Base scenario, its stiffness as the grid, c1, c2, c3, K_f (log-scaled, 0.3x..3x of the base
/// gains) and, when the controllers' model has spool dynamics, the two valve leads in [0, 1] as the
/// variables, and search_widths (bilevel dead zones). For explicit width variables,
/// add one DecisionVariable per force phase, e.g. {kDeadZoneWidth, p, 0.0, 2.0}, and clear
/// search_widths.
TuneOptions DefaultTuneOptions(const Scenario& base);

/// Throws std::invalid_argument naming the field, e.g. "tune.variables[0].lower: must be
/// <= upper (got 5 > 2)", "tune.grid.stiffness: must not be empty",
/// "tune.variables[2].lower: a gain must be > 0 1/s (got 0)", "tune.threads: must be in
/// [0, MaxThreads()] ...". Also validates the base scenario.
void Validate(const TuneOptions& o);

enum class TuneStatus {
  kConverged,         // NLopt met xtol/ftol at a feasible point
  kMaxEvaluations,    // evaluation budget used; best feasible point returned
  kMaxTime,           // time budget used; best feasible point returned
  kRoundoffLimited,   // NLopt stopped on roundoff; the best feasible point is usable
  kInfeasible,        // no evaluated point satisfies every constraint (message names the worst)
  kCancelled,         // the progress callback asked to stop
  kEvaluationFailed,  // an evaluation threw (message has what); the best point so far is kept
  kSolverFailed,      // NLopt failed (invalid arguments, out of memory, generic failure)
  kNotRun,
};
std::string_view ToString(TuneStatus s);

/// One distinct point the search evaluated.
struct EvaluationRecord {
  int index = 0;               // 0-based; 0 is the initial point
  std::vector<double> x;       // decision vector, in the variables' units
  double objective = 0.0;      // [s]
  double max_violation = 0.0;  // max(0, max normalised constraint) [-]
  bool feasible = false;       // every constraint <= 0
};

/// A dead zone of one scenario.
struct DeadZoneReport {
  int scenario = 0;      // index in the grid
  int phase = 0;         // force phase, 0-based
  int switch_index = 0;  // index of the switch back in SimulationResult::switches
  /// ComputeAnalyticDeadZone at the measured residual state [s]; like minimal_width, at the
  /// result's gains with search_widths, else at the start gains.
  double analytic_width = 0.0;
  bool analytic_feasible = false;
  std::string analytic_detail;
  /// FindMinimalDeadZones' w_min [s]: at the result's gains with search_widths, else (and in
  /// analytic_width) at the start gains.
  double minimal_width = 0.0;
  bool minimal_found = false;       // false: no width <= max_width keeps the peak <= F_tol
  double peak_at_minimal = 0.0;     // switch-back peak at w_min [N]
  double peak_below_minimal = 0.0;  // at w_min - Ts [N] (> F_tol by construction)
  double tuned_width = 0.0;         // width used at the result's point [s]
  double peak = 0.0;                // switch-back peak at the result's point [N]
  /// The S1 -> S2 switch of this phase, as the width search's checkpoint saw it [N]: measured
  /// and judged against F_tol (entry_within), not a constraint (see the header).
  double entry_peak = 0.0;
  double entry_floor = 0.0;   // its hold-ripple floor F_floor (core/switch_floor.h) [N]
  bool entry_within = false;  // entry_peak - entry_floor <= F_tol
};

/// Outcome on one scenario at the result's point.
struct ScenarioReport {
  int index = 0;
  GridPoint grid;
  SimulationStatus simulation_status = SimulationStatus::kCompleted;
  std::string simulation_message;
  double objective = 0.0;            // J_s [s]
  double dead_zone_time = 0.0;       // sum of the widths [s]
  double position_rms_sum = 0.0;     // [m]
  double force_rms_sum = 0.0;        // [N]
  std::vector<double> peaks;         // switch-back peaks, one per force phase [N]
  std::vector<double> entry_peaks;   // S1 -> S2 peaks, one per force phase [N] (reported,
                                     // not constrained: see the header)
  std::vector<double> entry_floors;  // their hold-ripple floors (core/switch_floor.h) [N]
  /// Per force phase: the largest switch-back peak over the `checks` widths spread over
  /// [w, w + margin(w)] above the width w used (WidthSearchOptions), each simulated from the
  /// phase's checkpoint [N]. The peak constraint covers them too: a width must sit at the start
  /// of a settled run, as the minimal-width search requires, not in a narrow feasible window.
  /// Zero when the widths come from the scenario's own policy (no width variable).
  std::vector<double> settle_peaks;
  double max_peak = 0.0;         // [N]
  double peak_u = 0.0;           // max |u| logged [V]
  double spectral_radius = 0.0;  // max over loops and phases [-]
  double max_violation = 0.0;    // [-]
};

/// One model-margin constraint (see the header) at the result's point.
struct MarginConstraintReport {
  int scenario = -1;            // grid index (GridPoints order); -1: the base scenario
  double stiffness = 0.0;       // that scenario's model stiffness k [N/m]
  std::string parameter;        // "b", "k" or "M"
  double plant = 0.0;           // the plant's value [N s/m, N/m or kg]
  double model = 0.0;           // the model's value [same unit]
  double ratio = 1.0;           // r = plant / model [1]
  double required = 1.0;        // r s (r > 1) or r / s (r < 1), s the safety factor [1]
  bool nominal_passes = false;  // the model itself passes at the result's gains
  /// The margin at the result's gains [1], on r's side only and up to 1.5 x the requirement
  /// (see the header): the other bound is that of a one-step scan, and a bound at the reach is
  /// "at least" (its scan stopped passing there).
  double lower = 1.0;
  double upper = 1.0;    // [1]
  bool covered = false;  // MarginCovers(margin, required, required)
  std::string message;   // "b / b_model upper bound 1.799 (above: valve saturates)"
  /// Over every point the search evaluated: the bound on r's side nearest the requirement
  /// (the largest upper for r > 1, the smallest lower for r < 1) [1], the point's x (in the
  /// variables' units) and whether any point covered the requirement.
  double best_bound = 1.0;
  std::vector<double> best_x;
  bool covered_anywhere = false;
};

/// The result of FindMinimalDeadZones.
struct DeadZoneSearchResult {
  TuneStatus status = TuneStatus::kNotRun;  // kConverged, kInfeasible or kEvaluationFailed
  std::string message = "FindMinimalDeadZones was not called.";
  std::vector<DeadZoneReport> dead_zones;  // scenario-major, then phase
  int simulations = 0;                     // simulation runs (full or from a checkpoint)
  double wall_time = 0.0;                  // [s]
};

struct TuneResult {
  TuneStatus status = TuneStatus::kNotRun;
  std::string message = "Tune was not called.";
  std::uint64_t seed = 0;     // the seed applied (nlopt::srand and multi-start)
  std::string algorithm;      // NLopt's name, e.g. "COBYLA (Constrained Optimization BY ..."
  std::string nlopt_version;  // e.g. "NLopt 2.7.1"
  std::vector<std::string> variable_names;
  std::vector<std::string> variable_units;
  std::vector<double> x_initial;  // in the variables' units
  std::vector<double> x_best;
  double objective_initial = 0.0;  // [s]
  double objective_best = 0.0;     // [s]
  double max_violation_initial = 0.0;
  double max_violation_best = 0.0;
  bool initial_feasible = false;
  bool best_feasible = false;
  ControllerOptions gains_before;
  ControllerOptions gains_after;
  std::vector<DeadZoneReport> dead_zones;  // at x_best, scenario-major, then phase
  std::vector<ScenarioReport> scenarios;   // at x_best
  std::vector<EvaluationRecord> history;
  /// The model-margin constraints at x_best (empty for a matched model) and the safety factor
  /// they used (ConstraintOptions::model_margin_safety) [1].
  std::vector<MarginConstraintReport> margins;
  double model_margin_safety = 1.0;
  int evaluations = 0;     // distinct points evaluated
  int simulations = 0;     // simulation runs (full or from a checkpoint)
  double wall_time = 0.0;  // [s]

  /// A feasible point was found (x_best satisfies every constraint).
  bool ok() const { return best_feasible; }
  /// A short multi-line human-readable report (no trailing newline).
  std::string BriefReport() const;
};

/// Dead-zone-only search at the base gains (plus the start values of the gain variables):
/// the minimal width per switch of every grid scenario, next to the analytic width.
/// Throws std::invalid_argument on invalid options.
DeadZoneSearchResult FindMinimalDeadZones(const TuneOptions& options);

/// Evaluates the problem at x (in the variables' units) without optimising: the objective,
/// the constraints and the per-scenario report. Throws std::invalid_argument on invalid options
/// or a wrong size of x.
TuneResult EvaluatePoint(const TuneOptions& options, const std::vector<double>& x);

/// The search. Throws std::invalid_argument on invalid options; every other outcome is a status.
TuneResult Tune(const TuneOptions& options);

/// Which width of a DeadZoneReport a program is run with.
enum class ReportedWidth {
  kMinimal,  // minimal_width: FindMinimalDeadZones' w_min
  kTuned,    // tuned_width: the width at Tune's result
};

/// The one rule from a search's dead zones to SwitchingOptions::supplied_widths (policy
/// kSupplied; `bumpless tune --out-bench` and commissioning's tuned policy row): one width per
/// force phase 0 .. phases-1 [s], the largest `which` width over the grid's scenarios, so that
/// one set of widths serves every load of the grid. nullopt when some phase has no report (no
/// switch back of that phase was measured): no width is known for it.
/// @throws FieldError for phases < 0 or a report's phase outside [0, phases).
std::optional<std::vector<double>> SuppliedWidths(const std::vector<DeadZoneReport>& zones,
                                                  int phases, ReportedWidth which);

}  // namespace bumpless::optim
