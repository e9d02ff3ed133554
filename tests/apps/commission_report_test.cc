// The commissioning report in process, without running the pipeline (issue 17, deliver 4): the
// valve a run assumed or identified (commissioning::CommissionRun::valve) is in report.json (the
// summary's fact and the bench's "valve" table, with the key that set each bench value) and in
// the HTML (the verdict box and the table). The pipeline that fills CommissionRun::valve is
// tested in tests/commissioning; `bumpless commission`'s summary line in commission_test.cc.
#include <limits>
#include <string>

#include <gmock/gmock.h>
#include <gtest/gtest.h>
#include <nlohmann/json.hpp>

#include "bumpless/app/commission.h"
#include "bumpless/app/commission_report.h"
#include "bumpless/io/config.h"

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

}  // namespace
}  // namespace bumpless::app
