// `bumpless simulate`: load a scenario, run it, write the time series (CSV) and optionally the
// events and metrics (JSON), print a summary.
#pragma once

#include <cstdint>
#include <filesystem>
#include <optional>
#include <ostream>

#include "bumpless/app/command.h"

namespace bumpless::app {

/// Default CSV output, relative to the current directory.
inline constexpr const char* kDefaultCsvPath = "bumpless-run.csv";

struct SimulateArgs {
  std::optional<std::filesystem::path> file;  // absent: core's DefaultScenario()
  std::filesystem::path out = kDefaultCsvPath;
  std::optional<std::filesystem::path> json;
  std::optional<double> plant_step;   // overrides simulation.plant_step [s]
  std::optional<int> decimation;      // overrides simulation.decimation
  std::optional<std::uint64_t> seed;  // overrides simulation.noise.seed
  std::optional<int> control_delay;   // overrides simulation.control_delay [control periods]
};

/// Runs the command. Prints the summary on `out` and "bumpless: <message>" lines on `err`;
/// returns one of the exit statuses above. Never throws.
int RunSimulate(const SimulateArgs& args, std::ostream& out, std::ostream& err);

}  // namespace bumpless::app
