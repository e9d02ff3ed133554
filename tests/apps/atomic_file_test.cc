// Tests of WriteFileAtomically (atomic_file.h).
#include "bumpless/app/atomic_file.h"

#include <signal.h>
#include <sys/resource.h>
#include <unistd.h>

#include <filesystem>
#include <string>
#include <vector>

#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include "report_test_util.h"

namespace bumpless::app {
namespace {

namespace fs = std::filesystem;
using ::testing::ElementsAre;
using ::testing::HasSubstr;
using report::testing::ReadFile;
using report::testing::ScratchDir;
using report::testing::WriteFile;

TEST(AtomicFileTest, CreatesAndReplacesLeavingNoTemporaryFile) {
  ScratchDir dir("atomic");
  const fs::path out = dir.path() / "report.html";
  WriteFileAtomically(out, "first");
  EXPECT_EQ(ReadFile(out), "first");
  WriteFileAtomically(out, std::string(100000, 'x'));
  EXPECT_EQ(ReadFile(out), std::string(100000, 'x'));
  WriteFileAtomically(out, "");
  EXPECT_EQ(ReadFile(out), "");
  EXPECT_THAT(dir.Entries(), ElementsAre("report.html"));
}

TEST(AtomicFileTest, RefusesToOverwriteAnInputUnderAnySpelling) {
  ScratchDir dir("atomic");
  const fs::path input = dir.path() / "log.csv";
  WriteFile(input, "t,y\n0,1\n");
  fs::create_symlink(input, dir.path() / "link.csv");
  fs::create_hard_link(input, dir.path() / "hard.csv");
  const std::vector<fs::path> inputs = {dir.path() / "config.toml", input};
  const std::vector<fs::path> aliases = {input, dir.path() / "." / "log.csv",
                                         dir.path() / "sub" / ".." / "log.csv",
                                         dir.path() / "link.csv", dir.path() / "hard.csv"};
  fs::create_directory(dir.path() / "sub");
  for (const fs::path& target : aliases) {
    try {
      WriteFileAtomically(target, "clobbered", inputs);
      ADD_FAILURE() << "overwrote " << target;
    } catch (const OutputError& e) {
      EXPECT_THAT(e.what(), HasSubstr("refusing to overwrite the input file " + input.string()));
      EXPECT_THAT(e.what(), HasSubstr(target.string()));
    }
  }
  // An input that does not exist yet is protected by its path.
  EXPECT_THROW(WriteFileAtomically(dir.path() / "config.toml", "x", inputs), OutputError);
  EXPECT_EQ(ReadFile(input), "t,y\n0,1\n");
  EXPECT_THAT(dir.Entries(), ElementsAre("hard.csv", "link.csv", "log.csv", "sub"));
  // Other outputs next to the inputs are fine.
  WriteFileAtomically(dir.path() / "report.html", "ok", inputs);
  EXPECT_EQ(ReadFile(dir.path() / "report.html"), "ok");
}

TEST(AtomicFileTest, FailedRenameRemovesTheTemporaryFile) {
  ScratchDir dir("atomic");
  const fs::path target = dir.path() / "out";
  fs::create_directory(target);
  WriteFile(target / "keep", "k");  // rename(file, non-empty directory) fails
  try {
    WriteFileAtomically(target, "data");
    FAIL() << "no exception";
  } catch (const OutputError& e) {
    EXPECT_EQ(e.kind(), OutputError::Kind::kIo);
    EXPECT_EQ(std::string(e.what()), target.string() + ": cannot write: Is a directory");
  }
  EXPECT_THAT(dir.Entries(), ElementsAre("out"));
  EXPECT_EQ(ReadFile(target / "keep"), "k");
}

TEST(AtomicFileTest, FailedWriteRemovesTheTemporaryFile) {
  ScratchDir dir("atomic");
  const fs::path target = dir.path() / "big.csv";
  WriteFile(target, "old");
  // Limit the file size so that write() fails with EFBIG (SIGXFSZ ignored), then restore.
  rlimit saved{};
  ASSERT_EQ(::getrlimit(RLIMIT_FSIZE, &saved), 0);
  const auto old_handler = ::signal(SIGXFSZ, SIG_IGN);
  rlimit small = saved;
  small.rlim_cur = 4096;
  ASSERT_EQ(::setrlimit(RLIMIT_FSIZE, &small), 0);
  std::string message;
  try {
    WriteFileAtomically(target, std::string(100000, 'y'));
  } catch (const OutputError& e) {
    message = e.what();
  }
  ::setrlimit(RLIMIT_FSIZE, &saved);
  ::signal(SIGXFSZ, old_handler);
  EXPECT_EQ(message, target.string() + ": cannot write: File too large");
  EXPECT_EQ(ReadFile(target), "old");  // the target is untouched
  EXPECT_THAT(dir.Entries(), ElementsAre("big.csv"));
}

TEST(AtomicFileTest, MissingDirectoryIsReportedWithItsPath) {
  ScratchDir dir("atomic");
  const fs::path target = dir.path() / "no_such_dir" / "report.html";
  try {
    WriteFileAtomically(target, "x");
    FAIL() << "no exception";
  } catch (const OutputError& e) {
    EXPECT_EQ(std::string(e.what()), target.string() + ": cannot write: directory " +
                                         (dir.path() / "no_such_dir").string() +
                                         " does not exist");
  }
  EXPECT_TRUE(dir.Entries().empty());
  EXPECT_THROW(WriteFileAtomically(dir.path() / "", "x"), OutputError);
}

}  // namespace
}  // namespace bumpless::app
