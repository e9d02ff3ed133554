// The pieces of `bumpless robustness` (apps/src/robustness_command.cc) that tests reach.
#pragma once

#include <cstddef>
#include <filesystem>
#include <optional>
#include <string>
#include <vector>

#include <nlohmann/json.hpp>

#include "bumpless/core/params.h"
#include "bumpless/core/validation.h"
#include "bumpless/io/config.h"
#include "bumpless/optim/robustness.h"

namespace CLI {
class App;
}

namespace bumpless::app {

/// The sampling flags of `bumpless robustness`, shared with `tune --robust-target` (issue 18):
/// --vary, --normal, --bench, --control-delay, --samples, --confidence, --interval.
struct SamplingFlags {
  std::vector<std::string> vary;    // NAME=LO:HI
  std::vector<std::string> normal;  // NAME=MEAN:SD
  std::string bench;                // identified bench file; empty: none
  std::optional<int> control_delay;
  std::optional<double> delay_probability;  // P(a sample runs with the one-sample delay) [1]
  std::size_t samples = 1000;
  double confidence = 0.95;
  std::string interval = "wilson";  // or "clopper-pearson"
};

/// Adds the SamplingFlags options to `cmd` (the default of --samples is flags.samples).
void AddSamplingOptions(CLI::App& cmd, SamplingFlags& flags);

/// The identified bench of --bench: its plant, and its [uncertainty] (required), and the keys
/// of its [switching] table, when it has one (e.g. policy = "reinitialised", reinitialise =
/// true, as the commissioning of a load with friction picks): they override the scenario's.
struct SamplingBench {
  PlantParams plant;
  io::PlantUncertainty uncertainty;
  std::vector<std::filesystem::path> inputs;
  SwitchingOptions switching;               // the scenario's, with the keys the bench sets
  std::vector<std::string> switching_keys;  // the [switching] keys it sets ("policy", ...)
};
/// Reads the bench file over `scenario_switching` (io::ReadScenarioFile with a base), so that
/// `switching` is the scenario's switching with the bench's [switching] keys applied.
/// @throws std::invalid_argument naming --bench when the file has no [uncertainty].
SamplingBench ReadSamplingBench(const std::string& path,
                                const SwitchingOptions& scenario_switching);

/// The study's scenario (the bench's plant with --bench), box, gaussian (the bench's, then
/// --normal), delay, samples, confidence and interval; the seed, threads and worst cases are the
/// caller's. @throws std::invalid_argument naming the flag for a malformed item.
optim::RobustnessOptions SamplingOptionsOf(const SamplingFlags& flags, const Scenario& scenario,
                                           const std::optional<SamplingBench>& bench);

/// A robust width as the JSON of robustness --target and tune --robust-target: {"phase",
/// "found", "width_s" (the width searched: the robust one when found, else the largest),
/// "exceedances", "interval", "sample_sets", "message"}.
nlohmann::ordered_json RobustWidthJson(const optim::RobustWidth& w);

/// Throws the FieldError of a sampling field (robustness.box[i], robustness.gaussian...,
/// robustness.samples, robustness.confidence, simulation.control_delay) as the flag that set it
/// (std::invalid_argument); returns for any other field.
void RethrowSamplingError(const FieldError& e, const SamplingFlags& flags);

}  // namespace bumpless::app
