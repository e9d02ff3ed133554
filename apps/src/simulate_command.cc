#include "bumpless/app/simulate_command.h"

#include <cmath>
#include <cstdint>
#include <memory>

#include <exception>
#include <stdexcept>
#include <string>
#include <system_error>
#include <vector>

#include <CLI/CLI.hpp>
#include <fmt/core.h>

#include "bumpless/app/atomic_file.h"
#include "bumpless/app/command.h"
#include "bumpless/io/config.h"
#include "bumpless/io/csv.h"
#include "bumpless/app/run_summary.h"
#include "bumpless/core/model_margin.h"

namespace bumpless::app {
namespace {

constexpr const char* kSimulateDescription =
    "Simulate a scenario; write its time series (CSV) and switching metrics (JSON)";

constexpr const char* kSimulateFooter = R"(
A scenario file (TOML) gives the plant, the controllers' model of it, the position and force
laws, the test program and the switching policy; see data/README.md. Quantities are SI numbers
or strings "<number> <unit>", e.g. pP = "210 bar", stroke = "330 mm". The summary on stdout
lists the status, the outputs, the model's check against the force loop's margin (before
the run: the plant/model ratios of b, k and M against the ranges over which every force cycle
is predicted stable and unsaturated, bumpless/core/model_margin.h; exit 1 outside them), the
switch events, the phase metrics and the dead zones.
)";

// The command-line values, alive until the command has run.
struct SimulateFlags {
  std::string file;
  std::string csv = kDefaultCsvPath;
  std::string json;
  double plant_step = 0.0;
  int decimation = 0;
  std::uint64_t seed = 0;
  int control_delay = 0;
  CLI::Option* plant_step_option = nullptr;
  CLI::Option* control_delay_option = nullptr;
  CLI::Option* decimation_option = nullptr;
  CLI::Option* seed_option = nullptr;
};

}  // namespace

int RunSimulate(const SimulateArgs& args, std::ostream& out, std::ostream& err) {
  try {
    // 1. The scenario.
    io::ScenarioFile file;
    if (args.file) {
      file = io::ReadScenarioFile(*args.file);
    } else {
      file.scenario = DefaultScenario();
      file.name = kBuiltInScenarioName;
    }
    if (args.plant_step) {
      file.scenario.simulation.plant_step = *args.plant_step;
      file.sources["simulation.plant_step"] = io::SourceLocation{"", 0, "--plant-step"};
    }
    if (args.decimation) {
      file.scenario.simulation.decimation = *args.decimation;
      file.sources["simulation.decimation"] = io::SourceLocation{"", 0, "--decimation"};
    }
    if (args.seed) {
      file.scenario.simulation.noise.seed = *args.seed;
      file.sources["simulation.noise.seed"] = io::SourceLocation{"", 0, "--seed"};
    }
    if (args.control_delay) {
      file.scenario.simulation.control_delay = *args.control_delay;
      file.sources["simulation.control_delay"] = io::SourceLocation{"", 0, "--control-delay"};
    }

    // 2. The outputs, before any work.
    std::vector<std::filesystem::path> outputs = {args.out};
    std::vector<std::string_view> names = {"--out"};
    if (args.json) {
      outputs.push_back(*args.json);
      names.push_back("--json");
    }
    CheckOutputs(outputs, file.inputs, names);

    // 3. Ranges.
    io::CheckScenario(file, [](const Scenario& s) { Validate(s, SeriesStorage::kStreamed); });

    // 4. The model against the force loop's margin (model_margin.h), before the run.
    ModelMarginCheck margin;
    io::CheckScenario(file, [&](const Scenario& s) { margin = CheckModelMargin(s); });

    // 5. The run, its CSV streamed to the output's temporary file as it runs (constant memory
    //    for a program of any length). Simulate throws std::invalid_argument only for invalid
    //    input, which CheckScenario maps back to the file.
    OutputStream csv(args.out, file.inputs);
    io::CsvSink sink([&csv](std::string_view text) { csv.Write(text); });
    SimulationResult result;
    io::CheckScenario(file, [&](const Scenario& s) { result = Simulate(s, sink); });

    // 6. Outputs.
    RunInfo info;
    info.scenario = file.name;
    info.csv = args.out.string();
    if (args.json) info.json = args.json->string();
    // Both outputs as one set. A failed run (exit 1) writes them too: they hold the partial
    // run up to the event, the diagnosis of the failure, and stderr says so.
    try {
      sink.Flush();
      std::vector<OutputFile> files;
      if (args.json) files.push_back({*args.json, FormatResultJson(result, info, &margin)});
      OutputStream* const streams[] = {&csv};
      WriteFilesAtomically(files, file.inputs, streams);
    } catch (const OutputError& e) {
      return Fail(err, e.what(), ExitStatusOf(e));
    }
    out << FormatSummary(result, info, &margin);
    if (!result.ok()) {
      Fail(err, fmt::format("simulate: {} (the outputs hold the partial run)", result.message),
           kExitFailure);
    }
    // Outside the margin the run is a prediction the model cannot vouch for: a failed verdict.
    if (!margin.inside) return Fail(err, "simulate: " + margin.message, kExitFailure);
    return result.ok() ? kExitOk : kExitFailure;
  } catch (const io::ConfigError& e) {
    return Fail(err, e.what(), kExitBadInput);
  } catch (const OutputError& e) {
    // From the checks before the run: an unusable target, or one over an input.
    return Fail(err, e.what(), ExitStatusOf(e));
  } catch (const std::exception& e) {
    return Fail(err, std::string("simulate: ") + e.what(), kExitFailure);
  }
}

void AddSimulateCommand(CLI::App& app, CommandList& commands) {
  auto flags = std::make_shared<SimulateFlags>();
  CLI::App* simulate = app.add_subcommand("simulate", kSimulateDescription);
  simulate
      ->add_option("FILE", flags->file,
                   "Scenario file (TOML). Default: the built-in default scenario "
                   "(DESIGN.md sections 1 and 6, data/programs/default.toml)")
      ->type_name("PATH");
  simulate
      ->add_option("--out", flags->csv,
                   "CSV output of the time series, one column per signal with its unit "
                   "in the header (t [s], y [m], ...). Default: bumpless-run.csv in the "
                   "current directory. Never an input file")
      ->option_text("PATH");
  simulate
      ->add_option("--json", flags->json,
                   "Also write the status, switch events, phase metrics and dead zones as "
                   "JSON (SI units: s, m, m/s, m/s^2, N)")
      ->option_text("PATH");
  flags->plant_step_option =
      simulate
          ->add_option("--plant-step", flags->plant_step,
                       "RK4 plant step h [s], overriding simulation.plant_step (default 1e-5 "
                       "s); the control period Ts must be an integer multiple of h")
          ->option_text("S");
  flags->decimation_option =
      simulate
          ->add_option("--decimation", flags->decimation,
                       "Log every N-th control sample (N >= 1), overriding "
                       "simulation.decimation (default 1: every control period Ts)")
          ->option_text("N");
  flags->control_delay_option =
      simulate
          ->add_option("--control-delay", flags->control_delay,
                       "0 or 1: the command computed at sample k is applied at k + 1 (1), "
                       "overriding simulation.control_delay (default 0)")
          ->option_text("N");
  flags->seed_option =
      AddSeedOption(*simulate, flags->seed,
                    "Seed of the sensor noise ([simulation.noise] sigma_y, sigma_p), in "
                    "[0, 2^64), overriding simulation.noise.seed: another noise realisation of "
                    "the same run");
  simulate->footer(std::string(kSimulateFooter) + kExitStatusHelp);

  commands.push_back({simulate, [flags](std::ostream& out, std::ostream& err) {
                        SimulateArgs args;
                        if (!flags->file.empty()) args.file = flags->file;
                        args.out = flags->csv;
                        if (!flags->json.empty()) args.json = flags->json;
                        // Ranges are Validate(SimulationOptions)'s, named as the flag
                        // through the source the flag records (RunSimulate).
                        if (flags->plant_step_option->count() > 0) {
                          args.plant_step = flags->plant_step;
                        }
                        if (flags->decimation_option->count() > 0) {
                          args.decimation = flags->decimation;
                        }
                        if (flags->seed_option->count() > 0) args.seed = flags->seed;
                        if (flags->control_delay_option->count() > 0) {
                          args.control_delay = flags->control_delay;
                        }
                        return RunSimulate(args, out, err);
                      }});
}

}  // namespace bumpless::app
