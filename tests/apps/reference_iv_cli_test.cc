// `bumpless identify --method equation-error --iv-reference` through the real executable on a
// long closed-loop log with noisy sensors (issue 16, the reference instrument from the CLI): the
// rig of data/logs/rig.toml (no dry friction, k = 2500 N/m, b = 140 N s/m, M = 5.9 kg, ra 10 %
// below the controllers' model), its program repeated 15 times (120 s at 1 kHz), 1 um / 0.1 bar
// sensor noise fed back to the controllers (seed 7), written by `bumpless simulate`'s CSV writer
// (its y_d column is the reference the controllers tracked), the scenario of
// tests/identification/closed_loop_test.cc.
//
// Least squares: M 8.06 kg, its intervals exclude the truth (the noise fed back). The reference
// IV with --zoh (the controller runs at the log's rate): every robust interval printed holds the
// truth, M's among them (closed_loop_test: 6.09 [5.57, 6.61] kg). The reference IV with the
// sample kernel (no --zoh): the kernel's sampled-data bias, which no instrument removes, is found
// by the force-sampling check (M 4.81 -> 6.09 kg with the ZOH average): M gets no robust
// interval, the verdict is "does not fit" with --zoh as the hint, exit 1. About 20 s of CPU:
// labelled slow.
#include <cstdio>
#include <string>
#include <utility>
#include <vector>

#include <gmock/gmock.h>
#include <gtest/gtest.h>
#include <nlohmann/json.hpp>

#include "bumpless/core/simulator.h"
#include "bumpless/io/csv.h"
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

constexpr std::pair<const char*, double> kTruth[] = {
    {"M", 5.9}, {"b", 140.0}, {"k", 2500.0}, {"F_offset", 0.0}};

TEST(ReferenceIvCliTest, TheReferenceInstrumentHoldsTheTruthWhereLeastSquaresExcludesIt) {
  Scenario s = identification::testing::CommissioningScenario(7);
  s.plant.F_C = s.plant.F_S = 0.0;  // data/logs/rig.toml
  const std::vector<Segment> once = s.program.segments;
  for (int r = 1; r < 15; ++r) {
    s.program.segments.insert(s.program.segments.end(), once.begin(), once.end());
  }
  const SimulationResult sim = Simulate(s);
  ASSERT_TRUE(sim.ok()) << sim.message;
  TempDir dir;
  WriteText(dir / "loop.csv", io::FormatCsv(sim.series));
  const std::string base = "identify loop.csv --method equation-error --free M,b,k,F_offset";

  const Outcome ls = Bumpless(dir, base + " --json ls.json");
  ASSERT_EQ(ls.status, 1) << ls.err << ls.out;
  const auto l = nlohmann::ordered_json::parse(ReadText(dir / "ls.json"));
  const auto& ls_m = l["parameters"]["M"]["ci95"];
  ASSERT_TRUE(ls_m.is_array()) << ls.out;
  EXPECT_GT(ls_m[0].get<double>(), 5.9) << ls.out;

  const Outcome zoh = Bumpless(dir, base + " --iv-reference --zoh --json zoh.json");
  ASSERT_NE(zoh.status, 2) << zoh.err;
  EXPECT_THAT(zoh.out, HasSubstr("instrumental variables: the reference position y_d"));
  const auto z = nlohmann::ordered_json::parse(ReadText(dir / "zoh.json"));
  EXPECT_EQ(z["instrument"]["kind"], "reference");
  EXPECT_FALSE(z["sampling_check"]["run"].get<bool>());  // --zoh: nothing to compare with
  ASSERT_TRUE(z["parameters"]["M"]["robust_ci95"].is_array()) << zoh.out;
  for (const auto& [name, truth] : kTruth) {
    const auto& ci = z["parameters"][name]["robust_ci95"];
    if (ci.is_null()) continue;
    EXPECT_LE(ci[0].get<double>(), truth) << name << "\n" << zoh.out;
    EXPECT_GE(ci[1].get<double>(), truth) << name << "\n" << zoh.out;
  }

  const Outcome kernel = Bumpless(dir, base + " --iv-reference --json kernel.json");
  ASSERT_EQ(kernel.status, 1) << kernel.err << kernel.out;
  const auto k = nlohmann::ordered_json::parse(ReadText(dir / "kernel.json"));
  EXPECT_TRUE(k["sampling_check"]["run"].get<bool>());
  EXPECT_FALSE(k["sampling_check"]["consistent"].get<bool>());
  EXPECT_FALSE(k["parameters"]["M"]["sampling_agree"].get<bool>());
  EXPECT_TRUE(k["parameters"]["M"]["robust_ci95"].is_null());
  EXPECT_THAT(kernel.out, HasSubstr("sampling check fails"));
  EXPECT_THAT(kernel.out, HasSubstr("(--zoh)"));
  for (const auto& [name, truth] : kTruth) {
    const auto& ci = k["parameters"][name]["robust_ci95"];
    if (ci.is_null()) continue;
    EXPECT_LE(ci[0].get<double>(), truth) << name << "\n" << kernel.out;
    EXPECT_GE(ci[1].get<double>(), truth) << name << "\n" << kernel.out;
  }
  std::printf("least squares M %.4g kg; reference IV --zoh M %.4g [%.4g, %.4g] kg; kernel %.4g\n",
              l["parameters"]["M"]["estimate"].get<double>(),
              z["parameters"]["M"]["estimate"].get<double>(),
              z["parameters"]["M"]["robust_ci95"][0].get<double>(),
              z["parameters"]["M"]["robust_ci95"][1].get<double>(),
              k["parameters"]["M"]["estimate"].get<double>());
}

}  // namespace
}  // namespace bumpless::app
