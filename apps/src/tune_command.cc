// `bumpless tune [FILE] [--grid FILE] [--stiffness K1,K2,...] [--dead-zone-only] [--seed N]
//                [--evaluations N] [--margin-safety S] [--threads N] [--json PATH]
//                [--out-bench PATH]`
//
// Offline tuning (issue 5): the minimal dead-zone widths for the current gains, or a joint
// search of c1, c2, c3, K_f with the minimal widths at every candidate (optim/tuner.h), over a
// grid of loads. The grid file: see grid.h. The model's check against the force loop's margin
// (model_margin.h, issue 14) is made before the search and again with the tuned gains, on the
// scenario and on every grid scenario, and the tuned ones decide whether the tuning is
// trustworthy (optim::CheckTunedModelMargin, kTuneFooter); where the plant differs from the model, the joint search also
// takes the margin as a constraint (optim/tuner.h, `margin`).
#include <unistd.h>

#include <charconv>
#include <chrono>
#include <cmath>
#include <fstream>
#include <memory>
#include <optional>
#include <sstream>
#include <stdexcept>
#include <string>
#include <vector>

#include <CLI/CLI.hpp>
#include <fmt/format.h>
#include <nlohmann/json.hpp>
#include <toml++/toml.h>

#include "bumpless/app/result_json.h"
#include "bumpless/app/atomic_file.h"
#include "bumpless/app/command.h"
#include "bumpless/app/robustness_command.h"
#include "bumpless/app/run_summary.h"
#include "bumpless/core/model_margin.h"
#include "bumpless/core/switch_floor.h"
#include "bumpless/core/validation.h"
#include "bumpless/io/config.h"
#include "bumpless/io/grid.h"
#include "bumpless/core/units.h"
#include "bumpless/optim/robustness.h"
#include "bumpless/optim/tuner.h"

namespace bumpless::app {
namespace {

constexpr const char* kTuneFooter = R"(
Without --dead-zone-only, NLopt (COBYLA, seeded) searches c1, c2, c3 and K_f (0.3x..3x of the
scenario's gains, log-scaled), and position_valve_lead, force_valve_lead in [0, 1] when [model]
has spool dynamics, minimising the total dead-zone time plus a weighted tracking cost,
with the minimal dead-zone widths found at every candidate, under these constraints on every
grid scenario: switch-back peak <= F_tol ([switching] F_tol), |u| <= 0.9 u_max, no physical-
domain event, sampled loops stable. With --dead-zone-only, the gains stay and only the minimal
widths are searched (1-D bracketing on the simulation), reported next to the analytic width.
The grid defaults to the scenario's own stiffness. Progress goes to stderr when it is a terminal.
With --robust-target P and the rig drawn by --vary, --normal or --bench (as `bumpless
robustness`; --samples default 200), the robust dead zone is found on the tuned gains and
printed next to the analytic and minimal widths (JSON "robust_dead_zone"), and --out-bench
writes, per force phase, the robust width where it was found and the tuned or minimal width
where it was not (the later phases' searches assume those), saying which ("used_s", "choice").
The model's check against the force loop's margin (bumpless/core/model_margin.h) depends on
the controller's gains, which the joint search changes: it is made before the search with the
scenario's gains and again after it on the tuned scenario (JSON "model_margin": {"before",
"tuned"}; with --dead-zone-only the gains stay and the two agree), and after it on every grid
scenario too (each grid stiffness is the model's there: JSON "model_margin": {"grid": [...]}).
The tuned ones decide: outside any of them the tuning is reported not trustworthy (JSON
"trustworthy": false), --out-bench is not written and the exit status is 1.
Where the plant differs from the model in b, k or M, the joint search also takes the margin as
a constraint: on the scenario and on every grid scenario, the margin at the candidate gains must
cover each plant / model ratio r pushed away from 1 by --margin-safety S (default 1: r itself;
r S above 1, r / S below), JSON "margin_constraint". When no gains the search evaluated cover a
ratio, tune says so, naming the parameter, the ratio and the best bound reached, and exits 1
without --out-bench. A matched model adds no constraint.
)";

struct TuneFlags {
  std::string file;
  std::string grid;
  std::vector<std::string> stiffness;
  bool dead_zone_only = false;
  std::uint64_t seed = 1;
  int evaluations = 0;
  double margin_safety = 1.0;  // ConstraintOptions::model_margin_safety [1]
  int threads = 0;
  std::string json;
  std::string out_bench;
  // The robust dead zone (issue 18): P(switch-back peak > F_tol) allowed, and the rigs drawn.
  std::optional<double> robust_target;
  SamplingFlags sampling;  // --samples default 200 (AddTuneCommand)
};

nlohmann::ordered_json GainsJson(const ControllerOptions& c) {
  return {{"c1_1_s", c.position.c1},
          {"c2_1_s", c.position.c2},
          {"c3_1_s", c.position.c3},
          {"K_f_1_s", c.force.K_f},
          {"position_valve_lead", c.position.valve_lead},
          {"force_valve_lead", c.force.valve_lead}};
}

nlohmann::ordered_json DeadZonesJson(const std::vector<optim::DeadZoneReport>& zones) {
  nlohmann::ordered_json out = nlohmann::ordered_json::array();
  for (const optim::DeadZoneReport& d : zones) {
    out.push_back({{"scenario", d.scenario},
                   {"phase", d.phase},
                   {"switch", d.switch_index},
                   {"analytic_s", d.analytic_feasible ? JsonNumber(d.analytic_width) : nullptr},
                   {"minimal_s", d.minimal_found ? JsonNumber(d.minimal_width) : nullptr},
                   {"tuned_s", JsonNumber(d.tuned_width)},
                   {"peak_at_minimal_N", JsonNumber(d.peak_at_minimal)},
                   {"peak_N", JsonNumber(d.peak)},
                   {"entry_peak_N", JsonNumber(d.entry_peak)},
                   {"entry_floor_N", JsonNumber(d.entry_floor)},
                   {"entry_excess_N", JsonNumber(d.entry_peak - d.entry_floor)},
                   {"entry_within_F_tol", d.entry_within}});
  }
  return out;
}

/// The model-margin constraints of the joint search (optim/tuner.h, `margin`), at the tuned
/// gains and the best over the search.
nlohmann::ordered_json MarginConstraintJson(const std::vector<optim::MarginConstraintReport>& ms,
                                            double safety, bool in_search) {
  nlohmann::ordered_json targets = nlohmann::ordered_json::array();
  for (const optim::MarginConstraintReport& m : ms) {
    targets.push_back(
        {{"scenario",
          m.scenario < 0 ? nlohmann::ordered_json("base") : nlohmann::ordered_json(m.scenario)},
         {"model_k_N_m", JsonNumber(m.stiffness)},
         {"parameter", m.parameter},
         {"plant", JsonNumber(m.plant)},
         {"model", JsonNumber(m.model)},
         {"ratio", JsonNumber(m.ratio)},
         {"required", JsonNumber(m.required)},
         {"margin_lower", m.nominal_passes ? JsonNumber(m.lower) : nlohmann::ordered_json(nullptr)},
         {"margin_upper", m.nominal_passes ? JsonNumber(m.upper) : nlohmann::ordered_json(nullptr)},
         {"covered", m.covered},
         {"message", m.message},
         {"best_bound", JsonNumber(m.best_bound)},
         {"covered_anywhere", m.covered_anywhere}});
  }
  return {{"safety", safety}, {"in_search", in_search}, {"targets", std::move(targets)}};
}

/// "margin-c   b / b_model = 1.977 on the base scenario (k_model 1000 N/m): the margin must
/// reach 1.977 (safety 1); at the tuned gains b / b_model upper bound >= 2.966 (...): covered;
/// the best upper bound over the search 2.966".
std::string FormatMarginConstraint(const optim::MarginConstraintReport& m, double safety) {
  return fmt::format(
      "margin-c   {0} / {0}_model = {1:.4g} on {2} (k_model {3:g} N/m): the margin must reach "
      "{4:.4g} (safety {5:g}); at the tuned gains {6}: {7}; the best {8} bound over the search "
      "{9:.4g}\n",
      m.parameter, m.ratio,
      m.scenario < 0 ? std::string("the base scenario")
                     : fmt::format("grid scenario {}", m.scenario),
      m.stiffness, m.required, safety, m.message, m.covered ? "covered" : "NOT covered",
      m.ratio > 1.0 ? "upper" : "lower", m.best_bound);
}

/// The rigs of --robust-target, checked before the tuning runs (exit 2 naming the flag).
std::optional<optim::RobustnessOptions> RobustOptionsOf(
    const TuneFlags& flags, const Scenario& scenario, std::vector<std::filesystem::path>& inputs) {
  const SamplingFlags& f = flags.sampling;
  const bool sampled = !f.vary.empty() || !f.normal.empty() || !f.bench.empty();
  if (!flags.robust_target) {
    if (sampled) {
      throw std::invalid_argument(
          "--vary, --normal, --bench: sample the rig of --robust-target; give --robust-target P");
    }
    return std::nullopt;
  }
  if (!sampled) {
    throw std::invalid_argument(
        "--robust-target: give at least one sampled parameter (--vary, --normal or --bench)");
  }
  std::optional<SamplingBench> bench;
  if (!f.bench.empty()) {
    bench = ReadSamplingBench(f.bench, scenario.switching);
    inputs.insert(inputs.end(), bench->inputs.begin(), bench->inputs.end());
  }
  optim::RobustnessOptions o = SamplingOptionsOf(f, scenario, bench);
  o.seed = flags.seed;
  o.threads = flags.threads;
  try {
    optim::Validate(o);
    optim::RobustDeadZoneOptions search;
    search.target = *flags.robust_target;
    optim::Validate(search);
  } catch (const FieldError& e) {
    RethrowSamplingError(e, f);
    if (e.path() == "robust_dead_zone.target" || e.path() == "robustness.threads") {
      throw std::invalid_argument(
          fmt::format("{}: {}", e.path() == "robustness.threads" ? "--threads" : "--robust-target",
                      e.detail()));
    }
    throw;
  }
  return o;
}

/// The robust widths of --robust-target on the tuned scenario, printed and in the JSON next to
/// the analytic and minimal widths of the grid's first scenario. `widths` (the tuned or minimal
/// ones, one per phase, when measured for every phase) become the widths --out-bench writes,
/// optim::UsedWidths: the robust one of each phase where found.
void RobustDeadZoneReport(const TuneFlags& flags, optim::RobustnessOptions o, const Scenario& tuned,
                          const std::vector<optim::DeadZoneReport>& zones,
                          std::optional<std::vector<double>>& widths, std::ostream& out,
                          nlohmann::ordered_json& j) {
  o.scenario.controller = tuned.controller;
  const double target = *flags.robust_target;
  optim::RobustDeadZoneOptions search;
  search.target = target;
  if (widths) search.fallback = *widths;  // the later phases' searches assume what is used
  const std::vector<optim::RobustWidth> robust = optim::RobustDeadZone(o, search);
  const optim::NominalWidths nominal =
      optim::NominalWidthsOf(zones, static_cast<int>(robust.size()));
  const std::vector<std::string> names = optim::SampledParameterNames(o);
  out << fmt::format(
      "\nrobust dead zone: P(switch-back peak > F_tol) <= {:g} % at {:g} % ({}), {} rigs "
      "(seed {}) drawn in {}\n",
      100.0 * target, 100.0 * o.confidence, optim::ToString(o.interval), o.samples, o.seed,
      fmt::join(names, ", "));
  out << fmt::format("{:>6} {:>13} {:>12} {:>11} {:>7} {:>22}\n", "phase", "analytic [s]",
                     "minimal [s]", "robust [s]", "exceed", "interval");
  // The widths --out-bench writes: robust where found, else the tuned or minimal one.
  const std::optional<std::vector<double>> used =
      widths ? std::optional(optim::UsedWidths(robust, *widths)) : std::nullopt;
  nlohmann::ordered_json phases = nlohmann::ordered_json::array();
  for (std::size_t p = 0; p < robust.size(); ++p) {
    const optim::RobustWidth& w = robust[p];
    const auto width = [](double x) {
      return std::isfinite(x) ? fmt::format("{:.4f}", x) : "none";
    };
    out << fmt::format(
        "{:>6} {:>13} {:>12} {:>11} {:>7} {:>22}{}\n", w.phase, width(nominal.analytic[p]),
        width(nominal.minimal[p]), w.found ? fmt::format("{:.4f}", w.width) : "NOT FOUND",
        w.exceedances,
        fmt::format("[{:.3g}, {:.3g}] %", 100.0 * w.interval.lo, 100.0 * w.interval.hi),
        w.found ? "" : "  " + w.message);
    nlohmann::ordered_json row = RobustWidthJson(w);
    row["analytic_s"] = JsonNumber(nominal.analytic[p]);
    row["minimal_s"] = JsonNumber(nominal.minimal[p]);
    row["robust_s"] = w.found ? JsonNumber(w.width) : nlohmann::ordered_json(nullptr);
    std::string choice;
    const char* kept = flags.dead_zone_only ? "minimal" : "tuned";
    if (used && w.found) {
      choice = fmt::format("robust width {:.4f} s used (the {} width was {:.4f} s)", (*used)[p],
                           kept, (*widths)[p]);
    } else if (used) {
      choice = fmt::format(
          "no robust width ({}): the {} width {:.4f} s kept, P(bump) not shown <= the target",
          w.message, kept, (*used)[p]);
    } else {
      choice = "no width measured for every force phase: nothing written";
    }
    out << "       " << choice << '\n';
    row["used_s"] = used ? JsonNumber((*used)[p]) : nlohmann::ordered_json(nullptr);
    row["choice"] = choice;
    phases.push_back(std::move(row));
  }
  j["robust_dead_zone"] = {{"target", target},
                           {"samples", o.samples},
                           {"seed", o.seed},
                           {"confidence", o.confidence},
                           {"interval", std::string(optim::ToString(o.interval))},
                           {"control_delay", o.scenario.simulation.control_delay},
                           {"delay_probability", o.delay_probability},
                           {"parameters", names},
                           {"phases", std::move(phases)}};
  widths = used;
}

// The flags that set TuneOptions' fields, by field path; --stiffness last: the grid's stiffness
// is the flag's only when given (else the grid file's, whose reader names its line).
constexpr FlagOfField kTuneFlags[] = {{"tune.threads", "--threads"},
                                      {"tune.solver.max_evaluations", "--evaluations"},
                                      {"tune.constraints.model_margin_safety", "--margin-safety"},
                                      {"tune.grid.stiffness", "--stiffness"}};

int RunTune(const TuneFlags& flags, std::ostream& out, std::ostream& err) {
  return RunReportingErrors(err, [&] {
    const io::ScenarioFile file = LoadCheckedScenario(flags.file);
    std::vector<std::filesystem::path> inputs = file.inputs;
    if (!flags.grid.empty()) inputs.emplace_back(flags.grid);
    const std::optional<optim::RobustnessOptions> robust =
        RobustOptionsOf(flags, file.scenario, inputs);
    {
      std::vector<std::filesystem::path> outputs;
      std::vector<std::string_view> names;
      if (!flags.out_bench.empty()) {
        outputs.emplace_back(flags.out_bench);
        names.push_back("--out-bench");
      }
      if (!flags.json.empty()) {
        outputs.emplace_back(flags.json);
        names.push_back("--json");
      }
      CheckOutputs(outputs, inputs, names);
    }

    optim::TuneOptions options = optim::DefaultTuneOptions(file.scenario);
    if (!flags.grid.empty()) options.grid = io::ReadGrid(flags.grid);
    if (!flags.stiffness.empty()) {
      options.grid.stiffness.clear();
      for (std::size_t i = 0; i < flags.stiffness.size(); ++i) {
        double k = 0.0;
        const std::string& text = flags.stiffness[i];
        const auto [end, ec] = std::from_chars(text.data(), text.data() + text.size(), k);
        if (ec != std::errc() || end != text.data() + text.size()) {  // not a plain SI number
          try {
            k = ParseQuantity(text, "N/m");
          } catch (const std::exception& e) {
            return Fail(err, fmt::format("--stiffness: {}", e.what()), kExitBadInput);
          }
        }
        options.grid.stiffness.push_back(k);  // > 0: Validate(TuneOptions)
      }
    }
    options.solver.seed = flags.seed;
    if (flags.evaluations > 0) options.solver.max_evaluations = flags.evaluations;
    options.threads = flags.threads;
    options.constraints.model_margin_safety = flags.margin_safety;
    try {
      optim::Validate(options);
    } catch (const FieldError& e) {  // the flags' fields by their flag names
      RethrowAtFlag(e, flags.stiffness.empty() ? std::span(kTuneFlags).first(3)
                                               : std::span<const FlagOfField>(kTuneFlags));
      throw;
    }
    const bool terminal = ::isatty(2) == 1;
    if (terminal) {
      options.progress = [&err](const optim::TuneProgress& p) {
        err << fmt::format("\rtune: {:4d} evaluations, best objective {:.4f} s ({}), {:.1f} s",
                           p.evaluations, p.best_objective, p.feasible ? "feasible" : "infeasible",
                           p.elapsed)
            << std::flush;
        return true;
      };
    }
    const int phases = CountForcePhases(file.scenario.program);
    // The model against the force loop's margin (model_margin.h), before the search, with the
    // scenario's gains; after the search it is made again with the tuned gains (the margin's
    // prediction runs the force law with them), and that one decides whether the tuning rests on
    // predictions the model can vouch for.
    const ModelMarginCheck before = CheckModelMargin(file.scenario);

    nlohmann::ordered_json j;
    j["scenario"] = file.name;
    j["seed"] = flags.seed;
    j["grid"] = {{"stiffness_N_m", options.grid.stiffness},
                 {"frequency_scale", options.grid.frequency_scale},
                 {"amplitude_scale", options.grid.amplitude_scale}};
    Scenario tuned = file.scenario;
    bool usable = false;
    out << fmt::format("scenario   {}\ngrid       k = {} N/m\nF_tol      {} N\n", file.name,
                       fmt::join(options.grid.stiffness, ", "), file.scenario.switching.F_tol);
    out << "checked    the model's margin with the scenario's gains, before the search\n"
        << FormatModelMargin(before);
    j["model_margin"]["before"] = ToJson(before);
    std::vector<optim::DeadZoneReport> zones;
    std::optional<std::vector<double>> widths;  // supplied_widths [s]; nullopt: not all phases
    std::vector<optim::MarginConstraintReport> uncovered;  // no evaluated gains covered these
    if (flags.dead_zone_only) {
      const optim::DeadZoneSearchResult r = optim::FindMinimalDeadZones(options);
      zones = r.dead_zones;
      usable = r.status == optim::TuneStatus::kConverged;
      out << fmt::format("status     {}: {}\nsearch     {} simulations, {:.2f} s\n\n",
                         optim::ToString(r.status), r.message, r.simulations, r.wall_time);
      j["mode"] = "dead-zone-only";
      j["status"] = std::string(optim::ToString(r.status));
      j["message"] = r.message;
      j["gains"] = GainsJson(file.scenario.controller);
      j["simulations"] = r.simulations;
      j["wall_time_s"] = r.wall_time;
      widths = optim::SuppliedWidths(zones, phases, optim::ReportedWidth::kMinimal);
      j["margin_constraint"] = MarginConstraintJson({}, flags.margin_safety, false);
    } else {
      const optim::TuneResult r = optim::Tune(options);
      if (terminal) err << "\n";
      zones = r.dead_zones;
      usable = r.ok();
      out << fmt::format(
          "status     {}: {}\nsearch     {}, {} evaluations, {} simulations, {:.2f} s\n",
          optim::ToString(r.status), r.message, r.algorithm, r.evaluations, r.simulations,
          r.wall_time);
      out << fmt::format("objective  {:.4f} s -> {:.4f} s ({})\n\n", r.objective_initial,
                         r.objective_best, r.best_feasible ? "feasible" : "infeasible");
      out << fmt::format("{:<6} {:>12} {:>12}  [1/s]\n", "gain", "before", "after");
      const auto& b = r.gains_before;
      const auto& a = r.gains_after;
      out << fmt::format("{:<6} {:>12.4g} {:>12.4g}\n{:<6} {:>12.4g} {:>12.4g}\n", "c1",
                         b.position.c1, a.position.c1, "c2", b.position.c2, a.position.c2);
      out << fmt::format("{:<6} {:>12.4g} {:>12.4g}\n{:<6} {:>12.4g} {:>12.4g}\n", "c3",
                         b.position.c3, a.position.c3, "K_f", b.force.K_f, a.force.K_f);
      if (file.scenario.model.value_or(file.scenario.plant).valve != ValveModel::kStatic) {
        out << fmt::format(
            "{:<6} {:>12.4g} {:>12.4g}  [1] position_valve_lead\n"
            "{:<6} {:>12.4g} {:>12.4g}  [1] force_valve_lead\n",
            "lead_p", b.position.valve_lead, a.position.valve_lead, "lead_F", b.force.valve_lead,
            a.force.valve_lead);
      }
      for (const optim::MarginConstraintReport& m : r.margins) {
        out << FormatMarginConstraint(m, r.model_margin_safety);
        if (!m.covered_anywhere) uncovered.push_back(m);
      }
      out << "\n";
      j["margin_constraint"] = MarginConstraintJson(r.margins, r.model_margin_safety, true);
      j["mode"] = "joint";
      j["status"] = std::string(optim::ToString(r.status));
      j["message"] = r.message;
      j["algorithm"] = r.algorithm;
      j["nlopt_version"] = r.nlopt_version;
      j["gains_before"] = GainsJson(r.gains_before);
      j["gains"] = GainsJson(r.gains_after);
      j["objective_initial_s"] = JsonNumber(r.objective_initial);
      j["objective_s"] = JsonNumber(r.objective_best);
      j["evaluations"] = r.evaluations;
      j["simulations"] = r.simulations;
      j["wall_time_s"] = r.wall_time;
      nlohmann::ordered_json history = nlohmann::ordered_json::array();
      for (const optim::EvaluationRecord& e : r.history) {
        nlohmann::ordered_json x;
        for (std::size_t i = 0; i < e.x.size(); ++i) x[r.variable_names[i]] = e.x[i];
        history.push_back({{"index", e.index},
                           {"x", x},
                           {"objective_s", JsonNumber(e.objective)},
                           {"max_violation", JsonNumber(e.max_violation)},
                           {"feasible", e.feasible}});
      }
      j["history"] = std::move(history);
      nlohmann::ordered_json scenarios = nlohmann::ordered_json::array();
      for (const optim::ScenarioReport& sr : r.scenarios) {
        scenarios.push_back({{"index", sr.index},
                             {"stiffness_N_m", sr.grid.stiffness},
                             {"max_peak_N", JsonNumber(sr.max_peak)},
                             {"peak_u_V", JsonNumber(sr.peak_u)},
                             {"spectral_radius", JsonNumber(sr.spectral_radius)},
                             {"status", std::string(ToString(sr.simulation_status))}});
      }
      j["scenarios"] = std::move(scenarios);
      tuned.controller = r.gains_after;
      widths = optim::SuppliedWidths(zones, phases, optim::ReportedWidth::kTuned);
    }
    out << fmt::format("{:<9} {:>6} {:>6} {:>13} {:>12} {:>10} {:>10} {:>10} {:>10}\n", "scenario",
                       "phase", "switch", "analytic [s]", "minimal [s]", "tuned [s]", "peak [N]",
                       "entry [N]", "floor [N]");
    bool entries_within = true;
    for (const optim::DeadZoneReport& d : zones) {
      entries_within = entries_within && d.entry_within;
      out << fmt::format(
          "{:<9} {:>6} {:>6} {:>13} {:>12} {:>10.4f} {:>10.4g} {:>10.4g} {:>10.4g}{}\n", d.scenario,
          d.phase, d.switch_index,
          d.analytic_feasible ? fmt::format("{:.4f}", d.analytic_width) : "infeasible",
          d.minimal_found ? fmt::format("{:.4f}", d.minimal_width) : "none", d.tuned_width,
          flags.dead_zone_only ? d.peak_at_minimal : d.peak, d.entry_peak, d.entry_floor,
          d.entry_within ? "" : "  entry exceeds F_tol above its floor");
    }
    if (!entries_within) {
      out << "note: an S1 -> S2 switch exceeds F_tol above its hold-ripple floor "
          << kHoldRippleFloorFormula
          << "; no dead-zone width changes that direction (the force loop tracking the start of "
             "the force segment)\n";
    }
    j["dead_zone"] = DeadZonesJson(zones);
    if (robust) RobustDeadZoneReport(flags, *robust, tuned, zones, widths, out, j);
    tuned.switching.supplied_widths = widths.value_or(std::vector<double>{});
    j["widths_s"] = widths ? nlohmann::ordered_json(*widths) : nlohmann::ordered_json(nullptr);
    // The check again on the tuned scenario (its gains; the widths do not enter it) and on every
    // grid scenario (optim::CheckTunedModelMargin): the verdict.
    const optim::TunedMarginCheck margin = optim::CheckTunedModelMargin(tuned, options.grid);
    out << "\nchecked    the model's margin with the tuned gains, after the search\n"
        << FormatModelMargin(margin.tuned);
    j["model_margin"]["tuned"] = ToJson(margin.tuned);
    nlohmann::ordered_json grid_checks = nlohmann::ordered_json::array();
    for (const optim::GridMarginCheck& g : margin.grid) {
      out << "checked    " << g.name << " with the tuned gains\n" << FormatModelMargin(g.check);
      grid_checks.push_back({{"index", g.index},
                             {"stiffness_N_m", g.grid.stiffness},
                             {"frequency_scale", g.grid.frequency_scale},
                             {"amplitude_scale", g.grid.amplitude_scale},
                             {"check", ToJson(g.check)}});
    }
    j["model_margin"]["grid"] = std::move(grid_checks);
    const bool trustworthy = margin.trustworthy;
    if (!trustworthy) {
      out << "tuning     NOT TRUSTWORTHY: the model is outside the margin at the tuned gains"
          << (margin.first_outside.value_or(-1) >= 0 ? " on " + margin.outside : "") << "\n";
    }
    j["trustworthy"] = trustworthy;

    if (!flags.json.empty()) {
      WriteFileAtomically(flags.json, j.dump(2) + "\n", inputs);
      out << fmt::format("\njson       {}\n", flags.json);
    }
    const std::string not_written = flags.out_bench.empty() ? "" : "; --out-bench not written";
    if (!usable && !uncovered.empty()) {
      std::string what;
      for (const optim::MarginConstraintReport& m : uncovered) {
        what += fmt::format(
            "{}{} / {}_model = {:.4g} on {} (k_model {:g} N/m; the margin must reach {:.4g}, "
            "safety {:g}; the best {} bound reached {:.4g})",
            what.empty() ? "" : "; ", m.parameter, m.parameter, m.ratio,
            m.scenario < 0 ? std::string("the base scenario")
                           : fmt::format("grid scenario {}", m.scenario),
            m.stiffness, m.required, flags.margin_safety, m.ratio > 1.0 ? "upper" : "lower",
            m.best_bound);
      }
      return Fail(err,
                  "tune: no gains the search evaluated in its box have a force-loop margin that "
                  "covers " +
                      what + not_written,
                  kExitFailure);
    }
    if (!trustworthy) {
      return Fail(err,
                  "tune: the tuning is not trustworthy (the model at the tuned gains): " +
                      margin.message + not_written,
                  kExitFailure);
    }
    if (!flags.out_bench.empty()) {
      if (!usable) {
        return Fail(err, "tune: no usable result; --out-bench not written", kExitFailure);
      }
      if (!widths) {
        return Fail(err,
                    "tune: no dead zone measured for every force phase; --out-bench not written",
                    kExitFailure);
      }
      tuned.switching.policy = SwitchPolicy::kSupplied;
      WriteFileAtomically(
          flags.out_bench,
          io::FormatScenarioToml(
              tuned, fmt::format("Written by `bumpless tune` from {} (seed {}):\n"
                                 "tuned gains and dead-zone widths (policy "
                                 "\"supplied\"), one per force phase{}.",
                                 file.name, flags.seed,
                                 robust ? fmt::format(", robust (P(bump) <= {:g}) where "
                                                      "found",
                                                      *flags.robust_target)
                                        : std::string())),
          inputs);
      out << fmt::format("bench      {}\n", flags.out_bench);
    }
    return usable ? kExitOk : kExitFailure;
  });
}

}  // namespace

void AddTuneCommand(CLI::App& app, CommandList& commands) {
  auto flags = std::make_shared<TuneFlags>();
  CLI::App* tune = app.add_subcommand(
      "tune", "Tune the dead-zone widths (and the gains c1, c2, c3, K_f) over a grid of loads");
  tune->add_option("FILE", flags->file, "Scenario file (TOML). Default: the built-in default")
      ->type_name("PATH");
  tune->add_option("--grid", flags->grid,
                   "Grid file (TOML [grid]: stiffness [N/m], frequency_scale, amplitude_scale)")
      ->option_text("PATH");
  tune->add_option("--stiffness", flags->stiffness,
                   "Load stiffnesses of the grid, e.g. 1000,\"3 N/mm\" [N/m] (overrides the "
                   "grid file's)")
      ->delimiter(',')
      ->option_text("K1,K2,...");
  tune->add_flag("--dead-zone-only", flags->dead_zone_only,
                 "Keep the gains; search only the minimal dead-zone widths");
  AddSeedOption(*tune, flags->seed,
                "Seed of NLopt and of the multi-start, in [0, 2^64) (default 1)");
  tune->add_option("--evaluations", flags->evaluations,
                   "Evaluation budget of the joint search (default 150)")
      ->check(CLI::PositiveNumber)
      ->option_text("N");
  tune->add_option("--margin-safety", flags->margin_safety,
                   "Safety factor of the joint search's model-margin constraint, >= 1: the "
                   "margin must cover each plant / model ratio r as r S above 1 and r / S below "
                   "(default 1; only where the plant differs from the model)")
      ->option_text("S");
  AddThreadsOption(*tune, flags->threads, "Simulation threads");
  tune->add_option("--robust-target", flags->robust_target,
                   "Also find the robust dead zone (issue 18) on the tuned gains: per force phase "
                   "the shortest width whose interval of P(switch-back peak > F_tol) over the "
                   "rigs drawn by --vary, --normal, --bench ends <= P, in ]0, 1[ (seeded by "
                   "--seed)")
      ->option_text("P");
  flags->sampling.samples = 200;
  AddSamplingOptions(*tune, flags->sampling);
  tune->add_option("--json", flags->json,
                   "Also write {\"dead_zone\": [{\"switch\", \"analytic_s\", \"minimal_s\", "
                   "\"peak_N\", ...}], \"gains\": {...}, \"status\", \"seed\", \"history\"}")
      ->option_text("PATH");
  tune->add_option("--out-bench", flags->out_bench,
                   "Write a scenario file with the tuned gains and dead-zone widths that "
                   "`bumpless simulate` accepts")
      ->option_text("PATH");
  tune->footer(std::string(kTuneFooter) + kExitStatusHelp);
  commands.push_back(
      {tune, [flags](std::ostream& out, std::ostream& err) { return RunTune(*flags, out, err); }});
}

}  // namespace bumpless::app
