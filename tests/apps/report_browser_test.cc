// Real-browser test of the sample report: headless Chromium renders it to a PNG (decoded here
// with zlib and checked for content and the chart colours) and dumps the DOM (checked for the
// section headings); its log must show no console message (CSP violations, errors).
//
// Without /usr/bin/chromium the test fails when CI=true and is skipped otherwise.
// BUMPLESS_REPORT_ARTIFACTS=<dir> keeps report.html and report.png there for inspection.
#include <array>
#include <cstdint>
#include <cstdlib>
#include <filesystem>
#include <set>
#include <string>
#include <vector>

#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include "bumpless/app/atomic_file.h"
#include "report_test_util.h"
#include "test_files.h"

namespace bumpless::report {
namespace {

namespace fs = std::filesystem;
using app::testing::ReadText;
using app::testing::TempDir;
using testing::ChromiumCommand;
using testing::ConsoleLines;
using testing::DecodePng;
using ::testing::HasSubstr;
using testing::Image;
using testing::kChromium;
using testing::kWindowHeight;
using testing::kWindowWidth;
using testing::Near;
using testing::Rgb;
using testing::RunCommandStreams;

TEST(ReportBrowserTest, ChromiumRendersTheSampleReport) {
  if (!fs::exists(kChromium)) {
    const char* ci = std::getenv("CI");
    if (ci != nullptr && std::string(ci) == "true") {
      FAIL() << kChromium << " is missing; .ci/setup installs it (package chromium)";
    }
    GTEST_SKIP() << kChromium << " not installed (apt-get install chromium)";
  }
  TempDir dir;
  const fs::path html = dir.path() / "report.html";
  const fs::path png = dir.path() / "report.png";
  app::WriteFileAtomically(html, testing::SampleReportHtml());

  // 1. Screenshot.
  fs::create_directory(dir.path() / "profile1");
  const auto shot = RunCommandStreams(
      ChromiumCommand(dir.path() / "profile1", "--screenshot='" + png.string() + "'", html),
      dir.path());
  ASSERT_EQ(shot.exit_code, 0) << shot.err;
  ASSERT_TRUE(fs::exists(png)) << shot.err;
  EXPECT_THAT(ConsoleLines(shot.err), ::testing::IsEmpty());
  std::string error;
  const Image image = DecodePng(ReadText(png), &error);
  ASSERT_TRUE(error.empty()) << error;
  EXPECT_EQ(image.width, static_cast<std::uint32_t>(kWindowWidth));
  EXPECT_EQ(image.height, static_cast<std::uint32_t>(kWindowHeight));
  std::set<int> colours;
  std::size_t non_white = 0, blue = 0, vermillion = 0;
  for (const Rgb& p : image.pixels) {
    colours.insert((p.r << 16) | (p.g << 8) | p.b);
    if (!Near(p, {255, 255, 255}, 8)) ++non_white;
    if (Near(p, {0x00, 0x72, 0xb2}, 40)) ++blue;        // palette colour of series 0
    if (Near(p, {0xd5, 0x5e, 0x00}, 40)) ++vermillion;  // palette colour of series 1
  }
  const double non_white_fraction =
      static_cast<double>(non_white) / static_cast<double>(image.pixels.size());
  EXPECT_GT(colours.size(), 50u) << "the page looks blank or flat";
  EXPECT_GT(non_white_fraction, 0.02);
  EXPECT_LT(non_white_fraction, 0.6);
  EXPECT_GT(blue, 1000u) << "series lines of the first chart not drawn";
  EXPECT_GT(vermillion, 1000u) << "series lines of the second series not drawn";

  // 2. DOM as the browser parsed it.
  fs::create_directory(dir.path() / "profile2");
  const auto dom =
      RunCommandStreams(ChromiumCommand(dir.path() / "profile2", "--dump-dom", html), dir.path());
  ASSERT_EQ(dom.exit_code, 0) << dom.err;
  for (const std::string& heading : testing::SampleReportHeadings()) {
    EXPECT_THAT(dom.out, HasSubstr("<h2>" + heading + "</h2>"));
  }
  EXPECT_THAT(dom.out, HasSubstr("<svg xmlns=\"http://www.w3.org/2000/svg\""));
  EXPECT_THAT(dom.out, HasSubstr(">switch to force</text>"));
  EXPECT_THAT(ConsoleLines(dom.err), ::testing::IsEmpty());

  if (const char* keep = std::getenv("BUMPLESS_REPORT_ARTIFACTS")) {
    fs::create_directories(keep);
    fs::copy_file(html, fs::path(keep) / "report.html", fs::copy_options::overwrite_existing);
    fs::copy_file(png, fs::path(keep) / "report.png", fs::copy_options::overwrite_existing);
  }
}

}  // namespace
}  // namespace bumpless::report
