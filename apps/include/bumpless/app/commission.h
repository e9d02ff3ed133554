// The commissioning pipeline of `bumpless commission` (issue 7): from a recorded run of the rig
// to a commissioned controller and the evidence that it meets the specification.
//
//   1. identify   the load from the log: multiple shooting (EstimateByShooting), free k, b, F_C,
//                 ra by default ([commission] free), F_S tied to F_C; the bench (FILE or the
//                 default bench) supplies every other parameter and the start values
//   2. tune       the dead zones for the identified load: the dead-zone-only search
//                 (FindMinimalDeadZones) at the bench's gains; with tune_gains the joint search
//                 (Tune: c1, c2, c3, K_f with bilevel dead zones) instead
//   3. verify     the bounds through a Verifier (below): the Ipopt verifier on boxes around the
//                 identified load, then SimulationCheck: the realised switch-back peaks against F_tol on the
//                 identified bench at a few load stiffnesses, labelled as such
//   4. simulate   the fatigue program (FILE's program or the default) on the identified plant,
//                 the controllers' model being the identified plant, automatic switching
//                 (analytic dead zone, sampled residual model), the tuned gains with tune_gains
//   5. compare    ComparePolicies on the identified bench (naive, hysteresis, fixed,
//                 analytic-paper, analytic, and the minimal widths of step 2 as "tuned")
// Each step feeds the next. A step that fails (an unusable estimate, an infeasible tuning, a
// simulation that leaves the physical domain, an exception) stops the pipeline; the steps after
// it are "not run" and the run is still reported.
//
// Specification (the report's summary; limits from [commission], config.h):
//   every switch-back peak |F - F_expected| of the simulated program <= switching.F_tol
//   max |y - y_d| over the position phases <= position_max_error      (default 0.5 mm)
//   RMS of F - F_d of every force phase    <= force_rms_error         (default 5 N)
//   no bound falsified by the verification step
//
// Inputs are read and checked by LoadCommissionInputs before anything runs or is written; a bad
// bench or log is a ConfigError / LogError naming the file, the line and the field.
// Deterministic: the same inputs and options give the same CommissionRun (the estimates are
// bitwise reproducible, their covariance to rounding, ~1e-15; the tuner does not depend on the
// thread count). Wall times are measured for the progress display only and kept out of the run.
#pragma once

#include <cstdint>
#include <filesystem>
#include <functional>
#include <optional>
#include <string>
#include <string_view>
#include <vector>

#include "bumpless/app/config.h"
#include "bumpless/core/policy_comparison.h"
#include "bumpless/core/simulator.h"
#include "bumpless/identification/estimation.h"
#include "bumpless/identification/log.h"
#include "bumpless/optim/tuner.h"

namespace bumpless::app {

/// The default commissioning log, relative to the current directory (the repository's root):
/// the synthetic log of a rig without dry friction made by `bumpless simulate` with seeded
/// sensor noise, its ground truth next to it (data/logs/rig.toml).
inline constexpr const char* kDefaultCommissioningLog = "data/logs/rig.csv";

/// The default output directory, relative to the current directory.
inline constexpr const char* kDefaultCommissioningDir = "bumpless-commissioning";

/// Names of the files written into the output directory.
inline constexpr const char* kReportHtmlName = "report.html";
inline constexpr const char* kReportJsonName = "report.json";
inline constexpr const char* kRunCsvName = "run.csv";

/// Iterations of the joint search with tune_gains (SolverOptions::max_evaluations).
inline constexpr int kCommissionTuneEvaluations = 30;

/// What the user asked for (the command line).
struct CommissionOptions {
  std::optional<std::filesystem::path> file;  // bench/scenario file; absent: the default bench
  std::filesystem::path log = kDefaultCommissioningLog;
  std::size_t max_log_bytes = identification::kDefaultMaxLogBytes;  // larger logs refused
  std::filesystem::path out_dir = kDefaultCommissioningDir;
  std::uint64_t seed = 1;                // the tuner's seed (nlopt::srand and multi-start)
  bool tune_gains = false;               // joint gain + dead-zone search instead of dead zones only
  bool quiet = false;                    // no progress display
  std::optional<std::string> timestamp;  // printed in the report only when given
  int threads = 2;                       // tuner and verification threads
};

/// One file read, with its digest taken when it was read.
struct InputFile {
  std::string role;            // "bench", "bench include", "log"
  std::filesystem::path path;  // as given (includes: as resolved from the including file)
  std::string sha256;          // lower-case hex
};

/// The checked inputs: the bench scenario with its [commission] settings, and the log.
struct CommissionInputs {
  ScenarioFile bench;  // name "built-in default bench" when no file was given
  identification::Log log;
  /// Every file read, in order: the bench file and its includes, then the log.
  std::vector<InputFile> files;
  /// The paths of `files` (outputs must not overwrite them).
  std::vector<std::filesystem::path> paths() const;
};

/// Reads and checks the bench (ranges included) and the log, runs nothing, writes nothing.
/// @throws ConfigError (bench: "file:line: key: what"), identification::LogError (log:
///         "file:line: column ...: what").
CommissionInputs LoadCommissionInputs(const CommissionOptions& options);

// ---------------------------------------------------------------------------------------------
// Verification: one interface, so that the Ipopt verifier (optim/verifier.h, `bumpless verify`)
// replaces the simulation check in one place (DefaultVerifier).

enum class Verdict { kHolds, kFalsified, kInconclusive };
/// "holds", "falsified", "inconclusive".
std::string_view ToString(Verdict v);

/// One bound tried.
struct VerificationRow {
  std::string bound;           // e.g. "dead zone 1: switch-back peak <= F_tol"
  std::string residual_model;  // e.g. "sampled (M_eff, b_eff)"
  Verdict verdict = Verdict::kInconclusive;
  double margin = 0.0;      // worst (limit - attained) over the cases tried [margin_unit]
  std::string margin_unit;  // e.g. "N"
  std::string worst_case;   // the case that attained the worst margin, e.g. "k = 2000 N/m"
  int starts = 0;           // cases / solver starts tried [-]
  int converged = 0;        // of which completed / converged [-]
};

struct VerificationReport {
  std::string method;  // what produced the rows (shown verbatim in the report)
  std::vector<VerificationRow> rows;
};

/// What a verifier gets: the commissioned scenario (identified plant = model, the gains in
/// use, analytic switching) and the identification it rests on.
struct VerificationInput {
  Scenario scenario;
  const identification::IdentificationResult* identification = nullptr;
  std::vector<double> stiffness_factors;  // [commission] verify_stiffness_factors
  int threads = 2;
};

using Verifier = std::function<VerificationReport(const VerificationInput&)>;

/// Label of SimulationCheck's report.
inline constexpr const char* kSimulationCheckMethod =
    "simulation check: the realised switch-back peak of every dead "
    "zone against F_tol, simulated on the identified bench at the load stiffnesses k_hat x "
    "verify_stiffness_factors";

/// The stand-in verifier: per force phase, the program is simulated at each stiffness
/// k = factor k_hat (plant and model), and the row gives margin = F_tol - max peak [N] over the
/// cases, the worst case's k, and how many runs completed. Verdict: falsified if a completed
/// run's peak exceeds F_tol, inconclusive if a run did not complete (and none falsified),
/// holds otherwise.
VerificationReport SimulationCheck(const VerificationInput& input);

/// The Ipopt verifier (optim/verifier.h) on boxes around the identified load (the corrected
/// T_res bound with the sampled and the paper residual models, the peak gains kappa), then the
/// rows of SimulationCheck.
VerificationReport IpoptVerification(const VerificationInput& input);

/// The verifier `bumpless commission` uses: IpoptVerification.
Verifier DefaultVerifier();

// ---------------------------------------------------------------------------------------------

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

/// Everything the pipeline did, in the order it did it.
struct CommissionRun {
  CommissionOptions options;
  CommissionInputs inputs;
  identification::ShootingOptions shooting;
  std::optional<identification::IdentificationResult> identification;
  Scenario identified;  // bench with the identified plant (model = plant)
  optim::TuneOptions tune_options;
  std::optional<optim::DeadZoneSearchResult> dead_zone_search;  // dead zones only
  std::optional<optim::TuneResult> tune;                        // tune_gains
  ControllerOptions gains_before;
  ControllerOptions gains_after;
  std::optional<VerificationReport> verification;
  Scenario program_scenario;  // as simulated in step 4
  std::optional<SimulationResult> program;
  std::optional<std::vector<PolicyRun>> policies;
  std::vector<StepOutcome> steps;  // one per CommissionStep, in order

  /// The first failed step, or nullopt.
  std::optional<CommissionStep> failed_step() const;
};

/// Runs the pipeline on checked inputs. Never throws for a failing step (the step records it).
CommissionRun RunCommissioning(const CommissionOptions& options, CommissionInputs inputs,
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
};

/// The specification checks on a run (the summary of the report).
std::vector<CriterionResult> CheckSpecification(const CommissionRun& run);

/// True when every step is done and every criterion passes.
bool Passed(const CommissionRun& run);

}  // namespace bumpless::app
