// Helpers shared by the report kit tests: a scratch directory, running a shell command with its
// output captured, and the sample report (two charts of 5e4 points, a table, a summary box)
// used by the xmllint and browser tests.
#pragma once

#include <filesystem>
#include <string>
#include <vector>

namespace bumpless::report::testing {

/// A fresh directory under the system temp directory, removed (recursively) on destruction.
class ScratchDir {
 public:
  explicit ScratchDir(const std::string& tag);
  ScratchDir(const ScratchDir&) = delete;
  ScratchDir& operator=(const ScratchDir&) = delete;
  ~ScratchDir();
  const std::filesystem::path& path() const { return path_; }
  /// Names of the entries of the directory, sorted.
  std::vector<std::string> Entries() const;

 private:
  std::filesystem::path path_;
};

/// Exit code (-1 if the shell did not exit normally) and combined stdout + stderr.
struct CommandResult {
  int exit_code = -1;
  std::string output;
};

/// Runs `command` with /bin/sh via std::system; stdout and stderr go to `scratch`.
CommandResult RunCommand(const std::string& command, const std::filesystem::path& scratch);

/// Like RunCommand, but stdout and stderr are returned separately.
struct CommandStreams {
  int exit_code = -1;
  std::string out;
  std::string err;
};
CommandStreams RunCommandStreams(const std::string& command, const std::filesystem::path& scratch);

std::string ReadFile(const std::filesystem::path& path);
void WriteFile(const std::filesystem::path& path, const std::string& contents);

/// The whole sample report: sections "overview", "position", "force"; two charts (damped
/// sines, 5e4 points each, a shaded span and two markers), a pass/fail table, a summary box.
std::string SampleReportHtml();

/// Headings of SampleReportHtml (h2), in order.
std::vector<std::string> SampleReportHeadings();

}  // namespace bumpless::report::testing
