// How a subcommand plugs into the `bumpless` command line: each command's file defines one
// Add<Name>Command that declares its options on a CLI11 subcommand and appends the function
// that runs it. cli.cc lists the Add functions and dispatches to the one that was parsed.
#pragma once

#include <cstddef>
#include <cstdint>
#include <functional>
#include <memory>
#include <ostream>
#include <span>
#include <string>
#include <string_view>
#include <vector>

namespace CLI {
class App;
class Formatter;
class Option;
}  // namespace CLI

namespace bumpless {
class FieldError;  // bumpless/core/validation.h
}  // namespace bumpless

namespace bumpless::io {
struct ScenarioFile;  // bumpless/io/config.h
}  // namespace bumpless::io

namespace bumpless::app {

/// Exit statuses of the program.
inline constexpr int kExitOk = 0;        // success
inline constexpr int kExitFailure = 1;   // the job failed (simulation status not completed,
                                         // solver failure, I/O error)
inline constexpr int kExitBadInput = 2;  // config error, bad flag, output over an input

/// The largest --max-log-mib (1 TiB): the flag of identify and commission that raises the
/// log size limit (identification::kDefaultMaxLogBytes, 256 MiB).
inline constexpr int kMaxLogMib = 1 << 20;

/// Adds "--max-log-mib N" (the largest log file read [MiB], default 256) to `command`.
CLI::Option* AddMaxLogOption(CLI::App& command, int& mib);

/// `mib` MiB in bytes. @throws ConfigError naming --max-log-mib unless 1 <= mib <= kMaxLogMib.
std::size_t MaxLogBytes(int mib);

/// A parsed subcommand and what runs it; Run returns an exit status and never throws.
struct RegisteredCommand {
  CLI::App* subcommand = nullptr;
  std::function<int(std::ostream& out, std::ostream& err)> run;
};
using CommandList = std::vector<RegisteredCommand>;

/// The footer every command's --help ends with.
extern const char* const kExitStatusHelp;

/// The widest line of `bumpless --help` and `bumpless <command> --help` [columns].
inline constexpr std::size_t kHelpWidth = 100;

/// CLI11's formatter with the help's prose wrapped at spaces to kHelpWidth columns: the
/// command's description, each option's and subcommand's description (in the right column,
/// after CLI11's name column) and each footer line. A wrapped line's continuation lines are
/// indented as the line is, plus two columns when it is indented (a footer's indented formula
/// reads as one item); lines that fit are left as written, and a single word longer than the
/// width is not split. RunCli sets it on the app before the commands are added (CLI11's
/// subcommands take their parent's formatter when they are made).
std::shared_ptr<CLI::Formatter> MakeHelpFormatter();

/// `text` with each of its lines wider than `width` columns (UTF-8 code points) broken at spaces
/// as MakeHelpFormatter's formatter breaks them.
std::string WrapHelpText(std::string_view text, std::size_t width);

/// The hold-ripple floor of a switch to force for a command's --help, two items indented by two
/// and ending in a newline: "  F_floor = " kHoldRippleFloorFormula, then its symbols in
/// parentheses (bumpless/core/switch_floor.h, the one description of the floor). The formula
/// is broken before its "min(" onto a line indented by four; the help formatter wraps the rest.
std::string HoldRippleFloorHelp();

/// Writes "bumpless: <message>" and a newline to `err`; returns `status`.
int Fail(std::ostream& err, std::string_view message, int status);

class OutputError;  // atomic_file.h

/// The exit status of an output error: 2 when the user named an unusable target
/// (OutputError::bad_input()), 1 when the system failed the write.
int ExitStatusOf(const OutputError& e);

/// Runs `body` and maps what it throws to the exit status, with the message on `err`:
/// ConfigError and std::invalid_argument -> 2; OutputError -> ExitStatusOf. Other exceptions propagate (cli.cc reports them as internal errors).
int RunReportingErrors(std::ostream& err, const std::function<int()>& body);

/// Adds "--seed N" to `command`, parsed strictly into `seed` (ParseSeed: digits only, a value
/// in [0, 2^64); anything else is a parse error naming --seed, exit 2).
CLI::Option* AddSeedOption(CLI::App& command, std::uint64_t& seed, const std::string& help);

/// Adds "--threads N" to `command` (0, the default: all cores; at most kMaxThreadsPerCore per
/// core), its help "<what> (default: all cores; at most 4 per core; results do not depend on
/// it)". tune, compare and robustness share it.
CLI::Option* AddThreadsOption(CLI::App& command, int& threads, std::string_view what);

/// A library option's field path and the flag of a command that sets it: each command keeps one
/// table of them, so that a library FieldError names the flag, never a parsed message.
struct FlagOfField {
  std::string_view field;  // "verify.options.starts"; matches "<field>" and "<field>[i]..."
  std::string_view flag;   // "--starts"
};

/// Throws `e` at the flag that set its field (a FieldError whose path is the flag, so its
/// message is "<flag>: <expected> (got <got>)") when `table` lists the field; returns
/// otherwise.
void RethrowAtFlag(const FieldError& e, std::span<const FlagOfField> table);

/// Display name of the scenario built into core (DefaultScenario()).
inline constexpr const char* kBuiltInScenarioName = "built-in default scenario";

/// The scenario of `path` (empty: the built-in default), validated; errors name the file, the
/// line and the key. @throws ConfigError
io::ScenarioFile LoadCheckedScenario(const std::string& path);

// One per command, each defined in its own <name>_command.cc.
void AddSimulateCommand(CLI::App& app, CommandList& commands);
void AddCompareCommand(CLI::App& app, CommandList& commands);
void AddTuneCommand(CLI::App& app, CommandList& commands);
void AddIdentifyCommand(CLI::App& app, CommandList& commands);
void AddCommissionCommand(CLI::App& app, CommandList& commands);
void AddVerifyCommand(CLI::App& app, CommandList& commands);
void AddRobustnessCommand(CLI::App& app, CommandList& commands);

}  // namespace bumpless::app
