// Golden outputs (issue 12 acceptance), the commissioning part: `bumpless commission` on the
// built-in default bench and the shipped log data/logs/rig.csv writes the report.json captured
// in tests/apps/golden/commission_report.json (rules in golden_json.h). The run is made in a
// scratch directory holding a copy of the log at data/logs/rig.csv, with --out out, so the
// command line the report echoes is the same in every checkout.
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
using testing::GoldenComparison;
using testing::Outcome;
using testing::ReadJsonFile;
using testing::ReadRenames;
using testing::ReadText;
using testing::TempDir;

TEST(GoldenCommissionTest, ReportJsonOfTheDefaultBench) {
  TempDir dir;
  std::filesystem::create_directories(dir / "data/logs");
  std::filesystem::copy_file(BUMPLESS_DATA_DIR "/logs/rig.csv", dir / "data/logs/rig.csv");
  const Outcome r = Bumpless(dir, "commission --quiet --out out");
  ASSERT_EQ(r.status, 0) << r.err;
  const std::string golden_file = BUMPLESS_SOURCE_DIR "/tests/apps/golden/commission_report.json";
  const nlohmann::json golden = ReadJsonFile(golden_file);
  ASSERT_FALSE(golden.is_discarded()) << golden_file;
  const nlohmann::json output = ReadJsonFile((dir / "out/report.json").string());
  ASSERT_FALSE(output.is_discarded());
  std::filesystem::create_directories("golden-actual");
  std::filesystem::copy_file(dir / "out/report.json", "golden-actual/commission_report.json",
                             std::filesystem::copy_options::overwrite_existing);
  GoldenComparison comparison("commission report.json",
                              ReadRenames(ReadText(BUMPLESS_SOURCE_DIR "/README.md")));
  comparison.Compare(golden, output);
  EXPECT_THAT(comparison.errors(), ::testing::IsEmpty())
      << "report.json differs from " << golden_file
      << "; a change that legitimately changes it updates the golden file (with the reason in "
         "the commit) or, for a renamed key, README.md's changelog table";
  EXPECT_THAT(comparison.UnusedRenames(), ::testing::IsEmpty());
}

}  // namespace
}  // namespace bumpless::app
