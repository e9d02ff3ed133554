// `bumpless identify --method equation-error --iv-reference` (and --iv-past) through the real
// executable on a long closed-loop log with noisy sensors (issue 16, the instruments from the
// CLI): the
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
// interval, the verdict is "does not fit" with --zoh as the hint, exit 1. The past-sample
// instruments (--iv-past) on the same log: the library's estimate. About 30 s of CPU: labelled
// slow.
#include <cstdio>
#include <string>
#include <utility>
#include <vector>

#include <gmock/gmock.h>
#include <gtest/gtest.h>
#include <nlohmann/json.hpp>

#include "bumpless/core/simulator.h"
#include "bumpless/identification/identify.h"
#include "bumpless/io/log_reader.h"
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

// The 120 s loop (seed 7) as `bumpless simulate` writes it, in `dir`/loop.csv.
void WriteLoop(const TempDir& dir) {
  const SimulationResult sim = Simulate(identification::testing::RigLoopScenario(7));
  ASSERT_TRUE(sim.ok()) << sim.message;
  WriteText(dir / "loop.csv", io::FormatCsv(sim.series));
}

TEST(ReferenceIvCliTest, TheReferenceInstrumentHoldsTheTruthWhereLeastSquaresExcludesIt) {
  TempDir dir;
  WriteLoop(dir);
  if (HasFatalFailure()) return;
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

// The past-sample instruments from the CLI (`--iv-past 8 --half-window 2 --zoh`) on the same
// log: the instrument echoed in the report and in --json, and the estimate the library's
// (Identify with past_instruments = 8 on the log read back from the CSV), to the last digit of
// the JSON; its robust interval holds the truth (recorded: M 5.851 kg [5.710, 5.993], exit 0: the
// window and filter checks agree, the model fits).
TEST(ReferenceIvCliTest, ThePastSampleInstrumentsFromTheCliAreTheLibrarysEstimate) {
  TempDir dir;
  WriteLoop(dir);
  if (HasFatalFailure()) return;
  const Outcome past =
      Bumpless(dir,
               "identify loop.csv --method equation-error --free M,b,k,F_offset --zoh "
               "--half-window 2 --iv-past 8 --json past.json");
  ASSERT_NE(past.status, 2) << past.err;
  EXPECT_THAT(past.out, HasSubstr("instrumental variables: the raw samples 7 ... 14 samples "
                                  "earlier of y, u, p1, p2 (--iv-past 8)"));
  const auto j = nlohmann::ordered_json::parse(ReadText(dir / "past.json"));
  EXPECT_EQ(j["instrument"]["kind"], "past samples");
  EXPECT_EQ(j["instrument"]["lags"], 8);

  identification::IdentifyOptions o;
  o.method = identification::IdentifyMethod::kEquationError;
  o.free = {"M", "b", "k", "F_offset"};
  o.zoh_force = true;
  o.half_window = 2;
  o.past_instruments = 8;
  const identification::IdentificationResult r =
      identification::Identify(io::ReadTextLog((dir / "loop.csv").string()), o).result;
  ASSERT_TRUE(r.ok()) << r.message;
  for (const auto& [name, truth] : kTruth) {
    const auto& p = j["parameters"][name];
    EXPECT_DOUBLE_EQ(p["estimate"].get<double>(), r.Parameter(name).value) << name;
    EXPECT_DOUBLE_EQ(p["std_error"].get<double>(), r.Parameter(name).std_error) << name;
  }
  const auto& m = j["parameters"]["M"]["robust_ci95"];
  ASSERT_TRUE(m.is_array()) << past.out;
  EXPECT_LE(m[0].get<double>(), 5.9) << past.out;
  EXPECT_GE(m[1].get<double>(), 5.9) << past.out;
  std::printf("--iv-past 8: M %.4g [%.4g, %.4g] kg, status %d\n",
              j["parameters"]["M"]["estimate"].get<double>(), m[0].get<double>(),
              m[1].get<double>(), past.status);
}

}  // namespace
}  // namespace bumpless::app
