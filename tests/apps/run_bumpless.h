// Test helper: runs the real `bumpless` executable (BUMPLESS_EXECUTABLE) in a directory and
// collects its exit status, stdout and stderr.
#pragma once

#include <sys/wait.h>

#include <cstdlib>
#include <string>
#include <string_view>

#include "test_files.h"

namespace bumpless::app::testing {

struct Outcome {
  int status = -1;
  std::string out;
  std::string err;
};

/// `s` quoted for the POSIX shell.
inline std::string Quote(const std::string& s) {
  std::string q = "'";
  for (char c : s) q += c == '\'' ? std::string("'\\''") : std::string(1, c);
  return q + "'";
}

/// Runs `bumpless <args>` in `dir` (`args` is passed through the shell as written).
inline Outcome Bumpless(const TempDir& dir, const std::string& args) {
  const std::string command =
      "cd " + Quote(dir.path().string()) + " && " + Quote(BUMPLESS_EXECUTABLE) + " " + args + " >" +
      Quote((dir / ".stdout").string()) + " 2>" + Quote((dir / ".stderr").string());
  const int rc = std::system(command.c_str());
  Outcome r;
  r.status = WIFEXITED(rc) ? WEXITSTATUS(rc) : -1;
  r.out = ReadText(dir / ".stdout");
  r.err = ReadText(dir / ".stderr");
  return r;
}

/// `text` with every run of spaces and line breaks made one space: a --help as one line, whatever
/// the help formatter's line breaks (app::MakeHelpFormatter wraps at 100 columns).
inline std::string OneLine(std::string_view text) {
  std::string out;
  for (const char c : text) {
    const char d = c == '\n' ? ' ' : c;
    if (d == ' ' && (out.empty() || out.back() == ' ')) continue;
    out += d;
  }
  if (!out.empty() && out.back() == ' ') out.pop_back();
  return out;
}

}  // namespace bumpless::app::testing
