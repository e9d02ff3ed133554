// `bumpless identify LOG --free valve_bandwidth` through the real executable (issue 17, deliver
// 4 and its acceptance point "identification"): a 10 s log of a rig with a 150 Hz second-order
// spool (zeta 0.7), written by `bumpless simulate`'s CSV writer from the scenario of
// tests/identification/valve_identification_test.cc (the commissioning moves twice, 1 um and
// 0.1 bar noise fed back, controllers on the nominal static-valve bench), identified from a bench
// file that declares a second-order valve of the datasheet's class at 120 Hz. The bandwidth is
// found within 10 %, the truth inside its 95 % interval (covariance and robust), in the JSON,
// the printed table and --out-bench. ~15 s of CPU: this executable is labelled slow (the rest of
// identify's CLI tests are identify_cli_test.cc, fast).
#include <cstdio>
#include <string>
#include <vector>

#include <gmock/gmock.h>
#include <gtest/gtest.h>
#include <nlohmann/json.hpp>

#include "bumpless/io/config.h"
#include "bumpless/io/csv.h"
#include "bumpless/core/simulator.h"
#include "run_bumpless.h"
#include "synthetic_log.h"
#include "test_files.h"

namespace bumpless::app {
namespace {

using testing::Bumpless;
using ::testing::HasSubstr;
using testing::Outcome;
using testing::ReadText;
using testing::TempDir;
using testing::WriteText;

constexpr double kTrueBandwidth = 150.0;  // [Hz]

Scenario ValvedRig() {
  Scenario s = identification::testing::CommissioningScenario(11);
  s.plant.valve = ValveModel::kSecondOrder;
  s.plant.valve_bandwidth = kTrueBandwidth;
  s.plant.valve_damping = 0.7;
  const std::vector<Segment> once = s.program.segments;
  s.program.segments.insert(s.program.segments.end(), once.begin(), once.end());
  s.simulation.t_end = 10.0;
  return s;
}

constexpr const char* kBench = R"(# the valve class of the datasheet: second order, 120 Hz, zeta 0.7
[plant]
valve = "second_order"
valve_bandwidth = "120 Hz"
valve_damping = 0.7
)";

TEST(IdentifyValveCliTest, FreeValveBandwidthOfA150HzSecondOrderValveWithin10Percent) {
  TempDir dir;
  const SimulationResult run = Simulate(ValvedRig());
  ASSERT_TRUE(run.ok()) << run.message;
  WriteText(dir / "valved.csv", io::FormatCsv(run.series));
  WriteText(dir / "bench.toml", kBench);
  const Outcome r =
      Bumpless(dir,
               "identify valved.csv --bench bench.toml --free k,b,F_C,ra,valve_bandwidth "
               "--json id.json --out-bench identified.toml");
  ASSERT_EQ(r.status, 0) << r.err << r.out;
  std::printf("%s", r.out.c_str());
  const auto json = nlohmann::ordered_json::parse(ReadText(dir / "id.json"));
  const auto& f = json["parameters"]["valve_bandwidth"];
  EXPECT_EQ(f["unit"], "Hz");
  EXPECT_EQ(f["initial"], 120.0);  // from the bench file
  const double estimate = f["estimate"].get<double>();
  EXPECT_NEAR(estimate, kTrueBandwidth, 0.10 * kTrueBandwidth);
  EXPECT_TRUE(f["identifiable"].get<bool>());
  for (const char* interval : {"ci95", "robust_ci95"}) {
    ASSERT_TRUE(f[interval].is_array()) << interval << ": " << f.dump();
    EXPECT_LE(f[interval][0].get<double>(), kTrueBandwidth) << interval;
    EXPECT_GE(f[interval][1].get<double>(), kTrueBandwidth) << interval;
    EXPECT_LT(f[interval][0].get<double>(), estimate) << interval;
    EXPECT_GT(f[interval][1].get<double>(), estimate) << interval;
  }
  // The damping was not free: the bench's.
  EXPECT_EQ(json["fixed"]["valve_damping"]["value"], 0.7);
  EXPECT_EQ(json["fixed"]["valve_damping"]["source"], "bench");
  // The table's name column fits the longest name.
  EXPECT_THAT(r.out, HasSubstr("\nparameter       | estimate           | 95 % CI (covariance)"));
  EXPECT_THAT(r.out, HasSubstr("\nk               | 2"));
  EXPECT_THAT(r.out, HasSubstr("\nvalve_bandwidth | 1"));
  // The bench written back carries the valve model and the estimate.
  const PlantParams identified = io::LoadScenario(dir / "identified.toml").plant;
  EXPECT_EQ(identified.valve, ValveModel::kSecondOrder);
  EXPECT_EQ(identified.valve_bandwidth, estimate);
  EXPECT_EQ(identified.valve_damping, 0.7);
}

}  // namespace
}  // namespace bumpless::app
