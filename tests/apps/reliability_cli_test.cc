// Issue 11 (reliability) on the real `bumpless` executable: output targets that are not
// regular files, two outputs naming one file, absurd values, unknown words on the command line.
#include <fcntl.h>
#include <sys/resource.h>
#include <sys/stat.h>
#include <sys/sysmacros.h>
#include <sys/wait.h>
#include <unistd.h>

#include <algorithm>
#include <chrono>
#include <filesystem>
#include <fstream>
#include <string>

#include <gmock/gmock.h>
#include <gtest/gtest.h>
#include <nlohmann/json.hpp>

#include "run_bumpless.h"
#include "test_files.h"

namespace bumpless::app {
namespace {

namespace fs = std::filesystem;
using testing::Bumpless;
using ::testing::HasSubstr;
using testing::Outcome;
using testing::Quote;
using testing::ReadText;
using ::testing::StartsWith;
using testing::TempDir;
using testing::WriteText;

const std::string kLog = BUMPLESS_DATA_DIR "/logs/commissioning.csv";
const std::string kRigLog = BUMPLESS_DATA_DIR "/logs/rig.csv";  // the built-in bench's log

/// A scenario that simulates in a fraction of a second.
constexpr const char* kShortScenario =
    "[[program.segment]]\ntype = \"hold\"\nduration = \"0.05 s\"\n"
    "[[program.segment]]\ntype = \"move\"\ntarget = \"5 mm\"\nduration = \"0.1 s\"\n"
    "[simulation]\ndecimation = 10\n";

std::string TypeOf(const fs::path& p) {
  struct stat st {};
  if (::lstat(p.c_str(), &st) != 0) return "missing";
  if (S_ISLNK(st.st_mode)) return "link";
  if (S_ISFIFO(st.st_mode)) return "fifo";
  if (S_ISCHR(st.st_mode)) return "chr";
  if (S_ISREG(st.st_mode)) return "file";
  return "other";
}

/// One run of the executable with its wall time and peak resident memory.
struct Measured {
  int status = -1;
  double seconds = 0.0;
  double max_rss_mib = 0.0;
  std::string err;
};

/// Runs `bumpless args...` in `dir` (no shell), stdout discarded, stderr kept.
Measured RunMeasured(const TempDir& dir, const std::vector<std::string>& args) {
  const fs::path err_file = dir / ".measured-stderr";
  const auto start = std::chrono::steady_clock::now();
  const pid_t pid = ::fork();
  if (pid == 0) {
    if (::chdir(dir.path().c_str()) != 0) ::_exit(126);
    const int null = ::open("/dev/null", O_WRONLY);
    const int err = ::open(err_file.c_str(), O_WRONLY | O_CREAT | O_TRUNC, 0644);
    ::dup2(null, 1);
    ::dup2(err, 2);
    std::vector<char*> argv;
    std::string program = BUMPLESS_EXECUTABLE;
    argv.push_back(program.data());
    std::vector<std::string> copies = args;
    for (std::string& a : copies) argv.push_back(a.data());
    argv.push_back(nullptr);
    ::execv(program.c_str(), argv.data());
    ::_exit(127);
  }
  Measured m;
  int status = 0;
  rusage usage{};
  ::wait4(pid, &status, 0, &usage);
  m.seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
  m.status = WIFEXITED(status) ? WEXITSTATUS(status) : -1;
  m.max_rss_mib = static_cast<double>(usage.ru_maxrss) / 1024.0;  // ru_maxrss is in KiB
  m.err = ReadText(err_file);
  return m;
}

// Issue 11, point 4: an endless input is refused quickly and in little memory.
// `bumpless commission` without --log reads the default log from any folder (it used to be
// "data/logs/rig.csv: cannot open" outside the repository's root). Run with a 1 MiB read limit,
// so it stops at the 1.7 MB log: the error names the file it found, in the source tree.
TEST(ReliabilityCliTest, CommissionFindsItsDefaultLogFromAnyFolder) {
  TempDir dir;
  const Outcome r = Bumpless(dir, "commission --quiet --max-log-mib 1");
  EXPECT_EQ(r.status, 2);
  const std::string source_log =
      (fs::path(BUMPLESS_DATA_DIR) / "logs" / "rig.csv").lexically_normal().string();
  EXPECT_THAT(r.err, HasSubstr(source_log + ": larger than the limit of 1 MiB")) << r.err;
  // A copy where the user stands comes first (the repository's root: the provenance's path).
  fs::create_directories(dir / "data" / "logs");
  WriteText(dir / "data" / "logs" / "rig.csv", "t [s],y [m]\n");
  const Outcome here = Bumpless(dir, "commission --quiet --max-log-mib 1");
  EXPECT_EQ(here.status, 2);
  EXPECT_THAT(here.err, HasSubstr("bumpless: data/logs/rig.csv: ")) << here.err;
}

TEST(ReliabilityCliTest, DevZeroAsScenarioIncludeOrLogExitsTwoFastInLittleMemory) {
  TempDir dir;
  WriteText(dir / "zero.toml", "include = \"/dev/zero\"\n");
  struct Case {
    std::vector<std::string> args;
    std::string err;
  };
  const std::vector<Case> cases = {
      {{"simulate", "/dev/zero"},
       "bumpless: /dev/zero: line 1 is longer than 64 KiB (not a text file?)\n"},
      {{"simulate", "zero.toml"},
       "bumpless: zero.toml:1: include: /dev/zero: line 1 is longer than 64 KiB (not a text "
       "file?)\n"},
      {{"identify", "/dev/zero"},
       "bumpless: /dev/zero: line 1 is longer than 1 MiB (not a text file?)\n"},
      {{"commission", "--log", "/dev/zero", "--quiet", "--out", "out"},
       "bumpless: /dev/zero: line 1 is longer than 1 MiB (not a text file?)\n"},
      {{"tune", "--grid", "/dev/zero"},
       "bumpless: /dev/zero: line 1 is longer than 64 KiB (not a text file?)\n"},
      {{"verify", "--box", "/dev/zero"},
       "bumpless: /dev/zero: line 1 is longer than 64 KiB (not a text file?)\n"},
  };
  for (const Case& c : cases) {
    const Measured m = RunMeasured(dir, c.args);
    EXPECT_EQ(m.status, 2) << c.args[0] << " " << c.args[1];
    EXPECT_EQ(m.err, c.err);
    EXPECT_LT(m.seconds, 5.0) << c.args[0];
    EXPECT_LT(m.max_rss_mib, 200.0) << c.args[0];
    RecordProperty(c.args[0] + "_" + c.args[1] + "_max_rss_mib", std::to_string(m.max_rss_mib));
  }
  // A log larger than the limit names the flag that raises it.
  std::string log = "t [s],u [V],y [m],F [N]\n";
  for (int i = 0; i < 120000; ++i) log += std::to_string(i) + "e-3,0,0,0\n";
  WriteText(dir / "long.csv", log);
  for (const std::string command : {"identify long.csv", "commission --quiet --log long.csv"}) {
    Outcome r = Bumpless(dir, command + " --max-log-mib 1");
    EXPECT_EQ(r.status, 2) << command;
    EXPECT_EQ(r.err,
              "bumpless: long.csv: larger than the limit of 1 MiB (raise it with "
              "--max-log-mib)\n");
    r = Bumpless(dir, command + " --max-log-mib 0");
    EXPECT_EQ(r.status, 2);
    EXPECT_EQ(r.err, "bumpless: --max-log-mib: must be an integer in [1, 1048576] (got 0)\n");
  }
}

TEST(ReliabilityCliTest, LogsFromSpreadsheetsAndTheOneUnitTable) {
  TempDir dir;
  // The shipped log's first 2 s as Excel's "CSV UTF-8" and as a tab-separated export: the
  // same estimate (the equation-error method: a fraction of a second, also under sanitizers).
  const std::string shipped = ReadText(kLog);
  std::size_t cut_at = 0;
  for (int line = 0; line < 2001; ++line) cut_at = shipped.find('\n', cut_at) + 1;
  const std::string csv = shipped.substr(0, cut_at);
  std::string tabbed = csv;
  for (char& ch : tabbed) ch = ch == ',' ? '\t' : ch;
  WriteText(dir / "bom.csv", "\xEF\xBB\xBF" + csv);
  WriteText(dir / "tab.txt", tabbed);
  for (const std::string name : {"bom.csv", "tab.txt"}) {
    const Outcome r =
        // F_C free: the log's load has 20 N Coulomb friction (without it the model rightly does
        // not fit); --windows 0: 0.5 s windows of this 2 s cut give b ~ 400 N s/m against 200
        // over the cut, which the window check rightly flags; --filter-check 0: the closed
        // loop's noise moves M with the filter window (7.75 kg at m = 10, 3.0 at 40), which the
        // filter check rightly flags. This test is about reading.
        Bumpless(dir, "identify " + name +
                          " --method equation-error --free M,b,k,F_offset,F_C --windows 0 "
                          "--filter-check 0 --json " +
                          name + ".json");
    EXPECT_EQ(r.status, 0) << name << r.err;
  }
  const auto bom = nlohmann::json::parse(ReadText(dir / "bom.csv.json"));
  const auto tab = nlohmann::json::parse(ReadText(dir / "tab.txt.json"));
  EXPECT_EQ(bom["samples"], 2000);
  EXPECT_EQ(bom["parameters"], tab["parameters"]);
  EXPECT_EQ(bom["final_cost"], tab["final_cost"]);
  // A cut last line names its line.
  std::string cut = csv.substr(0, csv.size() - 4);
  WriteText(dir / "cut.csv", cut);
  const std::size_t lines = static_cast<std::size_t>(std::count(cut.begin(), cut.end(), '\n')) + 1;
  const Outcome r = Bumpless(dir, "identify cut.csv");
  EXPECT_EQ(r.status, 2);
  EXPECT_EQ(r.err, "bumpless: cut.csv:" + std::to_string(lines) +
                       ": the last line has no line break: the file looks cut while it was "
                       "written (perhaps inside a number); complete the line or delete it\n");
  // A directory and a missing file give the reason.
  fs::create_directory(dir / "logs");
  EXPECT_EQ(Bumpless(dir, "identify logs").err, "bumpless: logs: cannot read: Is a directory\n");
  EXPECT_EQ(Bumpless(dir, "commission --quiet --log nope.csv").err,
            "bumpless: nope.csv: cannot open: No such file or directory\n");
  // The log headers' units are the flags' units: --sigma-y "1 um" is accepted.
  const Outcome sigma = Bumpless(dir, "identify bom.csv --sigma-y '1 um' --max-iterations 1");
  EXPECT_EQ(sigma.err.find("unknown unit"), std::string::npos) << sigma.err;
  EXPECT_NE(sigma.status, 2) << sigma.err;
}

TEST(ReliabilityCliTest, OutputAtASymlinkFifoOrDeviceIsRefusedAndTheNodeKept) {
  TempDir dir;
  WriteText(dir / "short.toml", kShortScenario);
  WriteText(dir / "real.csv", "kept\n");
  fs::create_symlink("real.csv", dir / "link.csv");
  ASSERT_EQ(::mkfifo((dir / "fifo.csv").c_str(), 0644), 0);
  std::vector<std::pair<std::string, std::string>> nodes = {{"link.csv", "link"},
                                                            {"fifo.csv", "fifo"}};
  if (::mknod((dir / "null.csv").c_str(), S_IFCHR | 0666, makedev(1, 3)) == 0) {
    nodes.push_back({"null.csv", "chr"});
  }
  for (const auto& [name, type] : nodes) {
    for (const std::string flag : {"--out", "--json"}) {
      const Outcome r = Bumpless(dir, "simulate short.toml " + flag + " " + name);
      EXPECT_EQ(r.status, 2) << flag << " " << name;
      EXPECT_THAT(r.err, StartsWith("bumpless: " + name + ": is a"));
      EXPECT_THAT(r.err, HasSubstr("not a regular file: refusing to replace it"));
      EXPECT_EQ(r.out, "");  // refused before the run
      EXPECT_EQ(TypeOf(dir / name), type);
    }
  }
  EXPECT_EQ(ReadText(dir / "real.csv"), "kept\n");
  // commission: --out DIR/link... a target inside the output directory is checked too.
  fs::create_directory(dir / "out");
  fs::create_symlink("../real.csv", dir / "out" / "run.csv");
  const Outcome r = Bumpless(dir, "commission --out out --quiet --log " + Quote(kRigLog));
  EXPECT_EQ(r.status, 2);
  EXPECT_THAT(r.err, HasSubstr("out/run.csv: is a symbolic link"));
  EXPECT_EQ(TypeOf(dir / "out" / "run.csv"), "link");
  EXPECT_EQ(ReadText(dir / "real.csv"), "kept\n");
  EXPECT_THAT(testing::OneLine(Bumpless(dir, "--help").out),
              HasSubstr("there is no \"-\" for standard output"));
}

TEST(ReliabilityCliTest, TwoOutputsNamingOneFileExitTwoBeforeAnyWork) {
  TempDir dir;
  WriteText(dir / "short.toml", kShortScenario);
  for (const std::string& json :
       {std::string("./o.csv"), (dir / "o.csv").string(), std::string("sub/../o.csv")}) {
    fs::create_directories(dir / "sub");
    const Outcome r = Bumpless(dir, "simulate short.toml --out o.csv --json " + Quote(json));
    EXPECT_EQ(r.status, 2) << json;
    EXPECT_EQ(r.err, "bumpless: " + json + ": --json and --out name the same file\n");
    EXPECT_EQ(r.out, "");
    EXPECT_FALSE(fs::exists(dir / "o.csv"));
  }
  const auto start = std::chrono::steady_clock::now();
  const Outcome r =
      Bumpless(dir, "identify " + Quote(kLog) + " --json x.toml --out-bench ./x.toml");
  const double seconds =
      std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
  EXPECT_EQ(r.status, 2);
  EXPECT_EQ(r.err, "bumpless: x.toml: --json and --out-bench name the same file\n");
  EXPECT_FALSE(fs::exists(dir / "x.toml"));
  EXPECT_LT(seconds, 2.0);  // before the estimation (about 2 s of CPU)
  // An empty path is refused, not read as "no output".
  for (const std::string args :
       {"simulate short.toml --out ''", "simulate short.toml --json ''", "simulate ''"}) {
    const Outcome e = Bumpless(dir, args);
    EXPECT_EQ(e.status, 2) << args;
    EXPECT_THAT(e.err, StartsWith("bumpless: ")) << args;
    EXPECT_THAT(e.err, HasSubstr("empty")) << args;
  }
  EXPECT_FALSE(fs::exists(dir / "bumpless-run.csv"));
}

TEST(ReliabilityCliTest, AFailedSimulationWritesBothOutputsAndSaysTheyArePartial) {
  TempDir dir;
  // A move beyond the reach of the valve in the time given: the run leaves the stroke.
  WriteText(dir / "fail.toml",
            "[[program.segment]]\ntype = \"hold\"\nduration = \"0.05 s\"\n"
            "[[program.segment]]\ntype = \"move\"\ntarget = \"160 mm\"\nduration = \"0.02 s\"\n"
            "[[program.segment]]\ntype = \"hold\"\nduration = \"0.5 s\"\n");
  WriteText(dir / "o.csv", "old\n");
  WriteText(dir / "o.json", "old\n");
  const Outcome r = Bumpless(dir, "simulate fail.toml --out o.csv --json o.json");
  ASSERT_EQ(r.status, 1) << r.err;
  EXPECT_THAT(r.err, HasSubstr("(the outputs hold the partial run)"));
  EXPECT_THAT(ReadText(dir / "o.csv"), StartsWith("t [s],"));
  EXPECT_THAT(ReadText(dir / "o.json"), HasSubstr("\"status\": \"left the physical domain\""));
}

// Issue 11, point 3. Under the sanitize preset (halt_on_error, float-cast-overflow named in
// CMakeLists.txt: GCC's -fsanitize=undefined leaves it out) a UBSan report ends the run with
// status 1, so "exit 2 with this message" also says "no report" (Ts = 5e-324 once converted
// inf to long).
TEST(ReliabilityCliTest, AbsurdSizesExitTwoNamingTheKeyOrFlag) {
  TempDir dir;
  struct Case {
    std::string toml;
    std::string error;  // the start of stderr
  };
  const std::vector<Case> cases = {
      {"[simulation]\nt_end = \"1e9 s\"\n",
       "bumpless: s.toml:2: simulation.t_end: the run would "
       "last more than 2147483647 control periods"},
      {"[[program.segment]]\ntype = \"hold\"\nduration = 0.1\n[[program.segment]]\n"
       "type = \"force_sine\"\namplitude = 10\nfrequency = 1\nperiods = 1e12\n",
       "bumpless: s.toml:8: program.segment[1].periods: the segment (periods / frequency) lasts "
       "more than 2147483647 control periods"},
      {"[[program.segment]]\ntype = \"hold\"\nduration = 1e300\n",
       "bumpless: s.toml:3: program.segment[0].duration: the segment lasts more than"},
      {"[controller]\nTs = 5e-324\n[simulation]\nplant_step = 5e-324\n",
       "bumpless: s.toml: program.segment[0].duration: the segment lasts more than 2147483647 "
       "control periods of controller.Ts = 4.94066e-324 s"},
      {"[simulation]\nplant_step = 1e-300\n",
       "bumpless: s.toml:2: simulation.plant_step: must divide the control period"},
  };
  for (const Case& c : cases) {
    WriteText(dir / "s.toml", c.toml);
    const Outcome r = Bumpless(dir, "simulate s.toml");
    EXPECT_EQ(r.status, 2) << c.toml << r.err;
    EXPECT_THAT(r.err, StartsWith(c.error)) << c.toml;
    EXPECT_EQ(r.err.find("bad_alloc"), std::string::npos);
  }
  // A command that holds the run's series in memory refuses more rows than it can hold
  // (simulate streams its rows to the CSV, so it has no such limit).
  WriteText(dir / "s.toml", "[simulation]\nt_end = \"1e5 s\"\n");
  const Outcome held = Bumpless(dir, "compare s.toml");
  EXPECT_EQ(held.status, 2) << held.err;
  EXPECT_THAT(held.err, HasSubstr("simulation.decimation: the run would log 100000003 samples, "
                                  "more than 16777216 (rows of up to 14 columns of 8 bytes); a "
                                  "run this long needs decimation >= 6 (got 1)"));
  Outcome r = Bumpless(dir, "tune --dead-zone-only --threads 100000");
  EXPECT_EQ(r.status, 2);
  EXPECT_THAT(r.err, StartsWith("bumpless: --threads: must be in [0, "));
  EXPECT_THAT(testing::OneLine(Bumpless(dir, "tune --help").out), HasSubstr("at most 4 per core"));
  const std::vector<std::string> bad_seeds = {
      "-1", "99999999999999999999999", "18446744073709551616", "1.5", "0x10", " 7", "+7"};
  for (const std::string command : {"simulate", "commission", "tune", "verify"}) {
    // Every form on simulate; the two of the issue on the others (one parser for all).
    const std::size_t n = command == "simulate" ? bad_seeds.size() : 2;
    for (std::size_t i = 0; i < n; ++i) {
      const std::string& seed = bad_seeds[i];
      r = Bumpless(dir, command + " --seed " + Quote(seed));
      EXPECT_EQ(r.status, 2) << command << " " << seed;
      EXPECT_EQ(r.err, "bumpless: --seed: must be an integer in [0, 18446744073709551615] (got " +
                           seed + ")\n")
          << command;
    }
  }
  WriteText(dir / "short.toml", kShortScenario);
  r = Bumpless(dir, "simulate short.toml --seed 18446744073709551615 --json run.json");
  EXPECT_EQ(r.status, 0) << r.err;
  EXPECT_THAT(ReadText(dir / "run.json"), HasSubstr("\"seed\": 18446744073709551615"));
}

// Issue 15: simulate writes its CSV while it runs, so its memory does not grow with the
// program. 60 s and one hour of the default bench at 1 kHz (10 RK4 steps per period): held as a
// series and one CSV string, the hour would take about 3.6 M rows x 13 x 8 B = 357 MiB for the
// series alone. The acceptance: the 1-hour program's peak RSS under 100 MiB (ru_maxrss of the
// child; 19.3 MB measured, README).
TEST(ReliabilityCliTest, SimulateTakesConstantMemoryForAnyProgramLength) {
  TempDir dir;
  const auto run = [&](const std::string& seconds) {
    WriteText(dir / "long.toml", "[[program.segment]]\ntype = \"hold\"\nduration = \"" + seconds +
                                     " s\"\n[simulation]\nplant_step = 1e-4\n");
    const Measured m = RunMeasured(dir, {"simulate", "long.toml", "--out", "long.csv"});
    EXPECT_EQ(m.status, 0) << m.err;
    RecordProperty("simulate_" + seconds + "_s_max_rss_mib", std::to_string(m.max_rss_mib));
    return m;
  };
  const Measured short_run = run("60");
  const Measured long_run = run("3600");
  // Every row is there: the header and t = 0, 1 ms, ..., 3600 s.
  std::ifstream csv(dir / "long.csv");
  std::size_t lines = 0;
  for (std::string line; std::getline(csv, line);) ++lines;
  EXPECT_EQ(lines, 1u + 3600001u);
#if !defined(__SANITIZE_ADDRESS__)  // ASan's shadow memory and quarantine are not the program's
  EXPECT_LT(long_run.max_rss_mib, 100.0) << long_run.max_rss_mib << " MiB for 3600 s";
#endif
  EXPECT_LT(long_run.max_rss_mib - short_run.max_rss_mib, 4.0)
      << short_run.max_rss_mib << " MiB for 60 s, " << long_run.max_rss_mib << " MiB for 3600 s";
}

TEST(ReliabilityCliTest, UnknownCommandsAndOptionsAreNamedWithTheNearestOne) {
  TempDir dir;
  Outcome r = Bumpless(dir, "simulat");
  EXPECT_EQ(r.status, 2);
  EXPECT_EQ(r.err,
            "bumpless: unknown command 'simulat' (did you mean 'simulate'?); the "
            "commands are simulate, compare, tune, identify, commission, verify, robustness\n");
  r = Bumpless(dir, "comission --out x");
  EXPECT_EQ(r.status, 2);
  EXPECT_THAT(r.err, StartsWith("bumpless: unknown command 'comission' (did you mean "
                                "'commission'?)"));
  r = Bumpless(dir, "frobnicate");
  EXPECT_EQ(r.status, 2);
  EXPECT_THAT(r.err, StartsWith("bumpless: unknown command 'frobnicate'; the commands are"));
  r = Bumpless(dir, "identify --frobnicate");
  EXPECT_EQ(r.status, 2);
  EXPECT_EQ(r.err,
            "bumpless: identify: unknown option '--frobnicate'; see bumpless identify "
            "--help\n");
  r = Bumpless(dir, "simulate --jsno x.json");
  EXPECT_EQ(r.status, 2);
  EXPECT_EQ(r.err,
            "bumpless: simulate: unknown option '--jsno' (did you mean '--json'?); see "
            "bumpless simulate --help\n");
  r = Bumpless(dir, "identify " + Quote(kLog) + " --sigma_y=1e-6");
  EXPECT_EQ(r.status, 2);
  EXPECT_THAT(r.err, StartsWith("bumpless: identify: unknown option '--sigma_y' (did you mean "
                                "'--sigma-y'?)"));
  r = Bumpless(dir, "--verison");
  EXPECT_EQ(r.status, 2);
  EXPECT_THAT(r.err, StartsWith("bumpless: unknown option '--verison' (did you mean "
                                "'--version'?)"));
}

}  // namespace
}  // namespace bumpless::app
