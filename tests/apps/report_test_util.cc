#include "report_test_util.h"

#include <sys/wait.h>
#include <zlib.h>
#include <unistd.h>

#include <algorithm>
#include <cstdint>
#include <atomic>
#include <cmath>
#include <cstdlib>
#include <fstream>
#include <numbers>
#include <set>
#include <sstream>
#include <stdexcept>

#include "bumpless/report/html.h"
#include "bumpless/report/svg_plot.h"
#include "test_files.h"

namespace bumpless::report::testing {

namespace fs = std::filesystem;

namespace {
int ExitCode(int status) {
  if (status == -1 || !WIFEXITED(status)) return -1;
  return WEXITSTATUS(status);
}
}  // namespace

CommandResult RunCommand(const std::string& command, const fs::path& scratch) {
  const fs::path output = scratch / "command_output.txt";
  const int status = std::system((command + " > '" + output.string() + "' 2>&1").c_str());
  CommandResult result;
  result.exit_code = ExitCode(status);
  result.output = fs::exists(output) ? app::testing::ReadText(output) : std::string();
  fs::remove(output);
  return result;
}

CommandStreams RunCommandStreams(const std::string& command, const fs::path& scratch) {
  const fs::path out = scratch / "command_stdout.txt";
  const fs::path err = scratch / "command_stderr.txt";
  const int status =
      std::system((command + " > '" + out.string() + "' 2> '" + err.string() + "'").c_str());
  CommandStreams result;
  result.exit_code = ExitCode(status);
  result.out = fs::exists(out) ? app::testing::ReadText(out) : std::string();
  result.err = fs::exists(err) ? app::testing::ReadText(err) : std::string();
  fs::remove(out);
  fs::remove(err);
  return result;
}

namespace {

constexpr std::size_t kSamplePoints = 50000;

/// Damped sine y = A exp(-t / tau) sin(2 pi f t) + offset on [0, duration].
void DampedSine(double amplitude, double tau, double frequency, double offset, double duration,
                std::vector<double>* t, std::vector<double>* y) {
  t->resize(kSamplePoints);
  y->resize(kSamplePoints);
  for (std::size_t i = 0; i < kSamplePoints; ++i) {
    const double ti = duration * static_cast<double>(i) / static_cast<double>(kSamplePoints - 1);
    (*t)[i] = ti;
    (*y)[i] = amplitude * std::exp(-ti / tau) * std::sin(2.0 * std::numbers::pi * frequency * ti) +
              offset;
  }
}

}  // namespace

std::vector<std::string> SampleReportHeadings() {
  return {"Overview", "Position tracking", "Force regulation"};
}

std::string SampleReportHtml() {
  const std::vector<std::string> headings = SampleReportHeadings();
  HtmlDocument doc("Commissioning report: rig A <test>");
  doc.AddMeta("bumpless version", "0.1.0");
  doc.AddMeta("config SHA-256", "3f5a0c0e9d2b4c7a8e1f6d5b4a3c2b1a0f9e8d7c6b5a4f3e2d1c0b9a8f7e6d5c");
  doc.AddMeta("seed", "42");

  Section& overview = doc.AddSection("overview", headings[0]);
  overview.AddSummary({"Verdict: FAIL (1 of 3 criteria not met)",
                       CellClass::kFail,
                       {{"position RMS error", "0.21 mm (limit 0.5 mm)"},
                        {"force overshoot", "3.1 % (limit 10 %)"},
                        {"switch jump", "0.62 V (limit 0.5 V)"}}});
  overview.AddParagraph(
      "The switching jump exceeds its limit; the other criteria are met. "
      "Values & limits are those of the commissioning plan.");
  overview.AddTable({"Acceptance criteria",
                     {"criterion", "value", "limit", "result"},
                     {{"position RMS error [mm]",
                       {"0.21", CellClass::kNumber},
                       {"0.5", CellClass::kNumber},
                       {"PASS", CellClass::kPass}},
                      {"force overshoot [%]",
                       {"3.1", CellClass::kNumber},
                       {"10", CellClass::kNumber},
                       {"PASS", CellClass::kPass}},
                      {"switch jump |du| [V]",
                       {"0.62", CellClass::kNumber},
                       {"0.5", CellClass::kNumber},
                       {"FAIL", CellClass::kFail}}}});

  std::vector<double> t1, y1, t2, y2, t3, y3;
  DampedSine(12.0, 0.35, 3.0, 0.0, 2.0, &t1, &y1);
  DampedSine(10.0, 0.5, 3.0, 1.0, 2.0, &t2, &y2);
  ChartSpec position;
  position.title = "Piston position during the switching test";
  position.x_axis = {"t", "s", {}, {}};
  position.y_axis = {"y", "mm", {}, {}};
  position.series = {{"measured y", t1, y1, {}, {}}, {"reference y_d", t2, y2, {}, {}}};
  position.markers = {{0.62, "switch to force"}, {1.41, "switch to position"}};
  position.spans = {{0.95, 1.2, "dead zone"}};
  Section& pos = doc.AddSection("position", headings[1]);
  pos.AddHeading("position-chart", "Position and reference");
  pos.AddChart(position,
               "Figure 1: measured and reference position; dashed lines are the "
               "switching instants, the grey band is the dead zone.");

  DampedSine(1500.0, 0.25, 5.0, 4000.0, 2.0, &t3, &y3);
  ChartSpec force;
  force.title = "Contact force";
  force.x_axis = {"t", "s", 0.0, 2.0};
  force.y_axis = {"F", "kN", {}, {}};
  std::vector<double> y3_kn(y3.size());
  for (std::size_t i = 0; i < y3.size(); ++i) y3_kn[i] = y3[i] / 1000.0;
  std::vector<double> ref_t = {0.0, 0.62, 0.62, 2.0};
  std::vector<double> ref_f = {0.0, 0.0, 4.0, 4.0};
  force.series = {{"F measured", t3, y3_kn, {}, {}}, {"F_d", ref_t, ref_f, {}, Dash::kDashed}};
  force.markers = {{0.62, "switch"}};
  Section& frc = doc.AddSection("force", headings[2]);
  frc.AddChart(force, "Figure 2: contact force.");
  frc.AddPre(
      "supervisor log\n t=0.620 s  position -> force  (|e_F| < 50 N)\n"
      " t=1.410 s  force -> position  (retract)");
  return doc.Render();
}

namespace {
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

}  // namespace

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
        case 0:
          predictor = 0;
          break;
        case 1:
          predictor = a;
          break;
        case 2:
          predictor = b;
          break;
        case 3:
          predictor = (a + b) / 2;
          break;
        case 4:
          predictor = Paeth(a, b, c);
          break;
        default:
          *error = "bad PNG filter " + std::to_string(filter);
          return {};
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
                            const fs::path& html, int width, int height) {
  return std::string("timeout 60 ") + kChromium +
         " --headless --no-sandbox --disable-gpu --disable-quic --no-first-run"
         " --disable-background-networking --disable-component-update --disable-sync"
         " --user-data-dir='" +
         profile.string() + "' --window-size=" + std::to_string(width) + "," +
         std::to_string(height) + " --enable-logging=stderr --v=0 " + action + " 'file://" +
         html.string() + "'";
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

std::vector<std::string> HtmlLintProblems(const std::string& xmllint_output) {
  static const std::set<std::string> kSvgElements = {"svg",  "g",    "path", "line",
                                                     "rect", "text", "title"};
  std::vector<std::string> problems;
  std::istringstream lines(xmllint_output);
  std::string line;
  while (std::getline(lines, line)) {
    // A diagnostic is "file:line: HTML parser error : message" + context + caret lines.
    const std::size_t kind = line.find("HTML parser ");
    const std::size_t colon = line.find(" : ", kind == std::string::npos ? 0 : kind);
    if (kind == std::string::npos || colon == std::string::npos) continue;
    const std::string message = line.substr(colon + 3);
    const std::string prefix = "Tag ", suffix = " invalid";
    if (message.starts_with(prefix) && message.ends_with(suffix) &&
        kSvgElements.count(
            message.substr(prefix.size(), message.size() - prefix.size() - suffix.size()))) {
      continue;
    }
    problems.push_back(message);
  }
  if (xmllint_output.find("HTML parser ") == std::string::npos && !xmllint_output.empty()) {
    problems.push_back("unexpected output: " + xmllint_output);
  }
  return problems;
}

}  // namespace bumpless::report::testing
