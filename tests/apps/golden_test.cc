// Golden outputs (issue 12 acceptance), the fast part: `bumpless simulate --json` and
// `bumpless compare --json` on the built-in default scenario and on data/programs/default.toml
// give the documents captured in tests/apps/golden/ (rules in golden_json.h); and the
// comparison itself fails on each kind of difference it exists to catch.
#include <filesystem>
#include <string>

#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include <nlohmann/json.hpp>

#include "golden_json.h"
#include "run_bumpless.h"
#include "test_files.h"

namespace bumpless::app {
namespace {

using testing::Bumpless;
using testing::ExpectGolden;
using testing::GoldenComparison;
using testing::Outcome;
using testing::ReadRenames;
using testing::Rename;
using testing::TempDir;

TEST(GoldenTest, SimulateJsonOfTheDefaultScenario) {
  TempDir dir;
  const Outcome r = Bumpless(dir, "simulate --json run.json --out run.csv");
  ASSERT_EQ(r.status, 0) << r.err;
  ExpectGolden("simulate --json", "simulate.json", dir / "run.json");
}

TEST(GoldenTest, CompareJsonOfTheDefaultScenario) {
  TempDir dir;
  const Outcome r = Bumpless(dir, "compare --json compare.json");
  ASSERT_EQ(r.status, 0) << r.err;
  ExpectGolden("compare --json", "compare.json", dir / "compare.json");
}

TEST(GoldenTest, CompareJsonOfTheShippedDefaultProgram) {
  // data/programs/default.toml is the built-in scenario written out: the same document.
  TempDir dir;
  const Outcome r = Bumpless(dir, "compare --json compare.json " +
                                      testing::Quote(BUMPLESS_DATA_DIR "/programs/default.toml"));
  ASSERT_EQ(r.status, 0) << r.err;
  ExpectGolden("compare --json", "compare.json", dir / "compare.json");
}

// The comparison fails on each difference it is there to catch.
TEST(GoldenTest, ComparisonCatchesChangedNumbersKeysAndStaleRenames) {
  const nlohmann::json golden = nlohmann::json::parse(
      R"({"a": 1.0, "peak": 2.0, "list": [1, 2], "git_commit": "abc", "s": "x"})");
  auto errors = [&](const std::string& actual, std::vector<Rename> renames = {}) {
    GoldenComparison c("doc", renames);
    c.Compare(golden, nlohmann::json::parse(actual));
    std::vector<std::string> all = c.errors();
    for (const std::string& u : c.UnusedRenames()) all.push_back("unused rename " + u);
    return all;
  };
  const std::string same =
      R"({"a": 1.0, "peak": 2.0, "list": [1, 2], "git_commit": "def", "s": "x"})";
  EXPECT_THAT(errors(same), ::testing::IsEmpty());
  // Within the tolerance, and beyond it.
  EXPECT_THAT(errors(R"({"a": 1.0000000000001, "peak": 2.0, "list": [1, 2], "git_commit": "",
                         "s": "x"})"),
              ::testing::IsEmpty());
  EXPECT_THAT(errors(R"({"a": 1.00000001, "peak": 2.0, "list": [1, 2], "git_commit": "",
                         "s": "x"})"),
              ::testing::ElementsAre(::testing::HasSubstr("doc .a: expected 1")));
  EXPECT_THAT(errors(R"({"a": 1.0, "peak": 2.0, "list": [1, 3], "git_commit": "", "s": "x"})"),
              ::testing::ElementsAre(::testing::HasSubstr(".list[1]")));
  EXPECT_THAT(errors(R"({"a": 1.0, "peak": 2.0, "list": [1], "git_commit": "", "s": "x"})"),
              ::testing::ElementsAre(::testing::HasSubstr("expected 2 elements")));
  EXPECT_THAT(errors(R"({"a": 1.0, "peak": 2.0, "list": [1, 2], "git_commit": "", "s": "y"})"),
              ::testing::ElementsAre(::testing::HasSubstr(".s: expected \"x\"")));
  // A key renamed without a changelog row: one missing, one new.
  const std::string renamed =
      R"({"a": 1.0, "peak_N": 2.0, "list": [1, 2], "git_commit": "", "s": "x"})";
  EXPECT_EQ(errors(renamed).size(), 2u);
  EXPECT_THAT(errors(renamed, {{"doc", "peak", "peak_N"}}), ::testing::IsEmpty());
  // A row of another document does not apply; a row whose key is not there is reported.
  EXPECT_EQ(errors(renamed, {{"other", "peak", "peak_N"}}).size(), 2u);
  EXPECT_THAT(errors(same, {{"doc", "nope", "nope_N"}}),
              ::testing::ElementsAre("unused rename nope -> nope_N"));
  // A key added since the capture passes only with its "(new)" row, which must then be used.
  const std::string added =
      R"({"a": 1.0, "peak": 2.0, "list": [1, 2], "git_commit": "", "s": "x", "unit": "N"})";
  EXPECT_THAT(errors(added),
              ::testing::ElementsAre(::testing::HasSubstr(".unit: a key the golden")));
  EXPECT_THAT(errors(added, {{"doc", "(new)", "unit"}}), ::testing::IsEmpty());
  EXPECT_THAT(errors(same, {{"doc", "(new)", "unit"}}),
              ::testing::ElementsAre("unused rename (new) -> unit"));
  // A key renamed by the row's unit: the new key with a value; "parent.key" only below
  // parent; a removed key.
  const nlohmann::json rows = nlohmann::json::parse(
      R"({"phases": [{"e": 1.0, "unit": "m"}, {"e": 2.0, "unit": "N"}], "unit": "s"})");
  const auto row_errors = [&](const std::string& actual, std::vector<Rename> renames) {
    GoldenComparison c("doc", renames);
    c.Compare(rows, nlohmann::json::parse(actual));
    std::vector<std::string> all = c.errors();
    for (const std::string& u : c.UnusedRenames()) all.push_back("unused rename " + u);
    return all;
  };
  const std::vector<Rename> by_unit = {
      {"doc", "e", "e_m"}, {"doc", "e", "e_N"}, {"doc", "phases.unit", "(removed)"}};
  EXPECT_THAT(row_errors(R"({"phases": [{"e_m": 1.0}, {"e_N": 2.0}], "unit": "s"})", by_unit),
              ::testing::IsEmpty());
  EXPECT_THAT(row_errors(R"({"phases": [{"e_m": 1.0, "e_N": null}, {"e_m": null, "e_N": 2.0}],
                             "unit": "s"})",
                         by_unit),
              ::testing::IsEmpty());
  EXPECT_THAT(row_errors(R"({"phases": [{"e_m": 1.0}, {"e_N": 3.0}], "unit": "s"})", by_unit),
              ::testing::ElementsAre(::testing::HasSubstr(".phases[1].e_N: expected 2")));
  // The top-level "unit" is not below phases: it stays, and must be there.
  EXPECT_EQ(row_errors(R"({"phases": [{"e_m": 1.0}, {"e_N": 2.0}]})", by_unit).size(), 1u);
  EXPECT_THAT(row_errors(R"({"phases": [{"e_m": 1.0}, {"e_m": 2.0}], "unit": "s"})", by_unit),
              ::testing::ElementsAre("unused rename e -> e_N"));
  // An ignored key must still be there.
  EXPECT_EQ(errors(R"({"a": 1.0, "peak": 2.0, "list": [1, 2], "s": "x"})").size(), 1u);
}

TEST(GoldenTest, ChangelogTableIsRead) {
  const std::vector<Rename> rows = ReadRenames(
      "# x\n## Changelog\n| output | old key | new key | why |\n| --- | --- | --- | --- |\n"
      "| `simulate --json` | `peak_jerk` | `peak_jerk_m_s3` | unit |\n## Next\n"
      "| `simulate --json` | `a` | `b` | not in the changelog |\n");
  ASSERT_EQ(rows.size(), 1u);
  EXPECT_EQ(rows[0].document, "simulate --json");
  EXPECT_EQ(rows[0].from, "peak_jerk");
  EXPECT_EQ(rows[0].to, "peak_jerk_m_s3");
}

}  // namespace
}  // namespace bumpless::app
