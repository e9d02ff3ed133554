#include "bumpless/io/log_reader.h"
#include "bumpless/app/commission.h"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <exception>
#include <limits>
#include <stdexcept>
#include <thread>
#include <utility>

#include <fmt/format.h>

#include "bumpless/app/sha256.h"
#include "bumpless/optim/verifier.h"

namespace bumpless::app {
namespace {

namespace id = identification;

constexpr const char* kDefaultBenchName = "built-in default bench";
constexpr double kNaN = std::numeric_limits<double>::quiet_NaN();

/// Typical step durations [s] on 2 loaded cores with a 15 s log of the default program
/// (measured: 2, 0.1 / 7, 1.2, 0.4, 2.1 s), shown by the progress display.
double TypicalDuration(CommissionStep step, bool tune_gains) {
  switch (step) {
    case CommissionStep::kIdentify:
      return 3.0;
    case CommissionStep::kTune:
      return tune_gains ? 10.0 : 1.0;
    case CommissionStep::kVerify:
      return 2.0;
    case CommissionStep::kSimulate:
      return 1.0;
    case CommissionStep::kCompare:
      return 3.0;
  }
  return 0.0;
}

bool Contains(const std::vector<std::string>& list, std::string_view name) {
  return std::find(list.begin(), list.end(), name) != list.end();
}

/// The shooting options of step 1: the bench as start and fixed values, the [commission] free
/// parameters, F_S tied to F_C when F_C is free and F_S is not.
id::ShootingOptions ShootingOptionsFor(const ScenarioFile& bench) {
  id::ShootingOptions o;
  o.initial = bench.scenario.plant;
  o.free = bench.commission.free;
  o.static_equals_coulomb = Contains(o.free, "F_C") && !Contains(o.free, "F_S");
  return o;
}

/// Samples EstimateByShooting requires (estimation.h).
std::size_t RequiredSamples(const id::ShootingOptions& o) {
  return std::max(2 * o.segment_samples, o.min_samples_per_parameter * o.free.size());
}

SourceLocation WhereIn(const ScenarioFile& bench, const std::string& key) {
  const auto it = bench.sources.find(key);
  return it != bench.sources.end() ? it->second : SourceLocation{bench.name, 0, key};
}

/// Switch-back peaks per force phase [N]; NaN for a phase without a switch back.
std::vector<double> SwitchBackPeaks(const SimulationResult& r, int phases) {
  std::vector<double> peaks(static_cast<std::size_t>(phases), kNaN);
  for (const SwitchEvent& e : r.switches) {
    if (e.to == Mode::kPosition && e.phase >= 0 && e.phase < phases) {
      peaks[static_cast<std::size_t>(e.phase)] = e.peak_force_deviation;
    }
  }
  return peaks;
}

std::string FormatK(double k) {
  return fmt::format("k = {:.6g} N/m", k);
}

/// Runs `jobs[i]()` for every i on up to `threads` threads; results in their own slots.
template <typename Result, typename Job>
std::vector<Result> RunParallel(std::size_t count, int threads, const Job& job) {
  std::vector<Result> results(count);
  const std::size_t workers =
      std::max<std::size_t>(1, std::min<std::size_t>(count, static_cast<std::size_t>(threads)));
  std::vector<std::exception_ptr> errors(count);
  {
    std::vector<std::jthread> pool;
    for (std::size_t w = 0; w < workers; ++w) {
      pool.emplace_back([&, w] {
        for (std::size_t i = w; i < count; i += workers) {
          try {
            results[i] = job(i);
          } catch (...) {
            errors[i] = std::current_exception();
          }
        }
      });
    }
  }
  for (const std::exception_ptr& e : errors) {
    if (e) std::rethrow_exception(e);
  }
  return results;
}

}  // namespace

// ---------------------------------------------------------------------------------------------
// Inputs.

CommissionInputs LoadCommissionInputs(const CommissionOptions& options) {
  CommissionInputs in;
  if (options.file) {
    in.bench = ReadScenarioFile(*options.file);
  } else {
    in.bench.scenario = DefaultScenario();
    in.bench.name = kDefaultBenchName;
  }
  CheckScenario(in.bench, [](const Scenario& s) { Validate(s); });
  // [commission].free: names, duplicates, F_S >= F_C of the start values (ShootingOptions).
  const id::ShootingOptions shooting = ShootingOptionsFor(in.bench);
  for (std::size_t i = 0; i < shooting.free.size(); ++i) {
    for (std::size_t j = 0; j < i; ++j) {
      if (shooting.free[i] == shooting.free[j]) {
        throw ConfigError(WhereIn(in.bench, "commission.free"),
                          fmt::format("\"{}\" is listed twice", shooting.free[i]));
      }
    }
  }
  std::string error;
  if (!shooting.IsValid(&error)) {
    const std::string_view what = error.starts_with("free")
                                      ? std::string_view(error).substr(error.find(':') + 2)
                                      : std::string_view(error);
    throw ConfigError(WhereIn(in.bench, "commission.free"), std::string(what));
  }
  for (std::size_t i = 0; i < in.bench.inputs.size(); ++i) {
    const std::filesystem::path& f = in.bench.inputs[i];
    in.files.push_back({i == 0 ? "bench" : "bench include", f, Sha256OfFile(f)});
  }

  io::LogReadOptions log_options;
  log_options.max_bytes = options.max_log_bytes;
  log_options.max_bytes_name = "--max-log-mib";
  in.log = io::ReadTextLog(options.log.string(), log_options);
  if (!in.log.has_pressures() && !in.log.has_force()) {
    throw id::LogError(in.log.source +
                       ": missing required column 'F' (or both 'p1' and 'p2') for identification");
  }
  id::RequireSamples(
      in.log, RequiredSamples(shooting),
      fmt::format("multiple shooting with {} free parameters", shooting.free.size()));
  in.files.push_back({"log", options.log, Sha256OfFile(options.log)});
  return in;
}

std::vector<std::filesystem::path> CommissionInputs::paths() const {
  std::vector<std::filesystem::path> out;
  for (const InputFile& f : files) out.push_back(f.path);
  return out;
}

// ---------------------------------------------------------------------------------------------
// Verification.

std::string_view ToString(Verdict v) {
  switch (v) {
    case Verdict::kHolds:
      return "holds";
    case Verdict::kFalsified:
      return "falsified";
    case Verdict::kInconclusive:
      return "inconclusive";
  }
  return "?";
}

VerificationReport SimulationCheck(const VerificationInput& input) {
  VerificationReport report;
  report.method = kSimulationCheckMethod;
  const Scenario& base = input.scenario;
  const int phases = CountForcePhases(base.program);
  const double k_hat = base.plant.k;
  std::vector<Scenario> cases;
  for (double f : input.stiffness_factors) {
    Scenario s = base;
    s.plant.k = f * k_hat;
    if (s.model) s.model->k = f * k_hat;
    cases.push_back(std::move(s));
  }
  const std::vector<SimulationResult> runs = RunParallel<SimulationResult>(
      cases.size(), input.threads, [&](std::size_t i) { return Simulate(cases[i]); });

  const double F_tol = base.switching.F_tol;
  const std::string model = base.switching.residual_model == ResidualModelKind::kSampled
                                ? "sampled (M_eff, b_eff)"
                                : "paper (M, b)";
  for (int p = 0; p < phases; ++p) {
    VerificationRow row;
    row.bound = fmt::format("dead zone {}: switch-back peak <= F_tol = {:.6g} N", p + 1, F_tol);
    row.residual_model = model;
    row.margin_unit = "N";
    row.margin = std::numeric_limits<double>::infinity();
    bool incomplete = false;
    for (std::size_t i = 0; i < runs.size(); ++i) {
      ++row.starts;
      const double peak = SwitchBackPeaks(runs[i], phases)[static_cast<std::size_t>(p)];
      if (!runs[i].ok() || !std::isfinite(peak)) {
        incomplete = true;
        if (!std::isfinite(row.margin) && row.worst_case.empty()) {
          row.worst_case = FormatK(cases[i].plant.k) + " (did not complete)";
        }
        continue;
      }
      ++row.converged;
      const double margin = F_tol - peak;
      if (margin < row.margin) {
        row.margin = margin;
        row.worst_case = FormatK(cases[i].plant.k);
      }
    }
    if (!std::isfinite(row.margin)) row.margin = kNaN;
    if (std::isfinite(row.margin) && row.margin < 0.0) {
      row.verdict = Verdict::kFalsified;
    } else if (incomplete || !std::isfinite(row.margin)) {
      row.verdict = Verdict::kInconclusive;
    } else {
      row.verdict = Verdict::kHolds;
    }
    report.rows.push_back(std::move(row));
  }
  return report;
}

namespace {

optim::Range Around(double center, double lo_factor, double hi_factor) {
  return {center * lo_factor, center * hi_factor};
}

VerificationRow RowOf(const optim::ConvergenceVerification& v, std::string_view model) {
  VerificationRow row;
  row.bound = "T_res closed form (corrected; the analytic dead zone)";
  row.residual_model = std::string(model);
  row.verdict = v.verdict == optim::Verdict::kHolds       ? Verdict::kHolds
                : v.verdict == optim::Verdict::kFalsified ? Verdict::kFalsified
                                                          : Verdict::kInconclusive;
  // The smaller relative margin of the two components, in the unit of the worst one.
  const bool position = v.worst.component == ResidualComponent::kPosition;
  row.margin = position ? v.margin_y : v.margin_v;
  row.margin_unit = position ? "m" : "m/s";
  row.worst_case = fmt::format(
      "k = {:.6g} N/m, M = {:.6g} kg, b = {:.6g} N s/m, y0 = {:.4g} m, "
      "v0 = {:.4g} m/s, tau = {:.4g} s",
      v.worst.load.k, v.worst.load.M, v.worst.load.b, v.worst.x0.y0, v.worst.x0.v0, v.worst.tau);
  row.starts = v.starts_total;
  row.converged = v.starts_converged;
  return row;
}

}  // namespace

VerificationReport IpoptVerification(const VerificationInput& input) {
  // The Ipopt verifier (optim/verifier.h) on boxes around the identified load: k in
  // k_hat x [min, max] of the stiffness factors, M and b the hull of the residual model over
  // that range, the residual state of any dead zone up to 50 mm and 0.5 m/s, |e_F| <= eps_F,
  // and the tolerances that keep the peak below F_tol over the range; then the peak gains;
  // then the simulation check, which realises the whole loop.
  VerificationReport report;
  report.method =
      "Ipopt verifier (optim/verifier.h): tries to break the corrected T_res bound and the peak "
      "gains kappa on boxes around the identified load (4 seeded starts each), then the "
      "simulation check of every dead zone";
  const Scenario& s = input.scenario;
  const PlantParams model = s.model.value_or(s.plant);
  double lo = 1.0, hi = 1.0;
  for (double f : input.stiffness_factors) {
    lo = std::min(lo, f);
    hi = std::max(hi, f);
  }
  const optim::Range k = Around(model.k, lo, hi);
  double y_sp = s.program.y_start;
  for (const Segment& seg : s.program.segments) {
    if (const auto* m = std::get_if<MoveSegment>(&seg)) y_sp = m->target;
    if (std::holds_alternative<ForceSineSegment>(seg)) break;
  }
  optim::VerifierOptions options;
  options.starts = 4;
  for (ResidualModelKind kind : {ResidualModelKind::kSampled, ResidualModelKind::kPaper}) {
    const ResidualTolerances tol = optim::TolerancesOverStiffness(
        model, s.controller, kind, k, y_sp, s.switching.F_tol, s.switching.eps_F);
    const optim::LoadHull hull = optim::ResidualLoadHull(model, s.controller, kind, k, y_sp);
    optim::ResidualBox box;
    box.name = fmt::format("identified load, {} model", ToString(kind));
    box.k = k;
    box.M = hull.M;
    box.b = hull.b;
    box.y0 = {-0.05, 0.05};
    box.v0 = {-0.5, 0.5};
    box.eps_F = {0.0, s.switching.eps_F};
    box.eps_y = tol.eps_y;
    box.eps_v = tol.eps_v;
    const optim::ConvergenceVerification v =
        optim::VerifyConvergenceBound(box, optim::CorrectedClosedFormBound(), options);
    report.rows.push_back(
        RowOf(v, kind == ResidualModelKind::kSampled ? "sampled (M_eff, b_eff)" : "paper (M, b)"));
  }
  optim::PeakGainBox peak;
  peak.name = "identified load, position loop";
  peak.plant = model;
  peak.gains = s.controller.position;
  peak.k = k;
  peak.y = {-0.05, 0.05};
  peak.v = {-0.5, 0.5};
  peak.e_F = {-10.0, 10.0};
  const optim::PeakGainVerification g =
      optim::VerifyPeakGains(peak, optim::ComputedPeakGainBound(), options);
  VerificationRow row;
  row.bound = "switch-back force transient <= kappa_y |y| + kappa_v |v| + kappa_F |e_F|";
  row.residual_model = "position error system (A_e)";
  row.verdict = g.verdict == optim::Verdict::kHolds       ? Verdict::kHolds
                : g.verdict == optim::Verdict::kFalsified ? Verdict::kFalsified
                                                          : Verdict::kInconclusive;
  row.margin = g.resimulated_margin;
  row.margin_unit = "N";
  row.worst_case = fmt::format(
      "k = {:.6g} N/m, t = {:.4g} s, y = {:.4g} m, v = {:.4g} m/s, "
      "e_F = {:.4g} N",
      g.worst.k, g.worst.t, g.worst.y, g.worst.v, g.worst.e_F);
  row.starts = g.starts_total;
  row.converged = g.starts_converged;
  report.rows.push_back(std::move(row));

  const VerificationReport simulated = SimulationCheck(input);
  for (const VerificationRow& r : simulated.rows) report.rows.push_back(r);
  return report;
}

Verifier DefaultVerifier() {
  return IpoptVerification;
}

// ---------------------------------------------------------------------------------------------
// The pipeline.

std::string_view ToString(CommissionStep s) {
  switch (s) {
    case CommissionStep::kIdentify:
      return "identify";
    case CommissionStep::kTune:
      return "tune";
    case CommissionStep::kVerify:
      return "verify";
    case CommissionStep::kSimulate:
      return "simulate";
    case CommissionStep::kCompare:
      return "compare";
  }
  return "?";
}

std::string_view ToString(StepState s) {
  switch (s) {
    case StepState::kNotRun:
      return "not run";
    case StepState::kDone:
      return "done";
    case StepState::kFailed:
      return "failed";
  }
  return "?";
}

std::optional<CommissionStep> CommissionRun::failed_step() const {
  for (const StepOutcome& s : steps) {
    if (s.state == StepState::kFailed) return s.step;
  }
  return std::nullopt;
}

namespace {

/// Thrown inside a step to fail it with a message.
class StepFailure : public std::runtime_error {
 public:
  using std::runtime_error::runtime_error;
};

void Identify(CommissionRun& run, StepOutcome& outcome) {
  run.shooting = ShootingOptionsFor(run.inputs.bench);
  run.identification = id::EstimateByShooting(run.inputs.log, run.shooting);
  const id::IdentificationResult& r = *run.identification;
  outcome.message =
      fmt::format("{}: {}; {}", id::ToString(r.status), r.message, r.adequacy.verdict);
  // Only an estimate that may become a bench goes on: converged, every parameter identified
  // (none at a bound), the model fits the log and its windows agree.
  if (!r.IsTrusted()) throw StepFailure(outcome.message);
  run.identified = run.inputs.bench.scenario;
  run.identified.plant = r.plant;
  run.identified.model.reset();  // the controllers now know the load
  Validate(run.identified);
}

void Tune(CommissionRun& run, StepOutcome& outcome) {
  run.tune_options = optim::DefaultTuneOptions(run.identified);
  run.tune_options.threads = run.options.threads;
  run.tune_options.solver.seed = run.options.seed;
  run.gains_before = run.identified.controller;
  run.gains_after = run.gains_before;
  if (!run.options.tune_gains) {
    run.dead_zone_search = optim::FindMinimalDeadZones(run.tune_options);
    const optim::DeadZoneSearchResult& r = *run.dead_zone_search;
    outcome.message = fmt::format("dead zones only: {}: {}", optim::ToString(r.status), r.message);
    if (r.status != optim::TuneStatus::kConverged) throw StepFailure(outcome.message);
    return;
  }
  run.tune_options.solver.max_evaluations = kCommissionTuneEvaluations;
  run.tune = optim::Tune(run.tune_options);
  const optim::TuneResult& r = *run.tune;
  outcome.message =
      fmt::format("gains and dead zones: {}: {}", optim::ToString(r.status), r.message);
  if (!r.IsUsable()) throw StepFailure(outcome.message);
  run.gains_after = r.gains_after;
}

/// The commissioned scenario: identified plant, gains in use, analytic sampled switching.
Scenario Commissioned(const CommissionRun& run) {
  Scenario s = run.identified;
  s.controller = run.gains_after;
  s.switching.policy = SwitchPolicy::kAnalytic;
  s.switching.residual_model = ResidualModelKind::kSampled;
  return s;
}

void Verify(CommissionRun& run, StepOutcome& outcome, const Verifier& verifier) {
  VerificationInput input;
  input.scenario = Commissioned(run);
  input.identification = &*run.identification;
  input.stiffness_factors = run.inputs.bench.commission.verify_stiffness_factors;
  input.threads = run.options.threads;
  run.verification = verifier(input);
  int holds = 0, falsified = 0, inconclusive = 0;
  for (const VerificationRow& r : run.verification->rows) {
    holds += r.verdict == Verdict::kHolds;
    falsified += r.verdict == Verdict::kFalsified;
    inconclusive += r.verdict == Verdict::kInconclusive;
  }
  outcome.message = fmt::format("{} bounds: {} hold, {} falsified, {} inconclusive",
                                run.verification->rows.size(), holds, falsified, inconclusive);
}

void SimulateProgram(CommissionRun& run, StepOutcome& outcome) {
  run.program_scenario = Commissioned(run);
  run.program = Simulate(run.program_scenario);
  outcome.message = run.program->message;
  if (!run.program->ok()) throw StepFailure("simulation " + run.program->message);
}

void Compare(CommissionRun& run, StepOutcome& outcome) {
  PolicyComparisonOptions options;
  std::vector<double> widths;
  const std::vector<optim::DeadZoneReport>& zones =
      run.tune ? run.tune->dead_zones : run.dead_zone_search->dead_zones;
  for (const optim::DeadZoneReport& d : zones) {
    if (d.scenario != 0) continue;
    widths.push_back(run.tune ? d.tuned_width : d.minimal_width);
  }
  if (static_cast<int>(widths.size()) == CountForcePhases(run.program_scenario.program)) {
    options.tuned_widths = widths;
  }
  run.policies = ComparePolicies(run.program_scenario, options);
  int failed = 0;
  for (const PolicyRun& p : *run.policies) failed += p.status != SimulationStatus::kCompleted;
  outcome.message =
      fmt::format("{} policies, {} runs did not complete", run.policies->size(), failed);
}

}  // namespace

CommissionRun RunCommissioning(const CommissionOptions& options, CommissionInputs inputs,
                               const Verifier& verifier, const CommissionProgress& progress) {
  CommissionRun run;
  run.options = options;
  run.inputs = std::move(inputs);
  run.identified = run.inputs.bench.scenario;
  run.program_scenario = run.identified;
  run.gains_before = run.identified.controller;
  run.gains_after = run.gains_before;
  for (int i = 0; i < kCommissionStepCount; ++i) {
    run.steps.push_back({static_cast<CommissionStep>(i), StepState::kNotRun, {}});
  }
  for (StepOutcome& outcome : run.steps) {
    const auto start = std::chrono::steady_clock::now();
    const double estimate = TypicalDuration(outcome.step, options.tune_gains);
    if (progress) progress({outcome.step, false, StepState::kNotRun, 0.0, estimate});
    try {
      switch (outcome.step) {
        case CommissionStep::kIdentify:
          Identify(run, outcome);
          break;
        case CommissionStep::kTune:
          Tune(run, outcome);
          break;
        case CommissionStep::kVerify:
          Verify(run, outcome, verifier);
          break;
        case CommissionStep::kSimulate:
          SimulateProgram(run, outcome);
          break;
        case CommissionStep::kCompare:
          Compare(run, outcome);
          break;
      }
      outcome.state = StepState::kDone;
    } catch (const StepFailure& e) {
      outcome.state = StepState::kFailed;
      outcome.message = e.what();
    } catch (const std::exception& e) {
      outcome.state = StepState::kFailed;
      outcome.message = fmt::format("{}: {}", ToString(outcome.step), e.what());
    }
    const double elapsed =
        std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
    if (progress) progress({outcome.step, true, outcome.state, elapsed, estimate});
    if (outcome.state == StepState::kFailed) break;
  }
  return run;
}

// ---------------------------------------------------------------------------------------------
// Specification.

std::vector<CriterionResult> CheckSpecification(const CommissionRun& run) {
  const CommissionSettings& limits = run.inputs.bench.commission;
  std::vector<CriterionResult> out;
  const SimulationResult* program = run.program ? &*run.program : nullptr;

  CriterionResult peak{"every switch-back peak |F - F_expected| <= F_tol",
                       kNaN,
                       run.program_scenario.switching.F_tol,
                       "N",
                       false,
                       false};
  CriterionResult position{"position tracking: max |y - y_d| over the position phases <= limit",
                           kNaN,
                           limits.position_max_error * 1e3,
                           "mm",
                           false,
                           false};
  CriterionResult force{"force tracking: RMS of F - F_d of every force phase <= limit",
                        kNaN,
                        limits.force_rms_error,
                        "N",
                        false,
                        false};
  if (program != nullptr) {
    double worst_position = 0.0, worst_force = 0.0;
    bool any_position = false, any_force = false;
    // Maxima over the plant sub-steps (metrics.h); unknown when a window was not seen to its end.
    const auto judge = [&](CriterionResult& c, Mode to) {
      const std::optional<SwitchPeaks> w = WorstSwitch(program->switches, to);
      c.evaluated = program->ok() && w && w->count > 0;
      c.value = c.evaluated ? w->force_deviation : kNaN;
      c.pass = c.evaluated && w->force_deviation <= c.limit;
    };
    judge(peak, Mode::kPosition);
    for (const PhaseMetrics& p : program->phases) {
      if (p.mode == Mode::kPosition) {
        worst_position = std::max(worst_position, p.max_error);
        any_position = true;
      } else {
        worst_force = std::max(worst_force, p.rms_error);
        any_force = true;
      }
    }
    position.evaluated = any_position;
    position.value = any_position ? worst_position * 1e3 : kNaN;
    position.pass = any_position && worst_position <= limits.position_max_error;
    force.evaluated = any_force;
    force.value = any_force ? worst_force : kNaN;
    force.pass = any_force && worst_force <= force.limit;
  }
  out.push_back(peak);
  out.push_back(position);
  out.push_back(force);

  CriterionResult bounds{
      "verification: no bound falsified (worst margin >= 0)", kNaN, 0.0, "N", false, false};
  if (run.verification && !run.verification->rows.empty()) {
    double worst = std::numeric_limits<double>::infinity();
    bool falsified = false;
    for (const VerificationRow& r : run.verification->rows) {
      falsified = falsified || r.verdict == Verdict::kFalsified;
      if (std::isfinite(r.margin)) worst = std::min(worst, r.margin);
    }
    bounds.evaluated = true;
    bounds.value = std::isfinite(worst) ? worst : kNaN;
    bounds.pass = !falsified;
  }
  out.push_back(bounds);
  return out;
}

bool Passed(const CommissionRun& run) {
  for (const StepOutcome& s : run.steps) {
    if (s.state != StepState::kDone) return false;
  }
  for (const CriterionResult& c : CheckSpecification(run)) {
    if (!c.evaluated || !c.pass) return false;
  }
  return true;
}

}  // namespace bumpless::app
