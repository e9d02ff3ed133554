// The log flags of `bumpless identify` and `bumpless commission` (issue 16, logs as they come):
// one definition (app/log_flags.h over io/log_mapping.h), so each bad flag gives exit status 2
// and the same message, naming the flag, from both commands, before anything is written; and
// both commands' --help describe the flags in the same words.
#include <filesystem>
#include <string>
#include <vector>

#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include "bumpless/app/log_flags.h"
#include "run_bumpless.h"
#include "test_files.h"

namespace bumpless::app {
namespace {

using testing::Bumpless;
using ::testing::HasSubstr;
using testing::Outcome;
using testing::Quote;
using ::testing::StartsWith;
using testing::TempDir;

const std::string kLog = BUMPLESS_DATA_DIR "/logs/rig.csv";

struct Case {
  std::string args;
  std::string err;
};

const std::vector<Case>& BadLogFlags() {
  static const std::vector<Case> cases = {
      {"--map q=3", "--map: 'q=3': unknown channel 'q' (expected t, u, y, v, p1, p2, F or y_d)"},
      {"--map y", "--map: 'y': expected CH=COL[:SCALE[:OFFSET[:UNIT]]]"},
      {"--map y=3:1:0:m:5", "--map: 'y=3:1:0:m:5': expected CH=COL[:SCALE[:OFFSET[:UNIT]]]"},
      {"--map y=3:x", "--map: 'y=3:x': scale 'x' is not a finite nonzero number"},
      {"--map y=3:0", "--map: 'y=3:0': scale '0' is not a finite nonzero number"},
      {"--map y=3:1:z", "--map: 'y=3:1:z': offset 'z' is not a finite number"},
      {"--map y=3:10:0:mmm",
       "--map: 'y=3:10:0:mmm': unknown unit 'mmm' for y (accepted: m, cm, mm or um)"},
      {"--map y=0", "--map: 'y=0': field numbers start at 1"},
      {"--map y=3,y=4", "--map: 'y=4': channel 'y' is mapped twice"},
      {"--map y=3 --map y=4", "--map: 'y=4': channel 'y' is mapped twice"},
      {"--no-header",
       "--no-header: a log without a header row needs --map for y, t (or --dt) "
       "and p1, p2 or F (u for the shooting method)"},
      {"--no-header --map t=1,y=pos",
       "--map: 'y=pos': a header name needs a header row (drop --no-header, or give a field "
       "number)"},
      // The reader's own check (io::Validate(LogReadOptions)), named by the flag.
      {"--skip=-1", "--skip: must be >= 0 (got -1)"},
      {"--delimiter pipe",
       "--delimiter: 'pipe': expected auto, comma, semicolon, tab or whitespace"},
      {"--mat-matrix data", "--mat-matrix: used with MAT files only"},
      {"--dt 0", "--dt: '0': must be > 0 s"},
      {"--dt '-1 ms'", "--dt: '-1 ms': must be > 0 s"},
      {"--dt '1 parsec'", "--dt: '1 parsec': unknown unit \"parsec\" (expected s, ms, us or min)"},
      {"--max-log-mib 0", "--max-log-mib: must be an integer in [1, 1048576] (got 0)"},
      // --mat-var makes the log a MAT file, whatever its name.
      {"--mat-var y=pos --skip 2", "--skip: not used with MAT files"},
      {"--mat-var y=pos --no-header", "--no-header: not used with MAT files"},
      {"--mat-var y=pos --delimiter tab", "--delimiter: not used with MAT files"},
      {"--mat-var t=time,y=pos --map u=3",
       "--map: give --map (matrix columns, variable names) or --mat-var, not both"},
      {"--mat-var q=pos",
       "--mat-var: 'q=pos': unknown channel 'q' (expected t, u, y, v, p1, p2, F or y_d)"},
      {"--mat-var t=time", "--mat-var: missing required channel 'y'"},
  };
  return cases;
}

TEST(LogFlagsCliTest, EachBadLogFlagExitsTwoNamingItInBothCommands) {
  TempDir dir;
  for (const Case& c : BadLogFlags()) {
    const Outcome identify = Bumpless(dir, "identify " + Quote(kLog) + " " + c.args);
    EXPECT_EQ(identify.status, 2) << c.args;
    EXPECT_EQ(identify.err, "bumpless: " + c.err + "\n") << c.args;
    EXPECT_EQ(identify.out, "") << c.args;
    const Outcome commission =
        Bumpless(dir, "commission --log " + Quote(kLog) + " --out out --quiet " + c.args);
    EXPECT_EQ(commission.status, 2) << c.args;
    EXPECT_EQ(commission.err, "bumpless: " + c.err + "\n") << c.args;
    EXPECT_EQ(commission.out, "") << c.args;
    EXPECT_FALSE(std::filesystem::exists(dir / "out")) << c.args << ": a report directory";
  }
}

/// The lines of `help` that describe `flag`: its line and the continuation lines below it.
std::string OptionHelp(const std::string& help, const std::string& flag) {
  const std::size_t at = help.find("\n  " + flag + " ");
  if (at == std::string::npos) return "(" + flag + " not in the help)";
  std::size_t end = help.find('\n', at + 1);
  // Continuation lines are indented further than an option's two columns.
  while (end != std::string::npos && help.compare(end, 4, "\n   ") == 0 &&
         help.compare(end, 4, "\n  -") != 0) {
    end = help.find('\n', end + 1);
  }
  return help.substr(at, end - at);
}

TEST(LogFlagsCliTest, BothCommandsDescribeTheLogFlagsInTheSameWords) {
  TempDir dir;
  const Outcome identify = Bumpless(dir, "identify --help");
  const Outcome commission = Bumpless(dir, "commission --help");
  ASSERT_EQ(identify.status, 0);
  ASSERT_EQ(commission.status, 0);
  for (const char* flag : {"--skip", "--no-header", "--delimiter", "--map", "--mat-var",
                           "--mat-matrix", "--max-log-mib", "--dt"}) {
    const std::string line = OptionHelp(identify.out, flag);
    EXPECT_THAT(line, StartsWith("\n  " + std::string(flag) + " ")) << line;
    EXPECT_EQ(line, OptionHelp(commission.out, flag)) << flag;
  }
  // The footer's paragraph on the mapping, in both.
  EXPECT_THAT(testing::OneLine(identify.out), HasSubstr(testing::OneLine(kLogFlagsHelp)));
  EXPECT_THAT(testing::OneLine(commission.out), HasSubstr(testing::OneLine(kLogFlagsHelp)));
}

}  // namespace
}  // namespace bumpless::app
