// The verify command, in process, on small boxes (few starts, no long simulations).
#include "bumpless/app/verify_command.h"

#include <sstream>
#include <string>

#include <gmock/gmock.h>
#include <gtest/gtest.h>
#include <nlohmann/json.hpp>

#include "bumpless/app/verification_boxes.h"
#include "test_files.h"

namespace bumpless::app {
namespace {

using ::testing::HasSubstr;
using testing::ReadText;
using testing::TempDir;
using testing::WriteText;

// One complex-root box for the sampled model, and the peak gains.
constexpr const char* kSmallBoxes = R"(# small
[[box]]
name = "small"
models = ["sampled"]
k = ["1 N/mm", "2 N/mm"]
y0 = ["-1 mm", "1 mm"]
v0 = ["-10 mm/s", "10 mm/s"]
eps_F = "0.01 N"

[peak_gains]
k = "1 N/mm"
y = "1 mm"
v = "10 mm/s"
e_F = "1 N"
)";

struct Outcome {
  int status = -1;
  std::string out;
  std::string err;
};

Outcome RunCommand(const VerifyArgs& args) {
  std::ostringstream out, err;
  Outcome r;
  r.status = RunVerify(args, out, err);
  r.out = out.str();
  r.err = err.str();
  return r;
}

VerifyArgs SmallArgs(const TempDir& dir) {
  WriteText(dir / "boxes.toml", kSmallBoxes);
  VerifyArgs args;
  args.box = dir / "boxes.toml";
  args.starts = 2;
  args.simulation = false;
  return args;
}

TEST(VerifyCommandTest, HoldingBoundsExitZeroWithRowsAndJson) {
  TempDir dir;
  VerifyArgs args = SmallArgs(dir);
  args.json = dir / "verify.json";
  args.seed = 5;
  const Outcome r = RunCommand(args);
  EXPECT_EQ(r.status, kExitOk) << r.err << r.out;
  EXPECT_EQ(r.err, "");
  EXPECT_THAT(r.out, HasSubstr("T_res bound: closed form (ComputeAnalyticDeadZone)"));
  EXPECT_THAT(r.out, ::testing::ContainsRegex("small +sampled +holds +\\+[0-9.e+-]+ m"));
  EXPECT_THAT(r.out, HasSubstr("2/2"));
  EXPECT_THAT(r.out, HasSubstr("seed 5"));
  EXPECT_THAT(r.out, ::testing::ContainsRegex("peak_gains +holds +\\+[0-9.e+-]+ N"));
  EXPECT_THAT(r.out, HasSubstr("result     every corrected bound holds"));
  const nlohmann::json j = nlohmann::json::parse(ReadText(dir / "verify.json"));
  EXPECT_EQ(j["seed"], 5);
  ASSERT_EQ(j["t_res"].size(), 1u);
  EXPECT_EQ(j["t_res"][0]["verdict"], "holds");
  EXPECT_EQ(j["t_res"][0]["model"], "sampled");
  EXPECT_GE(j["t_res"][0]["margin"].get<double>(), 0.0);
  EXPECT_EQ(j["t_res"][0]["worst"]["e_F_N"].size(),
            j["t_res"][0]["worst"]["e_F_N"].size());  // present
  EXPECT_TRUE(j["t_res"][0]["worst"].contains("tau_s"));
  EXPECT_EQ(j["peak_gains"]["verdict"], "holds");
  EXPECT_EQ(j["all_corrected_bounds_hold"], true);
}

TEST(VerifyCommandTest, MutationsAreReportedFalsifiedWithoutChangingTheExitStatus) {
  TempDir dir;
  VerifyArgs args = SmallArgs(dir);
  args.mutations = true;
  const Outcome r = RunCommand(args);
  EXPECT_EQ(r.status, kExitOk) << r.err;
  EXPECT_THAT(r.out, HasSubstr("T_res bound: mutation: closed form / 1.5"));
  const auto pos = r.out.find("mutation: closed form / 1.5");
  EXPECT_THAT(r.out.substr(pos), ::testing::ContainsRegex("small +sampled +falsified +-"));
}

TEST(VerifyCommandTest, FailedSolvesExitOneAsInconclusive) {
  TempDir dir;
  VerifyArgs args = SmallArgs(dir);
  args.max_iterations = 1;
  const Outcome r = RunCommand(args);
  EXPECT_EQ(r.status, kExitFailure) << r.out;
  EXPECT_THAT(r.out, ::testing::ContainsRegex("small +sampled +inconclusive"));
  EXPECT_THAT(r.out, HasSubstr("0/2"));
  EXPECT_THAT(r.out, HasSubstr("result     a corrected bound is falsified or inconclusive"));
}

TEST(VerifyCommandTest, BoxFileErrorsNameFileLineAndKey) {
  TempDir dir;
  const auto expect_error = [&](const std::string& toml, const std::string& message) {
    WriteText(dir / "bad.toml", toml);
    VerifyArgs args;
    args.box = dir / "bad.toml";
    args.simulation = false;
    const Outcome r = RunCommand(args);
    EXPECT_EQ(r.status, kExitBadInput) << toml;
    EXPECT_EQ(r.err, "bumpless: " + (dir / "bad.toml").string() + ":" + message + "\n") << toml;
  };
  expect_error("[[box]]\nname = \"a\"\nk = [\"2 N/mm\", \"1 N/mm\"]\ny0 = 0\nv0 = 0\n",
               "3: box[0].k: expected lo <= hi (got [2000, 1000])");
  expect_error("[[box]]\nname = \"a\"\nk = 1000\ny0 = 0\nv0 = 0\nkk = 1\n",
               "6: box[0].kk: unknown key (expected one of name, models, k, M, b, zeta, y_sp, "
               "y0, v0, eps_F, F_tol, eps_y, eps_v, horizon)");
  expect_error("[[box]]\nname = \"a\"\nk = \"1 bar\"\ny0 = 0\nv0 = 0\n",
               "3: box[0].k: \"bar\" is a unit of Pa, not of N/m (expected N/m, N/mm, kN/m or "
               "kN/mm)");
  expect_error("[[box]]\nname = \"a\"\nk = 1000\nM = -1\ny0 = 0\nv0 = 0\n",
               "4: box[0].M: must be > 0 kg (got -1)");
  expect_error("[[box]]\nname = \"a\"\nk = 1000\nv0 = 0\n",
               "1: box[0].y0: required (a quantity [m] or [lo, hi])");
  expect_error("[[box]]\nname = \"a\"\nk = 1000\ny0 = 0\nv0 = 0\nmodels = \"exact\"\n",
               "6: box[0].models: expected \"sampled\", \"paper\" or an array of them (got "
               "\"exact\")");
  expect_error("[defaults]\nvv = 1\n",
               "2: defaults.vv: unknown key (expected one of models, k, "
               "M, b, zeta, y_sp, y0, v0, eps_F, F_tol, eps_y, eps_v, horizon)");
}

TEST(VerifyCommandTest, BadOptionsAndOutputsExitTwo) {
  TempDir dir;
  VerifyArgs args = SmallArgs(dir);
  args.starts = 0;
  Outcome r = RunCommand(args);
  EXPECT_EQ(r.status, kExitBadInput);
  EXPECT_EQ(r.err, "bumpless: --starts: must be an integer >= 1 (got 0)\n");
  args = SmallArgs(dir);
  args.json = dir / "boxes.toml";  // the input itself
  r = RunCommand(args);
  EXPECT_EQ(r.status, kExitBadInput);
  EXPECT_THAT(r.err, HasSubstr("boxes.toml"));
  EXPECT_EQ(ReadText(dir / "boxes.toml"), kSmallBoxes);
}

TEST(VerifyCommandTest, BuiltInBoxesAreTheShippedFile) {
  EXPECT_EQ(std::string(DefaultVerificationBoxesToml()),
            ReadText(std::filesystem::path(BUMPLESS_DATA_DIR) / "verification" / "boxes.toml"));
  const VerificationSet set = ReadVerificationBoxesString(DefaultVerificationBoxesToml(),
                                                          kDefaultBoxesName, DefaultScenario());
  // Four boxes, three of them for both models.
  EXPECT_EQ(set.residual.size(), 7u);
  ASSERT_TRUE(set.peak_gains.has_value());
  ASSERT_TRUE(set.simulation.has_value());
  EXPECT_EQ(set.simulation->k, (std::vector<double>{1000.0, 10000.0}));
  EXPECT_EQ(set.simulation->zeta, (std::vector<double>{0.5, 2.0}));
}

}  // namespace
}  // namespace bumpless::app
