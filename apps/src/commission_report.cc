#include "bumpless/app/commission_report.h"

#include <algorithm>
#include <array>
#include <charconv>
#include <cmath>
#include <limits>
#include <map>
#include <span>
#include <string>
#include <string_view>
#include <tuple>
#include <utility>
#include <vector>

#include <fmt/format.h>
#include <nlohmann/json.hpp>

#include "bumpless/app/build_info.h"
#include "bumpless/app/result_json.h"
#include "bumpless/core/switch_floor.h"
#include "bumpless/io/csv.h"
#include "bumpless/report/html.h"
#include "bumpless/report/svg_plot.h"

namespace bumpless::app {

namespace id = identification;
using report::CellClass;
using namespace commissioning;  // the run the report describes (bumpless/commissioning)

ReportValue ReportNumber(double x) {
  if (!std::isfinite(x)) return std::monostate{};
  const std::string text = fmt::format("{:.{}g}", x, kReportDigits);
  double rounded = 0.0;
  std::from_chars(text.data(), text.data() + text.size(), rounded);
  if (rounded == 0.0) rounded = 0.0;  // no "-0"
  return rounded;
}

std::string FormatReportValue(const ReportValue& v) {
  struct Visitor {
    std::string operator()(std::monostate) const { return "n/a"; }
    std::string operator()(double x) const { return fmt::format("{}", x); }
    std::string operator()(std::int64_t x) const { return fmt::format("{}", x); }
    std::string operator()(const std::string& s) const { return s; }
    std::string operator()(bool b) const { return b ? "yes" : "no"; }
  };
  return std::visit(Visitor{}, v);
}

namespace {

ReportValue Num(double x) {
  return ReportNumber(x);
}
ReportValue Int(long long x) {
  return static_cast<std::int64_t>(x);
}
ReportValue Text(std::string s) {
  return s;
}

/// The report's length unit: mm from the SI metre (the one conversion factor of its tables).
constexpr double kMillimetresPerMetre = 1e3;

/// A value of a result's JSON form (result_json.h) as a report value, a number times `factor`
/// (kMillimetresPerMetre for m -> mm): the report's tables read the numbers that every command
/// writes, not the result's fields a second time.
ReportValue FromJson(const nlohmann::ordered_json& v, double factor = 1.0) {
  if (v.is_boolean()) return v.get<bool>();
  if (v.is_number_integer()) return Int(v.get<long long>());
  if (v.is_number()) return Num(v.get<double>() * factor);
  if (v.is_string()) return Text(v.get<std::string>());
  return {};  // null: unknown (n/a)
}

// ---------------------------------------------------------------------------------------------
// Building the data.

const CommissionSettings& Limits(const CommissionRun& run) {
  return run.options.settings;
}

StepOutcome Outcome(const CommissionRun& run, CommissionStep step) {
  for (const StepOutcome& s : run.steps) {
    if (s.step == step) return s;
  }
  return {step, StepState::kNotRun, {}};
}

void SetStatus(ReportSection& section, const CommissionRun& run, CommissionStep step) {
  const StepOutcome o = Outcome(run, step);
  section.status = std::string(ToString(o.state));
  section.message = o.state == StepState::kNotRun && run.failed_step()
                        ? fmt::format("not run: step \"{}\" failed", ToString(*run.failed_step()))
                        : o.message;
}

std::string SourceOf(const io::ScenarioFile& bench, const std::string& key) {
  const auto it = bench.sources.find(key);
  if (it == bench.sources.end()) return "default";
  const io::SourceLocation& w = it->second;
  if (w.line > 0) return fmt::format("{}:{}", w.file, w.line);
  return w.file.empty() ? w.path : w.file;
}

ReportSection SummarySection(const CommissionRun& run) {
  ReportSection s{"summary", "Summary", "", "", {}, {}};
  const bool pass = run.ok();
  s.facts.push_back({"verdict", "verdict", Text(pass ? "PASS" : "FAIL")});
  const auto failed = run.failed_step();
  s.facts.push_back(
      {"failed_step", "failed step", failed ? Text(std::string(ToString(*failed))) : Text("none")});
  s.facts.push_back({"valve", "servo-valve (assumed or identified)", Text(run.valve.Describe())});
  ReportTable criteria{"criteria",
                       "Specification: each criterion on the simulated program and the "
                       "verification",
                       {{"criterion", "criterion"},
                        {"value", "value"},
                        {"limit", "limit"},
                        {"unit", "unit"},
                        {"result", "result"},
                        {"cause", "cause (what was measured, what to change)"}},
                       {}};
  for (const CriterionResult& c : CheckSpecification(run)) {
    criteria.rows.push_back({Text(c.criterion), c.evaluated ? Num(c.value) : ReportValue{},
                             Num(c.limit), Text(c.unit),
                             Text(!c.evaluated ? "not evaluated"
                                  : c.pass     ? "PASS"
                                               : "FAIL"),
                             c.cause.empty() ? ReportValue{} : Text(c.cause)});
  }
  s.tables.push_back(std::move(criteria));
  ReportTable steps{"steps",
                    "Pipeline steps, in order; each feeds the next",
                    {{"step", "step"}, {"status", "status"}, {"message", "message"}},
                    {}};
  for (const StepOutcome& o : run.steps) {
    steps.rows.push_back({Text(std::string(ToString(o.step))), Text(std::string(ToString(o.state))),
                          Text(o.message)});
  }
  s.tables.push_back(std::move(steps));
  return s;
}

ReportSection BenchSection(const CommissionRecord& record) {
  const CommissionRun& run = record.run;
  const io::ScenarioFile& bench = record.inputs.bench;
  ReportSection s{"bench", "Bench", "", "", {}, {}};
  s.facts.push_back({"source", "bench source", Text(bench.name)});
  if (!record.inputs.files.empty() && record.inputs.files.front().role == "bench") {
    s.facts.push_back({"sha256", "bench file SHA-256", Text(record.inputs.files.front().sha256)});
  }
  const bool identified = run.identification.has_value() &&
                          Outcome(run, CommissionStep::kIdentify).state == StepState::kDone;
  ReportTable plant{"plant",
                    "Plant parameters: the bench (start and fixed values of the identification) "
                    "and the identified plant used from step 2 on",
                    {{"parameter", "parameter"},
                     {"unit", "unit"},
                     {"bench", "bench"},
                     {"identified", "identified"},
                     {"source", "source of the bench value"}},
                    {}};
  PlantParams bench_plant = bench.scenario.plant;
  PlantParams final_plant = run.identified.plant;
  std::vector<std::pair<std::string, double>> finals;
  ForEachField(final_plant,
               [&](const char* name, double& v, const char*) { finals.emplace_back(name, v); });
  std::size_t i = 0;
  ForEachField(bench_plant, [&](const char* name, double& v, const char* unit) {
    plant.rows.push_back({Text(name), Text(unit), Num(v),
                          identified ? Num(finals[i].second) : ReportValue{},
                          Text(SourceOf(bench, std::string("plant.") + name))});
    ++i;
  });
  s.tables.push_back(std::move(plant));

  // The valve the commissioning used from step 2 on (CommissionRun::valve, issue 17).
  const CommissionValve& v = run.valve;
  ReportTable valve{"valve",
                    "Servo-valve of the commissioned plant: the spool model of the bench and its "
                    "constants, identified from the log where free, else assumed from the bench "
                    "(95 % interval of an identified constant: robust where available)",
                    {{"quantity", "quantity"},
                     {"value", "value"},
                     {"unit", "unit"},
                     {"origin", "origin"},
                     {"ci_lower", "95 % CI low"},
                     {"ci_upper", "95 % CI high"},
                     {"source", "source of the bench value"}},
                    {}};
  valve.rows.push_back({Text("valve"), Text(std::string(ToString(v.model))), Text("-"),
                        Text("assumed from the bench"), ReportValue{}, ReportValue{},
                        Text(SourceOf(bench, "plant.valve"))});
  const auto constant = [&](const char* name, const ValveConstant& k, const char* unit) {
    const bool used = k.source != ValveConstantSource::kUnused;
    valve.rows.push_back({Text(name), used ? Num(k.value) : ReportValue{}, Text(unit),
                          Text(std::string(ToString(k.source))), Num(k.ci_lower), Num(k.ci_upper),
                          Text(SourceOf(bench, std::string("plant.") + name))});
  };
  constant("valve_bandwidth", v.bandwidth, "Hz");
  constant("valve_damping", v.damping, "1");
  s.tables.push_back(std::move(valve));

  const ControllerOptions& c = bench.scenario.controller;
  const SwitchingOptions& sw = bench.scenario.switching;
  const CommissionSettings& lim = Limits(run);
  ReportTable settings{
      "settings",
      "Controller, switching and specification settings of the bench",
      {{"setting", "setting"}, {"value", "value"}, {"unit", "unit"}, {"source", "source"}},
      {}};
  auto row = [&](const char* name, double value, const char* unit, const std::string& key) {
    settings.rows.push_back({Text(name), Num(value), Text(unit), Text(SourceOf(bench, key))});
  };
  row("controller.Ts", c.Ts, "s", "controller.Ts");
  row("controller.c1", c.position.c1, "1/s", "controller.position.c1");
  row("controller.c2", c.position.c2, "1/s", "controller.position.c2");
  row("controller.c3", c.position.c3, "1/s", "controller.position.c3");
  row("controller.K_f", c.force.K_f, "1/s", "controller.force.K_f");
  row("switching.F_tol", sw.F_tol, "N", "switching.F_tol");
  row("switching.eps_F", sw.eps_F, "N", "switching.eps_F");
  row("switching.metrics_window", sw.metrics_window, "s", "switching.metrics_window");
  row("commission.position_max_error", lim.position_max_error * kMillimetresPerMetre, "mm",
      "commission.position_max_error");
  row("commission.force_rms_error", lim.force_rms_error, "N", "commission.force_rms_error");
  std::string factors;
  for (double f : lim.verify_stiffness_factors) {
    factors += (factors.empty() ? "" : ", ") + FormatReportValue(Num(f));
  }
  settings.rows.push_back({Text("commission.verify_stiffness_factors"), Text(factors), Text("-"),
                           Text(SourceOf(bench, "commission.verify_stiffness_factors"))});
  s.tables.push_back(std::move(settings));
  return s;
}

ReportSection IdentificationSection(const CommissionRecord& record) {
  const CommissionRun& run = record.run;
  ReportSection s{"identification", "Identification", "", "", {}, {}};
  SetStatus(s, run, CommissionStep::kIdentify);
  const id::Log& log = record.inputs.log;
  std::string free;
  for (const std::string& f : run.plan.free) free += (free.empty() ? "" : ", ") + f;
  s.facts.push_back({"method", "method",
                     Text(fmt::format("multiple shooting (Ceres), {}-sample segments, RK4 step "
                                      "{} s, logged u held per sample{}",
                                      run.plan.shooting.segment_samples,
                                      FormatReportValue(Num(run.plan.shooting.integration_step)),
                                      run.plan.tied ? ", F_S = F_C" : ""))});
  s.facts.push_back({"free", "free parameters", Text(free)});
  s.facts.push_back({"log", "log", Text(log.source)});
  s.facts.push_back({"samples", "log samples", Int(static_cast<long long>(log.size()))});
  s.facts.push_back({"dt_s", "sampling interval [s]", Num(log.dt)});
  if (!run.identification) return s;
  const id::IdentificationResult& r = *run.identification;
  s.facts.push_back({"status", "status", Text(std::string(id::ToString(r.status)))});
  s.facts.push_back({"iterations", "iterations", Int(r.iterations)});
  s.facts.push_back({"initial_cost", "initial cost [-]", Num(r.initial_cost)});
  s.facts.push_back({"final_cost", "final cost [-]", Num(r.final_cost)});
  s.facts.push_back({"residual_variance", "residual variance [-]", Num(r.residual_variance)});
  s.facts.push_back({"residuals", "residuals", Int(static_cast<long long>(r.residuals))});

  ReportTable params{"parameters",
                     "Estimates with robust 95 % confidence intervals (HAC sandwich over the "
                     "shooting segments, never narrower than the covariance interval; empty "
                     "where the log's own windows disagree) and the covariance interval (white "
                     "residuals assumed; empty where a window's 95 % interval is disjoint from "
                     "it, or the windows disagree); an interval that reached past a parameter "
                     "bound is cut to it, and flagged",
                     {{"parameter", "parameter"},
                      {"unit", "unit"},
                      {"initial", "initial"},
                      {"estimate", "estimate"},
                      {"std_error", "std. error (robust)"},
                      {"ci_lower", "95 % CI low (robust)"},
                      {"ci_upper", "95 % CI high (robust)"},
                      {"covariance_ci_lower", "95 % CI low (covariance)"},
                      {"covariance_ci_upper", "95 % CI high (covariance)"},
                      {"ci_clipped", "robust CI cut at a bound"},
                      {"covariance_ci_clipped", "covariance CI cut at a bound"},
                      {"windows_agree", "windows agree"},
                      {"at_bound", "at bound"},
                      {"identifiable", "identifiable"}},
                     {}};
  std::vector<std::string> withheld;
  for (const id::ParameterEstimate& p : r.parameters) {
    if (!p.free) continue;
    const bool robust = p.identifiable && p.has_robust() && p.windows_agree;
    const bool covariance = p.identifiable && p.ci_contradicted.empty();
    params.rows.push_back({Text(p.name), Text(p.unit), Num(p.initial), Num(p.value),
                           robust ? Num(p.robust_std_error) : ReportValue{},
                           robust ? Num(p.robust_ci_lower) : ReportValue{},
                           robust ? Num(p.robust_ci_upper) : ReportValue{},
                           covariance ? Num(p.ci_lower) : ReportValue{},
                           covariance ? Num(p.ci_upper) : ReportValue{},
                           robust && p.robust_ci_clipped, covariance && p.ci_clipped,
                           p.windows_agree, p.at_bound, p.identifiable});
    // Why, where the record's windows contradict an interval (estimation.h).
    if (!p.ci_contradicted.empty()) {
      withheld.push_back(fmt::format("{} covariance interval: {}", p.name, p.ci_contradicted));
    }
    if (!p.robust_ci_contradicted.empty()) {
      withheld.push_back(fmt::format("{} robust interval: {}", p.name, p.robust_ci_contradicted));
    }
  }
  s.facts.push_back({"verdict", "adequacy", Text(r.adequacy.verdict)});
  s.facts.push_back({"window_check", "window check", Text(r.window_check.message)});
  if (!withheld.empty()) {
    std::string text;
    for (const std::string& w : withheld) text += (text.empty() ? "" : "; ") + w;
    s.facts.push_back({"intervals_withheld", "intervals withheld", Text(text)});
  }
  if (!r.discontinuities.empty()) {
    // The log is not one continuous record (log.h, "Discontinuities"): where, and what the
    // estimate did with the records.
    std::string joints;
    for (const id::Discontinuity& d : r.discontinuities) {
      joints += (joints.empty() ? "" : "; ") + d.message;
    }
    s.facts.push_back(
        {"records", "continuous records",
         Text(fmt::format("{} records ({}): {}", r.records.size(),
                          r.records_split ? "estimated over them jointly" : "not split", joints))});
  }
  s.tables.push_back(std::move(params));
  ReportTable channels{"channels",
                       "Fit per channel: RMS of fitted - measured, NRMSE = RMS / std(measured), "
                       "fit = 100 (1 - NRMSE), residual whiteness (Ljung-Box test, 95 %)",
                       {{"channel", "channel"},
                        {"unit", "unit"},
                        {"samples", "samples"},
                        {"rms", "RMS"},
                        {"nrmse", "NRMSE [-]"},
                        {"fit_percent", "fit [%]"},
                        {"white", "white residual"}},
                       {}};
  for (const id::ChannelFit& c : r.channels) {
    channels.rows.push_back({Text(c.name), Text(c.unit), Int(static_cast<long long>(c.samples)),
                             Num(c.rms), Num(c.nrmse), Num(c.fit_percent), c.white});
  }
  s.tables.push_back(std::move(channels));
  return s;
}

ReportSection TuningSection(const CommissionRun& run) {
  ReportSection s{"tuning", "Tuning", "", "", {}, {}};
  SetStatus(s, run, CommissionStep::kTune);
  s.facts.push_back({"mode", "mode",
                     Text(run.options.tune_gains
                              ? "joint: c1, c2, c3, K_f (COBYLA) with bilevel minimal dead zones"
                              : "dead zones only: minimal widths at the bench's gains")});
  s.facts.push_back({"seed", "seed", Int(static_cast<long long>(run.options.seed))});
  const std::vector<optim::DeadZoneReport>* zones = nullptr;
  if (run.dead_zone_search) {
    const optim::DeadZoneSearchResult& r = *run.dead_zone_search;
    s.facts.push_back({"status", "status", Text(std::string(optim::ToString(r.status)))});
    s.facts.push_back({"simulations", "simulations", Int(r.simulations)});
    zones = &r.dead_zones;
  } else if (run.tune) {
    const optim::TuneResult& r = *run.tune;
    s.facts.push_back({"status", "status", Text(std::string(optim::ToString(r.status)))});
    s.facts.push_back({"algorithm", "algorithm", Text(r.algorithm)});
    s.facts.push_back({"evaluations", "evaluations", Int(r.evaluations)});
    s.facts.push_back({"simulations", "simulations", Int(r.simulations)});
    s.facts.push_back({"objective_initial_s", "objective before [s]", Num(r.objective_initial)});
    s.facts.push_back({"objective_best_s", "objective after [s]", Num(r.objective_best)});
    zones = &r.dead_zones;
  } else {
    return s;
  }
  ReportTable gains{"gains",
                    "Controller gains before and after tuning",
                    {{"gain", "gain"}, {"unit", "unit"}, {"before", "before"}, {"after", "after"}},
                    {}};
  const ControllerOptions& b = run.gains_before;
  const ControllerOptions& a = run.gains_after;
  gains.rows.push_back({Text("c1"), Text("1/s"), Num(b.position.c1), Num(a.position.c1)});
  gains.rows.push_back({Text("c2"), Text("1/s"), Num(b.position.c2), Num(a.position.c2)});
  gains.rows.push_back({Text("c3"), Text("1/s"), Num(b.position.c3), Num(a.position.c3)});
  gains.rows.push_back({Text("K_f"), Text("1/s"), Num(b.force.K_f), Num(a.force.K_f)});
  s.tables.push_back(std::move(gains));
  ReportTable widths{"dead_zones",
                     "Dead-zone widths per force phase on the identified load: analytic "
                     "(ComputeAnalyticDeadZone at the measured residual state), minimal (the "
                     "shortest width keeping the switch-back peak <= F_tol), tuned (used)",
                     {{"phase", "phase"},
                      {"analytic_width_s", "analytic [s]"},
                      {"analytic_feasible", "analytic feasible"},
                      {"minimal_width_s", "minimal [s]"},
                      {"minimal_found", "minimal found"},
                      {"peak_at_minimal_N", "peak at minimal [N]"},
                      {"peak_below_minimal_N", "peak at minimal - Ts [N]"},
                      {"tuned_width_s", "tuned [s]"},
                      {"peak_N", "peak at tuned [N]"}},
                     {}};
  for (const optim::DeadZoneReport& d : *zones) {
    if (d.scenario != 0) continue;
    const bool tuned = run.tune.has_value();
    widths.rows.push_back({Int(d.phase + 1), Num(d.analytic_width), d.analytic_feasible,
                           Num(d.minimal_width), d.minimal_found, Num(d.peak_at_minimal),
                           Num(d.peak_below_minimal),
                           tuned ? Num(d.tuned_width) : Num(d.minimal_width),
                           tuned ? Num(d.peak) : Num(d.peak_at_minimal)});
  }
  s.tables.push_back(std::move(widths));
  return s;
}

ReportSection VerificationSection(const CommissionRun& run) {
  ReportSection s{"verification", "Verification", "", "", {}, {}};
  SetStatus(s, run, CommissionStep::kVerify);
  if (!run.verification) return s;
  s.facts.push_back({"method", "method", Text(run.verification->method)});
  std::string factors;
  for (double f : Limits(run).verify_stiffness_factors) {
    factors += (factors.empty() ? "" : ", ") + FormatReportValue(Num(f));
  }
  s.facts.push_back({"stiffness_factors", "stiffness factors [-]", Text(factors)});
  ReportTable rows{"bounds",
                   "Verdict per bound: margin = limit - worst attained value over the cases",
                   {{"bound", "bound"},
                    {"residual_model", "residual model"},
                    {"verdict", "verdict"},
                    {"margin", "margin"},
                    {"margin_unit", "unit"},
                    {"worst_case", "worst case"},
                    {"starts", "starts"},
                    {"converged", "converged"}},
                   {}};
  for (const VerificationRow& r : run.verification->rows) {
    rows.rows.push_back({Text(r.bound), Text(r.residual_model),
                         Text(std::string(ToString(r.verdict))), Num(r.margin), Text(r.margin_unit),
                         Text(r.worst_case), Int(r.starts), Int(r.converged)});
  }
  s.tables.push_back(std::move(rows));
  // The force loop's margins: at the identified load, then at every verified stiffness (the
  // same columns after the stiffness's own).
  const std::vector<ReportColumn> margin_columns = {{"parameter", "parameter"},
                                                    {"estimate", "estimate"},
                                                    {"interval_lower", "interval low / estimate"},
                                                    {"interval_upper", "interval high / estimate"},
                                                    {"margin_lower", "margin low"},
                                                    {"margin_upper", "margin high"},
                                                    {"limit_below", "limit below"},
                                                    {"limit_above", "limit above"},
                                                    {"share_used", "share used"},
                                                    {"covered", "covered"}};
  const auto margin_row = [](const CommissionMargin& m) {
    const auto limit = [](bool open, CycleLimit l) {
      return Text(open ? std::string("none in the scan") : std::string(ToString(l)));
    };
    return std::vector<ReportValue>{Text(m.margin.parameter),
                                    Num(m.estimate),
                                    Num(m.interval_lower),
                                    Num(m.interval_upper),
                                    Num(m.margin.lower),
                                    Num(m.margin.upper),
                                    limit(m.margin.lower_open, m.margin.lower_limit),
                                    limit(m.margin.upper_open, m.margin.upper_limit),
                                    Num(m.used),
                                    Text(m.covered ? "yes" : "NO")};
  };
  ReportTable margins{"model_margins",
                      "Force loop's margin against model error (bumpless/core/model_margin.h): "
                      "the true/identified ratios over which the force law stays stable and "
                      "unsaturated along the program's force cycles, against the parameter's 95 % "
                      "interval over its estimate",
                      margin_columns,
                      {}};
  for (const CommissionMargin& m : run.model_margins) margins.rows.push_back(margin_row(m));
  s.tables.push_back(std::move(margins));
  std::vector<ReportColumn> verified_columns = {{"stiffness_factor", "stiffness factor [-]"},
                                                {"stiffness_N_m", "k [N/m]"}};
  verified_columns.insert(verified_columns.end(), margin_columns.begin(), margin_columns.end());
  ReportTable verified{"verified_model_margins",
                       "The same margins at every stiffness the verification simulates, k = "
                       "k_hat x stiffness factor (plant and model): the margin moves with the "
                       "load's stiffness, the identified intervals stay",
                       std::move(verified_columns),
                       {}};
  for (const StiffnessMargins& at : run.verified_margins) {
    for (const CommissionMargin& m : at.margins) {
      std::vector<ReportValue> row{Num(at.factor), Num(at.stiffness)};
      const std::vector<ReportValue> rest = margin_row(m);
      row.insert(row.end(), rest.begin(), rest.end());
      verified.rows.push_back(std::move(row));
    }
  }
  s.tables.push_back(std::move(verified));
  return s;
}

ReportSection ProgramSection(const CommissionRun& run) {
  ReportSection s{"program", "Simulated program", "", "", {}, {}};
  SetStatus(s, run, CommissionStep::kSimulate);
  s.facts.push_back({"plant", "plant", Text("identified (the controllers' model = the plant)")});
  s.facts.push_back({"switching", "switching",
                     Text("analytic dead zone, sampled residual model (M_eff, b_eff)")});
  const SensorNoise& noise = run.program_scenario.simulation.noise;
  s.facts.push_back(
      {"noise_sigma_y_mm", "sensor noise sigma_y [mm]", Num(noise.sigma_y * kMillimetresPerMetre)});
  s.facts.push_back({"noise_sigma_p_bar", "sensor noise sigma_p [bar]", Num(noise.sigma_p * 1e-5)});
  s.facts.push_back({"noise_seed", "sensor-noise seed", Int(static_cast<long long>(noise.seed))});
  if (!run.program) return s;
  const SimulationResult& r = *run.program;
  s.facts.push_back({"status", "status", Text(std::string(ToString(r.status)))});
  s.facts.push_back({"samples", "samples", Int(static_cast<long long>(r.series.rows()))});
  if (r.series.rows() > 0) {
    s.facts.push_back({"t_end_s", "end time [s]", Num(r.series.column(0).back())});
  }
  ReportTable switches{
      "switches",
      "Switching metrics per switch, both directions (maxima over every plant sub-step of the "
      "window switching.metrics_window after it)",
      {{"index", "#"},
       {"phase", "phase"},
       {"t_s", "t [s]"},
       {"from", "from"},
       {"to", "to"},
       {"reason", "reason"},
       {"dead_zone_s", "dead zone [s]"},
       {"peak_force_deviation_N", "peak |F - F_exp| [N]"},
       {"hold_ripple_floor_N", "hold-ripple floor [N]"},
       {"peak_velocity_mm_s", "peak |v| [mm/s]"},
       {"acceleration_jump_m_s2", "|a - a_exp| [m/s^2]"},
       {"peak_acceleration_m_s2", "peak |a| [m/s^2]"},
       {"peak_jerk_m_s3", "peak |jerk| [m/s^3]"},
       {"position_error_mm", "y - y_d [mm]"}},
      {}};
  for (const SwitchEvent& e : r.switches) {
    // The switch's JSON form (null peaks over a window the run did not see to its end).
    const nlohmann::ordered_json j = ToJson(e);
    switches.rows.push_back(
        {Int(e.index + 1), Int(e.phase + 1), FromJson(j.at("t_s")), FromJson(j.at("from")),
         FromJson(j.at("to")), FromJson(j.at("reason")), FromJson(j.at("dead_zone_s")),
         FromJson(j.at("peak_force_deviation_N")), FromJson(j.at("hold_ripple_floor_N")),
         FromJson(j.at("peak_velocity_m_s"), kMillimetresPerMetre),
         FromJson(j.at("acceleration_jump_m_s2")), FromJson(j.at("peak_acceleration_m_s2")),
         FromJson(j.at("peak_jerk_m_s3")),
         FromJson(j.at("position_error_m"), kMillimetresPerMetre)});
  }
  s.tables.push_back(std::move(switches));
  ReportTable phases{"phases",
                     "Tracking per phase: y - y_d under position [mm], F - F_d under force [N] "
                     "(the dead zone belongs to the force phase)",
                     {{"index", "#"},
                      {"mode", "mode"},
                      {"t_begin_s", "begin [s]"},
                      {"t_end_s", "end [s]"},
                      {"rms_error_mm", "RMS y - y_d [mm]"},
                      {"max_error_mm", "max |y - y_d| [mm]"},
                      {"rms_error_N", "RMS F - F_d [N]"},
                      {"max_error_N", "max |F - F_d| [N]"}},
                     {}};
  for (const PhaseMetrics& p : r.phases) {
    const nlohmann::ordered_json j = ToJson(p);  // rms_error_m, max_error_m or _N (by mode)
    const bool position = p.mode == Mode::kPosition;
    const auto error = [&](std::string_view what, bool in_mode) {
      if (!in_mode) return ReportValue{};  // the other mode's column: empty
      return position ? FromJson(j.at(std::string(what) + "_m"), kMillimetresPerMetre)
                      : FromJson(j.at(std::string(what) + "_N"));
    };
    phases.rows.push_back({Int(p.index + 1), FromJson(j.at("mode")), FromJson(j.at("t_begin_s")),
                           FromJson(j.at("t_end_s")), error("rms_error", position),
                           error("max_error", position), error("rms_error", !position),
                           error("max_error", !position)});
  }
  s.tables.push_back(std::move(phases));
  ReportTable zones{"dead_zones",
                    "Dead zones as decided at t_ZM from the measured residual state",
                    {{"phase", "phase"},
                     {"t_zm_s", "t_ZM [s]"},
                     {"y0_mm", "y(t_ZM) - y_sp [mm]"},
                     {"v0_mm_s", "v(t_ZM) [mm/s]"},
                     {"width_s", "width [s]"},
                     {"feasible", "feasible"},
                     {"detail", "detail"}},
                    {}};
  for (const DeadZoneDecision& d : r.dead_zones) {
    const nlohmann::ordered_json j = ToJson(d);
    zones.rows.push_back({Int(d.phase + 1), FromJson(j.at("t_zm_s")),
                          FromJson(j.at("y0_m"), kMillimetresPerMetre),
                          FromJson(j.at("v0_m_s"), kMillimetresPerMetre), FromJson(j.at("width_s")),
                          FromJson(j.at("feasible")), FromJson(j.at("detail"))});
  }
  s.tables.push_back(std::move(zones));
  return s;
}

// ---------------------------------------------------------------------------------------------
// Switch zooms (issue 14, deliver 6): every switch of the program, both directions, as each
// policy of the comparison ran it, from the control-sample traces of the comparison's own runs
// (PolicyRun::traces, switch_trace.h).

/// One quantity of the zooms: where its trace and its sub-step peak are, and its report unit.
/// The one place where the zooms convert SI to the report's units.
struct ZoomQuantity {
  const char* key;     // JSON key stem
  const char* title;   // chart title
  const char* symbol;  // axis label
  const char* unit;    // report unit
  const char* suffix;  // unit suffix of the JSON keys
  double factor;       // SI -> report unit
  std::vector<double> SwitchTrace::*trace;
  double SwitchEvent::*peak;  // its sub-step maximum of |.| (metrics.h)
};

constexpr ZoomQuantity kZoomQuantities[] = {
    {"force_deviation", "F - F_expected", "F - F_exp", "N", "N", 1.0, &SwitchTrace::force_deviation,
     &SwitchEvent::peak_force_deviation},
    {"velocity", "Velocity v", "v", "mm/s", "mm_s", kMillimetresPerMetre, &SwitchTrace::v,
     &SwitchEvent::peak_velocity},
    {"acceleration", "Acceleration a", "a", "m/s^2", "m_s2", 1.0, &SwitchTrace::a,
     &SwitchEvent::peak_acceleration},
};

/// One switch of the program (force phase, direction, occurrence within the phase) as every
/// policy ran it: each policy's own switching instant, trace and switch event.
struct SwitchZoom {
  int phase = 0;
  Mode to = Mode::kForce;
  int occurrence = 0;  // 0-based, among the switches of this phase and direction
  struct PolicyTrace {
    std::size_t policy = 0;  // index in CommissionRun::policies (its palette entry)
    const PolicyRun* run = nullptr;
    const SwitchTrace* trace = nullptr;
    const SwitchEvent* event = nullptr;
  };
  std::vector<PolicyTrace> traces;

  std::string Id() const {
    return fmt::format("zoom-phase{}-{}{}", phase + 1, to == Mode::kForce ? "s1-s2" : "s2-s1",
                       occurrence == 0 ? std::string() : fmt::format("-{}", occurrence + 1));
  }
  std::string Direction() const { return to == Mode::kForce ? "S1→S2" : "S2→S1"; }
  std::string Label() const {
    return fmt::format("force phase {}, {} ({}){}", phase + 1, Direction(),
                       to == Mode::kForce ? "position to force" : "force to position",
                       occurrence == 0 ? std::string() : fmt::format(", #{}", occurrence + 1));
  }
};

std::vector<SwitchZoom> SwitchZooms(const CommissionRun& run) {
  std::vector<SwitchZoom> zooms;
  if (!run.policies) return zooms;
  for (std::size_t p = 0; p < run.policies->size(); ++p) {
    const PolicyRun& policy = (*run.policies)[p];
    std::map<std::pair<int, Mode>, int> seen;
    for (const SwitchTrace& trace : policy.traces) {
      if (trace.index < 0 || static_cast<std::size_t>(trace.index) >= policy.switches.size()) {
        continue;
      }
      const SwitchEvent& e = policy.switches[static_cast<std::size_t>(trace.index)];
      const int occurrence = seen[{e.phase, e.to}]++;
      auto it = std::find_if(zooms.begin(), zooms.end(), [&](const SwitchZoom& z) {
        return z.phase == e.phase && z.to == e.to && z.occurrence == occurrence;
      });
      if (it == zooms.end()) {
        zooms.push_back({e.phase, e.to, occurrence, {}});
        it = std::prev(zooms.end());
      }
      it->traces.push_back({p, &policy, &trace, &e});
    }
  }
  // In program order: by phase, the switch to force before the switch back, then occurrence.
  std::sort(zooms.begin(), zooms.end(), [](const SwitchZoom& a, const SwitchZoom& b) {
    return std::tuple(a.phase, a.to == Mode::kPosition, a.occurrence) <
           std::tuple(b.phase, b.to == Mode::kPosition, b.occurrence);
  });
  return zooms;
}

/// The end of the part of a trace the switch's metrics cover: [t_switch, window_end].
double MetricsEnd(const SwitchZoom::PolicyTrace& p) {
  return std::min(p.trace->t_end, p.event->window_end);
}

/// max |x| of the trace's samples in [t_switch, MetricsEnd] (SI).
double TracePeak(const SwitchZoom::PolicyTrace& p, const std::vector<double>& x) {
  double peak = 0.0;
  const double end = MetricsEnd(p);
  for (std::size_t i = 0; i < x.size() && i < p.trace->t.size(); ++i) {
    const double t = p.trace->t[i];
    if (t >= p.trace->t_switch && t <= end) peak = std::max(peak, std::abs(x[i]));
  }
  return peak;
}

/// The zooms as a table of the policies section: per switch and policy the window drawn, the
/// control-sample trace's maximum over the metrics window and the sub-step peak the tables
/// report.
ReportTable SwitchZoomTable(const CommissionRun& run) {
  ReportTable t{"switch_zooms",
                "Switch zooms (charts below): per switch and policy, the window of the "
                "control-sample trace drawn, and over the metrics window [t_s, window end] "
                "the trace's largest |.| beside the sub-step peak the tables report (maxima "
                "over every RK4 sub-step, so the trace's is never larger without sensor noise)",
                {{"zoom", "zoom"},
                 {"phase", "phase"},
                 {"direction", "direction"},
                 {"policy", "policy"},
                 {"t_switch_s", "t_s [s]"},
                 {"window_begin_s", "drawn from [s]"},
                 {"window_end_s", "drawn to [s]"},
                 {"metrics_window_end_s", "metrics window end [s]"},
                 {"samples", "control samples"}},
                {}};
  for (const ZoomQuantity& q : kZoomQuantities) {
    t.columns.push_back({fmt::format("trace_peak_{}_{}", q.key, q.suffix),
                         fmt::format("trace max |{}| [{}]", q.symbol, q.unit)});
    t.columns.push_back({fmt::format("peak_{}_{}", q.key, q.suffix),
                         fmt::format("sub-step peak |{}| [{}]", q.symbol, q.unit)});
  }
  for (const SwitchZoom& z : SwitchZooms(run)) {
    for (const SwitchZoom::PolicyTrace& p : z.traces) {
      std::vector<ReportValue> row = {Text(z.Id()),
                                      Int(z.phase + 1),
                                      Text(z.Direction()),
                                      Text(p.run->name),
                                      Num(p.trace->t_switch),
                                      Num(p.trace->t_begin),
                                      Num(p.trace->t_end),
                                      Num(p.event->window_end),
                                      Int(static_cast<long long>(p.trace->t.size()))};
      for (const ZoomQuantity& q : kZoomQuantities) {
        row.push_back(Num(TracePeak(p, (*p.trace).*q.trace) * q.factor));
        // A window the run did not see to its end has no peak (n/a), never a partial one.
        row.push_back(p.event->window_complete ? Num((*p.event).*q.peak * q.factor)
                                               : ReportValue{});
      }
      t.rows.push_back(std::move(row));
    }
  }
  return t;
}

ReportSection PoliciesSection(const CommissionRun& run) {
  ReportSection s{"policies", "Policy comparison", "", "", {}, {}};
  SetStatus(s, run, CommissionStep::kCompare);
  if (!run.policies) return s;
  const double F_tol = run.program_scenario.switching.F_tol;
  ReportTable t{
      "policies",
      fmt::format("The program on the identified bench under each switching policy (worst "
                  "switch of each direction, maxima over the plant sub-steps; \"tuned\" uses the "
                  "widths of the tuning step). Within F_tol: every switch back's peak, and every "
                  "switch to force's peak above its hold-ripple floor {} ({}; the switch that "
                  "rises most above it: its # in the switches table, its peak, floor and "
                  "excess; beside them the run's largest switch-to-force peak)",
                  kHoldRippleFloorFormula, kHoldRippleFloorSymbols),
      {{"policy", "policy"},
       {"status", "status"},
       {"switch_back_peak_N", "switch back: peak |F - F_exp| [N]"},
       {"switch_to_force_peak_N", "switch to force: largest peak |F - F_exp| [N]"},
       {"to_force_switch", "switch to force rising most above its floor: #"},
       {"to_force_switch_peak_N", "that switch: peak |F - F_exp| [N]"},
       {"to_force_floor_N", "that switch: hold-ripple floor [N]"},
       {"to_force_excess_N", "that switch: peak - floor [N]"},
       {"peak_velocity_mm_s", "switch back: peak |v| [mm/s]"},
       {"acceleration_jump_m_s2", "switch back: |a - a_exp| [m/s^2]"},
       {"peak_jerk_m_s3", "switch back: peak |jerk| [m/s^3]"},
       {"dead_zone_s", "dead-zone time [s]"},
       {"cycle_time_s", "cycle time [s]"},
       {"within_F_tol", "within F_tol"}},
      {}};
  for (const PolicyRun& p : *run.policies) {
    const bool completed = p.status == SimulationStatus::kCompleted;
    // Each direction's JSON form, as compare --json writes it (null when not completed).
    const nlohmann::ordered_json back = ToJson(p.switch_back);
    const nlohmann::ordered_json to_force = ToJson(p.switch_to_force);
    const auto cell = [](const nlohmann::ordered_json& peaks, const char* key, double factor) {
      return peaks.is_null() ? ReportValue{} : FromJson(peaks.at(key), factor);
    };
    t.rows.push_back(
        {Text(p.name), Text(std::string(ToString(p.status))),
         cell(back, "peak_force_deviation_N", 1.0), cell(to_force, "peak_force_deviation_N", 1.0),
         // 1-based, as the switches table numbers them.
         p.switch_to_force_excess_index ? Int(*p.switch_to_force_excess_index + 1) : ReportValue{},
         p.switch_to_force_excess_peak ? Num(*p.switch_to_force_excess_peak) : ReportValue{},
         p.switch_to_force_floor ? Num(*p.switch_to_force_floor) : ReportValue{},
         p.switch_to_force_excess ? Num(*p.switch_to_force_excess) : ReportValue{},
         cell(back, "peak_velocity_m_s", kMillimetresPerMetre),
         cell(back, "acceleration_jump_m_s2", 1.0), cell(back, "peak_jerk_m_s3", 1.0),
         Num(p.dead_zone), Num(p.cycle_time),
         Text(!completed                 ? "n/a"
              : p.WithinTolerance(F_tol) ? "PASS"
                                         : "FAIL")});
  }
  s.tables.push_back(std::move(t));
  s.tables.push_back(SwitchZoomTable(run));
  return s;
}

// The robustness section (issue 18, deliver 4), only when the study was asked for
// (CommissionRun::robustness): its own functions, apart from the other sections.

/// A JSON key from a parameter and its unit: "k_N_m" for k [N/m].
std::string RobustnessKey(const std::string& name, const std::string& unit) {
  std::string key = name;
  if (!unit.empty()) key += "_";
  for (char c : unit) {
    const bool alnum = (c >= 'a' && c <= 'z') || (c >= 'A' && c <= 'Z') || (c >= '0' && c <= '9');
    if (alnum) {
      key += c;
    } else if (key.back() != '_') {
      key += '_';
    }
  }
  while (key.back() == '_') key.pop_back();
  return key;
}

ReportTable RobustnessSwitchTable(const optim::RobustnessResult& r) {
  ReportTable t{"switches",
                fmt::format("P(peak |F - F_expected| > F_tol) per switch over the drawn rigs, with "
                            "its {:g} % {} interval (a run ended before the switch's window counts "
                            "as a bump), the rigs whose static force step at the switch back, "
                            "|L(y_sp, 0) - L_model(y_sp, 0)|, alone exceeds F_tol (no dead zone "
                            "removes it), and the margin F_tol - peak over the known peaks",
                            100.0 * r.confidence, optim::ToString(r.interval)),
                {{"switch", "switch"},
                 {"exceedances", "exceedances"},
                 {"unknown", "unknown"},
                 {"static_exceedances", "static step > F_tol"},
                 {"probability", "P [1]"},
                 {"interval_lo", "interval lower [1]"},
                 {"interval_hi", "interval upper [1]"},
                 {"margin_min_N", "margin min [N]"},
                 {"margin_q05_N", "margin 5 % [N]"},
                 {"margin_q50_N", "margin 50 % [N]"}},
                {}};
  for (const optim::SwitchRobustness& sw : r.switches) {
    const bool known = sw.margin.known > 0;
    t.rows.push_back(
        {Text(sw.id.name), Int(static_cast<long long>(sw.exceedances)),
         Int(static_cast<long long>(sw.unknown)),
         Int(static_cast<long long>(sw.static_exceedances)), Num(sw.probability),
         Num(sw.interval.lo), Num(sw.interval.hi), known ? Num(sw.margin.min) : ReportValue{},
         known ? Num(sw.margin.q05) : ReportValue{}, known ? Num(sw.margin.q50) : ReportValue{}});
  }
  return t;
}

ReportTable RobustnessWorstTable(const optim::RobustnessResult& r) {
  ReportTable t{"worst_cases",
                "The rigs of the smallest margin (over their switches), with their drawn "
                "parameters and seeds",
                {{"sample", "sample"},
                 {"seed", "seed"},
                 {"status", "run"},
                 {"switch", "worst switch"},
                 {"peak_N", "peak [N]"},
                 {"margin_N", "margin [N]"}},
                {}};
  for (std::size_t j = 0; j < r.parameter_names.size(); ++j) {
    t.columns.push_back({RobustnessKey(r.parameter_names[j], r.parameter_units[j]),
                         fmt::format("{} [{}]", r.parameter_names[j], r.parameter_units[j])});
  }
  for (const optim::WorstCase& w : r.worst) {
    std::vector<ReportValue> row{Int(static_cast<long long>(w.index)),
                                 Text(fmt::format("{}", w.seed)),
                                 Text(std::string(ToString(w.status))),
                                 Text(r.switches[static_cast<std::size_t>(w.worst_switch)].id.name),
                                 Num(w.peak),
                                 Num(w.margin)};
    for (double x : w.parameters) row.push_back(Num(x));
    t.rows.push_back(std::move(row));
  }
  return t;
}

ReportTable RobustWidthTable(const CommissionRobustness& rb) {
  ReportTable t{"robust_dead_zone",
                fmt::format("Dead-zone widths per force phase: analytic and minimal (step 2, the "
                            "identified load) and robust: the shortest width on the control-period "
                            "grid whose interval of P(switch-back peak > F_tol) over the drawn "
                            "rigs ends <= the target {:g} %; used: the width steps 3 to 5 use "
                            "(the robust one where found, else the commissioned policy's on the "
                            "identified load), and why",
                            100.0 * rb.target),
                {{"phase", "phase"},
                 {"analytic_width_s", "analytic [s]"},
                 {"minimal_width_s", "minimal [s]"},
                 {"nominal_width_s", "commissioned policy's [s]"},
                 {"robust_width_s", "robust [s]"},
                 {"robust_found", "robust found"},
                 {"exceedances", "exceedances at robust"},
                 {"interval_lo", "interval lower [1]"},
                 {"interval_hi", "interval upper [1]"},
                 {"sample_sets", "sample sets run"},
                 {"message", "message"},
                 {"used_width_s", "used [s]"},
                 {"choice", "choice"}},
                {}};
  const auto at = [](const std::vector<double>& v, std::size_t p) {
    return p < v.size() ? Num(v[p]) : ReportValue{};
  };
  for (std::size_t p = 0; p < rb.widths.size(); ++p) {
    const optim::RobustWidth& w = rb.widths[p];
    t.rows.push_back({Int(w.phase + 1), Num(rb.analytic_widths[p]), Num(rb.minimal_widths[p]),
                      at(rb.nominal_widths, p), Num(w.width), w.found,
                      Int(static_cast<long long>(w.exceedances)), Num(w.interval.lo),
                      Num(w.interval.hi), Int(w.evaluations), Text(w.message),
                      at(rb.used_widths, p),
                      Text(p < rb.choices.size() ? rb.choices[p] : std::string())});
  }
  return t;
}

ReportSection RobustnessSection(const CommissionRun& run) {
  const CommissionRobustness& rb = *run.robustness;
  ReportSection s{"robustness", "Robustness", "", "", {}, {}};
  s.facts.push_back({"message", "study", Text(rb.message)});
  s.facts.push_back({"target", "target P(switch-back peak > F_tol) [1]", Num(rb.target)});
  s.facts.push_back({"policy", "policy of the study (the commissioned one)",
                     Text(fmt::format("{}{}", ToString(rb.policy),
                                      rb.reinitialise ? ", re-initialised switch back" : ""))});
  if (!rb.study) return s;
  const optim::RobustnessResult& r = *rb.study;
  s.facts.push_back({"samples", "rigs drawn", Int(static_cast<long long>(r.samples))});
  s.facts.push_back(
      {"seed", "seed (sample i from (seed, i))", Int(static_cast<long long>(r.seed))});
  s.facts.push_back({"distribution", "drawn from",
                     Text(fmt::format("the identified estimates' covariance (truncated "
                                      "multivariate normal): {}",
                                      fmt::join(r.parameter_names, ", ")))});
  s.facts.push_back({"confidence", "confidence [1]", Num(r.confidence)});
  s.facts.push_back({"interval", "interval", Text(std::string(optim::ToString(r.interval)))});
  s.facts.push_back({"F_tol_N", "F_tol [N]", Num(r.F_tol)});
  s.facts.push_back(
      {"failed_runs", "runs that did not complete", Int(static_cast<long long>(r.failed_runs))});
  s.tables.push_back(RobustnessSwitchTable(r));
  s.tables.push_back(RobustnessWorstTable(r));
  s.tables.push_back(RobustWidthTable(rb));
  return s;
}

ReportSection ProvenanceSection(const CommissionRecord& record, const std::string& command) {
  const CommissionRun& run = record.run;
  ReportSection s{"provenance", "Provenance", "", "", {}, {}};
  s.facts.push_back({"bumpless_version", "bumpless version", Text(std::string(ToolkitVersion()))});
  s.facts.push_back({"git_commit", "git commit (at build)", Text(std::string(GitCommit()))});
  s.facts.push_back({"command", "command", Text(command)});
  if (record.options.timestamp)
    s.facts.push_back({"timestamp", "timestamp", Text(*record.options.timestamp)});
  ReportTable inputs{"inputs",
                     "Input files and their SHA-256",
                     {{"role", "role"}, {"path", "path"}, {"sha256", "SHA-256"}},
                     {}};
  for (const InputFile& f : record.inputs.files) {
    inputs.rows.push_back({Text(f.role), Text(f.path.string()), Text(f.sha256)});
  }
  s.tables.push_back(std::move(inputs));
  ReportTable options{
      "options", "Options of the run", {{"option", "option"}, {"value", "value"}}, {}};
  const CommissionOptions& o = record.options;
  options.rows.push_back({Text("FILE"), Text(o.file ? o.file->string() : "(default bench)")});
  options.rows.push_back({Text("--log"), Text(o.log.string())});
  options.rows.push_back({Text("--out"), Text(o.out_dir.string())});
  options.rows.push_back({Text("--seed"), Int(static_cast<long long>(o.seed))});
  options.rows.push_back({Text("--tune-gains"), o.tune_gains});
  options.rows.push_back({Text("--quiet"), o.quiet});
  options.rows.push_back({Text("--timestamp"), o.timestamp ? Text(*o.timestamp) : ReportValue{}});
  if (o.robust_target) options.rows.push_back({Text("--robust-target"), Num(*o.robust_target)});
  if (o.robust_samples) {
    options.rows.push_back(
        {Text("--robust-samples"), Int(static_cast<long long>(*o.robust_samples))});
  }
  s.tables.push_back(std::move(options));
  ReportTable seeds{"seeds", "Seeds applied", {{"seed", "seed"}, {"value", "value"}}, {}};
  seeds.rows.push_back(
      {Text("tuner (NLopt and multi-start)"), Int(static_cast<long long>(o.seed))});
  const SensorNoise& noise = run.program_scenario.simulation.noise;
  const bool noisy = noise.sigma_y > 0.0 || noise.sigma_p > 0.0;
  seeds.rows.push_back({Text(noisy ? "simulation sensor noise"
                                   : "simulation sensor noise (unused: sigma_y = sigma_p = 0)"),
                        Int(static_cast<long long>(noise.seed))});
  if (run.robustness && run.robustness->study) {
    seeds.rows.push_back({Text("robustness rigs (sample i from (seed, i))"),
                          Int(static_cast<long long>(run.robustness->study->seed))});
  }
  s.tables.push_back(std::move(seeds));
  return s;
}

// ---------------------------------------------------------------------------------------------
// JSON.

nlohmann::ordered_json ToJson(const ReportValue& v) {
  struct Visitor {
    nlohmann::ordered_json operator()(std::monostate) const { return nullptr; }
    nlohmann::ordered_json operator()(double x) const { return x; }
    nlohmann::ordered_json operator()(std::int64_t x) const { return x; }
    nlohmann::ordered_json operator()(const std::string& s) const { return s; }
    nlohmann::ordered_json operator()(bool b) const { return b; }
  };
  return std::visit(Visitor{}, v);
}

nlohmann::ordered_json ToJson(const std::vector<ReportFact>& facts) {
  nlohmann::ordered_json j = nlohmann::ordered_json::object();
  for (const ReportFact& f : facts) j[f.key] = ToJson(f.value);
  return j;
}

nlohmann::ordered_json ToJson(const ReportTable& t) {
  nlohmann::ordered_json rows = nlohmann::ordered_json::array();
  for (const std::vector<ReportValue>& row : t.rows) {
    nlohmann::ordered_json r = nlohmann::ordered_json::object();
    for (std::size_t c = 0; c < t.columns.size(); ++c) r[t.columns[c].key] = ToJson(row.at(c));
    rows.push_back(std::move(r));
  }
  return rows;
}

// ---------------------------------------------------------------------------------------------
// HTML.

CellClass ClassOf(const ReportValue& v) {
  if (std::holds_alternative<double>(v) || std::holds_alternative<std::int64_t>(v)) {
    return CellClass::kNumber;
  }
  if (const auto* s = std::get_if<std::string>(&v)) {
    if (*s == "PASS" || *s == "holds" || *s == "done") return CellClass::kPass;
    if (*s == "FAIL" || *s == "falsified" || *s == "failed") return CellClass::kFail;
    if (*s == "inconclusive" || *s == "not run" || *s == "not evaluated") return CellClass::kWarn;
  }
  return CellClass::kNone;
}

report::Table ToHtml(const ReportTable& t) {
  report::Table out;
  out.caption = t.caption;
  for (const ReportColumn& c : t.columns) out.header.push_back(c.heading);
  for (const std::vector<ReportValue>& row : t.rows) {
    std::vector<report::Cell> cells;
    for (const ReportValue& v : row) cells.emplace_back(FormatReportValue(v), ClassOf(v));
    out.rows.push_back(std::move(cells));
  }
  return out;
}

report::Table FactsTable(const ReportSection& s) {
  report::Table out;
  out.header = {"item", "value"};
  for (const ReportFact& f : s.facts) {
    out.rows.push_back(
        {report::Cell(f.label), report::Cell(FormatReportValue(f.value), ClassOf(f.value))});
  }
  return out;
}

/// A column of `series` scaled by `factor`.
std::vector<double> Scaled(const std::vector<double>& x, double factor) {
  std::vector<double> out(x.size());
  for (std::size_t i = 0; i < x.size(); ++i) out[i] = factor * x[i];
  return out;
}

std::vector<double> Difference(const std::vector<double>& a, const std::vector<double>& b,
                               double factor) {
  std::vector<double> out(std::min(a.size(), b.size()));
  for (std::size_t i = 0; i < out.size(); ++i) out[i] = factor * (a[i] - b[i]);
  return out;
}

void AddIdentificationCharts(report::Section& section, const CommissionRecord& record) {
  const CommissionRun& run = record.run;
  if (!run.identification) return;
  const id::Log& log = record.inputs.log;
  const id::FittedOutputs& fit = run.identification->fitted;
  if (fit.y.size() != log.size()) return;
  const double S = run.identification->plant.S;
  std::vector<double> F_meas, F_fit;
  if (log.has_pressures() && fit.p1.size() == log.size()) {
    F_meas = Difference(log.p1, log.p2, S);
    F_fit = Difference(fit.p1, fit.p2, S);
  } else if (log.has_force() && fit.F.size() == log.size()) {
    F_meas = log.F;
    F_fit = fit.F;
  }
  const std::vector<double> y_meas = Scaled(log.y, kMillimetresPerMetre),
                            y_fit = Scaled(fit.y, kMillimetresPerMetre);
  const std::vector<double> y_res = Difference(fit.y, log.y, 1e6);

  report::ChartSpec y;
  y.title = "Position: measured and fitted";
  y.x_axis = {"t", "s", {}, {}};
  y.y_axis = {"y", "mm", {}, {}};
  y.series = {{"measured y", log.t, y_meas, {}, {}},
              {"fitted y", log.t, y_fit, {}, report::Dash::kDashed}};
  section.AddHeading("identification-traces", "Measured and fitted traces");
  section.AddChart(y,
                   "Logged position and the identified model's segment-wise prediction "
                   "(each shooting segment from its estimated initial state, the logged u "
                   "held per sample).");
  if (!F_meas.empty()) {
    report::ChartSpec f;
    f.title = "Hydraulic force S (p1 - p2): measured and fitted";
    f.x_axis = {"t", "s", {}, {}};
    f.y_axis = {"F", "N", {}, {}};
    f.series = {{"measured F", log.t, F_meas, {}, {}},
                {"fitted F", log.t, F_fit, {}, report::Dash::kDashed}};
    section.AddChart(f, "Hydraulic force from the logged pressures and from the fitted model.");
  }
  section.AddHeading("identification-residuals", "Residuals");
  report::ChartSpec yr;
  yr.title = "Position residual (fitted - measured)";
  yr.x_axis = {"t", "s", {}, {}};
  yr.y_axis = {"e_y", "um", {}, {}};
  yr.series = {{"fitted - measured y", log.t, y_res, {}, {}}};
  section.AddChart(yr, "Position residual; with an adequate model it is the sensor noise.");
  if (!F_meas.empty()) {
    const std::vector<double> f_res = Difference(F_fit, F_meas, 1.0);
    report::ChartSpec fr;
    fr.title = "Force residual (fitted - measured)";
    fr.x_axis = {"t", "s", {}, {}};
    fr.y_axis = {"e_F", "N", {}, {}};
    fr.series = {{"fitted - measured F", log.t, f_res, {}, {}}};
    section.AddChart(fr,
                     "Force residual; with an adequate model it is the pressure noise times S.");
  }
}

void AddProgramCharts(report::Section& section, const CommissionRun& run) {
  if (!run.program || run.program->series.rows() == 0) return;
  const SimulationResult& r = *run.program;
  const TimeSeries& ts = r.series;
  const std::vector<double>& t = ts.column("t");
  std::vector<report::Marker> markers;
  for (const SwitchEvent& e : r.switches) {
    markers.push_back({e.t, e.to == Mode::kForce ? "S1→S2" : "S2→S1"});
  }
  std::vector<report::XSpan> spans;
  for (const DeadZoneDecision& d : r.dead_zones) {
    if (!std::isfinite(d.width)) continue;
    spans.push_back({d.t_zm, d.t_zm + d.width, fmt::format("dead zone {}", d.phase + 1)});
  }
  struct Quantity {
    const char* id;
    const char* title;
    const char* column;
    const char* reference;
    const char* symbol;
    const char* unit;
    double factor;
  };
  const Quantity quantities[] = {
      {"program-position", "Position y and reference y_d", "y", "y_d", "y", "mm",
       kMillimetresPerMetre},
      {"program-force", "Force F and reference F_d", "F", "F_d", "F", "N", 1.0},
      {"program-velocity", "Velocity v and reference v_d", "v", "v_d", "v", "mm/s",
       kMillimetresPerMetre},
      {"program-acceleration", "Acceleration a and reference a_d", "a", "a_d", "a", "m/s^2", 1.0},
  };
  section.AddHeading("program-charts", "Time histories");
  for (const Quantity& q : quantities) {
    const std::vector<double> value = Scaled(ts.column(q.column), q.factor);
    const std::vector<double> reference = Scaled(ts.column(q.reference), q.factor);
    report::ChartSpec c;
    c.title = q.title;
    c.x_axis = {"t", "s", {}, {}};
    c.y_axis = {q.symbol, q.unit, {}, {}};
    c.series = {{q.column, t, value, {}, {}},
                {q.reference, t, reference, {}, report::Dash::kDashed}};
    c.markers = markers;
    c.spans = spans;
    section.AddChart(c, fmt::format("{} (solid) and its reference {} (dashed); dashed vertical "
                                    "lines are the switching instants, grey bands the dead "
                                    "zones. Under force control the position reference is the "
                                    "held y_sp; under position control F_d is the force the "
                                    "position reference implies.",
                                    q.column, q.reference));
  }
}

/// Per switch (both directions), a zoom of F - F_expected, v and a: one line per policy of the
/// comparison against t - t_s of its own switch, and per policy a dotted level at the sub-step
/// peak of the switch table (the sign of the trace's extreme in the metrics window).
void AddSwitchZoomCharts(report::Section& section, const CommissionRun& run) {
  const std::vector<SwitchZoom> zooms = SwitchZooms(run);
  if (zooms.empty()) return;
  const double period =
      run.program_scenario.controller.Ts * run.program_scenario.simulation.decimation;
  for (const SwitchZoom& z : zooms) {
    section.AddHeading(z.Id(), "Switch zoom: " + z.Label());
    for (const ZoomQuantity& q : kZoomQuantities) {
      // The data the chart's spans view, alive until AddChart has rendered it.
      std::vector<std::vector<double>> x(z.traces.size()), y(z.traces.size());
      std::vector<std::array<double, 2>> peak_x(z.traces.size()), peak_y(z.traces.size());
      report::ChartSpec c;
      c.title = fmt::format("{}: {} around the switch", z.Label(), q.title);
      c.x_axis = {"t - t_s", "s", {}, {}};
      c.y_axis = {q.symbol, q.unit, {}, {}};
      for (std::size_t i = 0; i < z.traces.size(); ++i) {
        const SwitchZoom::PolicyTrace& p = z.traces[i];
        const std::vector<double>& value = (*p.trace).*q.trace;
        x[i].resize(p.trace->t.size());
        y[i].resize(value.size());
        double extreme = 0.0;
        for (std::size_t k = 0; k < p.trace->t.size() && k < value.size(); ++k) {
          x[i][k] = p.trace->t[k] - p.trace->t_switch;
          y[i][k] = value[k] * q.factor;
          const double t = p.trace->t[k];
          if (t >= p.trace->t_switch && t <= MetricsEnd(p) &&
              std::abs(value[k]) > std::abs(extreme))
            extreme = value[k];
        }
        c.series.push_back({p.run->name, x[i], y[i], p.policy, report::Dash::kSolid});
        if (p.event->window_complete) {
          const double level = (extreme < 0.0 ? -1.0 : 1.0) * (*p.event).*q.peak * q.factor;
          peak_x[i] = {0.0, MetricsEnd(p) - p.trace->t_switch};
          peak_y[i] = {level, level};
          c.series.push_back({"", peak_x[i], peak_y[i], p.policy, report::Dash::kDotted});
        }
      }
      c.markers = {{0.0, z.Direction()}};
      section.AddChart(
          c, fmt::format("{} around {}: control-sample trace (the logged rows at the control "
                         "instants, every {} s) of each policy's run of the comparison, against "
                         "the time since that run's own switching instant t_s. The dotted line of "
                         "each policy's colour is the sub-step peak |{}| of its switch (the "
                         "maximum over every RK4 sub-step of the metrics window, as the tables "
                         "report it), drawn over that window at the sign of the trace's extreme: "
                         "after t_s, between the control samples, the rig can exceed the "
                         "trace, never the dotted line.",
                         q.title, z.Label(), FormatReportValue(Num(period)), q.symbol));
    }
  }
}

}  // namespace

ReportData BuildReportData(const CommissionRecord& record, const std::string& command) {
  const CommissionRun& run = record.run;
  ReportData d;
  d.title = "Commissioning report: " + record.inputs.bench.name;
  d.verdict = run.ok() ? "PASS" : "FAIL";
  if (const auto failed = run.failed_step()) d.failed_step = std::string(ToString(*failed));
  d.provenance.push_back(
      {"bumpless_version", "bumpless version", Text(std::string(ToolkitVersion()))});
  d.provenance.push_back({"git_commit", "git commit", Text(std::string(GitCommit()))});
  d.provenance.push_back({"command", "command", Text(command)});
  for (std::size_t i = 0; i < record.inputs.files.size(); ++i) {
    const InputFile& f = record.inputs.files[i];
    const std::string key = f.role == "bench include" ? fmt::format("bench_include_{}", i) : f.role;
    d.provenance.push_back({key, f.role, Text(f.path.string())});
    d.provenance.push_back({key + "_sha256", f.role + " SHA-256", Text(f.sha256)});
  }
  if (record.inputs.bench.inputs.empty()) {
    d.provenance.push_back({"bench", "bench", Text(record.inputs.bench.name)});
  }
  d.provenance.push_back(
      {"tuner_seed", "tuner seed", Int(static_cast<long long>(run.options.seed))});
  if (record.options.timestamp)
    d.provenance.push_back({"timestamp", "timestamp", Text(*record.options.timestamp)});

  d.sections.push_back(SummarySection(run));
  d.sections.push_back(BenchSection(record));
  d.sections.push_back(IdentificationSection(record));
  d.sections.push_back(TuningSection(run));
  d.sections.push_back(VerificationSection(run));
  d.sections.push_back(ProgramSection(run));
  d.sections.push_back(PoliciesSection(run));
  if (run.robustness) d.sections.push_back(RobustnessSection(run));
  d.sections.push_back(ProvenanceSection(record, command));
  return d;
}

std::string RenderReportJson(const ReportData& data) {
  nlohmann::ordered_json doc;
  doc["report"] = "bumpless commissioning report";
  doc["title"] = data.title;
  doc["verdict"] = data.verdict;
  doc["failed_step"] = data.failed_step.empty() ? nlohmann::ordered_json(nullptr)
                                                : nlohmann::ordered_json(data.failed_step);
  doc["provenance"] = ToJson(data.provenance);
  nlohmann::ordered_json sections = nlohmann::ordered_json::object();
  for (const ReportSection& s : data.sections) {
    nlohmann::ordered_json j;
    j["heading"] = s.heading;
    if (!s.status.empty()) {
      j["status"] = s.status;
      j["message"] = s.message;
    }
    j["facts"] = ToJson(s.facts);
    nlohmann::ordered_json tables = nlohmann::ordered_json::object();
    for (const ReportTable& t : s.tables) tables[t.key] = ToJson(t);
    j["tables"] = std::move(tables);
    sections[s.id] = std::move(j);
  }
  doc["sections"] = std::move(sections);
  return doc.dump(2, ' ', false, nlohmann::ordered_json::error_handler_t::replace) + "\n";
}

std::string RenderReportHtml(const ReportData& data, const CommissionRecord& record) {
  const CommissionRun& run = record.run;
  report::HtmlDocument doc(data.title);
  for (const ReportFact& f : data.provenance) doc.AddMeta(f.label, FormatReportValue(f.value));
  for (const ReportSection& s : data.sections) {
    report::Section& section = doc.AddSection(s.id, s.heading);
    if (s.id == "summary") {
      report::SummaryBox box;
      const bool pass = data.verdict == "PASS";
      box.title = pass ? "Verdict: PASS, the commissioned rig meets the specification"
                  : data.failed_step.empty()
                      ? "Verdict: FAIL, the specification is not met"
                      : "Verdict: FAIL, step \"" + data.failed_step + "\" failed";
      box.status = pass ? CellClass::kPass : CellClass::kFail;
      for (const std::vector<ReportValue>& row : s.tables.front().rows) {
        std::string text = fmt::format("{} (limit {} {}): {}", FormatReportValue(row[1]),
                                       FormatReportValue(row[2]), FormatReportValue(row[3]),
                                       FormatReportValue(row[4]));
        if (const auto* cause = std::get_if<std::string>(&row[5])) text += ": " + *cause;
        box.items.emplace_back(FormatReportValue(row[0]), std::move(text));
      }
      for (const ReportFact& f : s.facts) {
        if (f.key == "valve") box.items.emplace_back(f.label, FormatReportValue(f.value));
      }
      section.AddSummary(std::move(box));
    }
    if (!s.status.empty()) {
      section.AddParagraph(fmt::format("Step status: {}. {}", s.status, s.message));
    }
    // The summary's facts (verdict, failed step) are the summary box.
    if (!s.facts.empty() && s.id != "summary") section.AddTable(FactsTable(s));
    if (s.id == "program") AddProgramCharts(section, run);
    for (const ReportTable& t : s.tables) section.AddTable(ToHtml(t));
    if (s.id == "identification") AddIdentificationCharts(section, record);
    if (s.id == "policies") AddSwitchZoomCharts(section, run);
  }
  return doc.Render();
}

std::string FormatRunCsv(const CommissionRun& run) {
  if (run.program) return io::FormatCsv(run.program->series);
  // Not simulated: the header row of the simulator's columns.
  const Simulation empty(run.program_scenario);
  return io::FormatCsv(empty.result().series);
}

}  // namespace bumpless::app
