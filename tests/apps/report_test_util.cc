#include "report_test_util.h"

#include <sys/wait.h>
#include <unistd.h>

#include <algorithm>
#include <atomic>
#include <cmath>
#include <cstdlib>
#include <fstream>
#include <numbers>
#include <sstream>
#include <stdexcept>

#include "bumpless/report/html.h"
#include "bumpless/report/svg_plot.h"

namespace bumpless::report::testing {

namespace fs = std::filesystem;

namespace {
std::atomic<int> scratch_counter{0};
}  // namespace

ScratchDir::ScratchDir(const std::string& tag)
    : path_(fs::temp_directory_path() /
            ("bumpless_" + tag + "_" + std::to_string(::getpid()) + "_" +
             std::to_string(scratch_counter.fetch_add(1)))) {
  fs::remove_all(path_);
  fs::create_directories(path_);
}

ScratchDir::~ScratchDir() {
  std::error_code ec;
  fs::remove_all(path_, ec);
}

std::vector<std::string> ScratchDir::Entries() const {
  std::vector<std::string> names;
  for (const auto& entry : fs::directory_iterator(path_)) {
    names.push_back(entry.path().filename().string());
  }
  std::sort(names.begin(), names.end());
  return names;
}

std::string ReadFile(const fs::path& path) {
  std::ifstream in(path, std::ios::binary);
  if (!in) throw std::runtime_error("cannot read " + path.string());
  std::ostringstream buffer;
  buffer << in.rdbuf();
  return buffer.str();
}

void WriteFile(const fs::path& path, const std::string& contents) {
  std::ofstream out(path, std::ios::binary);
  out << contents;
  if (!out) throw std::runtime_error("cannot write " + path.string());
}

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
  result.output = fs::exists(output) ? ReadFile(output) : std::string();
  fs::remove(output);
  return result;
}

CommandStreams RunCommandStreams(const std::string& command, const fs::path& scratch) {
  const fs::path out = scratch / "command_stdout.txt";
  const fs::path err = scratch / "command_stderr.txt";
  const int status = std::system(
      (command + " > '" + out.string() + "' 2> '" + err.string() + "'").c_str());
  CommandStreams result;
  result.exit_code = ExitCode(status);
  result.out = fs::exists(out) ? ReadFile(out) : std::string();
  result.err = fs::exists(err) ? ReadFile(err) : std::string();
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
  overview.AddParagraph("The switching jump exceeds its limit; the other criteria are met. "
                        "Values & limits are those of the commissioning plan.");
  overview.AddTable({"Acceptance criteria",
                     {"criterion", "value", "limit", "result"},
                     {{"position RMS error [mm]", {"0.21", CellClass::kNumber},
                       {"0.5", CellClass::kNumber}, {"PASS", CellClass::kPass}},
                      {"force overshoot [%]", {"3.1", CellClass::kNumber},
                       {"10", CellClass::kNumber}, {"PASS", CellClass::kPass}},
                      {"switch jump |du| [V]", {"0.62", CellClass::kNumber},
                       {"0.5", CellClass::kNumber}, {"FAIL", CellClass::kFail}}}});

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
  pos.AddChart(position, "Figure 1: measured and reference position; dashed lines are the "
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
  frc.AddPre("supervisor log\n t=0.620 s  position -> force  (|e_F| < 50 N)\n"
             " t=1.410 s  force -> position  (retract)");
  return doc.Render();
}

}  // namespace bumpless::report::testing
