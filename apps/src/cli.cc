#include "bumpless/app/cli.h"

#include <exception>
#include <string>

#include <CLI/CLI.hpp>

#include "bumpless/app/command.h"

namespace bumpless::app {

const char* const kExitStatusHelp = R"(
Exit status: 0 success; 1 the job failed (simulation status not "completed", an estimate not
converged or not identifiable, a solver failed, an output could not be written); 2 bad input
(configuration error, bad option, unreadable log, an output over an input file). Errors are printed to stderr as "bumpless: <message>", configuration errors as
"bumpless: file:line: key: what was expected".)";

int RunCli(int argc, const char* const* argv, std::ostream& out, std::ostream& err) {
  CLI::App app{"bumpless: hybrid position/force control of electrohydraulic servo-actuators "
               "with bumpless switching.",
               "bumpless"};
  app.set_version_flag("--version", BUMPLESS_VERSION, "Print the version and exit");
  app.require_subcommand(1);
  app.footer(kExitStatusHelp);

  CommandList commands;
  AddSimulateCommand(app, commands);
  AddCompareCommand(app, commands);
  AddTuneCommand(app, commands);
  AddIdentifyCommand(app, commands);
  AddCommissionCommand(app, commands);
  AddVerifyCommand(app, commands);

  try {
    app.parse(argc, argv);
  } catch (const CLI::CallForHelp& e) {
    return app.exit(e, out, err);
  } catch (const CLI::CallForAllHelp& e) {
    return app.exit(e, out, err);
  } catch (const CLI::CallForVersion& e) {
    return app.exit(e, out, err);
  } catch (const CLI::ParseError& e) {
    err << "bumpless: " << e.what() << "\n";
    err << "Run with --help for more information.\n";
    return kExitBadInput;
  }
  try {
    for (const RegisteredCommand& c : commands) {
      if (c.subcommand->parsed()) return c.run(out, err);
    }
  } catch (const std::exception& e) {
    err << "bumpless: internal error: " << e.what() << "\n";
    return kExitFailure;
  }
  return kExitBadInput;  // require_subcommand(1) makes this unreachable
}

}  // namespace bumpless::app
