#include "bumpless/app/cli.h"

#include <cmath>
#include <exception>
#include <string>

#include <CLI/CLI.hpp>
#include <fmt/core.h>

#include "bumpless/app/simulate_command.h"

namespace bumpless::app {
namespace {

constexpr const char* kFooter = R"(
Exit status: 0 success; 1 the run failed (simulation status not "completed", an output could
not be written); 2 bad input (configuration error, bad option, an output over an input file).
Errors are printed to stderr as "bumpless: <message>", configuration errors as
"bumpless: file:line: key: what was expected".)";

constexpr const char* kSimulateDescription =
    "Simulate a scenario; write its time series (CSV) and switching metrics (JSON)";

constexpr const char* kSimulateFooter = R"(
A scenario file (TOML) gives the plant, the controllers' model of it, the position and force
laws, the test program and the switching policy; see data/README.md. Quantities are SI numbers
or strings "<number> <unit>", e.g. pP = "210 bar", stroke = "330 mm". The summary on stdout
lists the status, the outputs, the switch events, the phase metrics and the dead zones.
)";

}  // namespace

int RunCli(int argc, const char* const* argv, std::ostream& out, std::ostream& err) {
  CLI::App app{"bumpless: hybrid position/force control of electrohydraulic servo-actuators "
               "with bumpless switching.",
               "bumpless"};
  app.set_version_flag("--version", BUMPLESS_VERSION, "Print the version and exit");
  app.require_subcommand(1);
  app.footer(kFooter);

  SimulateArgs args;
  std::string file;
  std::string csv = kDefaultCsvPath;
  std::string json;
  double plant_step = 0.0;
  int decimation = 0;
  CLI::App* simulate = app.add_subcommand("simulate", kSimulateDescription);
  simulate->add_option("FILE", file,
                       "Scenario file (TOML). Default: the built-in default scenario "
                       "(DESIGN.md sections 1 and 6, data/programs/default.toml)")
      ->type_name("PATH");
  simulate->add_option("--out", csv,
                       "CSV output of the time series, one column per signal with its unit "
                       "in the header (t [s], y [m], ...). Default: bumpless-run.csv in the "
                       "current directory. Never an input file")
      ->option_text("PATH");
  simulate->add_option("--json", json,
                       "Also write the status, switch events, phase metrics and dead zones as "
                       "JSON (SI units: s, m, m/s, m/s^2, N)")
      ->option_text("PATH");
  CLI::Option* plant_step_option =
      simulate
          ->add_option("--plant-step", plant_step,
                       "RK4 plant step h [s], overriding simulation.plant_step (default 1e-5 "
                       "s); the control period Ts must be an integer multiple of h")
          ->option_text("S");
  CLI::Option* decimation_option =
      simulate
          ->add_option("--decimation", decimation,
                       "Log every N-th control sample (N >= 1), overriding "
                       "simulation.decimation (default 1: every control period Ts)")
          ->option_text("N");
  simulate->footer(std::string(kSimulateFooter) + kFooter);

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
    if (simulate->parsed()) {
      if (!file.empty()) args.file = file;
      args.out = csv;
      if (!json.empty()) args.json = json;
      if (plant_step_option->count() > 0) {
        if (!(plant_step > 0.0) || !std::isfinite(plant_step)) {
          err << fmt::format("bumpless: --plant-step: must be a finite number > 0 s (got {})\n",
                             plant_step);
          return kExitBadInput;
        }
        args.plant_step = plant_step;
      }
      if (decimation_option->count() > 0) {
        if (decimation < 1) {
          err << fmt::format("bumpless: --decimation: must be an integer >= 1 (got {})\n",
                             decimation);
          return kExitBadInput;
        }
        args.decimation = decimation;
      }
      return RunSimulate(args, out, err);
    }
  } catch (const std::exception& e) {
    err << "bumpless: internal error: " << e.what() << "\n";
    return kExitFailure;
  }
  return kExitBadInput;  // require_subcommand(1) makes this unreachable
}

}  // namespace bumpless::app
