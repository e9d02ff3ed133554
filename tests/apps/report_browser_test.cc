// Real-browser test of the sample report: headless Chromium renders it to a PNG (decoded here
// with zlib and checked for content and the chart colours) and dumps the DOM (checked for the
// section headings); its log must show no console message (CSP violations, errors).
//
// Without /usr/bin/chromium the test fails when CI=true and is skipped otherwise.
// BUMPLESS_REPORT_ARTIFACTS=<dir> keeps report.html and report.png there for inspection.
#include <zlib.h>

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

namespace bumpless::report {
namespace {

namespace fs = std::filesystem;
using ::testing::HasSubstr;
using testing::ReadFile;
using testing::RunCommandStreams;
using testing::ScratchDir;

constexpr const char* kChromium = "/usr/bin/chromium";
constexpr int kWindowWidth = 1200;
constexpr int kWindowHeight = 2000;

struct Rgb {
  int r = 0, g = 0, b = 0;
};

/// A decoded 8-bit RGB or RGBA, non-interlaced PNG.
struct Image {
  std::uint32_t width = 0;
  std::uint32_t height = 0;
  std::vector<Rgb> pixels;  // row-major
};

std::uint32_t BigEndian32(const std::string& s, std::size_t at) {
  return (static_cast<std::uint32_t>(static_cast<unsigned char>(s[at])) << 24) |
         (static_cast<std::uint32_t>(static_cast<unsigned char>(s[at + 1])) << 16) |
         (static_cast<std::uint32_t>(static_cast<unsigned char>(s[at + 2])) << 8) |
         static_cast<std::uint32_t>(static_cast<unsigned char>(s[at + 3]));
}

int Paeth(int a, int b, int c) {
  const int p = a + b - c;
  const int pa = std::abs(p - a), pb = std::abs(p - b), pc = std::abs(p - c);
  if (pa <= pb && pa <= pc) return a;
  return pb <= pc ? b : c;
}

/// Decodes `png`; on failure returns an empty image and sets *error.
Image DecodePng(const std::string& png, std::string* error) {
  Image image;
  const std::string signature = "\x89PNG\r\n\x1a\n";
  if (png.compare(0, 8, signature) != 0) {
    *error = "not a PNG signature";
    return {};
  }
  int colour_type = -1, bit_depth = -1, interlace = -1;
  std::string idat;
  for (std::size_t at = 8; at + 12 <= png.size();) {
    const std::uint32_t length = BigEndian32(png, at);
    const std::string type = png.substr(at + 4, 4);
    if (at + 12 + length > png.size()) break;
    if (type == "IHDR") {
      image.width = BigEndian32(png, at + 8);
      image.height = BigEndian32(png, at + 12);
      bit_depth = static_cast<unsigned char>(png[at + 16]);
      colour_type = static_cast<unsigned char>(png[at + 17]);
      interlace = static_cast<unsigned char>(png[at + 20]);
    } else if (type == "IDAT") {
      idat.append(png, at + 8, length);
    } else if (type == "IEND") {
      break;
    }
    at += 12 + length;
  }
  if (bit_depth != 8 || (colour_type != 2 && colour_type != 6) || interlace != 0) {
    *error = "unsupported PNG: depth " + std::to_string(bit_depth) + ", colour type " +
             std::to_string(colour_type) + ", interlace " + std::to_string(interlace);
    return {};
  }
  const std::size_t channels = colour_type == 6 ? 4 : 3;
  const std::size_t stride = image.width * channels;
  std::vector<unsigned char> raw((stride + 1) * image.height);
  uLongf raw_size = static_cast<uLongf>(raw.size());
  if (::uncompress(raw.data(), &raw_size, reinterpret_cast<const Bytef*>(idat.data()),
                   static_cast<uLong>(idat.size())) != Z_OK ||
      raw_size != raw.size()) {
    *error = "zlib inflate failed";
    return {};
  }
  std::vector<unsigned char> previous(stride, 0), row(stride);
  image.pixels.reserve(static_cast<std::size_t>(image.width) * image.height);
  for (std::uint32_t y = 0; y < image.height; ++y) {
    const unsigned char* line = raw.data() + y * (stride + 1);
    const int filter = line[0];
    for (std::size_t i = 0; i < stride; ++i) {
      const int a = i >= channels ? row[i - channels] : 0;
      const int b = previous[i];
      const int c = i >= channels ? previous[i - channels] : 0;
      int predictor = 0;
      switch (filter) {
        case 0: predictor = 0; break;
        case 1: predictor = a; break;
        case 2: predictor = b; break;
        case 3: predictor = (a + b) / 2; break;
        case 4: predictor = Paeth(a, b, c); break;
        default: *error = "bad PNG filter " + std::to_string(filter); return {};
      }
      row[i] = static_cast<unsigned char>((line[1 + i] + predictor) & 0xFF);
    }
    for (std::uint32_t x = 0; x < image.width; ++x) {
      const unsigned char* p = row.data() + x * channels;
      image.pixels.push_back({p[0], p[1], p[2]});
    }
    previous.swap(row);
  }
  return image;
}

bool Near(const Rgb& a, const Rgb& b, int tolerance) {
  return std::abs(a.r - b.r) <= tolerance && std::abs(a.g - b.g) <= tolerance &&
         std::abs(a.b - b.b) <= tolerance;
}

std::string ChromiumCommand(const fs::path& profile, const std::string& action,
                            const fs::path& html) {
  return std::string("timeout 60 ") + kChromium +
         " --headless --no-sandbox --disable-gpu --disable-quic --no-first-run"
         " --disable-background-networking --disable-component-update --disable-sync"
         " --user-data-dir='" + profile.string() + "' --window-size=" +
         std::to_string(kWindowWidth) + "," + std::to_string(kWindowHeight) +
         " --enable-logging=stderr --v=0 " + action + " 'file://" + html.string() + "'";
}

/// Lines of Chromium's log that come from the page (console messages, CSP refusals).
std::vector<std::string> ConsoleLines(const std::string& log) {
  std::vector<std::string> lines;
  std::size_t start = 0;
  while (start < log.size()) {
    std::size_t end = log.find('\n', start);
    if (end == std::string::npos) end = log.size();
    const std::string line = log.substr(start, end - start);
    if (line.find(":CONSOLE") != std::string::npos ||
        line.find("Content Security Policy") != std::string::npos ||
        line.find("Refused to") != std::string::npos) {
      lines.push_back(line);
    }
    start = end + 1;
  }
  return lines;
}

TEST(ReportBrowserTest, ChromiumRendersTheSampleReport) {
  if (!fs::exists(kChromium)) {
    const char* ci = std::getenv("CI");
    if (ci != nullptr && std::string(ci) == "true") {
      FAIL() << kChromium << " is missing; .ci/setup installs it (package chromium)";
    }
    GTEST_SKIP() << kChromium << " not installed (apt-get install chromium)";
  }
  ScratchDir dir("browser");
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
  const Image image = DecodePng(ReadFile(png), &error);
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
