// The commissioning pipeline (issue 7; a library since issue 12): from a recorded run of the
// rig to a commissioned controller and the evidence that it meets the specification.
//
//   1. identify   the load from the log: `bumpless identify`'s request (identify.h, through
//                 IdentifyOptionsFor), multiple shooting, free k, b, F_C, ra by default
//                 (CommissionSettings::free), F_S tied to F_C; the bench supplies
//                 every other parameter and the start values; with spool dynamics in the
//                 bench's [plant] valve, valve_bandwidth (and valve_damping) may be free too:
//                 CommissionRun::valve says which valve constants were identified and which
//                 were assumed from the bench
//   2. tune       the dead zones for the identified load: the dead-zone-only search
//                 (FindMinimalDeadZones) at the bench's gains; with tune_gains the joint search
//                 (Tune: c1, c2, c3, K_f with bilevel dead zones) instead
//   3. verify     the bounds through a Verifier (verification.h): the Ipopt verifier on boxes
//                 around the identified load (boxes.h), then SimulationCheck: the realised
//                 switch-back peaks against F_tol on the identified bench at a few load
//                 stiffnesses, labelled as such; and the force loop's model-error margins
//                 (CommissionMargin) at the identified load and at each of those stiffnesses
//   4. simulate   the bench's program on the identified plant, the controllers' model being the
//                 identified plant, automatic switching (analytic dead zone, sampled residual
//                 model), the tuned gains with tune_gains
// Dry friction (issue 14): a load at rest in its friction band, |k (y - y_sp)| <= F_S, sits up
// to F_S / k from y_sp, and the plain switch to the hold at y_sp pulls it there against up to
// F_S: no dead zone keeps that within F_tol once F_S > F_tol. So when the identified static
// friction can exceed F_tol (the upper end of its 95 % interval), step 1 turns on the
// re-initialised switch back (SwitchingOptions::reinitialise, supervisor.h) for every later
// step, the comparison's policies included, verifies and simulates the program with the
// re-initialised policy (a dead zone until the load rests, then that switch; the analytic
// width is infeasible there and would run to max_dead_zone), and says so
// (CommissionRun::reinitialise_reason, the identify step's message). A bench that sets it
// keeps it.
// Position-to-force switches (issue 14, "both directions judged"): under the sampled-data law
// (ForceGains::sampled_force_law, the default) their peak is the hold ripple F_floor
// (kHoldRippleFloorFormula) no held command removes while the program's sine accelerates
// the load, not a bump of the switch (derived and measured in bumpless/core/switch_floor.h,
// where compare, verify and tune take it from too), and the specification judges each
// position-to-force switch by what it adds to that floor, peak |F - F_expected| - F_floor <=
// F_tol (SwitchEvent::hold_ripple_floor, WorstToForceExcess). The pipeline runs the force law the bench
// sets: a bench that asks for the continuous-time law with a static valve ([controller]
// sampled_force_law = false, or preset = "paper") keeps it, and step 1's message says what it
// costs (CommissionRun::force_law_reason: e_F ~ -2.5 N per m/s^2 of load acceleration, which
// the criterion then judges). Before the sampled-data law was the default, step 1 turned it on
// over such a bench; an explicit setting now wins.
//   5. compare    ComparePolicies on the identified bench (naive, hysteresis, fixed,
//                 analytic-paper, analytic, and the widths of step 2 as "tuned": TunedWidths)
// Each step feeds the next. A step that fails (an unusable estimate, an infeasible tuning, a
// simulation that leaves the physical domain, an exception) stops the pipeline; the steps after
// it are "not run" and the run is still returned, with the failure recorded.
//
// Specification (CheckSpecification; limits from CommissionSettings):
//   every switch-back peak |F - F_expected| of the simulated program <= switching.F_tol
//   every position-to-force peak |F - F_expected| <= switching.F_tol above its F_floor
//   max |y - y_d| over the position phases <= position_max_error      (default 0.5 mm)
//   RMS of F - F_d of every force phase    <= force_rms_error         (default 5 N)
//   no bound falsified by the verification step
//   the force loop's model-error margin covers the 95 % interval of every free parameter among
//   b, k, M (CommissionMargin, step 3): an identified interval that reaches a ratio where the
//   force loop saturates its valve or goes unstable along the program's force cycle fails
//   the same at every stiffness the verification simulates, k_hat x verify_stiffness_factors
//   (StiffnessMargins): the margin moves with the load's stiffness
//
// Inputs are values: a Scenario (the bench), an identification Log already read, settings.
// The library reads no file, writes none, prints nothing; the `bumpless commission` command
// (apps/) reads the bench and the log, shows the progress and writes the report.
// Deterministic: the same inputs and options give the same CommissionRun (the estimates are
// bitwise reproducible, their covariance to rounding, ~1e-15; the tuner does not depend on the
// thread count). Wall times are measured for the progress display only and kept out of the run.
#pragma once

#include <cstddef>
#include <cstdint>
#include <functional>
#include <limits>
#include <optional>
#include <stop_token>
#include <string>
#include <string_view>
#include <vector>

#include "bumpless/commissioning/settings.h"
#include "bumpless/commissioning/verification.h"
#include "bumpless/core/model_margin.h"
#include "bumpless/core/policy_comparison.h"
#include "bumpless/core/simulator.h"
#include "bumpless/identification/estimation.h"
#include "bumpless/identification/identify.h"
#include "bumpless/identification/log.h"
#include "bumpless/optim/robustness.h"
#include "bumpless/optim/tuner.h"

namespace bumpless::commissioning {

/// Iterations of the joint search with tune_gains (SolverOptions::max_evaluations).
inline constexpr int kCommissionTuneEvaluations = 30;

/// What to commission and how.
struct CommissioningOptions {
  Scenario bench;               // start and fixed values of the identification, gains, program
  CommissionSettings settings;  // free parameters, verification grid, specification limits
  std::uint64_t seed = 1;       // the tuner's seed (nlopt::srand and multi-start)
  bool tune_gains = false;      // joint gain + dead-zone search instead of dead zones only
  int threads = 2;  // tuner, verification and compare threads, in [1, MaxThreads()] (results
                    // do not depend on it)
  /// A stop request (from another thread) ends the pipeline: the step running fails with
  /// "cancelled" as soon as it looks (the tuner at each evaluation, the verifier between its
  /// problems, a simulation every kStopCheckPeriods control periods; identification runs to its
  /// end), and the steps after it are not run.
  std::stop_token stop{};
};

/// Step 1's request, the one `bumpless identify` makes (identification/identify.h): the
/// shooting method, the bench's plant as fixed and start values, the settings' free parameters.
/// The identification library decides the rest: the F_S = F_C tie (F_C free, F_S not), the
/// bounds, the window check, the method's options and the verdict.
identification::IdentifyOptions IdentifyOptionsFor(const Scenario& bench,
                                                   const CommissionSettings& settings);

/// PlanIdentification of IdentifyOptionsFor, its errors naming "<prefix>.free[i]".
/// @throws FieldError (identify.h Validate).
identification::IdentifyPlan PlanStepOne(const Scenario& bench, const CommissionSettings& settings,
                                         std::string_view prefix = "settings");

enum class CommissionStep { kIdentify, kTune, kVerify, kSimulate, kCompare };
inline constexpr int kCommissionStepCount = 5;
/// "identify", "tune", "verify", "simulate", "compare".
std::string_view ToString(CommissionStep s);

enum class StepState { kNotRun, kDone, kFailed };
/// "not run", "done", "failed".
std::string_view ToString(StepState s);

struct StepOutcome {
  CommissionStep step = CommissionStep::kIdentify;
  StepState state = StepState::kNotRun;
  std::string message;
};

/// Progress of the pipeline, for a display (never part of the run).
struct ProgressEvent {
  CommissionStep step = CommissionStep::kIdentify;
  bool finished = false;  // false: the step starts
  StepState state = StepState::kNotRun;
  double elapsed = 0.0;   // since the step started [s] (0 at the start)
  double estimate = 0.0;  // typical duration of the step on 2 cores [s]
};
using CommissionProgress = std::function<void(const ProgressEvent&)>;

/// Where a valve constant the commissioning used came from (issue 17, deliver 4).
enum class ValveConstantSource {
  kBench,                 // assumed: the bench's value, not free in the identification
  kIdentified,            // estimated from the log (free in CommissionSettings::free)
  kIdentificationFailed,  // free, but step 1 gave no usable estimate: the bench's value
  kUnused,                // the valve model has no such constant (static; damping of 1st order)
};
/// "assumed from the bench", "identified from the log", "not identified (step identify
/// failed): the bench's value", "unused by the valve model".
std::string_view ToString(ValveConstantSource s);

/// One spool constant of the valve the commissioning used.
struct ValveConstant {
  double value = 0.0;  // [Hz] (bandwidth) or [1] (damping)
  ValveConstantSource source = ValveConstantSource::kUnused;
  // 95 % interval of an identified constant (the robust one where the estimator gives it and
  // the log's windows agree, else the covariance one where they do not contradict it,
  // identification/estimation.h); NaN otherwise [unit of value].
  double ci_lower = std::numeric_limits<double>::quiet_NaN();
  double ci_upper = std::numeric_limits<double>::quiet_NaN();
};

/// The servo-valve the commissioning assumed or identified (issue 17): the bench's spool model
/// (params.h ValveModel; the model itself is never identified), with its bandwidth f_v and
/// damping zeta_v identified from the log where they are free, the bench's otherwise. The
/// identified plant (CommissionRun::identified) carries these values into steps 2 to 5.
struct CommissionValve {
  ValveModel model = ValveModel::kStatic;
  ValveConstant bandwidth;  // f_v [Hz] (params.h valve_bandwidth)
  ValveConstant damping;    // zeta_v [1] (params.h valve_damping)
  /// True when at least one constant was identified from the log.
  bool identified() const;
  /// One line, e.g. "second_order: f_v = 152.3 Hz (identified from the log, 95 % CI
  /// [141.2, 163.4] Hz), zeta_v = 0.7 (assumed from the bench)"; "static (no spool dynamics)".
  std::string Describe() const;
};

/// The valve of `plant` with the sources implied by the free parameters `free` of step 1 and
/// its outcome `identification` (nullptr or not trusted: not identified).
CommissionValve ValveOf(const PlantParams& plant, const std::vector<std::string>& free,
                        const identification::IdentificationResult* identification);

/// The robustness of the commissioned rig (issue 18, delivers 2 and 4), when
/// settings.robust_target > 0: at the end of step 2, `robust_samples` rigs drawn from the
/// identified estimates' covariance (IdentifiedGaussian), each running the commissioned
/// scenario (the policy steps 3 to 5 verify: analytic, or re-initialised where the friction
/// needs it) while the controllers keep the identified load; per switch P(peak > F_tol) with
/// its Wilson interval at robust_confidence, the worst cases, and the robust dead zone
/// (optim::RobustDeadZone: per force phase the shortest width whose interval's upper end is <=
/// robust_target) on the same rigs. Seeded with the pipeline's seed (sample i from (seed, i));
/// the result does not depend on the thread count.
///
/// The widths used: where a robust width is found, steps 3 to 5 use it (policy "supplied", the
/// re-initialised switch back kept where it was on); a phase without one keeps the width the
/// commissioned policy decides on the identified load (`nominal_widths`, from one run of the
/// commissioned scenario; the later phases' searches assume it too). When no phase has a robust
/// width, the commissioned policy is kept as it is. `choices` says per phase which and why.
///
/// A stop request (CommissioningOptions::stop) ends the study at the next sample or within
/// kStopCheckPeriods control periods: `cancelled`, and step 2 fails with "cancelled".
struct CommissionRobustness {
  double target = 0.0;                            // [1]
  SwitchPolicy policy = SwitchPolicy::kAnalytic;  // of the study: the commissioned one
  bool reinitialise = false;                      // the study's re-initialised switch back
  std::optional<optim::RobustnessResult> study;   // nullopt: not run (see message)
  std::vector<optim::RobustWidth> widths;         // per force phase
  std::vector<double> analytic_widths;  // of the identified load, per phase [s]; NaN: none
  std::vector<double> minimal_widths;   // step 2's, per phase [s]; NaN: none
  std::vector<double> nominal_widths;   // the commissioned policy's on the identified load [s]
  /// Per force phase, the width steps 3 to 5 use [s]; empty: no robust width was found (or a
  /// phase has no nominal width), the commissioned policy is kept.
  std::vector<double> used_widths;
  std::vector<std::string> choices;  // per force phase: the width used and why
  bool cancelled = false;            // a stop request ended the study
  std::string message;
};

/// The multivariate normal of the identified free parameters: means the estimates, covariance
/// D R D (D the robust standard errors where computed, else the classical ones; R
/// IdentificationResult::correlation), F_S moving with F_C when tied (as `identify
/// --out-bench`'s [uncertainty]); nullopt without a correlation.
std::optional<optim::ParameterGaussian> IdentifiedGaussian(
    const identification::IdentificationResult& r, const identification::IdentifyPlan& plan);

/// The force loop's margin against model error for one identified load parameter (issue 14; see
/// bumpless/core/model_margin.h): the range of true/identified ratios over which the commissioned
/// force law stays stable and unsaturated along the program's force cycles, judged against the
/// parameter's 95 % interval (robust where computed) as a ratio to its estimate. Computed in
/// step 3 for every free parameter among b, k and M.
struct CommissionMargin {
  ModelMargin margin;
  double estimate = 0.0;        // the identified value [unit of the parameter]
  double interval_lower = 0.0;  // the 95 % interval's ends over the estimate [1]
  double interval_upper = 0.0;  // [1]
  bool covered = false;         // the interval lies inside the margin (MarginCovers)
  /// The share of the margin the interval uses, max(log(upper) / log(margin.upper),
  /// log(lower) / log(margin.lower)) [1]: <= 1 when covered; +inf when the model fails itself.
  double used = 0.0;
};

/// The margin judged against an interval [interval_lower, interval_upper] of true/identified
/// ratios of the parameter whose estimate is `estimate`.
CommissionMargin JudgeMargin(const ModelMargin& margin, double estimate, double interval_lower,
                             double interval_upper);

/// Step 3's margins (CommissionMargin) of the scenario `s` (the commissioned one, or one of its
/// stiffness cases): for every free parameter among b, k and M of `identification` with an
/// estimate > 0, ForceLoopModelMargin about s.plant with s.controller along s.program's force
/// cycles (ModelMarginOptions' defaults otherwise), judged against the parameter's 95 % interval
/// (robust where computed) over its estimate. Empty without a force phase.
std::vector<CommissionMargin> CommissionModelMargins(
    const Scenario& s, const identification::IdentificationResult& identification);

/// Step 3's margins at one stiffness the verification simulates (issue 14 leftovers): the
/// verified load is the identified one with k = factor k_hat (StiffnessCases, verification.h),
/// and the force law's margin moves with it, so the identified intervals are judged there too.
struct StiffnessMargins {
  double factor = 1.0;                    // CommissionSettings::verify_stiffness_factors[i] [1]
  double stiffness = 0.0;                 // factor x k_hat [N/m]
  std::vector<CommissionMargin> margins;  // CommissionModelMargins of that stiffness case
};

/// CommissionModelMargins of every StiffnessCases(s, stiffness_factors) scenario, in order.
std::vector<StiffnessMargins> StiffnessCaseMargins(
    const Scenario& s, const identification::IdentificationResult& identification,
    const std::vector<double>& stiffness_factors);

struct CommissionRun;
/// The study of CommissionRobustness on a run whose step 2 is done (run.robustness not yet set:
/// the study runs the commissioned policy). @throws FieldError (the study's Validate).
CommissionRobustness StudyCommissionRobustness(const CommissionRun& run);

/// Everything the pipeline did, in the order it did it.
struct CommissionRun {
  CommissioningOptions options;
  identification::IdentifyPlan plan;  // step 1's request, resolved (PlanStepOne)
  std::optional<identification::IdentificationResult> identification;
  Scenario identified;  // bench with the identified plant (model = plant)
  /// Not empty: the pipeline turned on identified.switching.reinitialise, and why (the
  /// identified static friction can exceed F_tol; see the header).
  std::string reinitialise_reason;
  /// Not empty: the bench runs the continuous-time force law with a static valve
  /// (identified.controller.force.sampled_force_law = false, as the bench set it and kept), and
  /// what that costs the position-to-force switches (see the header).
  std::string force_law_reason;
  CommissionValve valve;  // the valve of `identified`: assumed from the bench or identified
  optim::TuneOptions tune_options;
  std::optional<optim::DeadZoneSearchResult> dead_zone_search;  // dead zones only
  std::optional<optim::TuneResult> tune;                        // tune_gains
  ControllerOptions gains_before;
  ControllerOptions gains_after;
  std::optional<VerificationReport> verification;
  std::vector<CommissionMargin> model_margins;  // step 3: per free parameter among b, k, M
  /// Step 3: the same at every verified stiffness (verify_stiffness_factors, in order).
  std::vector<StiffnessMargins> verified_margins;
  Scenario program_scenario;  // as simulated in step 4
  std::optional<SimulationResult> program;
  std::optional<std::vector<PolicyRun>> policies;
  std::optional<CommissionRobustness> robustness;  // settings.robust_target > 0, step 4 done
  std::vector<StepOutcome> steps;                  // one per CommissionStep, in order

  /// The first failed step, or nullopt.
  std::optional<CommissionStep> failed_step() const;
  /// Every step done and every criterion of CheckSpecification evaluated and met.
  bool ok() const;
  /// "specification met", "step \"tune\" failed: <its message>", or
  /// "specification not met: <the first criterion that fails or was not evaluated>[: <its
  /// cause>]", then "; also: <the next one>[: <its cause>]" for each further one.
  std::string message() const;
};

/// Throws FieldError (path() names the field: "<prefix>.free[1]: ...",
/// "<prefix>.verify_stiffness_factors[1]: must be > 0 (got 0)", "plant.F_S: ..." for the bench's
/// start values) for settings the pipeline cannot run with: a free parameter unknown or listed
/// twice, F_S below F_C in the start values when tied (Validate(ShootingOptions)), a limit or
/// factor not > 0, no factor.
void Validate(const CommissionSettings& settings, const Scenario& bench,
              std::string_view prefix = "commission");

/// Runs the pipeline on `log` (already read; identification/log.h). Never throws for a failing
/// step (the step records it).
/// @throws std::invalid_argument naming the field for invalid options: the bench (core's
///         Validate, "bench.plant.M: ..."), the settings (Validate above, "settings.free: ..."),
///         threads outside [1, MaxThreads()] ("threads: ...").
CommissionRun RunCommissioning(const CommissioningOptions& options, const identification::Log& log,
                               const Verifier& verifier = DefaultVerifier(),
                               const CommissionProgress& progress = {});

/// One criterion of the specification.
struct CriterionResult {
  std::string criterion;  // e.g. "every switch-back peak <= F_tol"
  double value = 0.0;     // attained (worst) value [unit]; NaN when not available
  double limit = 0.0;     // [unit]
  std::string unit;
  bool evaluated = false;  // false when the step it needs did not run
  bool pass = false;
  /// Why a criterion failed or could not be evaluated, in words a commissioning engineer can
  /// act on (what was measured, and what to change); empty when it passed or when a step it
  /// needs did not run (message() names the step). Stated for: a program without a force phase
  /// (no switch, no force phase to judge: the bench file's [program] is what step 4 simulates),
  /// and a position tracking error over its limit (where it peaks, the reference's acceleration
  /// and velocity before it, the position law's gains and control period, the sensor noise fed
  /// back).
  std::string cause;
};

/// The specification checks on a run (the summary of the report).
std::vector<CriterionResult> CheckSpecification(const CommissionRun& run);

}  // namespace bumpless::commissioning
