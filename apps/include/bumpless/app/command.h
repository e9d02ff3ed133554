// How a subcommand plugs into the `bumpless` command line: each command's file defines one
// Add<Name>Command that declares its options on a CLI11 subcommand and appends the function
// that runs it. cli.cc lists the Add functions and dispatches to the one that was parsed.
#pragma once

#include <functional>
#include <ostream>
#include <vector>

namespace CLI {
class App;
}  // namespace CLI

namespace bumpless::app {

/// Exit statuses of the program.
inline constexpr int kExitOk = 0;          // success
inline constexpr int kExitFailure = 1;     // the job failed (simulation status not completed,
                                           // solver failure, I/O error)
inline constexpr int kExitBadInput = 2;    // config error, bad flag, output over an input

/// A parsed subcommand and what runs it; Run returns an exit status and never throws.
struct RegisteredCommand {
  CLI::App* subcommand = nullptr;
  std::function<int(std::ostream& out, std::ostream& err)> run;
};
using CommandList = std::vector<RegisteredCommand>;

/// The footer every command's --help ends with.
extern const char* const kExitStatusHelp;

// One per command, each defined in its own <name>_command.cc.
void AddSimulateCommand(CLI::App& app, CommandList& commands);
void AddVerifyCommand(CLI::App& app, CommandList& commands);

}  // namespace bumpless::app
