// The commissioning report in process, without running the pipeline (issue 17, deliver 4): the
// valve a run assumed or identified (commissioning::CommissionRun::valve) is in report.json (the
// summary's fact and the bench's "valve" table, with the key that set each bench value) and in
// the HTML (the verdict box and the table). The pipeline that fills CommissionRun::valve is
// tested in tests/commissioning; `bumpless commission`'s summary line in commission_test.cc.
#include <algorithm>
#include <cstddef>
#include <limits>
#include <map>
#include <set>
#include <string>
#include <utility>
#include <variant>

#include <gmock/gmock.h>
#include <gtest/gtest.h>
#include <nlohmann/json.hpp>

#include "bumpless/app/commission.h"
#include "bumpless/app/commission_report.h"
#include "bumpless/app/result_json.h"
#include "bumpless/app/run_summary.h"
#include "bumpless/core/policy_comparison.h"
#include "bumpless/core/program.h"
#include "bumpless/core/validation.h"
#include "bumpless/identification/identify.h"
#include "bumpless/identification/log.h"
#include "bumpless/io/config.h"
#include "bumpless/io/log_reader.h"
#include "bumpless/optim/robustness.h"

namespace bumpless::app {
namespace {

using namespace commissioning;
using ::testing::HasSubstr;

constexpr const char* kValvedBench = R"(
[plant]
valve = "second_order"
valve_bandwidth = "120 Hz"
valve_damping = 0.7
)";

/// A record of a run whose steps did not run, with `valve` as the valve it used.
CommissionRecord RecordWith(const CommissionValve& valve) {
  CommissionRecord record;
  record.inputs.bench = io::ReadScenarioString(kValvedBench, "valved.toml");
  record.run.options.bench = record.inputs.bench.scenario;
  record.run.identified = record.inputs.bench.scenario;
  record.run.valve = valve;
  for (int i = 0; i < kCommissionStepCount; ++i) {
    record.run.steps.push_back({static_cast<CommissionStep>(i), StepState::kNotRun, {}});
  }
  return record;
}

nlohmann::json RowOf(const nlohmann::json& table, const std::string& quantity) {
  for (const auto& row : table) {
    if (row["quantity"] == quantity) return row;
  }
  ADD_FAILURE() << "no row " << quantity;
  return {};
}

TEST(CommissionReportValveTest, AnIdentifiedBandwidthAndAnAssumedDampingAreReportedAsSuch) {
  CommissionValve valve;
  valve.model = ValveModel::kSecondOrder;
  valve.bandwidth = {151.25, ValveConstantSource::kIdentified, 141.5, 161.0};
  valve.damping.value = 0.7;
  valve.damping.source = ValveConstantSource::kBench;
  const CommissionRecord record = RecordWith(valve);
  const ReportData data = BuildReportData(record, "test");
  const auto json = nlohmann::json::parse(RenderReportJson(data));

  const std::string line = json["sections"]["summary"]["facts"]["valve"];
  EXPECT_EQ(line,
            "second_order: f_v = 151.25 Hz (identified from the log, 95 % CI [141.5, 161] Hz), "
            "zeta_v = 0.7 (assumed from the bench)");
  const auto& table = json["sections"]["bench"]["tables"]["valve"];
  ASSERT_EQ(table.size(), 3u);
  const auto model = RowOf(table, "valve");
  EXPECT_EQ(model["value"], "second_order");
  EXPECT_EQ(model["origin"], "assumed from the bench");
  EXPECT_EQ(model["source"], "valved.toml:3");
  const auto f = RowOf(table, "valve_bandwidth");
  EXPECT_EQ(f["value"], 151.25);
  EXPECT_EQ(f["unit"], "Hz");
  EXPECT_EQ(f["origin"], "identified from the log");
  EXPECT_EQ(f["ci_lower"], 141.5);
  EXPECT_EQ(f["ci_upper"], 161.0);
  EXPECT_EQ(f["source"], "valved.toml:4");
  const auto zeta = RowOf(table, "valve_damping");
  EXPECT_EQ(zeta["value"], 0.7);
  EXPECT_EQ(zeta["origin"], "assumed from the bench");
  EXPECT_TRUE(zeta["ci_lower"].is_null());
  EXPECT_TRUE(zeta["ci_upper"].is_null());

  const std::string html = RenderReportHtml(data, record);
  EXPECT_THAT(html, HasSubstr("servo-valve (assumed or identified)"));
  EXPECT_THAT(html, HasSubstr("f_v = 151.25 Hz (identified from the log, 95 % CI [141.5, 161] "
                              "Hz), zeta_v = 0.7 (assumed from the bench)"));
  EXPECT_THAT(html, HasSubstr("identified from the log</td>"));
}

TEST(CommissionReportValveTest, AStaticValveHasNoConstants) {
  const CommissionRecord record =
      RecordWith(ValveOf(DefaultPlant(), CommissionSettings{}.free, nullptr));
  const auto json = nlohmann::json::parse(RenderReportJson(BuildReportData(record, "test")));
  EXPECT_EQ(json["sections"]["summary"]["facts"]["valve"], "static (no spool dynamics)");
  const auto& table = json["sections"]["bench"]["tables"]["valve"];
  EXPECT_EQ(RowOf(table, "valve")["value"], "static");
  for (const char* q : {"valve_bandwidth", "valve_damping"}) {
    EXPECT_TRUE(RowOf(table, q)["value"].is_null()) << q;
    EXPECT_EQ(RowOf(table, q)["origin"], "unused by the valve model") << q;
  }
}

// Issue 14, deliver 6: the switch zooms. Every switch of the program (both directions) has a
// zoom with one trace per policy of the comparison, from the comparison's own runs: report.json's
// table switch_zooms gives its window and, over the metrics window, the control-sample trace's
// largest value beside the sub-step peak that the policy table reports; report.html draws it.
TEST(CommissionReportZoomTest, EverySwitchHasAZoomPerPolicyWithTheTablesPeaks) {
  CommissionRecord record = RecordWith(ValveOf(DefaultPlant(), CommissionSettings{}.free, nullptr));
  record.run.program_scenario = DefaultScenario();
  PolicyComparisonOptions options;
  SwitchTraceOptions traces;  // as the pipeline asks (commissioning.cc)
  traces.after = record.run.program_scenario.switching.metrics_window;
  options.traces = traces;
  options.threads = 2;
  record.run.policies = ComparePolicies(record.run.program_scenario, options);
  const std::size_t policies = record.run.policies->size();
  ASSERT_EQ(policies, 6u);  // no tuned widths here

  const ReportData data = BuildReportData(record, "test");
  const auto json = nlohmann::json::parse(RenderReportJson(data));
  const auto& section = json["sections"]["policies"]["tables"];
  const auto& zooms = section["switch_zooms"];
  // Two force phases, each switched to and back: 4 zooms of 6 policies.
  ASSERT_EQ(zooms.size(), 4u * policies);
  std::map<std::string, std::set<std::string>> policies_of;
  // The worst sub-step peak of each policy and direction, from the zoom rows.
  std::map<std::pair<std::string, std::string>, double> worst;
  for (const auto& row : zooms) {
    const std::string zoom = row["zoom"];
    SCOPED_TRACE(zoom + " " + row["policy"].get<std::string>());
    policies_of[zoom].insert(row["policy"].get<std::string>());
    const double t_s = row["t_switch_s"];
    EXPECT_NEAR(row["window_begin_s"].get<double>(), t_s - traces.before, 1e-5 * t_s);
    EXPECT_NEAR(row["window_end_s"].get<double>(), t_s + traces.after, 1e-5 * t_s);
    EXPECT_GE(row["metrics_window_end_s"].get<double>(), t_s + traces.after - 1e-5 * t_s);
    // 50 ms before, 200 ms after, at 1 kHz, the switch sample included.
    EXPECT_EQ(row["samples"], 251);
    for (const char* q : {"force_deviation_N", "velocity_mm_s", "acceleration_m_s2"}) {
      const double trace = row[std::string("trace_peak_") + q];
      const double peak = row[std::string("peak_") + q];
      EXPECT_LE(trace, peak) << q;
      EXPECT_GT(peak, 0.0) << q;
    }
    auto& w = worst[{row["policy"].get<std::string>(), row["direction"].get<std::string>()}];
    w = std::max(w, row["peak_force_deviation_N"].get<double>());
  }
  const std::set<std::string> ids = {"zoom-phase1-s1-s2", "zoom-phase1-s2-s1", "zoom-phase2-s1-s2",
                                     "zoom-phase2-s2-s1"};
  ASSERT_EQ(policies_of.size(), ids.size());
  for (const auto& [zoom, names] : policies_of) {
    EXPECT_TRUE(ids.contains(zoom)) << zoom;
    EXPECT_EQ(names.size(), policies) << zoom;
  }
  // The peaks drawn are the policy table's: its worst switch of each direction.
  for (const auto& row : section["policies"]) {
    const std::string name = row["policy"];
    EXPECT_EQ(row["switch_back_peak_N"].get<double>(), (worst[{name, "S2→S1"}])) << name;
    EXPECT_EQ(row["switch_to_force_peak_N"].get<double>(), (worst[{name, "S1→S2"}])) << name;
  }

  // report.html: per zoom a heading and three charts (F - F_exp, v, a), each with a line of
  // every policy in its legend, and the caption saying what the trace is.
  const std::string html = RenderReportHtml(data, record);
  for (const std::string& id : ids) {
    SCOPED_TRACE(id);
    const std::size_t begin = html.find("id=\"" + id + "\"");
    ASSERT_NE(begin, std::string::npos);
    const std::size_t end =
        std::min(html.find("<h3", begin), html.find("<div class=\"section\"", begin));
    const std::string zoom = html.substr(begin, end - begin);
    std::size_t charts = 0;
    for (std::size_t at = zoom.find("<div class=\"figure\">"); at != std::string::npos;
         at = zoom.find("<div class=\"figure\">", at + 1)) {
      const std::string chart = zoom.substr(at, zoom.find("</div>", at) - at);
      ++charts;
      for (const PolicyRun& p : *record.run.policies) {
        EXPECT_THAT(chart, HasSubstr(">" + p.name + "</text>")) << "chart " << charts;
      }
      EXPECT_THAT(chart, HasSubstr("control-sample trace"));
      EXPECT_THAT(chart, HasSubstr("sub-step peak"));
    }
    EXPECT_EQ(charts, 3u);
  }
}

// An interval cut at a parameter bound is flagged in the identification table (report.json and
// the HTML), as `bumpless identify` prints "LO (bound)" and --json ci95_clipped (issue 16).
TEST(CommissionReportIdentificationTest, AnIntervalCutAtABoundIsFlagged) {
  CommissionRecord record = RecordWith(ValveOf(DefaultPlant(), CommissionSettings{}.free, nullptr));
  identification::IdentificationResult r;
  r.status = identification::IdentificationStatus::kConverged;
  identification::ParameterEstimate k;
  k.name = "k";
  k.unit = "N/m";
  k.free = true;
  k.value = 2500.0;
  k.std_error = 10.0;
  k.ci_lower = 2480.4;
  k.ci_upper = 2519.6;
  k.robust_std_error = 20.0;
  k.robust_ci_lower = 2460.8;
  k.robust_ci_upper = 2539.2;
  k.bounds = {0.0, 1e5};
  identification::ParameterEstimate friction = k;
  friction.name = "F_C";
  friction.unit = "N";
  friction.value = 0.07;
  friction.std_error = 0.04;
  friction.ci_lower = 0.0;  // 0.07 - 1.96 * 0.04 < 0, cut to the bound F_C >= 0
  friction.ci_upper = 0.148;
  friction.ci_clipped = true;
  friction.robust_std_error = 0.08;
  friction.robust_ci_lower = 0.0;
  friction.robust_ci_upper = 0.227;
  friction.robust_ci_clipped = true;
  friction.bounds = {0.0, 1e4};
  r.parameters = {k, friction};
  record.run.identification = r;
  const ReportData data = BuildReportData(record, "test");
  const auto json = nlohmann::json::parse(RenderReportJson(data));
  const auto& rows = json["sections"]["identification"]["tables"]["parameters"];
  ASSERT_EQ(rows.size(), 2u) << rows;
  EXPECT_EQ(rows[0]["parameter"], "k");
  EXPECT_EQ(rows[0]["ci_clipped"], false);
  EXPECT_EQ(rows[0]["covariance_ci_clipped"], false);
  EXPECT_EQ(rows[1]["parameter"], "F_C");
  EXPECT_EQ(rows[1]["ci_lower"], 0.0);
  EXPECT_EQ(rows[1]["ci_clipped"], true);
  EXPECT_EQ(rows[1]["covariance_ci_clipped"], true);
  const std::string html = RenderReportHtml(data, record);
  EXPECT_THAT(html, HasSubstr("robust CI cut at a bound"));
  EXPECT_THAT(html, HasSubstr("covariance CI cut at a bound"));
}

// Issue 16: the identification section's "records" fact, only for a log with joints (the
// default report has none, so the golden report never shows it). data/logs/rig.csv tiled twice
// (the second copy's t shifted so that t stays uniform), identified in process by equation
// error, which estimates over the two records: the fact names the records, that the estimate is
// over them jointly, and the joint's message; the same run on rig.csv alone has no such fact.
TEST(CommissionReportIdentificationTest, ALogWithAJointHasTheRecordsFact) {
  const identification::Log rig = io::ReadTextLog(BUMPLESS_DATA_DIR "/logs/rig.csv");
  identification::Log tiled = rig;
  tiled.source = "tiled rig.csv";
  const double shift = static_cast<double>(rig.size()) * rig.dt;
  for (int c = 0; c < identification::kNumChannels; ++c) {
    const auto channel = static_cast<identification::Channel>(c);
    const std::vector<double>& from = rig.data(channel);
    std::vector<double>& to = tiled.data(channel);
    const std::size_t n = to.size();
    to.insert(to.end(), from.begin(), from.end());
    if (channel == identification::Channel::kT) {
      for (std::size_t i = n; i < to.size(); ++i) to[i] += shift;
    }
  }
  tiled.line.clear();
  identification::ValidateLog(tiled, 0.01, 10);
  identification::IdentifyOptions o;
  o.method = identification::IdentifyMethod::kEquationError;
  o.bench = io::LoadScenario(BUMPLESS_DATA_DIR "/logs/rig.toml").plant;
  o.windows = 0;
  o.filter_check = 0;
  const auto fact_of = [&](const identification::Log& log) {
    CommissionRecord record =
        RecordWith(ValveOf(DefaultPlant(), CommissionSettings{}.free, nullptr));
    record.inputs.log = log;
    record.run.identification = identification::Identify(log, o).result;
    const auto json = nlohmann::json::parse(RenderReportJson(BuildReportData(record, "test")));
    const auto& facts = json["sections"]["identification"]["facts"];
    return std::pair{record.run.identification->discontinuities,
                     facts.contains("records") ? facts["records"].get<std::string>() : ""};
  };
  const auto [joints, fact] = fact_of(tiled);
  ASSERT_EQ(joints.size(), 1u);
  EXPECT_EQ(fact, "2 records (estimated over them jointly): " + joints[0].message);
  EXPECT_TRUE(joints[0].message.starts_with(
      "tiled rig.csv:8027: the log has a discontinuity at t = 8.026 s: position moves 38.6 um"))
      << joints[0].message;
  const auto [none, no_fact] = fact_of(rig);
  EXPECT_TRUE(none.empty());
  EXPECT_EQ(no_fact, "");
}

// Issue 12, one JSON form per result type: simulate --json and the report's program tables
// write a SwitchEvent, PhaseMetrics and DeadZoneDecision through result_json.h; the report's mm
// columns are the same numbers times 1e3.
TEST(ResultJsonTest, SimulateAndTheReportWriteTheSameForm) {
  CommissionRecord record = RecordWith(ValveOf(DefaultPlant(), CommissionSettings{}.free, nullptr));
  record.run.program_scenario = DefaultScenario();
  record.run.program = Simulate(record.run.program_scenario);
  const SimulationResult& r = *record.run.program;
  ASSERT_TRUE(r.ok()) << r.message;
  const auto simulate = nlohmann::json::parse(FormatResultJson(r, {"default", "run.csv", ""}));
  const auto report = nlohmann::json::parse(RenderReportJson(BuildReportData(record, "test")));
  const auto& tables = report["sections"]["program"]["tables"];
  ASSERT_EQ(simulate["switches"].size(), r.switches.size());
  ASSERT_EQ(tables["switches"].size(), r.switches.size());
  for (std::size_t i = 0; i < r.switches.size(); ++i) {
    const nlohmann::json form = nlohmann::json::parse(ToJson(r.switches[i]).dump());
    EXPECT_EQ(simulate["switches"][i], form);
    const auto& row = tables["switches"][i];
    EXPECT_EQ(row["t_s"], std::get<double>(ReportNumber(form["t_s"].get<double>())));
    EXPECT_EQ(row["peak_velocity_mm_s"],
              std::get<double>(ReportNumber(form["peak_velocity_m_s"].get<double>() * 1e3)));
    EXPECT_EQ(row["position_error_mm"],
              std::get<double>(ReportNumber(form["position_error_m"].get<double>() * 1e3)));
    EXPECT_EQ(row["peak_force_deviation_N"],
              std::get<double>(ReportNumber(form["peak_force_deviation_N"].get<double>())));
  }
  ASSERT_EQ(tables["dead_zones"].size(), r.dead_zones.size());
  for (std::size_t i = 0; i < r.dead_zones.size(); ++i) {
    const nlohmann::json form = nlohmann::json::parse(ToJson(r.dead_zones[i]).dump());
    EXPECT_EQ(simulate["dead_zones"][i], form);
    EXPECT_EQ(tables["dead_zones"][i]["y0_mm"],
              std::get<double>(ReportNumber(form["y0_m"].get<double>() * 1e3)));
  }
  ASSERT_EQ(tables["phases"].size(), r.phases.size());
  for (std::size_t i = 0; i < r.phases.size(); ++i) {
    EXPECT_EQ(simulate["phases"][i], nlohmann::json::parse(ToJson(r.phases[i]).dump()));
  }
}

// The robustness section (issue 18, deliver 4): only when the study ran; the probability per
// switch with its interval, the worst cases with their drawn parameters, the samples and the
// seed, and the robust width per phase next to the analytic and minimal ones.
TEST(CommissionReportRobustnessTest, TheSectionCarriesTheProbabilitiesTheWorstCaseAndTheSamples) {
  CommissionRecord record = RecordWith(ValveOf(DefaultPlant(), CommissionSettings{}.free, nullptr));
  const auto without = nlohmann::json::parse(RenderReportJson(BuildReportData(record, "test")));
  EXPECT_FALSE(without["sections"].contains("robustness"));

  optim::RobustnessOptions o;
  o.scenario = DefaultScenario();
  o.box = {{"k", 700.0, 1300.0}};
  o.samples = 6;
  o.seed = 7;
  o.worst_cases = 2;
  CommissionRobustness rb;
  rb.target = 0.2;
  rb.study = optim::StudyRobustness(o);
  rb.message = "study message";
  const int phases = CountForcePhases(o.scenario.program);
  for (int p = 0; p < phases; ++p) {
    optim::RobustWidth w;
    w.phase = p;
    w.found = p == 0;
    w.width = 0.5 + 0.125 * p;
    w.exceedances = static_cast<std::size_t>(p);
    w.interval =
        optim::BinomialInterval(w.exceedances, o.samples, 0.95, optim::IntervalMethod::kWilson);
    w.evaluations = 3 + p;
    w.message = p == 0 ? "found" : "not met";
    rb.widths.push_back(w);
    rb.analytic_widths.push_back(0.25 + 0.125 * p);
    rb.minimal_widths.push_back(p == 0 ? 0.375 : std::numeric_limits<double>::quiet_NaN());
  }
  record.run.robustness = rb;
  const ReportData data = BuildReportData(record, "test");
  const auto json = nlohmann::json::parse(RenderReportJson(data));
  ASSERT_TRUE(json["sections"].contains("robustness"));
  const auto& section = json["sections"]["robustness"];
  const optim::RobustnessResult& r = *rb.study;
  EXPECT_EQ(section["facts"]["samples"], 6);
  EXPECT_EQ(section["facts"]["seed"], 7);
  EXPECT_EQ(section["facts"]["target"], 0.2);
  EXPECT_EQ(section["facts"]["message"], "study message");
  EXPECT_EQ(section["facts"]["failed_runs"], r.failed_runs);
  const auto& switches = section["tables"]["switches"];
  ASSERT_EQ(switches.size(), r.switches.size());
  for (std::size_t i = 0; i < r.switches.size(); ++i) {
    const optim::SwitchRobustness& sw = r.switches[i];
    EXPECT_EQ(switches[i]["switch"], sw.id.name);
    EXPECT_EQ(switches[i]["exceedances"], sw.exceedances);
    EXPECT_NEAR(switches[i]["probability"].get<double>(), static_cast<double>(sw.exceedances) / 6.0,
                1e-9);
    // The report's numbers are rounded once to kReportDigits (ReportNumber).
    EXPECT_EQ(switches[i]["interval_lo"].get<double>(),
              std::get<double>(ReportNumber(sw.interval.lo)));
    EXPECT_EQ(switches[i]["interval_hi"].get<double>(),
              std::get<double>(ReportNumber(sw.interval.hi)));
  }
  const auto& worst = section["tables"]["worst_cases"];
  ASSERT_EQ(worst.size(), 2u);
  for (std::size_t i = 0; i < worst.size(); ++i) {
    EXPECT_EQ(worst[i]["sample"], r.worst[i].index);
    EXPECT_EQ(worst[i]["seed"], std::to_string(r.worst[i].seed));
    EXPECT_EQ(worst[i]["k_N_m"].get<double>(),
              std::get<double>(ReportNumber(r.worst[i].parameters[0])));
    EXPECT_EQ(worst[i]["switch"],
              r.switches[static_cast<std::size_t>(r.worst[i].worst_switch)].id.name);
  }
  const auto& widths = section["tables"]["robust_dead_zone"];
  ASSERT_EQ(widths.size(), static_cast<std::size_t>(phases));
  for (int p = 0; p < phases; ++p) {
    const auto& row = widths[static_cast<std::size_t>(p)];
    EXPECT_EQ(row["phase"], p + 1);
    EXPECT_EQ(row["robust_width_s"], rb.widths[static_cast<std::size_t>(p)].width);
    EXPECT_EQ(row["analytic_width_s"], rb.analytic_widths[static_cast<std::size_t>(p)]);
    EXPECT_EQ(row["robust_found"], p == 0);
    EXPECT_EQ(row["sample_sets"], 3 + p);
  }
  EXPECT_TRUE(widths.size() < 2 || widths[1]["minimal_width_s"].is_null());
  const std::string html = RenderReportHtml(data, record);
  EXPECT_THAT(html, HasSubstr("id=\"robustness\""));
  EXPECT_THAT(html, HasSubstr("k [N/m]"));
}

TEST(CommissionReportRobustnessTest, TheCommissionTableSetsTheStudyAndNamesABadKey) {
  const io::ScenarioFile f = io::ReadScenarioString(
      "[commission]\nrobust_target = 0.05\nrobust_samples = 300\nrobust_confidence = 0.9\n",
      "spec.toml");
  EXPECT_EQ(f.commission.robust_target, 0.05);
  EXPECT_EQ(f.commission.robust_samples, 300u);
  EXPECT_EQ(f.commission.robust_confidence, 0.9);
  EXPECT_EQ(f.sources.at("commission.robust_samples").line, 3);
  EXPECT_EQ(io::ReadScenarioString("", "empty.toml").commission.robust_target, 0.0);  // no study
  const auto error = [](const std::string& toml) {
    try {
      io::ReadScenarioString(toml, "spec.toml");
    } catch (const io::ConfigError& e) {
      return std::string(e.what());
    }
    return std::string("no error");
  };
  EXPECT_EQ(error("[commission]\nrobust_target = 1.5\n"),
            "spec.toml:2: commission.robust_target: must be in ]0, 1[ (0: no study) (got 1.5)");
  EXPECT_EQ(error("[commission]\nrobust_samples = 0\n"),
            "spec.toml:2: commission.robust_samples: must be >= 1 (got 0)");
  EXPECT_EQ(error("[commission]\nrobust_confidence = 1\n"),
            "spec.toml:2: commission.robust_confidence: must be in ]0, 1[ (got 1)");
  // The library's own check names the settings' field.
  CommissionSettings settings;
  settings.robust_target = -0.1;
  try {
    Validate(settings, DefaultScenario(), "settings");
    ADD_FAILURE() << "no exception";
  } catch (const FieldError& e) {
    EXPECT_EQ(e.path(), "settings.robust_target");
  }
}

}  // namespace
}  // namespace bumpless::app
