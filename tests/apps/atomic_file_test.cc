// Tests of WriteFileAtomically (atomic_file.h).
#include "bumpless/app/atomic_file.h"

#include <signal.h>
#include <sys/resource.h>
#include <sys/stat.h>
#include <sys/sysmacros.h>
#include <sys/wait.h>
#include <unistd.h>

#include <chrono>
#include <cstdlib>
#include <fstream>
#include <thread>

#include <filesystem>
#include <string>
#include <vector>

#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include "report_test_util.h"
#include "test_files.h"

namespace bumpless::app {
namespace {

namespace fs = std::filesystem;
using app::testing::ReadText;
using app::testing::TempDir;
using app::testing::WriteText;
using ::testing::ElementsAre;
using ::testing::HasSubstr;

TEST(AtomicFileTest, CreatesAndReplacesLeavingNoTemporaryFile) {
  TempDir dir;
  const fs::path out = dir.path() / "report.html";
  WriteFileAtomically(out, "first");
  EXPECT_EQ(ReadText(out), "first");
  WriteFileAtomically(out, std::string(100000, 'x'));
  EXPECT_EQ(ReadText(out), std::string(100000, 'x'));
  WriteFileAtomically(out, "");
  EXPECT_EQ(ReadText(out), "");
  EXPECT_THAT(dir.Entries(), ElementsAre("report.html"));
}

TEST(AtomicFileTest, RefusesToOverwriteAnInputUnderAnySpelling) {
  TempDir dir;
  const fs::path input = dir.path() / "log.csv";
  WriteText(input, "t,y\n0,1\n");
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
  EXPECT_EQ(ReadText(input), "t,y\n0,1\n");
  EXPECT_THAT(dir.Entries(), ElementsAre("hard.csv", "link.csv", "log.csv", "sub"));
  // Other outputs next to the inputs are fine.
  WriteFileAtomically(dir.path() / "report.html", "ok", inputs);
  EXPECT_EQ(ReadText(dir.path() / "report.html"), "ok");
}

TEST(AtomicFileTest, FailedRenameRemovesTheTemporaryFile) {
  TempDir dir;
  const fs::path target = dir.path() / "out";
  fs::create_directory(target);
  WriteText(target / "keep", "k");  // rename(file, non-empty directory) fails
  try {
    WriteFileAtomically(target, "data");
    FAIL() << "no exception";
  } catch (const OutputError& e) {
    EXPECT_EQ(e.kind(), OutputError::Kind::kUnusableTarget);
    EXPECT_EQ(std::string(e.what()), target.string() + ": cannot write: Is a directory");
  }
  EXPECT_THAT(dir.Entries(), ElementsAre("out"));
  EXPECT_EQ(ReadText(target / "keep"), "k");
}

TEST(AtomicFileTest, FailedWriteRemovesTheTemporaryFile) {
  TempDir dir;
  const fs::path target = dir.path() / "big.csv";
  WriteText(target, "old");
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
  EXPECT_EQ(ReadText(target), "old");  // the target is untouched
  EXPECT_THAT(dir.Entries(), ElementsAre("big.csv"));
}

TEST(AtomicFileTest, MissingDirectoryIsReportedWithItsPath) {
  TempDir dir;
  const fs::path target = dir.path() / "no_such_dir" / "report.html";
  try {
    WriteFileAtomically(target, "x");
    FAIL() << "no exception";
  } catch (const OutputError& e) {
    EXPECT_EQ(std::string(e.what()), target.string() + ": cannot write: directory " +
                                         (dir.path() / "no_such_dir").string() + " does not exist");
  }
  EXPECT_TRUE(dir.Entries().empty());
  EXPECT_THROW(WriteFileAtomically(dir.path() / "", "x"), OutputError);
}

// Issue 11, point 1: a symbolic link, a FIFO or a device node at the target is never replaced.
TEST(AtomicFileTest, NonRegularTargetsAreRefusedAndLeftAsTheyAre) {
  TempDir dir;
  const fs::path real = dir.path() / "real.csv";
  WriteText(real, "kept");
  const fs::path link = dir.path() / "link.csv";
  fs::create_symlink(real, link);
  const fs::path fifo = dir.path() / "fifo.csv";
  ASSERT_EQ(::mkfifo(fifo.c_str(), 0644), 0);
  std::vector<std::pair<fs::path, std::string>> nodes = {{link, "a symbolic link"},
                                                         {fifo, "a FIFO"}};
  // A device node like /dev/null (1, 3), made here; needs root (CAP_MKNOD).
  const fs::path device = dir.path() / "null.csv";
  const bool have_device = ::mknod(device.c_str(), S_IFCHR | 0666, makedev(1, 3)) == 0;
  if (have_device) nodes.push_back({device, "a character device"});
  for (const auto& [node, type] : nodes) {
    struct stat before {};
    ASSERT_EQ(::lstat(node.c_str(), &before), 0);
    try {
      WriteFileAtomically(node, "clobbered");
      ADD_FAILURE() << "wrote " << node;
    } catch (const OutputError& e) {
      EXPECT_EQ(e.kind(), OutputError::Kind::kUnusableTarget);
      EXPECT_TRUE(e.bad_input());
      EXPECT_EQ(std::string(e.what()),
                node.string() + ": is " + type +
                    ", not a regular file: refusing to replace it (outputs are new files "
                    "renamed over the target)");
    }
    struct stat after {};
    ASSERT_EQ(::lstat(node.c_str(), &after), 0);
    EXPECT_EQ(after.st_mode & S_IFMT, before.st_mode & S_IFMT) << node;
    EXPECT_EQ(after.st_ino, before.st_ino) << node;
  }
  EXPECT_EQ(ReadText(real), "kept");
  if (!have_device) GTEST_SKIP() << "mknod not permitted: device node not tested";
}

TEST(AtomicFileTest, SpellingsOfOneNewFileAreTheSameFile) {
  TempDir dir;
  fs::create_directory(dir.path() / "sub");
  const fs::path a = dir.path() / "o.csv";
  for (const fs::path& b : {dir.path() / "." / "o.csv", dir.path() / "sub" / ".." / "o.csv",
                            dir.path() / "sub/../././o.csv"}) {
    EXPECT_TRUE(SameFile(a, b)) << b;
    const std::vector<fs::path> outputs = {a, b};
    const std::vector<std::string_view> names = {"--out", "--json"};
    try {
      CheckOutputs(outputs, {}, names);
      ADD_FAILURE() << "not detected: " << b;
    } catch (const OutputError& e) {
      EXPECT_EQ(e.kind(), OutputError::Kind::kOverwritesInput);
      EXPECT_EQ(std::string(e.what()), b.string() + ": --json and --out name the same file");
    }
  }
  EXPECT_FALSE(SameFile(a, dir.path() / "sub" / "o.csv"));
  EXPECT_FALSE(SameFile(a, dir.path() / "p.csv"));
  EXPECT_TRUE(dir.Entries() == std::vector<std::string>{"sub"});  // nothing written
  // Existing files: by device and inode (a hard link is the same file).
  WriteText(a, "x");
  fs::create_hard_link(a, dir.path() / "sub" / "hard.csv");
  EXPECT_TRUE(SameFile(dir.path() / "sub" / "hard.csv", dir.path() / "sub/../o.csv"));
}

TEST(AtomicFileTest, UnusableTargetsAreFoundBeforeAnyWrite) {
  TempDir dir;
  auto kind_of = [](const fs::path& p) {
    try {
      CheckOutputPath(p, {});
    } catch (const OutputError& e) {
      return std::make_pair(e.kind(), std::string(e.what()));
    }
    return std::make_pair(OutputError::Kind::kIo, std::string("accepted"));
  };
  EXPECT_EQ(kind_of(""), std::make_pair(OutputError::Kind::kUnusableTarget,
                                        std::string("an output path is empty")));
  const auto proc = kind_of("/proc/bumpless-output.csv");
  EXPECT_EQ(proc.first, OutputError::Kind::kUnusableTarget);
  EXPECT_THAT(proc.second, HasSubstr("/proc/bumpless-output.csv: cannot write: cannot create a "
                                     "file in directory /proc: "));
  // A name of 250 bytes is written (the temporary name does not depend on it); 256 is refused.
  const fs::path long_name = dir.path() / std::string(250, 'n');
  WriteFileAtomically(long_name, "long");
  EXPECT_EQ(ReadText(long_name), "long");
  const auto too_long = kind_of(dir.path() / std::string(256, 'n'));
  EXPECT_EQ(too_long.first, OutputError::Kind::kUnusableTarget);
  EXPECT_THAT(too_long.second, HasSubstr("the file name is 256 bytes, longer than the 255 bytes"));
  EXPECT_THAT(dir.Entries(), ElementsAre(std::string(250, 'n')));
}

// A full file system is found before the job: a 128 KiB tmpfs filled to 4 KiB free (needs
// root with CAP_SYS_ADMIN to mount; skipped otherwise).
TEST(AtomicFileTest, AFullFileSystemIsFoundBeforeAnyWrite) {
  TempDir dir;
  const fs::path mnt = dir.path() / "tiny";
  fs::create_directory(mnt);
  if (std::system(
          ("mount -t tmpfs -o size=128k tmpfs '" + mnt.string() + "' 2>/dev/null").c_str()) != 0) {
    GTEST_SKIP() << "cannot mount a tmpfs here";
  }
  struct Unmount {
    fs::path path;
    ~Unmount() { std::system(("umount '" + path.string() + "'").c_str()); }
  } unmount{mnt};
  CheckOutputPath(mnt / "run.csv", {});  // 128 KiB free: fine
  WriteText(mnt / "filler", std::string(124 * 1024, 'x'));
  try {
    CheckOutputPath(mnt / "run.csv", {});
    ADD_FAILURE() << "a full file system was accepted";
  } catch (const OutputError& e) {
    EXPECT_EQ(e.kind(), OutputError::Kind::kUnusableTarget);
    EXPECT_THAT(e.what(), HasSubstr("run.csv: cannot write: no space left on the file system of"));
  }
  EXPECT_FALSE(fs::exists(mnt / "run.csv"));
}

TEST(AtomicFileTest, StaleTemporaryFilesOfDeadProcessesAreRemoved) {
  TempDir dir;
  // A pid that no longer runs: a child that has exited and been reaped.
  const pid_t child = ::fork();
  if (child == 0) ::_exit(0);
  ASSERT_GT(child, 0);
  ::waitpid(child, nullptr, 0);
  const fs::path stale = dir.path() / (".bumpless-" + std::to_string(child) + "-3.tmp");
  const fs::path young = dir.path() / (".bumpless-" + std::to_string(child) + "-4.tmp");
  const fs::path alive = dir.path() / (".bumpless-" + std::to_string(::getppid()) + "-0.tmp");
  const fs::path other = dir.path() / ".bumpless-notes.tmp";
  for (const fs::path& p : {stale, young, alive, other}) WriteText(p, "partial");
  const auto old = fs::file_time_type::clock::now() - std::chrono::hours(1);
  for (const fs::path& p : {stale, alive, other}) fs::last_write_time(p, old);
  WriteFileAtomically(dir.path() / "run.csv", "new");
  EXPECT_FALSE(fs::exists(stale));
  EXPECT_TRUE(fs::exists(young));  // perhaps still being written by another PID namespace
  EXPECT_TRUE(fs::exists(alive));
  EXPECT_TRUE(fs::exists(other));
  EXPECT_EQ(RemoveStaleTemporaries(dir.path()), 0);
}

// Issue 11, point 5: two writers of one set, the first delayed half-way through its renames by
// the test hook, leave the three files of one of them.
TEST(AtomicFileTest, ConcurrentSetsInOneDirectoryDoNotMix) {
  TempDir dir;
  auto set_of = [&](const std::string& run) {
    return std::vector<OutputFile>{{dir.path() / "report.html", run + " html"},
                                   {dir.path() / "report.json", run + " json"},
                                   {dir.path() / "run.csv", run + " csv"}};
  };
  const pid_t first = ::fork();
  if (first == 0) {
    ::setenv("BUMPLESS_TEST_RENAME_DELAY_MS", "400", 1);
    try {
      WriteFilesAtomically(set_of("A"));
    } catch (...) {
      ::_exit(3);
    }
    ::_exit(0);
  }
  ASSERT_GT(first, 0);
  // Wait until A's first rename is done (it then sleeps 400 ms before the second).
  const auto deadline = std::chrono::steady_clock::now() + std::chrono::seconds(10);
  while (!fs::exists(dir.path() / "report.html") && std::chrono::steady_clock::now() < deadline) {
    std::this_thread::sleep_for(std::chrono::milliseconds(5));
  }
  WriteFilesAtomically(set_of("B"));
  int status = 0;
  ::waitpid(first, &status, 0);
  ASSERT_TRUE(WIFEXITED(status) && WEXITSTATUS(status) == 0);
  const std::string html = ReadText(dir.path() / "report.html");
  ASSERT_FALSE(html.empty());
  const std::string run = html.substr(0, 1);
  EXPECT_EQ(ReadText(dir.path() / "report.json"), run + " json");
  EXPECT_EQ(ReadText(dir.path() / "run.csv"), run + " csv");
  EXPECT_EQ(run, "B");  // B waited for A's lock, then replaced all three
  EXPECT_THAT(dir.Entries(), ElementsAre("report.html", "report.json", "run.csv"));
}

}  // namespace
}  // namespace bumpless::app
