// `bumpless robustness` (issue 18) on the real executable: thread counts give the same bytes,
// bad input exits 2 naming the flag and the field, no progress when stderr is not a terminal.
#include <string>

#include <gmock/gmock.h>
#include <gtest/gtest.h>
#include <nlohmann/json.hpp>

#include "run_bumpless.h"
#include "test_files.h"

namespace bumpless::app {
namespace {

using testing::Bumpless;
using ::testing::HasSubstr;
using testing::Outcome;
using testing::ReadText;
using testing::TempDir;

const std::string kScenario = BUMPLESS_SOURCE_DIR "/tests/apps/data/robustness_short.toml";
const std::string kBox = " --vary k=995:1005 --vary b=50:200 --vary \"M=5.88 kg:5.92 kg\" ";

TEST(RobustnessCliTest, TheJsonDoesNotDependOnTheThreadCount) {
  TempDir dir;
  const Outcome one = Bumpless(
      dir, "robustness " + kScenario + kBox + "--samples 8 --seed 5 --threads 1 --json one.json");
  ASSERT_EQ(one.status, 0) << one.err;
  EXPECT_EQ(one.err, "");  // stderr is a file here: no progress display
  const Outcome two = Bumpless(
      dir, "robustness " + kScenario + kBox + "--samples 8 --seed 5 --threads 2 --json two.json");
  ASSERT_EQ(two.status, 0) << two.err;
  EXPECT_EQ(ReadText(dir / "one.json"), ReadText(dir / "two.json"));
  const nlohmann::json j = nlohmann::json::parse(ReadText(dir / "one.json"));
  EXPECT_EQ(j["seed"], 5);
  EXPECT_EQ(j["samples"], 8);
  ASSERT_EQ(j["switches"].size(), 2u);
  EXPECT_EQ(j["switches"][1]["switch"], "phase 0 switch back");
  const double p = j["switches"][1]["probability"];
  EXPECT_EQ(p, static_cast<double>(j["switches"][1]["exceedances"]) / 8.0);
  EXPECT_LE(static_cast<double>(j["switches"][1]["interval"][0]), p);
  EXPECT_GE(static_cast<double>(j["switches"][1]["interval"][1]), p);
  EXPECT_EQ(j["parameters"][2]["name"], "M");
  EXPECT_EQ(j["parameters"][2]["lo"], 5.88);
  EXPECT_THAT(one.out, HasSubstr("phase 0 switch back"));
  EXPECT_THAT(one.out, HasSubstr("worst cases"));
}

TEST(RobustnessCliTest, BadInputExits2NamingTheField) {
  TempDir dir;
  struct Case {
    std::string args;
    std::string message;
  };
  const Case cases[] = {
      {"--vary k=2000:1000", "bumpless: --vary k=2000:1000: lo: must be <= hi (1000) (got 2000)"},
      {"--vary valve_bandwidth=-10:100", "--vary valve_bandwidth=-10:100: lo: must be"},
      {"--vary k=1:2 --target 1.5", "bumpless: --target: must be in ]0, 1[ (got 1.5)"},
      {"--vary k=1:2 --target 0", "bumpless: --target: must be in ]0, 1[ (got 0)"},
      {"--vary k=1:2 --confidence 1", "bumpless: --confidence: must be in ]0, 1[ (got 1)"},
      {"--vary stiffness=1:2", "--vary stiffness=1:2: unknown plant parameter stiffness"},
      {"--normal k=1000:-5", "the standard deviation must be a finite number >= 0"},
      {"", "--vary or --normal: give at least one sampled parameter"},
  };
  for (const Case& c : cases) {
    const Outcome r = Bumpless(dir, "robustness " + kScenario + " --samples 2 " + c.args);
    EXPECT_EQ(r.status, 2) << c.args;
    EXPECT_THAT(r.err, HasSubstr(c.message)) << c.args;
  }
}

}  // namespace
}  // namespace bumpless::app
