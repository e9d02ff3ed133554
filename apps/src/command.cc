#include "bumpless/app/command.h"

#include <optional>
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

std::string HoldRippleFloorHelp() {
  return fmt::format("  F_floor = {}\n  ({})\n", kHoldRippleFloorFormula, kHoldRippleFloorSymbols);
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
