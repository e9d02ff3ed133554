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
using testing::ExpectGolden;
using testing::Outcome;
using testing::TempDir;

TEST(GoldenCommissionTest, ReportJsonOfTheDefaultBench) {
  TempDir dir;
  std::filesystem::create_directories(dir / "data/logs");
  std::filesystem::copy_file(BUMPLESS_DATA_DIR "/logs/rig.csv", dir / "data/logs/rig.csv");
  const Outcome r = Bumpless(dir, "commission --quiet --out out");
  ASSERT_EQ(r.status, 0) << r.err;
  ExpectGolden("commission report.json", "commission_report.json", dir / "out/report.json");
}

}  // namespace
}  // namespace bumpless::app
