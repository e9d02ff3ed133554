// Runs the real `bumpless` executable (BUMPLESS_EXECUTABLE) and checks exit statuses and
// messages.
#include <algorithm>
#include <cstddef>
#include <cstdlib>
#include <filesystem>
#include <optional>
#include <sstream>
#include <string>
#include <string_view>
#include <utility>
#include <vector>

#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include <nlohmann/json.hpp>

#include "bumpless/app/command.h"
#include "bumpless/core/switch_floor.h"
#include "run_bumpless.h"
#include "test_files.h"

namespace bumpless::app {
namespace {

using testing::Bumpless;
using ::testing::HasSubstr;
using testing::OneLine;
using testing::Outcome;
using testing::ReadText;
using ::testing::StartsWith;
using testing::TempDir;
using testing::WriteText;

TEST(CliTest, HelpExplainsEveryOptionWithUnits) {
  TempDir dir;
  Outcome r = Bumpless(dir, "--help");
  EXPECT_EQ(r.status, 0);
  EXPECT_THAT(r.out, HasSubstr("simulate"));
  EXPECT_THAT(r.out, HasSubstr("Exit status: 0 success; 1 the job failed"));
  r = Bumpless(dir, "simulate --help");
  EXPECT_EQ(r.status, 0);
  for (const char* text :
       {"FILE", "--out PATH", "--json PATH", "--plant-step S", "[s]", "--decimation N",
        "bumpless-run.csv in the current directory", "\"210 bar\""}) {
    EXPECT_THAT(OneLine(r.out), HasSubstr(text));
  }
  r = Bumpless(dir, "--version");
  EXPECT_EQ(r.status, 0);
  EXPECT_THAT(r.out, StartsWith("0."));
}

// The widest line of `text` [columns: UTF-8 code points] and that line.
std::pair<std::size_t, std::string> WidestLine(const std::string& text) {
  std::pair<std::size_t, std::string> widest{0, ""};
  std::istringstream in(text);
  for (std::string line; std::getline(in, line);) {
    std::size_t columns = 0;
    for (const char c : line) columns += (static_cast<unsigned char>(c) & 0xC0) != 0x80 ? 1 : 0;
    if (columns > widest.first) widest = {columns, line};
  }
  return widest;
}

// Every --help fits in 100 columns: the help formatter (command.h, MakeHelpFormatter) wraps the
// descriptions and footers, which were up to 310 columns wide (identify's), the floor formula's
// two lines 115 and 150 (verify, compare, commission, robustness). The words are kept: the
// formula and its symbols (switch_floor.h) read the same with the line breaks taken out.
TEST(CliTest, EveryHelpFitsInOneHundredColumns) {
  constexpr std::size_t kWidest = 100;  // [columns]
  TempDir dir;
  for (const std::string command :
       {"", "simulate", "compare", "tune", "identify", "commission", "verify", "robustness"}) {
    const Outcome r = Bumpless(dir, command + " --help");
    ASSERT_EQ(r.status, 0) << command << r.err;
    const auto [columns, line] = WidestLine(r.out);
    EXPECT_LE(columns, kWidest) << "bumpless " << command << " --help: " << line;
    EXPECT_GT(r.out.size(), 500u) << command;  // the help itself, not an error
    if (command == "verify" || command == "compare" || command == "commission" ||
        command == "robustness") {
      EXPECT_THAT(OneLine(r.out), HasSubstr("F_floor = " + std::string(kHoldRippleFloorFormula)))
          << command;
      EXPECT_THAT(OneLine(r.out), HasSubstr("(" + std::string(kHoldRippleFloorSymbols) + ")"))
          << command;
    }
  }
}

// The help formatter's line breaking (WrapHelpText): at the last space that fits, continuation
// lines indented as the line plus two when it is indented, lines that fit and a word longer than
// the width left whole, line breaks kept, UTF-8 counted in code points.
TEST(CliTest, HelpTextWrapsAtSpacesWithAHangingIndent) {
  EXPECT_EQ(WrapHelpText("one two three", 9), "one two\nthree\n");
  EXPECT_EQ(WrapHelpText("one two three", 13), "one two three\n");
  EXPECT_EQ(WrapHelpText("  one two three four", 12), "  one two\n    three\n    four\n");
  EXPECT_EQ(WrapHelpText("abcdefghij kl", 5), "abcdefghij\nkl\n");
  EXPECT_EQ(WrapHelpText("a b\n\nc d e\n", 3), "a b\n\nc d\ne\n");
  EXPECT_EQ(WrapHelpText("one  two", 4), "one\ntwo\n");
  // "\u00b5m" is two columns, three bytes: "10 \u00b5m" fits in 5 columns.
  EXPECT_EQ(WrapHelpText("10 \u00b5m x", 5), "10 \u00b5m\nx\n");
}

// Issue 15, deliver 6: the program does not link matio, whose HDF5 brings curl, GnuTLS, libssl,
// Kerberos, LDAP and SASL (32 shared objects, about 11 ms of CPU at every start), nor OpenSSL's
// libcrypto (about 3 ms), which only the report's SHA-256 uses. The dynamic loader lists every
// object it would map (LD_TRACE_LOADED_OBJECTS, what ldd runs); both are loaded at their first
// use, which IdentifyCliTest's MAT files and the commission tests exercise through this
// program.
TEST(CliTest, StartUpLoadsNeitherMatioNorOpenSsl) {
  TempDir dir;
  const std::string listing = (dir / "loaded.txt").string();
  const std::string command = "LD_TRACE_LOADED_OBJECTS=1 " + testing::Quote(BUMPLESS_EXECUTABLE) +
                              " >" + testing::Quote(listing);
  ASSERT_EQ(std::system(command.c_str()), 0);
  const std::string loaded = ReadText(listing);
  ASSERT_THAT(loaded, HasSubstr("libstdc++")) << "the loader lists the shared objects";
  for (const char* library : {"libmatio", "libhdf5", "libcurl", "libgnutls", "libssl.", "libkrb5",
                              "libldap", "libcrypto."}) {
    EXPECT_THAT(loaded, ::testing::Not(HasSubstr(library))) << library << " at start-up";
  }
}

// Issue 15: Open MPI is `robustness`'s transport under mpirun, in a module the program loads
// then (bumpless_mpi_transport.so): no command maps libmpi, Open MPI's runtime (open-rte,
// open-pal), hwloc or libevent at start-up.
TEST(CliTest, StartUpLoadsNoMpi) {
  TempDir dir;
  const std::string listing = (dir / "loaded.txt").string();
  const std::string command = "LD_TRACE_LOADED_OBJECTS=1 " + testing::Quote(BUMPLESS_EXECUTABLE) +
                              " --version >" + testing::Quote(listing);
  ASSERT_EQ(std::system(command.c_str()), 0);
  const std::string loaded = ReadText(listing);
  ASSERT_THAT(loaded, HasSubstr("libstdc++")) << "the loader lists the shared objects";
  for (const char* library : {"libmpi", "libopen-rte", "libopen-pal", "libhwloc", "libevent"}) {
    EXPECT_THAT(loaded, ::testing::Not(HasSubstr(library))) << library << " at start-up";
  }
}

/// The entries of each RUNPATH and RPATH that `readelf -d` shows for `file` ("Library runpath:
/// [a:b]"), with the number of such tags in `tags`.
std::vector<std::string> SearchPathEntries(const std::string& file, int& tags) {
  TempDir dir;
  const std::string listing = (dir / "dynamic.txt").string();
  const std::string command = testing::Quote(BUMPLESS_READELF) + " -d " + testing::Quote(file) +
                              " >" + testing::Quote(listing);
  EXPECT_EQ(std::system(command.c_str()), 0) << command;
  const std::string text = ReadText(listing);
  EXPECT_THAT(text, HasSubstr("Dynamic section")) << file;
  std::vector<std::string> entries;
  tags = 0;
  std::size_t at = 0;
  while ((at = text.find("Library r", at)) != std::string::npos) {
    const std::size_t open = text.find('[', at), close = text.find(']', open);
    if (open == std::string::npos || close == std::string::npos) break;
    ++tags;
    const std::string value = text.substr(open + 1, close - open - 1);
    std::size_t begin = 0;
    for (std::size_t colon; (colon = value.find(':', begin)) != std::string::npos;) {
      entries.push_back(value.substr(begin, colon - begin));
      begin = colon + 1;
    }
    entries.push_back(value.substr(begin));
    at = close;
  }
  return entries;
}

// An empty entry of a RUNPATH or RPATH ("/usr/lib/x86_64-linux-gnu/openmpi/lib:", the build
// tree's program when it linked Open MPI) makes the dynamic loader search the current folder
// for the program's libraries: a library planted there would be loaded. Neither the program nor
// the MPI transport module has one.
TEST(CliTest, NoEmptyEntryInTheLibrarySearchPath) {
  std::vector<std::string> files = {BUMPLESS_EXECUTABLE};
#ifdef BUMPLESS_MPI_TRANSPORT_FILE
  files.push_back(BUMPLESS_MPI_TRANSPORT_FILE);
#endif
  for (const std::string& file : files) {
    int tags = 0;
    for (const std::string& entry : SearchPathEntries(file, tags)) {
      EXPECT_FALSE(entry.empty()) << file << ": an empty RUNPATH/RPATH entry (" << tags
                                  << " tag(s))";
    }
  }
}

TEST(CliTest, BadFlagsExitTwo) {
  TempDir dir;
  Outcome r = Bumpless(dir, "");
  EXPECT_EQ(r.status, 2);
  EXPECT_THAT(r.err, StartsWith("bumpless: A subcommand is required"));
  r = Bumpless(dir, "frobnicate");
  EXPECT_EQ(r.status, 2);
  EXPECT_THAT(r.err, StartsWith("bumpless: "));
  r = Bumpless(dir, "simulate --decimation many");
  EXPECT_EQ(r.status, 2);
  EXPECT_THAT(r.err, StartsWith("bumpless: "));
  r = Bumpless(dir, "simulate --decimation 0");
  EXPECT_EQ(r.status, 2);
  EXPECT_EQ(r.err, "bumpless: --decimation: must be >= 1 (got 0)\n");
  r = Bumpless(dir, "simulate --plant-step -1e-5");
  EXPECT_EQ(r.status, 2);
  EXPECT_EQ(r.err, "bumpless: --plant-step: must be a finite number > 0 s (got -1e-05)\n");
  r = Bumpless(dir, "simulate --plant-step inf");  // the library's check, named as the flag
  EXPECT_EQ(r.status, 2);
  EXPECT_EQ(r.err, "bumpless: --plant-step: must be a finite number > 0 s (got inf)\n");
  r = Bumpless(dir, "simulate a.toml b.toml");
  EXPECT_EQ(r.status, 2);
}

TEST(CliTest, ConfigErrorsExitTwoWithFileLineKey) {
  TempDir dir;
  Outcome r = Bumpless(dir, "simulate missing.toml");
  EXPECT_EQ(r.status, 2);
  EXPECT_EQ(r.err, "bumpless: missing.toml: cannot open: No such file or directory\n");
  WriteText(dir / "bad.toml", "[plant]\nM = 5.9\nmass = 3\n");
  r = Bumpless(dir, "simulate bad.toml");
  EXPECT_EQ(r.status, 2);
  EXPECT_THAT(r.err, StartsWith("bumpless: bad.toml:3: plant.mass: unknown key (expected one "
                                "of M, b, k,"));
  WriteText(dir / "negative.toml", "[plant]\nM = \"-5 kg\"\n");
  r = Bumpless(dir, "simulate negative.toml");
  EXPECT_EQ(r.status, 2);
  EXPECT_EQ(r.err, "bumpless: negative.toml:2: plant.M: must be > 0 kg (got -5)\n");
  EXPECT_FALSE(std::filesystem::exists(dir / "bumpless-run.csv"));
}

TEST(CliTest, RefusesToWriteOverAnInput) {
  TempDir dir;
  WriteText(dir / "bench.toml", "[plant]\nM = 5.9\n");
  WriteText(dir / "run.toml", "include = \"bench.toml\"\n");
  Outcome r = Bumpless(dir, "simulate run.toml --out run.toml");
  EXPECT_EQ(r.status, 2);
  EXPECT_EQ(r.err, "bumpless: run.toml: refusing to overwrite the input file run.toml\n");
  r = Bumpless(dir, "simulate run.toml --out ./bench.toml");
  EXPECT_EQ(r.status, 2);
  EXPECT_EQ(r.err, "bumpless: ./bench.toml: refusing to overwrite the input file bench.toml\n");
  r = Bumpless(dir, "simulate run.toml --json bench.toml");
  EXPECT_EQ(r.status, 2);
  EXPECT_EQ(ReadText(dir / "run.toml"), "include = \"bench.toml\"\n");
  EXPECT_EQ(ReadText(dir / "bench.toml"), "[plant]\nM = 5.9\n");
}

TEST(CliTest, SimulatesAShortScenario) {
  TempDir dir;
  WriteText(dir / "short.toml",
            "[[program.segment]]\ntype = \"hold\"\nduration = \"0.05 s\"\n"
            "[[program.segment]]\ntype = \"move\"\ntarget = \"5 mm\"\nduration = \"0.1 s\"\n"
            "[simulation]\ndecimation = 10\n");
  const Outcome r = Bumpless(dir, "simulate short.toml --json run.json");
  EXPECT_EQ(r.status, 0) << r.err;
  EXPECT_THAT(r.out, HasSubstr("csv        bumpless-run.csv"));
  EXPECT_THAT(ReadText(dir / "bumpless-run.csv"), StartsWith("t [s],"));
  EXPECT_THAT(ReadText(dir / "run.json"), HasSubstr("\"status\": \"completed\""));
}

}  // namespace
}  // namespace bumpless::app

namespace bumpless::app {
namespace {

TEST(CompareCommandTest, OneRowPerPolicyAndTheJsonDocument) {
  TempDir dir;
  const Outcome r = Bumpless(dir, "compare --json cmp.json --tuned-widths 0.6,0.6");
  ASSERT_EQ(r.status, 0) << r.err;
  for (const char* name :
       {"naive", "hysteresis", "fixed", "analytic-paper", "analytic", "reinitialised", "tuned"}) {
    EXPECT_THAT(r.out, HasSubstr(std::string("\n") + name + " ")) << name;
  }
  // The friction analysis of each force phase (frictionless here): it comes to rest.
  EXPECT_THAT(r.out, HasSubstr("friction   phase 1"));
  const nlohmann::json j = nlohmann::json::parse(ReadText(dir / "cmp.json"));
  ASSERT_EQ(j["residual_friction"].size(), 2u);
  EXPECT_EQ(j["residual_friction"][0]["comes_to_rest"], true);
  ASSERT_EQ(j["policies"].size(), 7u);
  EXPECT_EQ(j["policies"][5]["policy"], "reinitialised");
  EXPECT_EQ(j["policies"][5]["residual_rests"], true);
  EXPECT_EQ(j["policies"][0]["policy"], "naive");
  EXPECT_GE(j["policies"][0]["switch_back"]["peak_force_deviation_N"].get<double>(), 50.0);
  EXPECT_EQ(j["policies"][4]["policy"], "analytic");
  EXPECT_LE(j["policies"][4]["switch_back"]["peak_force_deviation_N"].get<double>(), 1.0);
  // The worst over both directions includes the force entries (metrics_test.cc: their floor).
  EXPECT_GE(j["policies"][4]["peak_force_deviation_N"].get<double>(),
            j["policies"][4]["switch_to_force"]["peak_force_deviation_N"].get<double>());
  for (const auto& p : j["policies"]) {
    for (const char* key : {"peak_force_deviation_N", "dead_zone_s", "cycle_time_s"}) {
      EXPECT_TRUE(p[key].is_number()) << p["policy"] << " " << key;
    }
    EXPECT_EQ(p["all_dead_zones_feasible"].is_boolean(), true) << p["policy"];
    // The switch to force that rises most above its hold-ripple floor (switch_floor.h).
    EXPECT_GT(p["to_force_floor_N"].get<double>(), 0.0) << p["policy"];
    EXPECT_LE(p["to_force_excess_N"].get<double>(),
              p["switch_to_force"]["peak_force_deviation_N"].get<double>() -
                  p["to_force_floor_N"].get<double>() + 1e-12)
        << p["policy"];
    EXPECT_EQ(p["within_F_tol"].get<bool>(),
              p["residual_rests"].get<bool>() &&
                  p["switch_back"]["peak_force_deviation_N"].get<double>() <= j["F_tol_N"] &&
                  p["to_force_excess_N"].get<double>() <= j["F_tol_N"])
        << p["policy"];
    for (const char* direction : {"switch_back", "switch_to_force"}) {
      EXPECT_EQ(p[direction]["switches"], 2) << p["policy"] << " " << direction;
      for (const char* key :
           {"peak_force_deviation_N", "peak_velocity_m_s", "acceleration_jump_m_s2",
            "peak_acceleration_m_s2", "peak_jerk_m_s3"}) {
        EXPECT_TRUE(p[direction][key].is_number()) << p["policy"] << " " << direction << key;
      }
    }
  }
}

TEST(CompareCommandTest, ARunThatLeavesTheStrokeHasNullPeaksAndNoVerdict) {
  TempDir dir;
  // 400 N on the 1000 N/m spring asks for 0.4 m: every policy's run hits the end of stroke.
  WriteText(dir / "stroke.toml",
            "[[program.segment]]\ntype = \"hold\"\nduration = \"0.1 s\"\n"
            "[[program.segment]]\ntype = \"force_sine\"\namplitude = \"400 N\"\n"
            "frequency = \"1 Hz\"\nperiods = 1\n"
            "[[program.segment]]\ntype = \"hold\"\nduration = \"0.5 s\"\n");
  const Outcome r = Bumpless(dir, "compare stroke.toml --json cmp.json");
  EXPECT_EQ(r.status, 1) << r.err;
  EXPECT_THAT(r.out, HasSubstr("run failed: left the physical domain"));
  EXPECT_THAT(r.out, HasSubstr("n/a"));
  const nlohmann::json j = nlohmann::json::parse(ReadText(dir / "cmp.json"));
  ASSERT_EQ(j["policies"].size(), 6u);
  for (const auto& p : j["policies"]) {
    EXPECT_EQ(p["status"], "left the physical domain") << p["policy"];
    EXPECT_EQ(p["within_F_tol"], false) << p["policy"];
    for (const char* key :
         {"peak_force_deviation_N", "switch_back", "switch_to_force", "to_force_switch",
          "to_force_switch_peak_N", "to_force_floor_N", "to_force_excess_N",
          "all_dead_zones_feasible", "move_peak_jerk_m_s3"}) {
      EXPECT_TRUE(p[key].is_null()) << p["policy"] << " " << key;
    }
  }
}

// Issue 14, "both directions judged ... in compare": the bench identified from data/logs/rig.csv
// with the sampled-data force law, as commission runs it. Its switches to force peak above
// F_tol (the hold ripple of the sine's start), so a strict F_tol would fail every policy;
// judged by their excess over the floor, as commission's specification judges them, the
// analytic policy is within F_tol, and the row shows peak, floor and excess.
TEST(CompareCommandTest, TheRigLogsBenchIsWithinFtolAboveTheHoldRippleFloor) {
  TempDir dir;
  const Outcome id = Bumpless(dir, "identify " + testing::Quote(BUMPLESS_DATA_DIR "/logs/rig.csv") +
                                       " --out-bench rig_bench.toml");
  ASSERT_EQ(id.status, 0) << id.err;
  WriteText(dir / "rig.toml",
            "include = \"rig_bench.toml\"\n[controller]\nsampled_force_law = true\n");
  const Outcome r = Bumpless(dir, "compare rig.toml --json cmp.json");
  ASSERT_EQ(r.status, 0) << r.err;
  EXPECT_THAT(r.out, HasSubstr("to-F # to-F dF [N]   floor [N]  excess [N]"));
  EXPECT_THAT(r.out, ::testing::ContainsRegex("\nanalytic +[^\n]*within F_tol\n"));
  const nlohmann::json j = nlohmann::json::parse(ReadText(dir / "cmp.json"));
  const nlohmann::json& analytic = j["policies"][4];
  ASSERT_EQ(analytic["policy"], "analytic");
  const double F_tol = j["F_tol_N"].get<double>();
  EXPECT_GT(analytic["switch_to_force"]["peak_force_deviation_N"].get<double>(), F_tol);
  EXPECT_LE(analytic["to_force_excess_N"].get<double>(), F_tol);
  // One switch's peak, floor and excess (the largest excess), beside the run's largest peak.
  const double peak = analytic["to_force_switch_peak_N"].get<double>();
  EXPECT_DOUBLE_EQ(peak - analytic["to_force_floor_N"].get<double>(),
                   analytic["to_force_excess_N"].get<double>());
  EXPECT_LE(peak, analytic["switch_to_force"]["peak_force_deviation_N"].get<double>());
  EXPECT_TRUE(analytic["to_force_switch"].is_number_integer());
  EXPECT_LE(analytic["switch_back"]["peak_force_deviation_N"].get<double>(), F_tol);
  EXPECT_EQ(analytic["within_F_tol"], true);
  // Naive still fails, by its switch back.
  EXPECT_EQ(j["policies"][0]["within_F_tol"], false);
  EXPECT_GT(j["policies"][0]["switch_back"]["peak_force_deviation_N"].get<double>(), F_tol);
}

// Issue 14, "friction unknown to the controllers": 20 N of friction in the plant, none in the
// controllers' model. The sampled force loop reverses the friction the model lacks: compare
// says limit cycle for each force phase, with the predicted amplitude and the cause and the
// advice to identify the friction, no policy claims F_tol, and the exit status is 1 (no
// bumpless switch can be claimed). Measured (this scenario): loop reaction c = 1.577 / 1.487,
// predicted amplitude 10.96 / 9.27 mm, 0.147 / 0.124 m/s.
TEST(CompareCommandTest, FrictionUnknownToTheControllersIsALimitCycleAndNoClaim) {
  TempDir dir;
  WriteText(
      dir / "unknown.toml",
      "include = " + testing::Quote(BUMPLESS_DATA_DIR "/programs/default.toml") +
          "\n[plant]\nF_C = \"20 N\"\nF_S = \"20 N\"\n[model]\nF_C = \"0 N\"\nF_S = \"0 N\"\n");
  const Outcome r = Bumpless(dir, "compare unknown.toml --json cmp.json");
  EXPECT_EQ(r.status, 1) << r.out << r.err;
  EXPECT_THAT(r.err, HasSubstr("no bumpless switch can be claimed"));
  EXPECT_THAT(r.err, HasSubstr("identify the friction"));
  for (const char* phase : {"friction   phase 0", "friction   phase 1"}) {
    // The phase's line: the rest class, the cause, the predicted amplitude, the advice.
    const std::size_t at = r.out.find(phase);
    ASSERT_NE(at, std::string::npos) << phase << "\n" << r.out;
    const std::string line = r.out.substr(at, r.out.find('\n', at) - at);
    EXPECT_THAT(line, HasSubstr("limit cycle")) << line;
    EXPECT_THAT(line, HasSubstr("the sampled force loop reverses the friction")) << line;
    EXPECT_THAT(line, HasSubstr("never comes to rest, predicted amplitude")) << line;
    EXPECT_THAT(line, HasSubstr("Identify the friction")) << line;
  }
  // No policy's verdict says within F_tol; each says why there is no claim.
  EXPECT_THAT(r.out, ::testing::Not(::testing::ContainsRegex("\n[a-z-]+ +[^\n]* within F_tol")));
  const nlohmann::json j = nlohmann::json::parse(ReadText(dir / "cmp.json"));
  ASSERT_EQ(j["residual_friction"].size(), 2u);
  for (const auto& a : j["residual_friction"]) {
    EXPECT_EQ(a["rest"], "limit cycle") << a["phase"];
    EXPECT_EQ(a["comes_to_rest"], false) << a["phase"];
    EXPECT_GT(a["loop_reaction"].get<double>(), 1.0) << a["phase"];
    EXPECT_GT(a["cycle_position_m"].get<double>(), 0.0) << a["phase"];
    EXPECT_GT(a["cycle_velocity_m_s"].get<double>(), 0.0) << a["phase"];
  }
  ASSERT_EQ(j["policies"].size(), 6u);
  for (const auto& p : j["policies"]) {
    EXPECT_EQ(p["status"], "completed") << p["policy"];
    EXPECT_EQ(p["within_F_tol"], false) << p["policy"];
    EXPECT_EQ(p["residual_rests"], false) << p["policy"];
  }
  EXPECT_THAT(r.out, HasSubstr("no bumpless claim: the residual motion does not come to rest"));
}

// Issue 17, the baseline: a 200 Hz second-order valve (zeta 0.7) at k = 1e4 N/m unknown to the
// controllers ([model] valve = "static": the static-valve laws, analysis and dead zone) breaks
// F_tol, in both directions, with the analytic policy; the same rig with the valve known keeps
// every switch within it.
TEST(CompareCommandTest, AValveUnknownToTheControllersBreaksFtolAndAKnownOneDoesNot) {
  TempDir dir;
  const std::string rig =
      "[plant]\nk = \"10 N/mm\"\nvalve = \"second_order\"\nvalve_bandwidth = \"200 Hz\"\n"
      "valve_damping = 0.7\n";
  WriteText(dir / "blind.toml", rig + "[model]\nvalve = \"static\"\n");
  WriteText(dir / "known.toml", rig);
  const auto analytic = [&](const char* file) {
    const Outcome r = Bumpless(dir, std::string("compare ") + file + " --json cmp.json");
    EXPECT_EQ(r.status, 0) << r.err;
    const nlohmann::json j = nlohmann::json::parse(ReadText(dir / "cmp.json"));
    EXPECT_EQ(j["policies"][4]["policy"], "analytic");
    return std::pair{r, j["policies"][4]};
  };
  const auto [blind_out, blind] = analytic("blind.toml");
  EXPECT_THAT(blind_out.out,
              ::testing::Not(::testing::ContainsRegex("\nanalytic +[^\n]*within F_tol")));
  EXPECT_GT(blind["switch_back"]["peak_force_deviation_N"].get<double>(), 1.0);
  EXPECT_GT(blind["switch_to_force"]["peak_force_deviation_N"].get<double>(), 1.0);
  const auto [known_out, known] = analytic("known.toml");
  EXPECT_LE(known["switch_back"]["peak_force_deviation_N"].get<double>(), 1.0);
  EXPECT_LE(known["switch_to_force"]["peak_force_deviation_N"].get<double>(), 1.0);
  EXPECT_THAT(known_out.out, ::testing::ContainsRegex("\nanalytic +[^\n]*within F_tol"));
}

// Issue 15: the policies run in parallel, each into its own slot; the table and the JSON are the
// same bytes whatever the thread count (a run that fails included).
TEST(CompareCommandTest, IdenticalBytesForAnyThreadCount) {
  TempDir dir;
  WriteText(dir / "stroke.toml",
            "[[program.segment]]\ntype = \"hold\"\nduration = \"0.1 s\"\n"
            "[[program.segment]]\ntype = \"force_sine\"\namplitude = \"400 N\"\n"
            "frequency = \"1 Hz\"\nperiods = 1\n");
  for (const std::string scenario : {"--tuned-widths 0.6,0.6", "stroke.toml"}) {
    std::optional<std::pair<Outcome, std::string>> first;
    for (int threads : {1, 2, 4}) {
      const Outcome r = Bumpless(
          dir, "compare " + scenario + " --json cmp.json --threads " + std::to_string(threads));
      EXPECT_EQ(r.status, scenario == "stroke.toml" ? 1 : 0) << r.err;
      const std::string json = ReadText(dir / "cmp.json");
      EXPECT_THAT(json, HasSubstr("\"reinitialised\"")) << scenario;
      if (!first) {
        first.emplace(r, json);
        continue;
      }
      EXPECT_EQ(r.out, first->first.out) << scenario << ", " << threads << " threads";
      EXPECT_EQ(r.err, first->first.err) << scenario << ", " << threads << " threads";
      EXPECT_EQ(json, first->second) << scenario << ", " << threads << " threads";
    }
  }
  Outcome bad = Bumpless(dir, "compare --threads -1");
  EXPECT_EQ(bad.status, 2);
  EXPECT_THAT(bad.err, HasSubstr("--threads"));
  bad = Bumpless(dir, "compare --threads 100000");
  EXPECT_EQ(bad.status, 2);
  EXPECT_THAT(bad.err, StartsWith("bumpless: --threads: must be in [0, "));
}

TEST(CompareCommandTest, BadWidthsAreRejected) {
  TempDir dir;
  Outcome r = Bumpless(dir, "compare --tuned-widths 0.5");
  EXPECT_EQ(r.status, 2);
  EXPECT_EQ(r.err, "bumpless: --tuned-widths: must have one width per force phase (2) (got 1)\n");
  r = Bumpless(dir, "compare --tuned-widths 0.5,-1");
  EXPECT_EQ(r.status, 2);
  EXPECT_EQ(r.err, "bumpless: --tuned-widths: must be a finite width >= 0 s (got -1)\n");
}

// A bench whose sampled force loop the residual analysis cannot resolve (b = 1e18 N s/m: the
// load's fast pole z ~ -6e-33 decays within one period to the rounding of Phi_r, sampled_model.h
// "Conditioning") is refused before any run, naming the plant: exit 2 (invalid input), one line,
// no NaN, no document written. compare computes the analytic widths up front; verify builds the
// sampled residual model of every box.
TEST(CompareCommandTest, APlantTheSampledAnalysisCannotResolveExitsTwoNamingThePlant) {
  TempDir dir;
  WriteText(dir / "stiff.toml", "include = \"" BUMPLESS_SOURCE_DIR
                                "/data/programs/default.toml\"\n[plant]\nb = \"1e18 N s/m\"\n");
  const std::string refusal =
      "plant: must give a sampled loop whose poles are finite and resolved to 0.0001 relative in "
      "s = ln(z) / Ts";
  Outcome r = Bumpless(dir, "compare stiff.toml --json c.json");
  EXPECT_EQ(r.status, 2) << r.err;
  EXPECT_THAT(r.err, StartsWith("bumpless: " + refusal)) << r.err;
  EXPECT_THAT(r.err, HasSubstr("a mode that decays within one period"));
  EXPECT_THAT(r.err, HasSubstr("plant.b Ts / plant.M = 1.69e+14"));
  EXPECT_THAT(r.err, ::testing::Not(HasSubstr("nan")));
  EXPECT_EQ(std::count(r.err.begin(), r.err.end(), '\n'), 1) << r.err;
  EXPECT_FALSE(std::filesystem::exists(dir / "c.json"));
  r = Bumpless(dir, "verify stiff.toml");
  EXPECT_EQ(r.status, 2) << r.err;
  EXPECT_THAT(r.err, HasSubstr("the sampled residual model cannot be built: " + refusal)) << r.err;
  EXPECT_THAT(r.err, ::testing::Not(HasSubstr("nan")));
}

}  // namespace
}  // namespace bumpless::app

namespace bumpless::app {
namespace {

TEST(TuneCommandTest, DeadZoneOnlyWritesJsonAndABenchThatSimulatesWithinFtol) {
  TempDir dir;
  const Outcome r = Bumpless(dir, "tune --dead-zone-only --json tune.json --out-bench tuned.toml");
  ASSERT_EQ(r.status, 0) << r.err;
  EXPECT_THAT(r.out, HasSubstr("minimal [s]"));
  const nlohmann::json j = nlohmann::json::parse(ReadText(dir / "tune.json"));
  EXPECT_EQ(j["status"], "converged");
  EXPECT_EQ(j["seed"], 1);
  ASSERT_EQ(j["dead_zone"].size(), 2u);
  for (const auto& d : j["dead_zone"]) {
    EXPECT_LE(d["minimal_s"].get<double>(), d["analytic_s"].get<double>());
    EXPECT_LE(d["peak_at_minimal_N"].get<double>(), 1.0);
  }
  // The bench file runs with `bumpless simulate` and keeps every switch-back within F_tol.
  const Outcome sim = Bumpless(dir, "simulate tuned.toml --out run.csv --json run.json");
  ASSERT_EQ(sim.status, 0) << sim.err;
  const nlohmann::json run = nlohmann::json::parse(ReadText(dir / "run.json"));
  int backs = 0;
  for (const auto& e : run["switches"]) {
    if (e["to"] != "position") continue;
    ++backs;
    EXPECT_LE(e["peak_force_deviation_N"].get<double>(), 1.0);
  }
  EXPECT_EQ(backs, 2);
}

TEST(TuneCommandTest, BadGridFilesAndFlagsAreRejected) {
  TempDir dir;
  WriteText(dir / "grid.toml", "[grid]\nstiffness = [1000, 3000]\nstifness = [1]\n");
  Outcome r = Bumpless(dir, "tune --dead-zone-only --grid grid.toml");
  EXPECT_EQ(r.status, 2);
  EXPECT_EQ(r.err,
            "bumpless: grid.toml:3: grid.stifness: unknown key (expected one of "
            "stiffness, frequency_scale, amplitude_scale)\n");
  WriteText(dir / "grid.toml", "[grid]\nstiffness = [1000, \"-3 N/mm\"]\n");
  r = Bumpless(dir, "tune --dead-zone-only --grid grid.toml");
  EXPECT_EQ(r.status, 2);
  EXPECT_EQ(r.err,
            "bumpless: grid.toml:2: grid.stiffness[1]: must be a finite number > 0 (got -3000)\n");
  r = Bumpless(dir, "tune --dead-zone-only --stiffness 1000,abc");
  EXPECT_EQ(r.status, 2);
  EXPECT_THAT(r.err, HasSubstr("bumpless: --stiffness: "));
  // The flag's values by Validate(TuneOptions), named by the flag (not by the grid file's line).
  r = Bumpless(dir, "tune --dead-zone-only --stiffness 1000,-3");
  EXPECT_EQ(r.status, 2);
  EXPECT_EQ(r.err, "bumpless: --stiffness: must be > 0 N/m (got -3)\n");
  r = Bumpless(dir, "tune --dead-zone-only --grid grid.toml --json grid.toml");
  EXPECT_EQ(r.status, 2);
  EXPECT_THAT(r.err, HasSubstr("refusing to overwrite the input file"));
}

}  // namespace
}  // namespace bumpless::app
