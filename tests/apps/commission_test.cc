// `bumpless commission` (issue 7): the real executable on a commissioning log made here with
// Simulate (until data/logs/commissioning.csv lands), and the pipeline and report in process.
//
// The log: the default program on a "true" load k = 2500 N/m, b = 140 N s/m, ra 10 % below the
// bench, controllers tuned on it, seeded sensor noise (1 um, 0.1 bar) in the log only. The
// bench is the default one (k = 1000 N/m, b = 100 N s/m), so identification has to find it.
#include <sys/wait.h>
#include <unistd.h>

#include <algorithm>
#include <charconv>
#include <chrono>
#include <cmath>
#include <cstdlib>
#include <cstring>
#include <filesystem>
#include <map>
#include <regex>
#include <set>
#include <sstream>
#include <string>
#include <thread>
#include <vector>

#include <gmock/gmock.h>
#include <gtest/gtest.h>
#include <nlohmann/json.hpp>

#include "bumpless/app/atomic_file.h"
#include "bumpless/app/commission.h"
#include "bumpless/app/commission_report.h"
#include "bumpless/io/config.h"
#include "bumpless/io/csv.h"
#include "bumpless/app/sha256.h"
#include "bumpless/core/simulator.h"
#include "report_test_util.h"
#include "test_files.h"

namespace bumpless::app {
namespace {

namespace fs = std::filesystem;
using namespace commissioning;  // the pipeline's types (bumpless/commissioning)
using app::testing::ReadText;
using app::testing::TempDir;
using app::testing::WriteText;
using report::testing::RunCommandStreams;
using ::testing::HasSubstr;

/// Acceptance: the default commissioning on 2 cores [s].
constexpr double kMaxDefaultRunTime = 120.0;

/// The true load of the synthetic log.
PlantParams TrueLoad() {
  PlantParams p = DefaultPlant();
  p.k = 2500.0;
  p.b = 140.0;
  p.ra = 0.9 * p.ra;
  return p;
}

/// The commissioning log as `bumpless simulate` writes it, with seeded sensor noise.
std::string CommissioningLogCsv() {
  Scenario s = DefaultScenario();
  s.plant = TrueLoad();
  s.simulation.noise.sigma_y = 1e-6;
  s.simulation.noise.sigma_p = 1e4;
  s.simulation.noise.feed_back = false;
  s.simulation.noise.seed = 7;
  const SimulationResult r = Simulate(s);
  EXPECT_TRUE(r.ok()) << r.message;
  return io::FormatCsv(r.series);
}

std::string Quote(const std::string& s) {
  return "'" + s + "'";
}

struct CommandRun {
  int exit_code = -1;
  std::string out;
  std::string err;
  double seconds = 0.0;
};

/// Runs the executable in `dir` (relative paths as a user would type them).
CommandRun Commission(const fs::path& dir, const std::string& args) {
  const auto start = std::chrono::steady_clock::now();
  const auto r = RunCommandStreams(
      "cd " + Quote(dir.string()) + " && " + Quote(BUMPLESS_EXECUTABLE) + " commission " + args,
      dir);
  CommandRun run{r.exit_code, r.out, r.err, 0.0};
  run.seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
  return run;
}

/// A scratch directory with the log in it and one good default run into out/.
class CommissionRunTest : public ::testing::Test {
 protected:
  void SetUp() override { WriteText(dir_.path() / "log.csv", CommissioningLogCsv()); }
  CommandRun RunDefault(const std::string& extra = "") {
    return Commission(dir_.path(), "--log log.csv --out out --quiet" + extra);
  }
  fs::path Out(const std::string& name) const { return dir_.path() / "out" / name; }
  TempDir dir_;
};

std::map<std::string, std::string> ReadOutputs(const fs::path& out) {
  std::map<std::string, std::string> files;
  for (const char* name : {kReportHtmlName, kReportJsonName, kRunCsvName}) {
    files[name] = ReadText(out / name);
  }
  return files;
}

// ---------------------------------------------------------------------------------------------

TEST_F(CommissionRunTest, DefaultRunWritesAllThreeFilesAndARerunGivesIdenticalBytes) {
  const CommandRun first = RunDefault();
  ASSERT_EQ(first.exit_code, 0) << first.out << first.err;
  EXPECT_LT(first.seconds, kMaxDefaultRunTime);
  EXPECT_THAT(first.out, HasSubstr("verdict    PASS\n"));
  EXPECT_THAT(first.out, HasSubstr("report     out/report.html\n"));
  EXPECT_THAT(first.out, HasSubstr("\nvalve      static (no spool dynamics)\n"));
  EXPECT_EQ(first.err, "") << "--quiet and not a terminal: no progress";
  const auto files = ReadOutputs(dir_.path() / "out");
  EXPECT_THAT(files.at(kReportHtmlName), ::testing::StartsWith("<!DOCTYPE html>"));
  EXPECT_THAT(files.at(kRunCsvName), ::testing::StartsWith("t [s],y [m],v [m/s],a [m/s^2],"));
  const auto json = nlohmann::json::parse(files.at(kReportJsonName));
  EXPECT_EQ(json["verdict"], "PASS");
  EXPECT_TRUE(json["failed_step"].is_null());
  // Provenance: version, commit, the log's digest, the seed, the command.
  const auto& prov = json["provenance"];
  EXPECT_EQ(prov["log_sha256"], Sha256OfFile(dir_.path() / "log.csv"));
  EXPECT_FALSE(prov["git_commit"].get<std::string>().empty());
  EXPECT_EQ(prov["command"], "bumpless commission --log log.csv --out out --seed 1 --quiet");
  EXPECT_FALSE(prov.contains("timestamp"));
  // Identification found the true load (acceptance tolerances of issue 4) with CIs around it.
  const auto& params = json["sections"]["identification"]["tables"]["parameters"];
  ASSERT_EQ(params.size(), 4u);
  const PlantParams truth = TrueLoad();
  for (const auto& p : params) {
    if (p["parameter"] == "k") {
      EXPECT_NEAR(p["estimate"].get<double>(), truth.k, 0.02 * truth.k);
    }
    if (p["parameter"] == "b") {
      EXPECT_NEAR(p["estimate"].get<double>(), truth.b, 0.10 * truth.b);
    }
    if (p["parameter"] == "ra") {
      EXPECT_NEAR(p["estimate"].get<double>(), truth.ra, 0.03 * truth.ra);
    }
  }
  std::vector<std::string> statuses;
  for (const auto& s : json["sections"]["summary"]["tables"]["steps"])
    statuses.push_back(s["status"]);
  EXPECT_THAT(statuses, ::testing::Each(std::string("done")));

  // Rerun on one thread (tune, the verifier's simulation checks and compare run on 2 by
  // default): the same bytes (the three files); --threads changes no result and is not recorded.
  const CommandRun second = RunDefault(" --threads 1");
  ASSERT_EQ(second.exit_code, 0) << second.err;
  const auto again = ReadOutputs(dir_.path() / "out");
  for (const auto& [name, content] : files) {
    EXPECT_TRUE(again.at(name) == content) << name << " differs on the rerun on one thread";
  }
  // --timestamp is the only way a time gets in.
  const CommandRun stamped = RunDefault(" --timestamp '2024-05-01 10:00'");
  ASSERT_EQ(stamped.exit_code, 0) << stamped.err;
  EXPECT_THAT(ReadText(Out(kReportHtmlName)), HasSubstr("2024-05-01 10:00"));
  EXPECT_EQ(nlohmann::json::parse(ReadText(Out(kReportJsonName)))["provenance"]["timestamp"],
            "2024-05-01 10:00");
  // No temporary files are left behind.
  std::vector<std::string> names;
  for (const auto& e : fs::directory_iterator(dir_.path() / "out")) {
    names.push_back(e.path().filename().string());
  }
  EXPECT_THAT(names, ::testing::UnorderedElementsAre("report.html", "report.json", "run.csv"));
}

// Issue 16, logs as they come: the commissioning engineer who identified from a raw DAQ export
// commissions from the same file with the same flags. The export is the log as a DAQ writes it:
// two lines of preamble, no header, semicolons, a sample number first, the channels in another
// order, y in units of 1/1024 m and the pressures in 1/65536 Pa (scales exact in binary, so the
// mapped file holds the canonical log's doubles), and the acceleration and mode left out. The
// identified parameters are the canonical log's, bit for bit, and the report's provenance
// records the mapping.
TEST_F(CommissionRunTest, ARawExportOfTheLogCommissionsAsTheCanonicalLog) {
  const std::string csv = ReadText(dir_.path() / "log.csv");
  std::vector<std::string> header;
  std::size_t end = csv.find('\n');
  for (std::size_t at = 0; at < end;) {
    const std::size_t comma = std::min(csv.find(',', at), end);
    header.push_back(csv.substr(at, comma - at));
    at = comma + 1;
  }
  const auto column = [&](const std::string& name) {
    const auto it = std::find(header.begin(), header.end(), name);
    EXPECT_NE(it, header.end()) << name;
    return static_cast<std::size_t>(it - header.begin());
  };
  // Raw field k (1-based, after the sample number) <- canonical column, raw = value * factor.
  const std::vector<std::pair<std::string, double>> raw_columns = {
      {"u [V]", 1.0},           {"t [s]", 1.0},   {"y [m]", 1024.0}, {"p2 [Pa]", 1.0 / 65536},
      {"p1 [Pa]", 1.0 / 65536}, {"v [m/s]", 1.0}, {"F [N]", 1.0},    {"y_d [m]", 1.0}};
  std::string raw = "DAQ export, channel list below\nrate 1000 Hz\n";
  std::size_t line = end + 1;
  for (int sample = 1; line < csv.size(); ++sample) {
    end = csv.find('\n', line);
    std::vector<double> values;
    for (std::size_t at = line; at <= end;) {
      const std::size_t comma = std::min(csv.find(',', at), end);
      values.push_back(std::stod(csv.substr(at, comma - at)));
      at = comma + 1;
    }
    raw += std::to_string(sample);
    for (const auto& [name, factor] : raw_columns) {
      char text[32];
      const auto printed =
          std::to_chars(text, text + sizeof text, values.at(column(name)) * factor);
      raw += ';';
      raw.append(text, printed.ptr);  // the shortest text that reads back exactly
    }
    raw += "\n";
    line = end + 1;
  }
  WriteText(dir_.path() / "raw.txt", raw);
  const std::string mapping =
      " --skip 2 --no-header --delimiter semicolon --map "
      "u=2,t=3:1:0:s,y=4:0.0009765625:0:m,p2=5:65536,p1=6:65536:0:Pa,v=7,F=8,y_d=9";
  const CommandRun canonical = Commission(dir_.path(), "--log log.csv --out a --quiet");
  ASSERT_EQ(canonical.exit_code, 0) << canonical.err;
  const CommandRun mapped = Commission(dir_.path(), "--log raw.txt" + mapping + " --out b --quiet");
  ASSERT_EQ(mapped.exit_code, 0) << mapped.err;
  const auto a = nlohmann::json::parse(ReadText(dir_.path() / "a" / kReportJsonName));
  const auto b = nlohmann::json::parse(ReadText(dir_.path() / "b" / kReportJsonName));
  const auto& params = a["sections"]["identification"]["tables"]["parameters"];
  ASSERT_EQ(params.size(), 4u);
  EXPECT_EQ(b["sections"]["identification"]["tables"]["parameters"], params);
  EXPECT_EQ(b["verdict"], a["verdict"]);
  EXPECT_EQ(b["provenance"]["command"],
            "bumpless commission --log raw.txt --skip 2 --no-header --delimiter semicolon --map "
            "u=2,t=3:1:0:s,y=4:0.0009765625:0:m,p2=5:65536,p1=6:65536:0:Pa,v=7,F=8,y_d=9 --out b "
            "--seed 1 --quiet");
  // The same file, read without its mapping, is refused naming its line (exit 2, no report).
  const CommandRun unmapped = Commission(dir_.path(), "--log raw.txt --out c --quiet");
  EXPECT_EQ(unmapped.exit_code, 2);
  EXPECT_THAT(unmapped.err, HasSubstr("raw.txt:1"));
  EXPECT_FALSE(fs::exists(dir_.path() / "c"));
}

TEST_F(CommissionRunTest, TheFrictionLogPassesWithTheReinitialisedSwitchBack) {
  // Issue 14's acceptance: data/logs/commissioning.csv (20 N Coulomb friction) with the default
  // bench. The identified static friction exceeds F_tol, so the pipeline turns on the
  // re-initialised switch back and says so; before, tune was infeasible and the verdict FAIL.
  const CommandRun run =
      Commission(dir_.path(), "--log " + Quote(BUMPLESS_DATA_DIR "/logs/commissioning.csv") +
                                  " --out friction --quiet");
  ASSERT_EQ(run.exit_code, 0) << run.out << run.err;
  EXPECT_THAT(run.out, HasSubstr("verdict    PASS\n"));
  EXPECT_THAT(run.out, HasSubstr("re-initialised switch back: the static friction can reach"));
  const auto json = nlohmann::json::parse(ReadText(dir_.path() / "friction" / kReportJsonName));
  EXPECT_EQ(json["verdict"], "PASS");
  // The program runs the re-initialised policy: each dead zone ends when the load rests (well
  // before max_dead_zone), is feasible, and its switch back keeps F_tol.
  const auto& program = json["sections"]["program"]["tables"];
  ASSERT_EQ(program["dead_zones"].size(), 2u);
  for (const auto& d : program["dead_zones"]) {
    EXPECT_TRUE(d["feasible"].get<bool>()) << d.dump();
    EXPECT_LT(d["width_s"].get<double>(), 5.0) << d.dump();
  }
  for (const auto& s : program["switches"]) {
    if (s["to"] == "position") {
      EXPECT_LE(s["peak_force_deviation_N"].get<double>(), 1.0) << s.dump();
    }
  }
  // Both directions judged (issue 14): the position-to-force switches, under the sampled-data
  // force law (the default controller's since issue 14: no continuous-time law to note), add at
  // most F_tol to their hold-ripple floor.
  EXPECT_THAT(run.out, ::testing::Not(HasSubstr("continuous-time force law, as the bench sets")));
  bool judged = false;
  for (const auto& c : json["sections"]["summary"]["tables"]["criteria"]) {
    if (c["criterion"].get<std::string>().starts_with("every position-to-force peak")) {
      judged = true;
      EXPECT_EQ(c["result"], "PASS") << c.dump();
      EXPECT_LE(c["value"].get<double>(), 1.0) << c.dump();
    }
  }
  EXPECT_TRUE(judged);
  for (const auto& p : json["sections"]["identification"]["tables"]["parameters"]) {
    if (p["parameter"] == "F_C") {
      EXPECT_GT(p["ci_lower"].get<double>(), 1.0) << "the log's friction is 20 N";
    }
  }
  // The frictionless default log keeps the plain switch (no reason in its output).
  const CommandRun plain = RunDefault();
  ASSERT_EQ(plain.exit_code, 0) << plain.err;
  EXPECT_THAT(plain.out, ::testing::Not(HasSubstr("re-initialised switch back")));
}

TEST_F(CommissionRunTest, TuneGainsTunesTheGainsJointlyWithTheDeadZones) {
  const CommandRun run = RunDefault(" --tune-gains --seed 3");
  ASSERT_EQ(run.exit_code, 0) << run.out << run.err;
  const auto json = nlohmann::json::parse(ReadText(Out(kReportJsonName)));
  const auto& tuning = json["sections"]["tuning"];
  EXPECT_EQ(tuning["status"], "done");
  EXPECT_THAT(tuning["facts"]["mode"].get<std::string>(), HasSubstr("joint"));
  EXPECT_EQ(tuning["facts"]["seed"], 3);
  EXPECT_LT(tuning["facts"]["objective_best_s"].get<double>(),
            tuning["facts"]["objective_initial_s"].get<double>());
  bool changed = false;
  for (const auto& g : tuning["tables"]["gains"]) changed = changed || g["before"] != g["after"];
  EXPECT_TRUE(changed) << tuning["tables"]["gains"].dump();
  EXPECT_EQ(json["provenance"]["tuner_seed"], 3);
  EXPECT_EQ(json["verdict"], "PASS");
}

TEST_F(CommissionRunTest, RobustTargetAddsTheRobustnessSectionNextToTheTunedWidths) {
  // Issue 18, delivers 2 and 4: rigs drawn from the identified covariance; the section gives
  // the probability per switch with its interval, the worst cases with their parameters, the
  // samples and seed, and the robust width per phase next to step 2's analytic and minimal.
  const CommandRun run = RunDefault(" --seed 4 --robust-target 0.4 --robust-samples 8");
  ASSERT_NE(run.exit_code, 2) << run.out << run.err;
  const auto json = nlohmann::json::parse(ReadText(Out(kReportJsonName)));
  ASSERT_TRUE(json["sections"].contains("robustness")) << run.out;
  const auto& section = json["sections"]["robustness"];
  EXPECT_EQ(section["facts"]["samples"], 8);
  EXPECT_EQ(section["facts"]["seed"], 4);
  EXPECT_EQ(section["facts"]["target"], 0.4);
  EXPECT_THAT(section["facts"]["distribution"].get<std::string>(), HasSubstr("k, b"));
  const auto& switches = section["tables"]["switches"];
  ASSERT_GE(switches.size(), 2u);
  for (const auto& sw : switches) {
    const double p = sw["probability"];
    EXPECT_NEAR(p, sw["exceedances"].get<double>() / 8.0, 1e-9) << sw.dump();
    EXPECT_LE(sw["interval_lo"].get<double>(), p);
    EXPECT_GE(sw["interval_hi"].get<double>(), p);
  }
  const auto& worst = section["tables"]["worst_cases"];
  ASSERT_FALSE(worst.empty());
  EXPECT_TRUE(worst[0].contains("k_N_m")) << worst[0].dump();
  EXPECT_TRUE(worst[0].contains("F_S_N")) << worst[0].dump();  // tied to F_C
  const auto& widths = section["tables"]["robust_dead_zone"];
  const auto& tuned = json["sections"]["tuning"]["tables"]["dead_zones"];
  ASSERT_EQ(widths.size(), tuned.size());
  for (std::size_t p = 0; p < widths.size(); ++p) {
    EXPECT_EQ(widths[p]["analytic_width_s"], tuned[p]["analytic_width_s"]);
    EXPECT_EQ(widths[p]["minimal_width_s"], tuned[p]["minimal_width_s"]);
    if (widths[p]["robust_found"].get<bool>()) {
      EXPECT_LE(widths[p]["interval_hi"].get<double>(), 0.4) << widths[p].dump();
    }
  }
  EXPECT_THAT(json["provenance"]["command"].get<std::string>(),
              HasSubstr("--robust-target 0.4 --robust-samples 8"));
  EXPECT_THAT(ReadText(Out(kReportHtmlName)), HasSubstr("id=\"robustness\""));
  EXPECT_THAT(run.out, HasSubstr("robustness: 8 rigs (seed 4)"));
}

// ---------------------------------------------------------------------------------------------
// xmllint

/// Problems of `xmllint --html --noout` on `file` (report_test_util.h's filter) and its exit
/// code if not 0.
std::vector<std::string> HtmlLintProblems(const fs::path& file, const fs::path& scratch) {
  const auto lint =
      report::testing::RunCommand("xmllint --html --noout " + Quote(file.string()), scratch);
  std::vector<std::string> problems = report::testing::HtmlLintProblems(lint.output);
  if (lint.exit_code != 0) problems.push_back("exit code " + std::to_string(lint.exit_code));
  return problems;
}

/// The top-level <svg>...</svg> elements of `html` (charts nest an <svg> for clipping).
std::vector<std::string> TopLevelSvgs(const std::string& html) {
  std::vector<std::string> svgs;
  std::size_t at = 0;
  while ((at = html.find("<svg", at)) != std::string::npos) {
    int depth = 0;
    std::size_t i = at;
    while (i < html.size()) {
      if (html.compare(i, 4, "<svg") == 0) {
        ++depth;
        i += 4;
      } else if (html.compare(i, 6, "</svg>") == 0) {
        i += 6;
        if (--depth == 0) break;
      } else {
        ++i;
      }
    }
    svgs.push_back(html.substr(at, i - at));
    at = i;
  }
  return svgs;
}

TEST_F(CommissionRunTest, ReportPassesXmllintAndEverySvgParsesAsXml) {
  const CommandRun run = RunDefault();
  ASSERT_EQ(run.exit_code, 0) << run.err;
  const std::string html = ReadText(Out(kReportHtmlName));
  const std::vector<std::string> svgs = TopLevelSvgs(html);
  // The page is linted as HTML with each chart emptied to <svg></svg>; the charts are parsed
  // as XML one by one below. Linting the whole page does not work with libxml2 2.9.14's HTML
  // parser (Debian 12's xmllint): it reports "error parsing attribute name" inside a valid
  // 3 kB `d` attribute at some byte offsets and not at others (the report of 72eb446: one
  // error at line 1789; the same file with one space added before it: none).
  std::string page = html;
  for (const std::string& svg : svgs) {
    page.replace(page.find(svg), svg.size(), "<svg></svg>");
  }
  WriteText(dir_.path() / "page.html", page);
  EXPECT_THAT(HtmlLintProblems(dir_.path() / "page.html", dir_.path()), ::testing::IsEmpty());
  // Identification: position, force, two residuals; program: y, F, v, a; the policy
  // comparison's switch zooms: F - F_exp, v, a for each of the 4 switches.
  EXPECT_EQ(svgs.size(), 8u + 3u * 4u);
  for (std::size_t i = 0; i < svgs.size(); ++i) {
    const fs::path file = dir_.path() / ("chart" + std::to_string(i) + ".svg");
    WriteText(file, svgs[i]);
    const auto lint =
        report::testing::RunCommand("xmllint --noout " + Quote(file.string()), dir_.path());
    EXPECT_EQ(lint.exit_code, 0) << "chart " << i << ": " << lint.output;
    EXPECT_EQ(lint.output, "") << "chart " << i;
  }
  // The check has teeth: a broken chart is reported.
  WriteText(dir_.path() / "broken.svg", svgs.front().substr(0, svgs.front().size() / 2));
  EXPECT_NE(report::testing::RunCommand(
                "xmllint --noout " + Quote((dir_.path() / "broken.svg").string()), dir_.path())
                .exit_code,
            0);
  // Self-contained.
  EXPECT_THAT(html, ::testing::Not(HasSubstr("<script")));
  EXPECT_THAT(html, ::testing::Not(HasSubstr("<link")));
  EXPECT_THAT(html, ::testing::Not(HasSubstr("url(")));
}

// ---------------------------------------------------------------------------------------------
// Headless Chromium

TEST_F(CommissionRunTest, ChromiumRendersTheReportWithItsSections) {
  using report::testing::kChromium;
  if (!fs::exists(kChromium)) {
    const char* ci = std::getenv("CI");
    if (ci != nullptr && std::string(ci) == "true") FAIL() << kChromium << " is missing";
    GTEST_SKIP() << kChromium << " not installed";
  }
  const CommandRun run = RunDefault();
  ASSERT_EQ(run.exit_code, 0) << run.err;
  const fs::path html = fs::absolute(Out(kReportHtmlName));
  const fs::path png = dir_.path() / "report.png";
  fs::create_directory(dir_.path() / "profile1");
  const auto shot =
      RunCommandStreams(report::testing::ChromiumCommand(
                            dir_.path() / "profile1", "--screenshot=" + Quote(png.string()), html),
                        dir_.path());
  ASSERT_EQ(shot.exit_code, 0) << shot.err;
  EXPECT_THAT(report::testing::ConsoleLines(shot.err), ::testing::IsEmpty());
  std::string error;
  const report::testing::Image image = report::testing::DecodePng(ReadText(png), &error);
  ASSERT_TRUE(error.empty()) << error;
  ASSERT_EQ(image.width, static_cast<std::uint32_t>(report::testing::kWindowWidth));
  std::set<int> colours;
  std::size_t non_white = 0, red_or_green = 0;
  for (const report::testing::Rgb& p : image.pixels) {
    colours.insert((p.r << 16) | (p.g << 8) | p.b);
    if (!report::testing::Near(p, {255, 255, 255}, 8)) ++non_white;
    // The verdict box's frame (the summary is at the top of the first screen).
    if (p.g > p.r + 60 || p.r > p.g + 80) ++red_or_green;
  }
  const double fraction = static_cast<double>(non_white) / static_cast<double>(image.pixels.size());
  EXPECT_GT(colours.size(), 50u) << "the page looks blank or flat";
  EXPECT_GT(fraction, 0.02);
  EXPECT_LT(fraction, 0.7);
  EXPECT_GT(red_or_green, 200u) << "no coloured verdict box or pass/fail cells";

  fs::create_directory(dir_.path() / "profile2");
  const auto dom = RunCommandStreams(
      report::testing::ChromiumCommand(dir_.path() / "profile2", "--dump-dom", html), dir_.path());
  ASSERT_EQ(dom.exit_code, 0) << dom.err;
  for (const char* heading : {"Summary", "Bench", "Identification", "Tuning", "Verification",
                              "Simulated program", "Policy comparison", "Provenance"}) {
    EXPECT_THAT(dom.out, HasSubstr(std::string("<h2>") + heading + "</h2>"));
  }
  EXPECT_THAT(dom.out, HasSubstr("Verdict: PASS"));
  EXPECT_THAT(dom.out, HasSubstr("Ipopt verifier (optim/verifier.h)"));
  EXPECT_THAT(report::testing::ConsoleLines(dom.err), ::testing::IsEmpty());
  if (const char* keep = std::getenv("BUMPLESS_REPORT_ARTIFACTS")) {
    fs::create_directories(keep);
    fs::copy_file(html, fs::path(keep) / "commission.html", fs::copy_options::overwrite_existing);
    fs::copy_file(png, fs::path(keep) / "commission.png", fs::copy_options::overwrite_existing);
  }
}

// ---------------------------------------------------------------------------------------------
// The report's numbers are report.json's.

/// HTML text back to plain text (the five escapes of EscapeHtml).
std::string Unescape(std::string s) {
  const std::pair<const char*, const char*> kEntities[] = {
      {"&lt;", "<"}, {"&gt;", ">"}, {"&quot;", "\""}, {"&#39;", "'"}, {"&amp;", "&"}};
  for (const auto& [entity, text] : kEntities) {
    for (std::size_t at = s.find(entity); at != std::string::npos; at = s.find(entity, at + 1)) {
      s.replace(at, std::strlen(entity), text);
    }
  }
  return s;
}

/// Cells of the <table class="data"> elements of one section, table by table, row by row.
std::vector<std::vector<std::vector<std::string>>> DataTables(const std::string& html,
                                                              const std::string& section_id) {
  const std::string open = "<div class=\"section\" id=\"" + section_id + "\">";
  const std::size_t begin = html.find(open);
  if (begin == std::string::npos) return {};
  std::size_t end = html.find("<div class=\"section\"", begin + open.size());
  if (end == std::string::npos) end = html.size();
  const std::string body = html.substr(begin, end - begin);
  std::vector<std::vector<std::vector<std::string>>> tables;
  const std::regex row_re("<tr>(.*?)</tr>");
  const std::regex cell_re("<td(?: class=\"[a-z]+\")?>(.*?)</td>");
  for (std::size_t at = body.find("<table class=\"data\">"); at != std::string::npos;
       at = body.find("<table class=\"data\">", at + 1)) {
    const std::size_t stop = body.find("</table>", at);
    const std::string table = body.substr(at, stop - at);
    std::vector<std::vector<std::string>> rows;
    for (auto r = std::sregex_iterator(table.begin(), table.end(), row_re);
         r != std::sregex_iterator(); ++r) {
      const std::string row = (*r)[1];
      std::vector<std::string> cells;
      for (auto c = std::sregex_iterator(row.begin(), row.end(), cell_re);
           c != std::sregex_iterator(); ++c) {
        cells.push_back(Unescape((*c)[1]));
      }
      if (!cells.empty()) rows.push_back(std::move(cells));  // the header row has <th> only
    }
    tables.push_back(std::move(rows));
  }
  return tables;
}

/// `cell` (HTML text) is the JSON value: a number parses to exactly the same double.
::testing::AssertionResult SameValue(const std::string& cell, const nlohmann::json& value) {
  if (value.is_null()) {
    return cell == "n/a" ? ::testing::AssertionSuccess()
                         : ::testing::AssertionFailure() << "'" << cell << "' vs null";
  }
  if (value.is_boolean()) {
    return cell == (value.get<bool>() ? "yes" : "no")
               ? ::testing::AssertionSuccess()
               : ::testing::AssertionFailure() << "'" << cell << "' vs " << value;
  }
  if (value.is_number()) {
    char* end = nullptr;
    const double parsed = std::strtod(cell.c_str(), &end);
    if (end != cell.c_str() + cell.size()) {
      return ::testing::AssertionFailure()
             << "'" << cell << "' is not a number (JSON " << value << ")";
    }
    return parsed == value.get<double>()
               ? ::testing::AssertionSuccess()
               : ::testing::AssertionFailure() << "'" << cell << "' vs " << value.dump();
  }
  return cell == value.get<std::string>()
             ? ::testing::AssertionSuccess()
             : ::testing::AssertionFailure() << "'" << cell << "' vs " << value;
}

TEST_F(CommissionRunTest, EveryNumberOfTheHtmlTablesIsTheJsonNumber) {
  const CommandRun run = RunDefault();
  ASSERT_EQ(run.exit_code, 0) << run.err;
  const std::string html = ReadText(Out(kReportHtmlName));
  const auto json = nlohmann::ordered_json::parse(ReadText(Out(kReportJsonName)));
  int numbers = 0;
  for (const auto& [id, section] : json["sections"].items()) {
    SCOPED_TRACE("section " + id);
    const auto tables = DataTables(html, id);
    // HTML: the facts table (not in the summary, whose facts are the verdict box), then the
    // tables in JSON order.
    std::size_t t = 0;
    if (id != "summary" && !section["facts"].empty()) {
      ASSERT_LT(t, tables.size());
      const auto& facts = tables[t++];
      ASSERT_EQ(facts.size(), section["facts"].size());
      std::size_t i = 0;
      for (const auto& [key, value] : section["facts"].items()) {
        EXPECT_TRUE(SameValue(facts[i++].at(1), value)) << key;
        numbers += value.is_number();
      }
    }
    for (const auto& [key, rows] : section["tables"].items()) {
      SCOPED_TRACE("table " + key);
      ASSERT_LT(t, tables.size());
      const auto& cells = tables[t++];
      ASSERT_EQ(cells.size(), rows.size());
      for (std::size_t r = 0; r < rows.size(); ++r) {
        ASSERT_EQ(cells[r].size(), rows[r].size()) << "row " << r;
        std::size_t c = 0;
        for (const auto& [column, value] : rows[r].items()) {
          EXPECT_TRUE(SameValue(cells[r][c++], value)) << "row " << r << " column " << column;
          numbers += value.is_number();
        }
      }
    }
    EXPECT_EQ(t, tables.size()) << "an HTML table that the JSON does not have";
  }
  EXPECT_GT(numbers, 200);
  // The identification and metrics tables are there and full.
  EXPECT_EQ(json["sections"]["identification"]["tables"]["parameters"].size(), 4u);
  EXPECT_EQ(json["sections"]["program"]["tables"]["switches"].size(), 4u);
  EXPECT_EQ(json["sections"]["program"]["tables"]["phases"].size(), 5u);
  // The check has teeth: a changed digit is found.
  const std::string k =
      json["sections"]["identification"]["tables"]["parameters"][0]["estimate"].dump();
  EXPECT_FALSE(SameValue(
      k + "1", json["sections"]["identification"]["tables"]["parameters"][0]["estimate"]));
}

// ---------------------------------------------------------------------------------------------
// Bad inputs: nothing runs, nothing is written.

TEST_F(CommissionRunTest, BadLogOrBenchStopsBeforeWritingAndKeepsTheEarlierReport) {
  const CommandRun good = RunDefault();
  ASSERT_EQ(good.exit_code, 0) << good.err;
  const auto earlier = ReadOutputs(dir_.path() / "out");

  // A log with a bad value on line 5, column y.
  std::string log = ReadText(dir_.path() / "log.csv");
  std::size_t line_start = 0;
  for (int i = 0; i < 4; ++i) line_start = log.find('\n', line_start) + 1;
  const std::size_t comma = log.find(',', line_start);
  log.replace(comma + 1, log.find(',', comma + 1) - comma - 1, "0.0x1");
  WriteText(dir_.path() / "bad.csv", log);
  const CommandRun bad_log = Commission(dir_.path(), "--log bad.csv --out out --quiet");
  EXPECT_EQ(bad_log.exit_code, 2);
  EXPECT_THAT(bad_log.err, HasSubstr("bad.csv:5"));
  EXPECT_THAT(bad_log.err, HasSubstr("(y)"));
  EXPECT_EQ(bad_log.out, "");

  // A log without the pressures or force.
  WriteText(dir_.path() / "noforce.csv", "t [s],u [V],y [m]\n0,0,0\n0.001,0,0\n");
  const CommandRun no_force = Commission(dir_.path(), "--log noforce.csv --out out --quiet");
  EXPECT_EQ(no_force.exit_code, 2);
  EXPECT_THAT(no_force.err, HasSubstr("noforce.csv"));

  // A bench with an invalid value, an unknown [commission] key, a bad free parameter.
  WriteText(dir_.path() / "bench.toml", "[plant]\nk = \"2 N/mm\"\nM = -1\n");
  const CommandRun bad_bench =
      Commission(dir_.path(), "bench.toml --log log.csv --out out --quiet");
  EXPECT_EQ(bad_bench.exit_code, 2);
  EXPECT_THAT(bad_bench.err, HasSubstr("bench.toml:3: plant.M: must be > 0"));
  WriteText(dir_.path() / "spec.toml", "[commission]\nforce_rms_error = \"3 N\"\nposition = 1\n");
  const CommandRun bad_key = Commission(dir_.path(), "spec.toml --log log.csv --out out --quiet");
  EXPECT_EQ(bad_key.exit_code, 2);
  EXPECT_THAT(bad_key.err, HasSubstr("spec.toml:3: commission.position: unknown key"));
  WriteText(dir_.path() / "free.toml", "[commission]\nfree = [\"k\", \"mass\"]\n");
  const CommandRun bad_free = Commission(dir_.path(), "free.toml --log log.csv --out out --quiet");
  EXPECT_EQ(bad_free.exit_code, 2);
  EXPECT_THAT(bad_free.err,
              HasSubstr("free.toml:2: commission.free[1]: unknown parameter (expected one of"));
  // A missing log.
  const CommandRun missing = Commission(dir_.path(), "--log nosuch.csv --out out --quiet");
  EXPECT_EQ(missing.exit_code, 2);
  EXPECT_THAT(missing.err, HasSubstr("nosuch.csv"));

  // The earlier report is untouched, and nothing else appeared.
  const auto after = ReadOutputs(dir_.path() / "out");
  for (const auto& [name, content] : earlier) {
    EXPECT_TRUE(after.at(name) == content) << name << " was modified";
  }
  std::size_t entries = 0;
  for ([[maybe_unused]] const auto& e : fs::directory_iterator(dir_.path() / "out")) ++entries;
  EXPECT_EQ(entries, 3u);
  // A bad input with a new --out creates no directory.
  const CommandRun fresh = Commission(dir_.path(), "--log bad.csv --out fresh --quiet");
  EXPECT_EQ(fresh.exit_code, 2);
  EXPECT_FALSE(fs::exists(dir_.path() / "fresh"));
}

// ---------------------------------------------------------------------------------------------
// In process: the verifier hook and a failing step.

TEST_F(CommissionRunTest, AFailingStepStopsThePipelineAndIsReported) {
  CommissionOptions options;
  options.log = dir_.path() / "log.csv";
  options.out_dir = dir_.path() / "out";
  CommissionInputs inputs = LoadCommissionInputs(options);
  int calls = 0;
  const Verifier broken = [&calls](const VerificationInput& in) -> VerificationReport {
    ++calls;
    EXPECT_EQ(in.scenario.switching.policy, SwitchPolicy::kAnalytic);
    EXPECT_NE(in.identification, nullptr);
    throw std::runtime_error("solver exploded");
  };
  const CommissionRecord record = RunCommissioningOn(options, std::move(inputs), broken);
  const commissioning::CommissionRun& run = record.run;
  EXPECT_EQ(calls, 1);
  ASSERT_EQ(run.failed_step(), CommissionStep::kVerify);
  EXPECT_EQ(run.steps[0].state, StepState::kDone);
  EXPECT_EQ(run.steps[1].state, StepState::kDone);
  EXPECT_EQ(run.steps[2].state, StepState::kFailed);
  EXPECT_EQ(run.steps[2].message, "verify: solver exploded");
  EXPECT_EQ(run.steps[3].state, StepState::kNotRun);
  EXPECT_EQ(run.steps[4].state, StepState::kNotRun);
  EXPECT_FALSE(run.ok());
  EXPECT_EQ(run.message(), "step \"verify\" failed: verify: solver exploded");
  // Still reported: the steps done, the one that failed, the ones not run.
  const ReportData data = BuildReportData(record, "test");
  EXPECT_EQ(data.verdict, "FAIL");
  EXPECT_EQ(data.failed_step, "verify");
  const std::string html = RenderReportHtml(data, record);
  EXPECT_THAT(html, HasSubstr("Verdict: FAIL, step &quot;verify&quot; failed"));
  EXPECT_THAT(html, HasSubstr("Step status: not run. not run: step &quot;verify&quot; failed"));
  const auto json = nlohmann::json::parse(RenderReportJson(data));
  EXPECT_EQ(json["failed_step"], "verify");
  EXPECT_EQ(json["sections"]["verification"]["status"], "failed");
  EXPECT_EQ(json["sections"]["program"]["status"], "not run");
  EXPECT_EQ(json["sections"]["identification"]["tables"]["parameters"].size(), 4u);
  EXPECT_EQ(FormatRunCsv(run).find('\n') + 1, FormatRunCsv(run).size()) << "header only";
}

// ---------------------------------------------------------------------------------------------
// Small pieces.

// Issue 11, point 5: two commissions into one folder, the first delayed between its renames by
// the test hook (BUMPLESS_TEST_RENAME_DELAY_MS), leave the three files of one run. Without the
// folder lock the second run's three renames land between the first run's, and the folder
// holds report.html from B with report.json and run.csv from A. ~15 s (5 s + 5 s of delay).
TEST(CommissionConcurrencyTest, TwoRunsIntoOneFolderLeaveTheFilesOfOneRun) {
  TempDir dir;
  // Short programs of different lengths, so that run.csv tells the runs apart too.
  for (const auto& [name, periods] : {std::pair<std::string, int>{"a.toml", 2}, {"b.toml", 3}}) {
    WriteText(dir.path() / name,
              "[[program.segment]]\ntype = \"hold\"\nduration = 0.2\n"
              "[[program.segment]]\ntype = \"move\"\ntarget = \"10 mm\"\nduration = 0.3\n"
              "[[program.segment]]\ntype = \"force_sine\"\namplitude = 20\nfrequency = 2\n"
              "periods = " +
                  std::to_string(periods) +
                  "\n[[program.segment]]\ntype = \"hold\"\nduration = 0.3\n");
  }
  const std::string log = Quote(BUMPLESS_DATA_DIR "/logs/rig.csv");
  auto command = [&](const std::string& run) {
    return Quote(BUMPLESS_EXECUTABLE) + " commission " + run + ".toml --log " + log +
           " --out out --quiet --timestamp " + run + " >" + run + ".out 2>&1";
  };
  const std::string a = "cd " + Quote(dir.path().string()) +
                        " && BUMPLESS_TEST_RENAME_DELAY_MS=5000 " + command("a") +
                        "; echo $? >a.status";
  const pid_t first = ::fork();
  if (first == 0) {
    ::execl("/bin/sh", "sh", "-c", a.c_str(), static_cast<char*>(nullptr));
    ::_exit(127);
  }
  ASSERT_GT(first, 0);
  // B starts once A has renamed its first file (A then sleeps 5 s before each of the others).
  const auto deadline = std::chrono::steady_clock::now() + std::chrono::seconds(120);
  while (!fs::exists(dir.path() / "out" / kReportHtmlName) &&
         std::chrono::steady_clock::now() < deadline) {
    std::this_thread::sleep_for(std::chrono::milliseconds(20));
  }
  const auto b =
      RunCommandStreams("cd " + Quote(dir.path().string()) + " && " + command("b"), dir.path());
  ::waitpid(first, nullptr, 0);
  EXPECT_EQ(b.exit_code, 0) << ReadText(dir.path() / "b.out");
  EXPECT_EQ(ReadText(dir.path() / "a.status"), "0\n") << ReadText(dir.path() / "a.out");

  const auto json = nlohmann::json::parse(ReadText(dir.path() / "out" / kReportJsonName));
  const std::string run = json["provenance"]["timestamp"].get<std::string>();
  const std::string html = ReadText(dir.path() / "out" / kReportHtmlName);
  const std::string csv = ReadText(dir.path() / "out" / kRunCsvName);
  const long rows = static_cast<long>(std::count(csv.begin(), csv.end(), '\n')) - 1;
  EXPECT_EQ(rows, json["sections"]["program"]["facts"]["samples"].get<long>())
      << "run.csv and report.json come from different runs";
  const std::string other = run == "a" ? "b" : "a";
  EXPECT_NE(html.find("--timestamp &#39;" + run + "&#39;"), std::string::npos)
      << "report.html and report.json come from different runs";
  EXPECT_EQ(html.find("--timestamp &#39;" + other + "&#39;"), std::string::npos);
  EXPECT_EQ(run, "b");  // B waited for A's lock on the folder, then replaced all three
}

TEST(ReportValueTest, NumbersAreRoundedOnceAndPrintedSoTheyReadBack) {
  EXPECT_EQ(FormatReportValue(ReportNumber(2499.951234)), "2499.95");
  EXPECT_EQ(FormatReportValue(ReportNumber(3.0467912e-8)), "3.04679e-08");
  EXPECT_EQ(FormatReportValue(ReportNumber(0.1 + 0.2)), "0.3");
  EXPECT_EQ(FormatReportValue(ReportNumber(-0.0)), "0");
  EXPECT_EQ(FormatReportValue(ReportNumber(std::nan(""))), "n/a");
  EXPECT_EQ(FormatReportValue(ReportValue{std::int64_t{15454}}), "15454");
  EXPECT_EQ(FormatReportValue(ReportValue{true}), "yes");
  for (double x : {1.0 / 3.0, 12345678.9, -7.77e-12, 1e300, 0.000123456789}) {
    const ReportValue v = ReportNumber(x);
    const std::string text = FormatReportValue(v);
    EXPECT_EQ(std::strtod(text.c_str(), nullptr), std::get<double>(v)) << text;
    EXPECT_EQ(nlohmann::json(std::get<double>(v)).get<double>(), std::get<double>(v));
  }
}

TEST(Sha256Test, KnownVectors) {
  EXPECT_EQ(Sha256Hex(""), "e3b0c44298fc1c149afbf4c8996fb92427ae41e4649b934ca495991b7852b855");
  EXPECT_EQ(Sha256Hex("abc"), "ba7816bf8f01cfea414140de5dae2223b00361a396177a9cb410ff61f20015ad");
  TempDir dir;
  WriteText(dir.path() / "abc.txt", "abc");
  EXPECT_EQ(Sha256OfFile(dir.path() / "abc.txt"), Sha256Hex("abc"));
  EXPECT_THROW(Sha256OfFile(dir.path() / "missing"), std::runtime_error);
}

TEST(CommissionConfigTest, TheCommissionTableIsReadWithLocations) {
  const io::ScenarioFile f = io::ReadScenarioString(
      "[commission]\nposition_max_error = \"0.2 mm\"\nforce_rms_error = 3\n"
      "free = [\"k\", \"b\"]\nverify_stiffness_factors = [0.5, 2]\n",
      "spec.toml");
  EXPECT_EQ(f.commission.position_max_error, 0.2e-3);
  EXPECT_EQ(f.commission.force_rms_error, 3.0);
  EXPECT_THAT(f.commission.free, ::testing::ElementsAre("k", "b"));
  EXPECT_THAT(f.commission.verify_stiffness_factors, ::testing::ElementsAre(0.5, 2.0));
  EXPECT_EQ(f.sources.at("commission.free").line, 4);
  const CommissionSettings defaults;
  EXPECT_EQ(io::ReadScenarioString("", "empty.toml").commission.free, defaults.free);
  auto error = [](const std::string& toml) {
    try {
      io::ReadScenarioString(toml, "spec.toml");
    } catch (const io::ConfigError& e) {
      return std::string(e.what());
    }
    return std::string("no error");
  };
  EXPECT_EQ(error("[commission]\nforce_rms_error = -1\n"),
            "spec.toml:2: commission.force_rms_error: must be > 0 N (got -1)");
  EXPECT_EQ(error("[commission]\nverify_stiffness_factors = [1, 0]\n"),
            "spec.toml:2: commission.verify_stiffness_factors[1]: must be a finite number > 0 "
            "(got 0)");
  EXPECT_EQ(error("[commission]\nfree = []\n"),
            "spec.toml:2: commission.free: expected a non-empty array of parameter names (got "
            "an empty array)");
}

TEST(WriteFilesAtomicallyTest, AllOrNothingBeforeTheRenames) {
  TempDir dir;
  const fs::path a = dir.path() / "a.txt", b = dir.path() / "b.txt";
  WriteText(a, "old a");
  WriteText(b, "old b");
  const std::vector<OutputFile> files = {{a, "new a"}, {b, "new b"}};
  WriteFilesAtomically(files);
  EXPECT_EQ(ReadText(a), "new a");
  EXPECT_EQ(ReadText(b), "new b");
  // The second target over an input: nothing is replaced.
  const std::vector<fs::path> inputs = {b};
  const std::vector<OutputFile> again = {{a, "newer a"}, {b, "newer b"}};
  EXPECT_THROW(WriteFilesAtomically(again, inputs), OutputError);
  EXPECT_EQ(ReadText(a), "new a");
  // A target in a missing directory: nothing is replaced either.
  const std::vector<OutputFile> missing = {{a, "newer a"}, {dir.path() / "no" / "c", "c"}};
  EXPECT_THROW(WriteFilesAtomically(missing), OutputError);
  EXPECT_EQ(ReadText(a), "new a");
  // The same target twice.
  const std::vector<OutputFile> twice = {{a, "1"}, {dir.path() / "." / "a.txt", "2"}};
  EXPECT_THROW(WriteFilesAtomically(twice), OutputError);
  EXPECT_EQ(dir.Entries(), (std::vector<std::string>{"a.txt", "b.txt"}));
}

}  // namespace
}  // namespace bumpless::app
