#include "bumpless/app/run_summary.h"

#include <string>

#include <gmock/gmock.h>
#include <gtest/gtest.h>
#include <nlohmann/json.hpp>

namespace bumpless::app {
namespace {

using ::testing::HasSubstr;

SimulationResult SampleResult() {
  SimulationResult r;
  r.status = SimulationStatus::kCompleted;
  r.message = "completed at t = 3 s";
  r.seed = 7;
  SwitchEvent to_force;
  to_force.index = 0;
  to_force.t = 2.1;
  to_force.from = Mode::kPosition;
  to_force.to = Mode::kForce;
  to_force.reason = SwitchReason::kForceSegmentStart;
  to_force.peak_force_deviation = 0.25;
  to_force.window_complete = true;
  SwitchEvent back;
  back.index = 1;
  back.t = 8.6;
  back.from = Mode::kForce;
  back.to = Mode::kPosition;
  back.reason = SwitchReason::kDeadZoneElapsed;
  back.dead_zone = 0.5;
  back.peak_force_deviation = 0.75;
  back.window_complete = true;
  r.switches = {to_force, back};
  r.phases = {PhaseMetrics{0, Mode::kPosition, 0.0, 2.1, 1e-6, 3e-6},
              PhaseMetrics{1, Mode::kForce, 2.1, 8.6, 0.1, 0.4}};
  r.dead_zones = {DeadZoneDecision{.phase = 0,
                                   .t_zm = 8.1,
                                   .y_sp = 0.05,
                                   .y0 = 1e-5,
                                   .v0 = -2e-4,
                                   .e_F0 = 0.3,
                                   .width = 0.5,
                                   .feasible = true,
                                   .detail = "T_res from y0, v0"}};
  return r;
}

TEST(RunSummaryTest, TextListsStatusOutputsEventsPhasesAndDeadZones) {
  const std::string text =
      FormatSummary(SampleResult(), RunInfo{"data/programs/default.toml", "run.csv", "run.json"});
  EXPECT_THAT(text, HasSubstr("status     completed: completed at t = 3 s\n"));
  EXPECT_THAT(text, HasSubstr("scenario   data/programs/default.toml\n"));
  EXPECT_THAT(text, HasSubstr("csv        run.csv\n"));
  EXPECT_THAT(text, HasSubstr("json       run.json\n"));
  EXPECT_THAT(text, HasSubstr("switch events (2)\n"));
  EXPECT_THAT(text, HasSubstr("  1     0    8.6000    force position          0.5         0.75"));
  EXPECT_THAT(text, HasSubstr("dead zone elapsed\n"));
  EXPECT_THAT(text, HasSubstr("phases (2)"));
  EXPECT_THAT(text, HasSubstr("dead zones (1)"));
  EXPECT_THAT(text, HasSubstr("T_res from y0, v0"));
  // Deterministic.
  EXPECT_EQ(text, FormatSummary(SampleResult(),
                                RunInfo{"data/programs/default.toml", "run.csv", "run.json"}));
}

TEST(RunSummaryTest, FailedRunShowsTheEventTime) {
  SimulationResult r = SampleResult();
  r.status = SimulationStatus::kDiverged;
  r.message = "non-finite state";
  r.t_event = 1.25;
  const std::string text = FormatSummary(r, RunInfo{"x.toml", "run.csv", ""});
  EXPECT_THAT(text, HasSubstr("status     diverged: non-finite state\nt_event    1.25 s\n"));
  EXPECT_THAT(text, ::testing::Not(HasSubstr("json ")));
}

TEST(RunSummaryTest, JsonCarriesEventsMetricsAndStatus) {
  SimulationResult r = SampleResult();
  r.switches[0].position_error = std::nan("");
  const nlohmann::json j =
      nlohmann::json::parse(FormatResultJson(r, RunInfo{"s.toml", "run.csv", "run.json"}));
  EXPECT_EQ(j["status"], "completed");
  EXPECT_EQ(j["seed"], 7);
  EXPECT_EQ(j["scenario"], "s.toml");
  EXPECT_EQ(j["csv"], "run.csv");
  ASSERT_EQ(j["switches"].size(), 2u);
  EXPECT_EQ(j["switches"][1]["from"], "force");
  EXPECT_EQ(j["switches"][1]["to"], "position");
  EXPECT_EQ(j["switches"][1]["t_s"], 8.6);
  EXPECT_EQ(j["switches"][1]["dead_zone_s"], 0.5);
  EXPECT_TRUE(j["switches"][0]["position_error_m"].is_null()) << "NaN becomes null";
  ASSERT_EQ(j["phases"].size(), 2u);
  EXPECT_EQ(j["phases"][1]["mode"], "force");
  // The unit in the key, by mode: N under force, m under position, and no "unit" key.
  EXPECT_EQ(j["phases"][1]["max_error_N"], 0.4);
  EXPECT_FALSE(j["phases"][1].contains("max_error_m"));
  EXPECT_TRUE(j["phases"][0].contains("max_error_m"));
  EXPECT_TRUE(j["phases"][0].contains("rms_error_m"));
  EXPECT_FALSE(j["phases"][0].contains("unit"));
  ASSERT_EQ(j["dead_zones"].size(), 1u);
  EXPECT_EQ(j["dead_zones"][0]["v0_m_s"], -2e-4);
  EXPECT_EQ(j["dead_zones"][0]["feasible"], true);
}

TEST(RunSummaryTest, ASwitchWhoseWindowTheRunDidNotSeeHasNullPeaks) {
  SimulationResult r = SampleResult();
  r.status = SimulationStatus::kLeftPhysicalDomain;
  r.switches[1].window_complete = false;  // the run ended inside the switch-back's window
  const nlohmann::json j =
      nlohmann::json::parse(FormatResultJson(r, RunInfo{"s.toml", "run.csv", "run.json"}));
  EXPECT_EQ(j["switches"][0]["peak_force_deviation_N"], 0.25);
  for (const char* key : {"peak_force_deviation_N", "peak_velocity_m_s", "acceleration_jump_m_s2",
                          "peak_acceleration_m_s2", "peak_jerk_m_s3"}) {
    EXPECT_TRUE(j["switches"][1][key].is_null()) << key;
  }
  EXPECT_EQ(j["switches"][1]["window_complete"], false);
  const std::string text = FormatSummary(r, RunInfo{"x.toml", "run.csv", ""});
  EXPECT_THAT(text, HasSubstr("  1     0    8.6000    force position          0.5          n/a"));
}

}  // namespace
}  // namespace bumpless::app
