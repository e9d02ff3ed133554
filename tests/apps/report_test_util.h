// Helpers shared by the report kit tests (scratch directories and files: test_files.h): running
// a shell command with its output captured, and the sample report (two charts of 5e4 points, a table, a summary box)
// used by the xmllint and browser tests.
#pragma once

#include <cstdint>
#include <filesystem>
#include <string>
#include <vector>

namespace bumpless::report::testing {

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

/// The problems in the output of `xmllint --html --noout`: each diagnostic's message, less
/// libxml2 2.9's "Tag X invalid" for the SVG element names (its HTML parser knows HTML4 only;
/// inline SVG is HTML5), and any output that is not a diagnostic at all.
std::vector<std::string> HtmlLintProblems(const std::string& xmllint_output);

/// The whole sample report: sections "overview", "position", "force"; two charts (damped
/// sines, 5e4 points each, a shaded span and two markers), a pass/fail table, a summary box.
std::string SampleReportHtml();

/// Headings of SampleReportHtml (h2), in order.
std::vector<std::string> SampleReportHeadings();

// Headless Chromium harness: screenshot and DOM dump of a local HTML file, the PNG decoded.

inline constexpr const char* kChromium = "/usr/bin/chromium";
inline constexpr int kWindowWidth = 1200;   // [px]
inline constexpr int kWindowHeight = 2000;  // [px]

struct Rgb {
  int r = 0, g = 0, b = 0;
};

/// A decoded 8-bit RGB or RGBA, non-interlaced PNG.
struct Image {
  std::uint32_t width = 0;
  std::uint32_t height = 0;
  std::vector<Rgb> pixels;  // row-major
};

/// Decodes `png` (zlib); on failure returns an empty image and sets *error.
Image DecodePng(const std::string& png, std::string* error);

/// Every channel of a and b within `tolerance`.
bool Near(const Rgb& a, const Rgb& b, int tolerance);

/// The shell command running headless Chromium on `html` with `action` (e.g.
/// "--screenshot='out.png'" or "--dump-dom"), logging to stderr, with its own profile.
std::string ChromiumCommand(const std::filesystem::path& profile, const std::string& action,
                            const std::filesystem::path& html, int width = kWindowWidth,
                            int height = kWindowHeight);

/// Lines of Chromium's log that come from the page (console messages, CSP refusals).
std::vector<std::string> ConsoleLines(const std::string& log);

}  // namespace bumpless::report::testing
