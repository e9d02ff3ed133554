// `bumpless verify` on a friction box (issue 14: friction boxes in the verify command): the
// time-to-rest bound of the friction analysis (friction.h) is attacked by Ipopt over F_C and
// F_S - F_C (verifier_friction.h) and reported with its verdict, beside a deliberately weakened
// copy (--mutations: a third of the bound), which must be falsified. In process through
// RunVerify, the command's own entry point. Slow: the search integrates the stiff friction law
// (about 1 min of CPU with 2 starts).
#include <sstream>
#include <string>

#include <gmock/gmock.h>
#include <gtest/gtest.h>
#include <nlohmann/json.hpp>

#include "bumpless/app/command.h"
#include "bumpless/app/verify_command.h"
#include "test_files.h"

namespace bumpless::app {
namespace {

using ::testing::ContainsRegex;
using ::testing::HasSubstr;
using testing::ReadText;
using testing::TempDir;
using testing::WriteText;

// The box of verifier_friction_test (loads of the bench's size, up to 7 N of dry friction,
// under-damped), with its search options.
constexpr const char* kFrictionBoxes = R"(# friction
[[friction_box]]
name = "under-damped"
k = ["1 N/mm", "10 N/mm"]
M = ["4 kg", "8 kg"]
zeta = [0.2, 0.9]
F_C = ["0 N", "5 N"]
static_excess = ["0 N", "2 N"]
y0 = ["-10 mm", "10 mm"]
v0 = ["-100 mm/s", "100 mm/s"]
v_t = "2 mm/s"
eps_y = "0.5 mm"
eps_v = "10 mm/s"
eps_F = "0.05 N"
horizon = "0.5 s"
intervals = 8
max_iterations = 15
max_step = "0.2 ms"
)";

TEST(VerifyFrictionCliTest, FrictionBoxesGetAVerdictAndTheWeakenedBoundIsFalsified) {
  TempDir dir;
  WriteText(dir / "friction.toml", kFrictionBoxes);
  VerifyArgs args;
  args.box = dir / "friction.toml";
  args.json = dir / "verify.json";
  args.starts = 2;
  args.seed = 14;
  args.mutations = true;
  args.simulation = false;
  std::ostringstream out, err;
  const int status = RunVerify(args, out, err);
  const std::string text = out.str();
  std::cout << text;
  EXPECT_EQ(err.str(), "");
  EXPECT_THAT(text, HasSubstr("friction bound: time to rest band (TimeToRestBand)"));
  EXPECT_THAT(text, HasSubstr("friction bound: mutation: time to rest band / 3"));
  const nlohmann::json j = nlohmann::json::parse(ReadText(dir / "verify.json"));
  ASSERT_EQ(j["friction"].size(), 2u);
  const nlohmann::json& real = j["friction"][0];
  const nlohmann::json& weak = j["friction"][1];
  EXPECT_EQ(real["box"], "under-damped");
  EXPECT_EQ(real["corrected"], true);
  EXPECT_EQ(real["seed"], 14);
  EXPECT_EQ(real["F_C_N"][1], 5.0);
  EXPECT_EQ(real["F_S_minus_F_C_N"][1], 2.0);
  // The real bound holds: every solve converged (Ipopt, then the derivative-free polish where
  // Ipopt ends short of its tolerance on this non-smooth problem), and the exit status is 0.
  EXPECT_EQ(real["verdict"], "holds") << real.dump(2);
  EXPECT_EQ(status, kExitOk);
  EXPECT_EQ(j["all_corrected_bounds_hold"], true);
  EXPECT_EQ(real["solves_converged"], real["solves"]);
  EXPECT_GT(real["solves_polished"].get<int>(), 0);
  EXPECT_THAT(text, ContainsRegex("under-damped +0\\.\\.5 +holds +.* 8/8 "));
  // The weakened bound is falsified, with a confirmed negative margin, and does not set the
  // exit status.
  EXPECT_EQ(weak["corrected"], false);
  EXPECT_EQ(weak["verdict"], "falsified") << weak.dump(2);
  const std::string margin =
      weak["worst"]["component"] == "position" ? "margin_m" : "margin_m_per_s";
  EXPECT_LT(weak[margin].get<double>(), 0.0);
  EXPECT_GE(weak["worst"]["tau_s"].get<double>(), weak["worst"]["T_bound_s"].get<double>());
  EXPECT_GE(weak["worst"]["F_S_N"].get<double>(), weak["worst"]["F_C_N"].get<double>());
  EXPECT_THAT(text, ContainsRegex("under-damped +0\\.\\.5 +falsified +-"));
  RecordProperty("real_verdict", real["verdict"].get<std::string>());
}

}  // namespace
}  // namespace bumpless::app
