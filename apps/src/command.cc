#include "bumpless/app/command.h"

#include <algorithm>
#include <memory>
#include <optional>
#include <sstream>
#include <stdexcept>
#include <string>

#include <CLI/CLI.hpp>
#include <fmt/format.h>

#include "bumpless/app/atomic_file.h"
#include "bumpless/core/switch_floor.h"
#include "bumpless/core/thread_pool.h"
#include "bumpless/core/validation.h"
#include "bumpless/io/config.h"

namespace bumpless::app {

int Fail(std::ostream& err, std::string_view message, int status) {
  err << "bumpless: " << message << '\n';
  return status;
}

namespace {

// Columns of `text`: its UTF-8 code points (the bytes that do not continue one).
std::size_t Columns(std::string_view text) {
  std::size_t n = 0;
  for (const char c : text) n += (static_cast<unsigned char>(c) & 0xC0) != 0x80 ? 1 : 0;
  return n;
}

// The longest prefix of `text` of at most `columns` columns [bytes].
std::size_t PrefixBytes(std::string_view text, std::size_t columns) {
  std::size_t n = 0;
  for (std::size_t i = 0; i < text.size(); ++i) {
    if ((static_cast<unsigned char>(text[i]) & 0xC0) == 0x80) continue;
    if (n == columns) return i;
    ++n;
  }
  return text.size();
}

// One line (no '\n') broken at spaces into lines of at most `width` columns where its words
// allow; continuation lines indented by the line's indent, plus 2 when that is not zero.
void WrapLine(std::string_view line, std::size_t width, std::string& out) {
  const std::size_t indent = std::min(line.find_first_not_of(' '), line.size());
  const std::string hanging(indent == 0 ? 0 : indent + 2, ' ');
  std::string_view rest = line;
  std::string prefix;  // "" on the first line, `hanging` after
  while (Columns(prefix) + Columns(rest) > width) {
    const std::size_t room = width > Columns(prefix) ? width - Columns(prefix) : 0;
    const std::size_t first_word = prefix.empty() ? indent : 0;  // spaces before it are the indent
    // The last space within `room` columns that ends a word; else the first one after it.
    std::size_t cut = rest.rfind(' ', PrefixBytes(rest, room));
    if (cut == std::string_view::npos || cut <= first_word) cut = rest.find(' ', first_word);
    if (cut == std::string_view::npos) break;
    std::string_view head = rest.substr(0, cut);
    head = head.substr(0, head.find_last_not_of(' ') + 1);
    out += prefix;
    out += head;
    out += '\n';
    rest = rest.substr(cut);
    rest.remove_prefix(std::min(rest.find_first_not_of(' '), rest.size()));
    prefix = hanging;
    if (rest.empty()) return;
  }
  out += prefix;
  out += rest;
  out += '\n';
}

class HelpFormatter final : public CLI::Formatter {
 public:
  std::string make_description(const CLI::App* app) const override {
    return WrapHelpText(CLI::Formatter::make_description(app), kHelpWidth);
  }
  std::string make_footer(const CLI::App* app) const override {
    return WrapHelpText(CLI::Formatter::make_footer(app), kHelpWidth);
  }
  // The right column: CLI11 indents each line after the first by the name column.
  std::string make_option_desc(const CLI::Option* option) const override {
    return RightColumn(CLI::Formatter::make_option_desc(option));
  }
  std::string make_subcommand(const CLI::App* sub) const override {
    std::ostringstream out;
    CLI::detail::format_help(out, sub->get_display_name(true), RightColumn(sub->get_description()),
                             get_column_width());
    return out.str();
  }

 private:
  std::string RightColumn(const std::string& text) const {
    std::string wrapped = WrapHelpText(text, kHelpWidth - get_column_width());
    if (!text.empty() && text.back() != '\n' && !wrapped.empty()) wrapped.pop_back();
    return wrapped;
  }
};

}  // namespace

std::string WrapHelpText(std::string_view text, std::size_t width) {
  std::string out;
  while (!text.empty()) {
    const std::size_t end = std::min(text.find('\n'), text.size());
    WrapLine(text.substr(0, end), width, out);
    text.remove_prefix(std::min(end + 1, text.size()));
  }
  return out;
}

std::shared_ptr<CLI::Formatter> MakeHelpFormatter() {
  return std::make_shared<HelpFormatter>();
}

std::string HoldRippleFloorHelp() {
  // The formula broken before its min(...), which the help's width would otherwise split.
  std::string formula(kHoldRippleFloorFormula);
  if (const std::size_t at = formula.find(" of min("); at != std::string::npos) {
    formula.replace(at + 3, 1, "\n    ");
  }
  return fmt::format("  F_floor = {}\n  ({})\n", formula, kHoldRippleFloorSymbols);
}

CLI::Option* AddThreadsOption(CLI::App& command, int& threads, std::string_view what) {
  return command
      .add_option("--threads", threads,
                  fmt::format("{} (default: all cores; at most {} per core; results do not "
                              "depend on it)",
                              what, kMaxThreadsPerCore))
      ->check(CLI::NonNegativeNumber)
      ->option_text("N");
}

CLI::Option* AddSeedOption(CLI::App& command, std::uint64_t& seed, const std::string& help) {
  CLI::Option* option = command.add_option_function<std::string>(
      "--seed",
      [&seed](const std::string& text) {
        const std::optional<std::uint64_t> parsed = io::ParseSeed(text);
        if (!parsed) throw CLI::ValidationError("--seed", io::DescribeSeedError(text));
        seed = *parsed;
      },
      help);
  option->option_text("N");
  return option;
}

CLI::Option* AddMaxLogOption(CLI::App& command, int& mib) {
  return command
      .add_option("--max-log-mib", mib,
                  "Largest log file read [MiB] (default 256; an endless source such as "
                  "/dev/zero stops at its first 1 MiB without a line break)")
      ->option_text("N");
}

std::size_t MaxLogBytes(int mib) {
  if (mib < 1 || mib > kMaxLogMib) {
    throw io::ConfigError({"", 0, "--max-log-mib"},
                          fmt::format("must be an integer in [1, {}] (got {})", kMaxLogMib, mib));
  }
  return static_cast<std::size_t>(mib) << 20;
}

int ExitStatusOf(const OutputError& e) {
  return e.bad_input() ? kExitBadInput : kExitFailure;
}

int RunReportingErrors(std::ostream& err, const std::function<int()>& body) {
  try {
    return body();
  } catch (const io::ConfigError& e) {
    return Fail(err, e.what(), kExitBadInput);
  } catch (const OutputError& e) {
    return Fail(err, e.what(), ExitStatusOf(e));
  } catch (const std::invalid_argument& e) {
    return Fail(err, e.what(), kExitBadInput);
  }
}

void RethrowAtFlag(const FieldError& e, std::span<const FlagOfField> table) {
  const std::string& path = e.path();
  for (const FlagOfField& entry : table) {
    if (path.starts_with(entry.field) &&
        (path.size() == entry.field.size() || path[entry.field.size()] == '[')) {
      throw e.At({"", 0, std::string(entry.flag)});
    }
  }
}

io::ScenarioFile LoadCheckedScenario(const std::string& path) {
  io::ScenarioFile file;
  if (path.empty()) {
    file.scenario = DefaultScenario();
    file.name = kBuiltInScenarioName;
  } else {
    file = io::ReadScenarioFile(path);
  }
  io::CheckScenario(file, [](const Scenario& s) { Validate(s); });
  return file;
}

}  // namespace bumpless::app
