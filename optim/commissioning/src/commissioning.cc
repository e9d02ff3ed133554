#include "bumpless/commissioning/commissioning.h"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <exception>
#include <limits>
#include <stdexcept>
#include <utility>

#include <fmt/format.h>

#include "bumpless/core/hydraulics.h"
#include "bumpless/core/params.h"
#include "bumpless/core/program.h"
#include "bumpless/core/switch_floor.h"
#include "bumpless/core/validation.h"
#include "bumpless/core/thread_pool.h"

namespace bumpless::commissioning {
namespace {

namespace id = identification;

constexpr double kNaN = std::numeric_limits<double>::quiet_NaN();
constexpr double kInf = std::numeric_limits<double>::infinity();

/// Typical step durations [s] on 2 loaded cores with a 15 s log of the default program
/// (measured: 2, 0.1 / 7, 1.2, 0.4, 2.1 s), shown by a progress display.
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

/// The commissioned policy without the robust widths: identified plant, gains in use, analytic
/// sampled switching, or the re-initialised policy (a dead zone until the load rests, then the
/// re-initialised switch back) where the identified friction needs it
/// (RequireReinitialisationOverFriction): there the analytic width is infeasible (the friction
/// band does not fit eps_y) and would run to max_dead_zone.
Scenario CommissionedPolicy(const CommissionRun& run) {
  Scenario s = run.identified;
  s.controller = run.gains_after;
  s.switching.policy =
      run.reinitialise_reason.empty() ? SwitchPolicy::kAnalytic : SwitchPolicy::kReinitialised;
  s.switching.residual_model = ResidualModelKind::kSampled;
  return s;
}

/// The commissioned scenario of steps 3 to 5: CommissionedPolicy, with the widths of the
/// robustness study where it found robust ones (CommissionRobustness::used_widths).
Scenario Commissioned(const CommissionRun& run) {
  Scenario s = CommissionedPolicy(run);
  if (run.robustness && !run.robustness->used_widths.empty()) {
    s.switching.policy = SwitchPolicy::kSupplied;  // reinitialise stays as it was
    s.switching.supplied_widths = run.robustness->used_widths;
  }
  return s;
}

}  // namespace

// ---------------------------------------------------------------------------------------------
// Settings.

id::IdentifyOptions IdentifyOptionsFor(const Scenario& bench, const CommissionSettings& settings) {
  id::IdentifyOptions o;
  o.method = id::IdentifyMethod::kShooting;
  o.bench = bench.plant;
  o.free = settings.free;
  return o;
}

id::IdentifyPlan PlanStepOne(const Scenario& bench, const CommissionSettings& settings,
                             std::string_view prefix) {
  id::IdentifyOptionNames names;
  names.free = fmt::format("{}.free", prefix);
  return id::PlanIdentification(IdentifyOptionsFor(bench, settings), names);
}

void Validate(const CommissionSettings& settings, const Scenario& bench, std::string_view prefix) {
  const auto positive = [&](std::string_view name, double x, std::string_view unit) {
    if (!(x > 0.0)) {
      throw FieldError(fmt::format("{}.{}", prefix, name),
                       fmt::format("must be > 0{}{}", unit.empty() ? "" : " ", unit),
                       fmt::format("{}", x));
    }
  };
  positive("position_max_error", settings.position_max_error, "m");
  positive("force_rms_error", settings.force_rms_error, "N");
  if (settings.robust_target != 0.0 &&
      !(settings.robust_target > 0.0 && settings.robust_target < 1.0)) {
    throw FieldError(fmt::format("{}.robust_target", prefix), "must be in ]0, 1[ (0: no study)",
                     fmt::format("{}", settings.robust_target));
  }
  if (settings.robust_samples < 1) {
    throw FieldError(fmt::format("{}.robust_samples", prefix), "must be >= 1",
                     fmt::format("{}", settings.robust_samples));
  }
  if (!(settings.robust_confidence > 0.0 && settings.robust_confidence < 1.0)) {
    throw FieldError(fmt::format("{}.robust_confidence", prefix), "must be in ]0, 1[",
                     fmt::format("{}", settings.robust_confidence));
  }
  if (settings.verify_stiffness_factors.empty()) {
    throw FieldError(fmt::format("{}.verify_stiffness_factors", prefix), "empty");
  }
  for (std::size_t i = 0; i < settings.verify_stiffness_factors.size(); ++i) {
    positive(fmt::format("verify_stiffness_factors[{}]", i), settings.verify_stiffness_factors[i],
             "");
  }
  // An empty list would be the method's default in the request (identify.h): here it is an
  // error, the settings' default being that list already.
  if (settings.free.empty()) {
    throw FieldError(fmt::format("{}.free", prefix), "no free parameter");
  }
  const id::ShootingOptions shooting = PlanStepOne(bench, settings, prefix).shooting;
  try {
    id::Validate(shooting, "shooting");
  } catch (const FieldError& e) {
    // The shooting options' free list is the settings' (shooting.free[2] is <prefix>.free[2]);
    // the rest of them is the bench's plant (shooting.initial.F_C is plant.F_C) or defaults.
    const std::string_view path = e.path();
    if (path.starts_with("shooting.free")) {
      throw FieldError(
          fmt::format("{}{}", prefix, path.substr(std::string_view("shooting").size())),
          e.expected(), e.got());
    }
    if (path.starts_with("shooting.initial")) {
      throw FieldError(
          fmt::format("plant{}", path.substr(std::string_view("shooting.initial").size())),
          e.expected(), e.got());
    }
    throw;
  }
}

// ---------------------------------------------------------------------------------------------
// The valve.

std::string_view ToString(ValveConstantSource s) {
  switch (s) {
    case ValveConstantSource::kBench:
      return "assumed from the bench";
    case ValveConstantSource::kIdentified:
      return "identified from the log";
    case ValveConstantSource::kIdentificationFailed:
      return "not identified (step identify failed): the bench's value";
    case ValveConstantSource::kUnused:
      return "unused by the valve model";
  }
  return "?";
}

bool CommissionValve::identified() const {
  return bandwidth.source == ValveConstantSource::kIdentified ||
         damping.source == ValveConstantSource::kIdentified;
}

std::string CommissionValve::Describe() const {
  if (model == ValveModel::kStatic) return "static (no spool dynamics)";
  const auto constant = [](std::string_view symbol, const ValveConstant& c, std::string_view unit) {
    std::string text =
        fmt::format("{} = {:.6g}{}{}", symbol, c.value, unit.empty() ? "" : " ", unit);
    if (c.source == ValveConstantSource::kIdentified && std::isfinite(c.ci_lower)) {
      return fmt::format("{} ({}, 95 % CI [{:.6g}, {:.6g}]{}{})", text, ToString(c.source),
                         c.ci_lower, c.ci_upper, unit.empty() ? "" : " ", unit);
    }
    return fmt::format("{} ({})", text, ToString(c.source));
  };
  std::string out = fmt::format("{}: {}", ToString(model), constant("f_v", bandwidth, "Hz"));
  if (model == ValveModel::kSecondOrder) out += ", " + constant("zeta_v", damping, "");
  return out;
}

CommissionValve ValveOf(const PlantParams& plant, const std::vector<std::string>& free,
                        const id::IdentificationResult* identification) {
  CommissionValve v;
  v.model = plant.valve;
  v.bandwidth.value = plant.valve_bandwidth;
  v.damping.value = plant.valve_damping;
  const bool trusted = identification != nullptr && identification->trusted();
  const auto fill = [&](ValveConstant& c, std::string_view name, bool used) {
    if (!used) {
      c.source = ValveConstantSource::kUnused;
      return;
    }
    if (!Contains(free, name)) {
      c.source = ValveConstantSource::kBench;
      return;
    }
    if (!trusted) {
      c.source = ValveConstantSource::kIdentificationFailed;
      return;
    }
    const id::ParameterEstimate& p = identification->Parameter(name);
    c.source = ValveConstantSource::kIdentified;
    c.value = p.value;
    const bool robust = p.identifiable && p.has_robust() && p.windows_agree;
    // No interval that the log's windows contradict (estimation.h): NaN, none printed.
    if (!robust && !p.ci_contradicted.empty()) return;
    c.ci_lower = robust ? p.robust_ci_lower : p.ci_lower;
    c.ci_upper = robust ? p.robust_ci_upper : p.ci_upper;
  };
  fill(v.bandwidth, "valve_bandwidth", plant.valve != ValveModel::kStatic);
  fill(v.damping, "valve_damping", plant.valve == ValveModel::kSecondOrder);
  return v;
}

// ---------------------------------------------------------------------------------------------
// Robustness (issue 18).

std::optional<optim::ParameterGaussian> IdentifiedGaussian(const id::IdentificationResult& r,
                                                           const id::IdentifyPlan& plan) {
  // The bench file's [uncertainty] (identify.h): a tied F_S = F_C moves with F_C.
  const id::ParameterUncertainty u = id::BenchUncertainty(r, plan.tied);
  const auto n = static_cast<Eigen::Index>(u.names.size());
  if (n == 0 || u.correlation.rows() != n || u.correlation.cols() != n) return std::nullopt;
  optim::ParameterGaussian g;
  g.names = u.names;
  const Eigen::VectorXd d = Eigen::Map<const Eigen::VectorXd>(u.std_error.data(), n);
  g.covariance = d.asDiagonal() * u.correlation * d.asDiagonal();
  g.mean.resize(n);
  PlantParams plant = r.plant;
  for (std::size_t j = 0; j < g.names.size(); ++j) {
    ForEachField(plant, [&](std::string_view name, double& v, std::string_view) {
      if (name == g.names[j]) g.mean[static_cast<Eigen::Index>(j)] = v;
    });
  }
  return g;
}

CommissionRobustness StudyCommissionRobustness(const CommissionRun& run) {
  CommissionRobustness out;
  const CommissionSettings& settings = run.options.settings;
  out.target = settings.robust_target;
  if (!run.identification) {
    out.message = "not run: no identification";
    return out;
  }
  std::optional<optim::ParameterGaussian> g = IdentifiedGaussian(*run.identification, run.plan);
  if (!g) {
    out.message = "not run: the identification gave no covariance of its estimates";
    return out;
  }
  optim::RobustnessOptions o;
  o.scenario = CommissionedPolicy(run);
  o.scenario.model = o.scenario.plant;  // the controllers keep the identified load
  o.gaussian = std::move(g);
  o.samples = settings.robust_samples;
  o.seed = run.options.seed;
  o.threads = run.options.threads;
  o.confidence = settings.robust_confidence;
  o.interval = optim::IntervalMethod::kWilson;
  o.stop = run.options.stop;
  out.policy = o.scenario.switching.policy;
  out.reinitialise = o.scenario.switching.reinitialise;
  const int phases = CountForcePhases(o.scenario.program);
  const auto cancel = [&out] {
    out.cancelled = true;
    out.used_widths.clear();
    out.message = "cancelled: a stop was requested";
    return out;
  };
  // The widths the commissioned policy decides on the identified load (one nominal run).
  const SimulationResult nominal = Simulate(o.scenario, o.stop);
  if (nominal.status == SimulationStatus::kCancelled) return cancel();
  out.nominal_widths.assign(static_cast<std::size_t>(phases), kNaN);
  for (const DeadZoneDecision& d : nominal.dead_zones) {
    if (d.phase >= 0 && d.phase < phases && d.feasible) {
      out.nominal_widths[static_cast<std::size_t>(d.phase)] = d.width;
    }
  }
  out.study = optim::StudyRobustness(o);
  if (out.study->cancelled) return cancel();
  optim::RobustDeadZoneOptions search;
  search.target = settings.robust_target;
  search.fallback = out.nominal_widths;
  out.widths = optim::RobustDeadZone(o, search);
  if (o.stop.stop_requested()) return cancel();
  const optim::NominalWidths nominal_zones =
      optim::NominalWidthsOf(run.tune               ? run.tune->dead_zones
                             : run.dead_zone_search ? run.dead_zone_search->dead_zones
                                                    : std::vector<optim::DeadZoneReport>{},
                             phases);
  out.analytic_widths = nominal_zones.analytic;
  out.minimal_widths = nominal_zones.minimal;
  // The widths used (see the header): robust where found, else the nominal one.
  const std::string_view policy_name =
      out.policy == SwitchPolicy::kReinitialised ? "re-initialised" : "analytic";
  int found = 0;
  bool complete = true;
  std::vector<double> used;
  for (const optim::RobustWidth& w : out.widths) {
    const double nominal_width = out.nominal_widths[static_cast<std::size_t>(w.phase)];
    found += w.found;
    if (w.found) {
      used.push_back(w.width);
      out.choices.push_back(fmt::format(
          "phase {}: robust width {:.4g} s used ({} of {} rigs bump, interval up to {:.3g} % <= "
          "target {:.3g} %; the {} policy's width on the identified load is {:.4g} s)",
          w.phase, w.width, w.exceedances, o.samples, 100.0 * w.interval.hi, 100.0 * out.target,
          policy_name, nominal_width));
    } else {
      used.push_back(nominal_width);
      complete = complete && std::isfinite(nominal_width);
      out.choices.push_back(fmt::format(
          "phase {}: no robust width ({}); the {} policy's width on the identified load, {:.4g} "
          "s, kept: P(bump) there is not shown to be <= the target",
          w.phase, w.message, policy_name, nominal_width));
    }
  }
  if (found > 0 && complete) out.used_widths = std::move(used);
  double worst = 0.0;
  for (const optim::SwitchRobustness& sw : out.study->switches) {
    if (sw.id.to == Mode::kPosition) worst = std::max(worst, sw.probability);
  }
  out.message = fmt::format(
      "{} rigs (seed {}): P(switch-back bump) up to {:.3g} % under the {} policy; robust width "
      "found for {} of {} force phases (target {:.3g} %); {}",
      o.samples, o.seed, 100.0 * worst, policy_name, found, out.widths.size(), 100.0 * out.target,
      !out.used_widths.empty()
          ? fmt::format("steps 3-5 use the widths [{:.4g}] s", fmt::join(out.used_widths, ", "))
      : found > 0 ? "a phase without a robust width has no nominal width: the " +
                        std::string(policy_name) + " policy is kept"
                  : "the " + std::string(policy_name) + " policy is kept");
  return out;
}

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

bool CommissionRun::ok() const {
  return message() == "specification met";
}

std::string CommissionRun::message() const {
  for (const StepOutcome& s : steps) {
    if (s.state == StepState::kFailed) {
      return fmt::format("step \"{}\" failed: {}", ToString(s.step), s.message);
    }
  }
  for (const StepOutcome& s : steps) {
    if (s.state != StepState::kDone) return fmt::format("step \"{}\" not run", ToString(s.step));
  }
  if (steps.empty()) return "no step run";
  // Every criterion not met, each with its cause; a cause already stated is not repeated.
  std::string out;
  std::vector<std::string> stated;
  for (const CriterionResult& c : CheckSpecification(*this)) {
    if (c.evaluated && c.pass) continue;
    out += out.empty() ? "specification not met: " : "; also: ";
    out += c.evaluated ? fmt::format("{} ({:.6g} {}, limit {:.6g} {})", c.criterion, c.value,
                                     c.unit, c.limit, c.unit)
                       : "not evaluated: " + c.criterion;
    if (c.cause.empty()) continue;
    if (Contains(stated, c.cause)) {
      out += ": the same cause";
    } else {
      out += ": " + c.cause;
      stated.push_back(c.cause);
    }
  }
  return out.empty() ? "specification met" : out;
}

namespace {

/// Thrown inside a step to fail it with a message.
class StepFailure : public std::runtime_error {
 public:
  using std::runtime_error::runtime_error;
};

/// The re-initialised switch back where the identified friction needs it (see the header): a
/// load at rest in its friction band sits up to F_S / k from y_sp, and a plain switch to the
/// hold at y_sp pulls it there against up to F_S. So when the static friction can exceed F_tol
/// (the upper end of its 95 % interval, robust where computed; F_S tied to F_C takes F_C's),
/// the commissioned bench re-initialises the position loop at every switch back.
void RequireReinitialisationOverFriction(CommissionRun& run) {
  Scenario& s = run.identified;
  if (s.switching.reinitialise) return;  // the bench asked for it already
  double upper = s.plant.F_S;
  for (const id::ParameterEstimate& p : run.identification->parameters) {
    const bool static_level = p.name == "F_S" || (p.name == "F_C" && run.plan.tied);
    if (p.free && static_level) {
      upper = std::max(upper, p.has_robust() ? p.robust_ci_upper : p.ci_upper);
    }
  }
  if (upper <= s.switching.F_tol) return;
  s.switching.reinitialise = true;
  run.reinitialise_reason = fmt::format(
      "re-initialised switch back: the static friction can reach {:.4g} N (F_S {:.4g} N, upper "
      "end of its 95 % interval), above F_tol = {:.4g} N",
      upper, s.plant.F_S, s.switching.F_tol);
}

/// The bench's force law, as it set it (see the header): the sampled-data law is the default,
/// so a bench with a static valve and the continuous-time law asked for it ([controller]
/// sampled_force_law = false, or preset = "paper"). It is kept; the run says what it costs.
void NoteContinuousForceLaw(CommissionRun& run) {
  const ControllerOptions& c = run.identified.controller;
  if (c.force.sampled_force_law || run.identified.plant.valve != ValveModel::kStatic) return;
  run.force_law_reason =
      "continuous-time force law, as the bench sets it (controller.force.sampled_force_law = "
      "false, kept): it leaves e_F ~ -2.5 N per m/s^2 of load acceleration in the force phases, "
      "which the position-to-force criterion judges; the sampled-data law (true, the default) "
      "leaves only the hold ripple";
}

void Identify(CommissionRun& run, const id::Log& log, StepOutcome& outcome) {
  id::Identification done = id::RunIdentification(log, run.plan);
  // Only an estimate that may become a bench goes on (identify.h WritesBench, not forced):
  // converged, every parameter identified (none at a bound), the model fits the log and its
  // windows agree.
  const bool trusted = done.WritesBench(false);
  run.identification = std::move(done.result);
  const id::IdentificationResult& r = *run.identification;
  outcome.message =
      fmt::format("{}: {}; {}", id::ToString(r.status), r.message, r.adequacy.verdict);
  if (!trusted) throw StepFailure(outcome.message);
  run.identified = run.options.bench;
  run.identified.plant = r.plant;
  run.identified.model.reset();  // the controllers now know the load
  RequireReinitialisationOverFriction(run);
  if (!run.reinitialise_reason.empty()) outcome.message += "; " + run.reinitialise_reason;
  NoteContinuousForceLaw(run);
  if (!run.force_law_reason.empty()) outcome.message += "; " + run.force_law_reason;
  run.valve = ValveOf(run.identified.plant, run.plan.free, &r);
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
  if (run.options.stop.stop_possible()) {
    run.tune_options.progress = [stop = run.options.stop](const optim::TuneProgress&) {
      return !stop.stop_requested();
    };
  }
  run.tune = optim::Tune(run.tune_options);
  const optim::TuneResult& r = *run.tune;
  outcome.message =
      fmt::format("gains and dead zones: {}: {}", optim::ToString(r.status), r.message);
  if (!r.ok()) throw StepFailure(outcome.message);
  run.gains_after = r.gains_after;
}

/// The robustness study at the end of step 2, where asked for: its widths are the commissioned
/// ones of steps 3 to 5 where it found robust ones (CommissionRobustness).
void StudyRobustnessAfterTune(CommissionRun& run, StepOutcome& outcome) {
  if (!(run.options.settings.robust_target > 0.0)) return;
  run.robustness = StudyCommissionRobustness(run);
  if (run.robustness->cancelled) throw StepFailure("tune: robustness study cancelled");
  outcome.message += "; robustness: " + run.robustness->message;
}

void Verify(CommissionRun& run, StepOutcome& outcome, const Verifier& verifier) {
  VerificationInput input;
  input.scenario = Commissioned(run);
  input.identification = &*run.identification;
  input.stiffness_factors = run.options.settings.verify_stiffness_factors;
  input.threads = run.options.threads;
  input.stop = run.options.stop;
  run.verification = verifier(input);
  if (run.verification->cancelled) throw StepFailure("verify: cancelled");
  int holds = 0, falsified = 0, inconclusive = 0;
  for (const VerificationRow& r : run.verification->rows) {
    holds += r.verdict == Verdict::kHolds;
    falsified += r.verdict == Verdict::kFalsified;
    inconclusive += r.verdict == Verdict::kInconclusive;
  }
  outcome.message = fmt::format("{} bounds: {} hold, {} falsified, {} inconclusive",
                                run.verification->rows.size(), holds, falsified, inconclusive);
  run.model_margins = CommissionModelMargins(input.scenario, *run.identification);
  for (const CommissionMargin& m : run.model_margins) {
    outcome.message += fmt::format("; margin {}{}", m.margin.message,
                                   m.covered ? "" : ", does not cover the identified interval");
  }
  // The same at every stiffness the simulation check runs (StiffnessCases): the margin moves
  // with the load's stiffness. Those that do not cover their interval are named.
  run.verified_margins =
      StiffnessCaseMargins(input.scenario, *run.identification, input.stiffness_factors);
  std::string uncovered;
  for (const StiffnessMargins& at : run.verified_margins) {
    for (const CommissionMargin& m : at.margins) {
      if (m.covered) continue;
      uncovered += fmt::format(
          "; at k = {:.6g} N/m (k_hat x {:g}) margin {}, does not cover the "
          "identified interval",
          at.stiffness, at.factor, m.margin.message);
    }
  }
  if (!run.verified_margins.empty() && !run.verified_margins.front().margins.empty()) {
    outcome.message += uncovered.empty()
                           ? fmt::format("; the margins at k_hat x {} cover every interval",
                                         fmt::join(input.stiffness_factors, ", "))
                           : uncovered;
  }
}

void SimulateProgram(CommissionRun& run, StepOutcome& outcome) {
  run.program_scenario = Commissioned(run);
  run.program = Simulate(run.program_scenario, run.options.stop);
  outcome.message = run.program->message;
  if (!run.program->ok()) throw StepFailure("simulation " + run.program->message);
  if (run.robustness && !run.robustness->used_widths.empty()) {
    outcome.message += fmt::format("; dead zones [{:.4g}] s from the robustness study",
                                   fmt::join(run.robustness->used_widths, ", "));
  }
}

void Compare(CommissionRun& run, StepOutcome& outcome) {
  PolicyComparisonOptions options;
  // The widths `bumpless tune --out-bench` would write (optim::SuppliedWidths); no "tuned" row
  // when a force phase has no measured dead zone.
  options.tuned_widths = optim::SuppliedWidths(
      run.tune ? run.tune->dead_zones : run.dead_zone_search->dead_zones,
      CountForcePhases(run.program_scenario.program),
      run.tune ? optim::ReportedWidth::kTuned : optim::ReportedWidth::kMinimal);
  if (run.robustness && !run.robustness->used_widths.empty()) {
    options.robust_widths = run.robustness->used_widths;  // the commissioned widths, a row
  }
  options.threads = run.options.threads;  // the runs in parallel (results do not depend on it)
  options.stop = run.options.stop;
  // The report's switch zooms (issue 14): from the same runs, 50 ms before each switch to the
  // end of its metrics window (the traces only: the runs stream their rows).
  SwitchTraceOptions traces;
  traces.after = run.program_scenario.switching.metrics_window;
  options.traces = traces;
  run.policies = ComparePolicies(run.program_scenario, options);
  if (run.options.stop.stop_requested()) throw StepFailure("compare: cancelled");
  int failed = 0;
  for (const PolicyRun& p : *run.policies) failed += p.status != SimulationStatus::kCompleted;
  outcome.message =
      fmt::format("{} policies, {} runs did not complete", run.policies->size(), failed);
}

}  // namespace

CommissionRun RunCommissioning(const CommissioningOptions& options, const id::Log& log,
                               const Verifier& verifier, const CommissionProgress& progress) {
  Validate(options.bench);
  Validate(options.settings, options.bench, "settings");
  if (options.threads < 1 || options.threads > MaxThreads()) {
    throw std::invalid_argument(
        fmt::format("threads: must be in [1, {}] (at most {} per core) (got {})", MaxThreads(),
                    kMaxThreadsPerCore, options.threads));
  }
  CommissionRun run;
  run.options = options;
  run.plan = PlanStepOne(options.bench, options.settings);
  run.plan.shooting.stop = options.stop;
  run.identified = options.bench;
  // Until step 1 succeeds, the bench's valve (its free constants marked not identified).
  run.valve = ValveOf(options.bench.plant, options.settings.free, nullptr);
  run.program_scenario = run.identified;
  run.gains_before = run.identified.controller;
  run.gains_after = run.gains_before;
  for (int i = 0; i < kCommissionStepCount; ++i) {
    run.steps.push_back({static_cast<CommissionStep>(i), StepState::kNotRun, {}});
  }
  for (StepOutcome& outcome : run.steps) {
    if (options.stop.stop_requested()) {
      outcome.state = StepState::kFailed;
      outcome.message = fmt::format("{}: cancelled", ToString(outcome.step));
      break;
    }
    const auto start = std::chrono::steady_clock::now();
    const double estimate = TypicalDuration(outcome.step, options.tune_gains);
    if (progress) progress({outcome.step, false, StepState::kNotRun, 0.0, estimate});
    try {
      switch (outcome.step) {
        case CommissionStep::kIdentify:
          Identify(run, log, outcome);
          break;
        case CommissionStep::kTune:
          Tune(run, outcome);
          StudyRobustnessAfterTune(run, outcome);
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

std::vector<CommissionMargin> CommissionModelMargins(
    const Scenario& s, const id::IdentificationResult& identification) {
  std::vector<CommissionMargin> out;
  const std::vector<ForceCycle> cycles = ProgramForceCycles(s.program);
  if (cycles.empty()) return out;
  for (const id::ParameterEstimate& p : identification.parameters) {
    if (!p.free || (p.name != "b" && p.name != "k" && p.name != "M")) continue;
    if (!(p.value > 0.0)) continue;
    ModelMarginOptions o;
    o.cycles = cycles;
    o.parameter = p.name;
    const double lower = p.has_robust() ? p.robust_ci_lower : p.ci_lower;
    const double upper = p.has_robust() ? p.robust_ci_upper : p.ci_upper;
    out.push_back(JudgeMargin(ForceLoopModelMargin(s.plant, s.controller, o), p.value,
                              lower / p.value, upper / p.value));
  }
  return out;
}

std::vector<StiffnessMargins> StiffnessCaseMargins(const Scenario& s,
                                                   const id::IdentificationResult& identification,
                                                   const std::vector<double>& stiffness_factors) {
  const std::vector<Scenario> cases = StiffnessCases(s, stiffness_factors);
  std::vector<StiffnessMargins> out;
  for (std::size_t i = 0; i < cases.size(); ++i) {
    out.push_back(
        {stiffness_factors[i], cases[i].plant.k, CommissionModelMargins(cases[i], identification)});
  }
  return out;
}

// ---------------------------------------------------------------------------------------------
// Specification.

namespace {

/// CriterionResult::cause of the switching and force criteria on a program without a force
/// phase: nothing to judge, whatever the rig does.
std::string NoForcePhaseCause() {
  return "the simulated program has no force phase (no force_sine segment in the bench file's "
         "[program], the program step 4 simulates), so there is no switch and no force phase to "
         "judge: give the bench file the rig's test program (position moves, holds and force "
         "phases); an identification excitation (position moves only) does not commission the "
         "switching";
}

/// The look-back of PositionTrackingCause: the reference's motion within this time before the
/// worst error [s] (the position loop's error poles, c1 = c2 = 50 1/s by default, settle
/// within about 0.1 s).
constexpr double kTrackingLookBack = 0.1;

/// CriterionResult::cause of a position tracking error over its limit: where it peaks and what
/// the reference did just before (from the program's logged rows, decimated or not: the
/// criterion's maximum is over every plant sub-step, at least the rows' worst), the law's
/// gains and period and the sensor noise fed back; the plant simulated is the identified one
/// and the controllers' model equals it (step 4), so the error is the loop's, not the
/// identification's.
std::string PositionTrackingCause(const Scenario& s, const SimulationResult& program,
                                  const CommissionSettings& limits) {
  const TimeSeries& series = program.series;
  const int it = series.IndexOf("t"), iy = series.IndexOf("y"), iyd = series.IndexOf("y_d");
  const int iv = series.IndexOf("v_d"), ia = series.IndexOf("a_d"), im = series.IndexOf("mode");
  // The criterion's value is the maximum over every plant sub-step (core/metrics.h); the
  // instant named is the logged rows' worst (the rows are every decimation-th control instant),
  // whose error the sub-step maximum is at least.
  std::string where = "(the maximum over every plant sub-step) is in the position phases";
  if (series.rows() > 0 && it >= 0 && iy >= 0 && iyd >= 0 && iv >= 0 && ia >= 0 && im >= 0) {
    const std::vector<double>& t = series.column(static_cast<std::size_t>(it));
    const std::vector<double>& y = series.column(static_cast<std::size_t>(iy));
    const std::vector<double>& y_d = series.column(static_cast<std::size_t>(iyd));
    const std::vector<double>& v_d = series.column(static_cast<std::size_t>(iv));
    const std::vector<double>& a_d = series.column(static_cast<std::size_t>(ia));
    const std::vector<double>& mode = series.column(static_cast<std::size_t>(im));
    std::size_t worst = series.rows();
    double largest = -1.0;
    for (std::size_t i = 0; i < series.rows(); ++i) {
      if (mode[i] != static_cast<double>(Mode::kPosition)) continue;
      const double e = std::abs(y[i] - y_d[i]);
      if (e > largest) {
        largest = e;
        worst = i;
      }
    }
    if (worst < series.rows()) {
      double a_max = 0.0, v_max = 0.0;  // [m/s^2], [m/s]
      for (std::size_t i = worst + 1; i-- > 0 && t[i] >= t[worst] - kTrackingLookBack;) {
        a_max = std::max(a_max, std::abs(a_d[i]));
        v_max = std::max(v_max, std::abs(v_d[i]));
      }
      const int decimation = s.simulation.decimation;
      const std::string rows = decimation == 1
                                   ? std::string("every control instant")
                                   : fmt::format("one every {} control instants", decimation);
      where = fmt::format(
          "of the logged rows ({}; the criterion's maximum, over every plant sub-step, is at "
          "least this) is {:.4g} mm at t = {:.4g} s (y_d = {:.4g} mm), after the reference "
          "accelerated at up to |a_d| = {:.3g} m/s^2 and moved at up to |v_d| = {:.3g} m/s "
          "within the {:.3g} s before",
          rows, 1e3 * largest, t[worst], 1e3 * y_d[worst], a_max, v_max, kTrackingLookBack);
    }
  }
  const PositionGains& g = s.controller.position;
  const SensorNoise& n = s.simulation.noise;
  std::vector<std::string> sigmas;  // the noise the controllers see, where there is some
  if (n.sigma_y > 0.0) sigmas.push_back(fmt::format("sigma_y = {:.3g} um", 1e6 * n.sigma_y));
  if (n.sigma_p > 0.0) sigmas.push_back(fmt::format("sigma_p = {:.3g} bar", 1e-5 * n.sigma_p));
  if (n.sigma_v > 0.0) sigmas.push_back(fmt::format("sigma_v = {:.3g} mm/s", 1e3 * n.sigma_v));
  const std::string noise =
      n.feed_back && !sigmas.empty()
          ? fmt::format(", the bench's sensor noise fed back: {}", fmt::join(sigmas, ", "))
          : "";
  return fmt::format(
      "the largest error {}; the simulated plant is the identified one and the controllers' "
      "model equals it, so this is the position loop's own lag behind the program's moves "
      "(position law c1 = {:.4g}, c2 = {:.4g}, c3 = {:.4g} 1/s sampled at Ts = {:.4g} ms{}), not "
      "an identification error. To meet the limit: give the program slower moves (a longer "
      "duration: the lag grows with the reference's acceleration), raise c1, c2, c3 or shorten "
      "Ts ([controller]), or, if {:.4g} mm is not the rig's requirement, set [commission] "
      "position_max_error to it",
      where, g.c1, g.c2, g.c3, 1e3 * s.controller.Ts, noise, 1e3 * limits.position_max_error);
}

}  // namespace

CommissionMargin JudgeMargin(const ModelMargin& margin, double estimate, double interval_lower,
                             double interval_upper) {
  CommissionMargin m;
  m.margin = margin;
  m.estimate = estimate;
  m.interval_lower = interval_lower;
  m.interval_upper = interval_upper;
  m.covered = MarginCovers(margin, interval_lower, interval_upper);
  if (!margin.nominal_passes || !(interval_lower > 0.0)) {
    m.used = kInf;
    return m;
  }
  const double up =
      margin.upper > 1.0 ? std::log(std::max(interval_upper, 1.0)) / std::log(margin.upper) : kInf;
  const double down =
      margin.lower < 1.0 ? std::log(std::min(interval_lower, 1.0)) / std::log(margin.lower) : kInf;
  m.used = std::max(up, down);
  return m;
}

std::vector<CriterionResult> CheckSpecification(const CommissionRun& run) {
  const CommissionSettings& limits = run.options.settings;
  std::vector<CriterionResult> out;
  const SimulationResult* program = run.program ? &*run.program : nullptr;

  CriterionResult peak{"every switch-back peak |F - F_expected| <= F_tol",
                       kNaN,
                       run.program_scenario.switching.F_tol,
                       "N",
                       false,
                       false,
                       {}};
  CriterionResult to_force{
      fmt::format("every position-to-force peak |F - F_expected| <= F_tol above its hold-ripple "
                  "floor {} (value: the largest peak - floor)",
                  kHoldRippleFloorFormula),
      kNaN,
      run.program_scenario.switching.F_tol,
      "N",
      false,
      false,
      {}};
  CriterionResult position{"position tracking: max |y - y_d| over the position phases <= limit",
                           kNaN,
                           limits.position_max_error * 1e3,
                           "mm",
                           false,
                           false,
                           {}};
  CriterionResult force{"force tracking: RMS of F - F_d of every force phase <= limit",
                        kNaN,
                        limits.force_rms_error,
                        "N",
                        false,
                        false,
                        {}};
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
    // Position-to-force: what each switch adds to its floor (core/switch_floor.h); unknown
    // when a window was not seen to its end.
    if (const std::optional<ToForceExcess> x = WorstToForceExcess(*program); x && x->count > 0) {
      to_force.evaluated = true;
      to_force.value = x->excess;
      to_force.pass = x->excess <= to_force.limit;
    }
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
  if (program != nullptr && program->ok() && CountForcePhases(run.program_scenario.program) == 0) {
    for (CriterionResult* c : {&peak, &to_force, &force}) c->cause = NoForcePhaseCause();
  }
  if (position.evaluated && !position.pass) {
    position.cause = PositionTrackingCause(run.program_scenario, *program, limits);
  }
  out.push_back(peak);
  out.push_back(to_force);
  out.push_back(position);
  out.push_back(force);

  // The count of falsified bounds: the rows' margins have their own units (m for T_res, m/s,
  // N for the peak gains), so their minimum is no quantity; each row's margin is in the
  // verification table.
  CriterionResult bounds{"verification: no bound falsified (falsified bounds = 0)",
                         kNaN,
                         0.0,
                         "bounds",
                         false,
                         false,
                         {}};
  if (run.verification && !run.verification->rows.empty()) {
    int falsified = 0;
    for (const VerificationRow& r : run.verification->rows) {
      falsified += r.verdict == Verdict::kFalsified;
    }
    bounds.evaluated = true;
    bounds.value = falsified;
    bounds.pass = falsified == 0;
  }
  out.push_back(bounds);

  // The force loop's model-error margins (step 3): the largest share of a margin an identified
  // interval uses, <= 1.
  CriterionResult margin{
      "force loop's model-error margin covers the 95 % interval of every free b, k, M (value: "
      "the largest share of a margin used, log ratio)",
      kNaN,
      1.0,
      "1",
      false,
      false,
      {}};
  // The same at every verified stiffness (k_hat x verify_stiffness_factors).
  CriterionResult verified{
      "force loop's model-error margin at every verified stiffness k_hat x "
      "verify_stiffness_factors covers the 95 % interval of every free b, k, M (value: the "
      "largest share of a margin used, log ratio)",
      kNaN,
      1.0,
      "1",
      false,
      false,
      {}};
  const auto judge_margins = [](CriterionResult& c, const std::vector<CommissionMargin>& ms) {
    for (const CommissionMargin& m : ms) {
      c.value = std::max(c.value, m.used);
      c.pass = c.pass && m.covered;
    }
  };
  if (run.verification) {
    margin.evaluated = verified.evaluated = true;
    margin.value = verified.value = 0.0;
    margin.pass = verified.pass = true;
    judge_margins(margin, run.model_margins);
    for (const StiffnessMargins& at : run.verified_margins) judge_margins(verified, at.margins);
  }
  out.push_back(margin);
  out.push_back(verified);
  return out;
}

}  // namespace bumpless::commissioning
