#include "bumpless/app/simulate_command.h"

#include <exception>
#include <stdexcept>
#include <string>
#include <system_error>

#include "bumpless/app/atomic_file.h"
#include "bumpless/app/config.h"
#include "bumpless/app/csv.h"
#include "bumpless/app/run_summary.h"

namespace bumpless::app {
namespace {

constexpr const char* kDefaultScenarioName = "built-in default scenario";

bool SamePath(const std::filesystem::path& a, const std::filesystem::path& b) {
  std::error_code ec;
  if (std::filesystem::equivalent(a, b, ec) && !ec) return true;
  return std::filesystem::absolute(a, ec).lexically_normal() ==
         std::filesystem::absolute(b, ec).lexically_normal();
}

int Fail(std::ostream& err, std::string_view message, int status) {
  err << "bumpless: " << message << '\n';
  return status;
}

}  // namespace

int RunSimulate(const SimulateArgs& args, std::ostream& out, std::ostream& err) {
  try {
    // 1. The scenario.
    ScenarioFile file;
    if (args.file) {
      file = ReadScenarioFile(*args.file);
    } else {
      file.scenario = DefaultScenario();
      file.name = kDefaultScenarioName;
    }
    if (args.plant_step) {
      file.scenario.simulation.plant_step = *args.plant_step;
      file.sources["simulation.plant_step"] = SourceLocation{"", 0, "--plant-step"};
    }
    if (args.decimation) {
      file.scenario.simulation.decimation = *args.decimation;
      file.sources["simulation.decimation"] = SourceLocation{"", 0, "--decimation"};
    }

    // 2. The outputs, before any work.
    CheckOutputPath(args.out, file.inputs);
    if (args.json) {
      CheckOutputPath(*args.json, file.inputs);
      if (SamePath(*args.json, args.out)) {
        return Fail(err,
                    args.json->string() + ": --json and --out name the same file", kExitBadInput);
      }
    }

    // 3. Ranges.
    CheckScenario(file, ValidatePlantAndController);
    CheckScenario(file, [](const Scenario& s) { Validate(s); });

    // 4. The run. Simulate throws std::invalid_argument only for invalid input, which
    //    CheckScenario maps back to the file.
    SimulationResult result;
    CheckScenario(file, [&](const Scenario& s) { result = Simulate(s); });

    // 5. Outputs.
    RunInfo info;
    info.scenario = file.name;
    info.csv = args.out.string();
    if (args.json) info.json = args.json->string();
    try {
      WriteTimeSeriesCsv(result.series, args.out, file.inputs);
      if (args.json) {
        WriteFileAtomically(*args.json, FormatResultJson(result, info), file.inputs);
      }
    } catch (const OutputError& e) {
      return Fail(err, e.what(), e.kind() == OutputError::Kind::kOverwritesInput ? kExitBadInput
                                                                                 : kExitFailure);
    }
    out << FormatSummary(result, info);
    if (!result.ok()) {
      return Fail(err, "simulate: " + std::string(result.message), kExitFailure);
    }
    return kExitOk;
  } catch (const ConfigError& e) {
    return Fail(err, e.what(), kExitBadInput);
  } catch (const OutputError& e) {
    // From the checks before the run: an output over an input, or no such directory.
    return Fail(err, e.what(), kExitBadInput);
  } catch (const std::exception& e) {
    return Fail(err, std::string("simulate: ") + e.what(), kExitFailure);
  }
}

}  // namespace bumpless::app
