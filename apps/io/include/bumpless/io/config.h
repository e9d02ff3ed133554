// Scenario configuration files (TOML), read and written by bumpless_io (the file boundary:
// link bumpless::io; no CLI11 or OpenSSL).
//
// One file describes a complete run (core's Scenario). Tables and keys:
//
//   include = "../bench/default.toml"   # optional: string or array of strings, resolved against
//                                       # this file's directory; read first, this file overrides
//   [plant]        every PlantParams field by its ForEachField name (params.h), plus the
//                  alternatives piston_diameter + rod_diameter (instead of S:
//                  S = pi/4 (piston^2 - rod^2), double rod) and rated_flow + rated_drop (instead
//                  of ra: ra = Q_rated / (u_max sqrt(rated_drop / 2)), the rated drop being the
//                  total over both metering edges, DESIGN.md section 1)
//   [model]        the controllers' model of the plant: the plant's final values, then these
//                  overrides (same keys as [plant]); absent = the model is the plant
//   [controller]   preset = "default" | "paper" (applied first), Ts [s], velocity_prediction
//                  (bool), c1, c2, c3, K_f [1/s], position_valve_lead, force_valve_lead
//                  (fraction of the model's spool lag in each law's prediction horizon, 0..2;
//                  0 = the static-valve law), valve_lead (sets both)
//   [program]      y_start [m]
//   [[program.segment]]  type = "hold" (duration [s]) | "move" (target [m], duration [s]) |
//                  "force_sine" (amplitude [N], frequency [Hz], periods, ramp_periods = 0)
//   [switching]    policy = "naive" | "hysteresis" | "fixed" | "analytic" | "supplied",
//                  residual_model = "sampled" | "paper", F_tol [N], eps_F [N], fixed_width [s],
//                  supplied_widths = [s, ...], max_dead_zone [s], entry = "scheduled" |
//                  "force_threshold", entry_threshold [N], metrics_window [s]
//   [switching.hysteresis]  signal = "position" | "force", release, arm ([m] or [N] after signal)
//   [simulation]   plant_step [s], decimation (integer >= 1), t_end [s] (0 = program end),
//                  x0 = [y, v, p1, p2] (SI; default: at rest at program.y_start),
//                  control_delay = 0 | 1 (control periods from computing a command to
//                  applying it)
//   [simulation.noise]  sigma_y [m], sigma_p [Pa], feed_back (bool), seed (integer in
//                  [0, 2^64): a TOML integer >= 0, or a string of digits for any value)
//   [uncertainty]  a bench's identified uncertainty (written by `bumpless identify --out-bench`,
//                  read by `bumpless robustness --bench`): names = ["k", ...] (PlantParams
//                  fields, each once), std_error = [...] (one per name, in the field's SI
//                  unit, >= 0), correlation = [[1, r01, ...], ...] (n x n, symmetric, unit
//                  diagonal, |r| <= 1, positive semi-definite [1]). The means are the final
//                  [plant] values of those fields. Included files: the last table read wins.
//   [commission]   read by `bumpless commission` only (commissioning/settings.h):
//                  position_max_error [m], force_rms_error [N], free = ["k", ...],
//                  verify_stiffness_factors = [0.8, 1, 1.25]
//
// Quantities: a number in the key's SI unit, or a string "<number> <unit>" (units.h), e.g.
// pP = "210 bar", stroke = "330 mm", rated_flow = "38 L/min". Absent keys keep the defaults of
// the core structs (Scenario{}: the default bench, ControllerOptions{}, ...). Merging: included
// files first, in order, then the including file key by key; a file with [[program.segment]]
// replaces the whole segment list. A file included more than once (two files including one
// base) is read and applied once, at its first inclusion.
//
// Limits: every file is at most 1 MiB (an endless source such as /dev/zero is refused after
// 1 MiB), includes nest at most 16 files deep, and at most 256 distinct files are read.
//
// Errors are ConfigError with the message "file:line: key: what was expected": unknown keys and
// tables, wrong types, bad units, missing required segment fields, TOML syntax errors
// ("file:line: syntax error: ..."), unreadable files ("file: cannot open: <reason>"), and the
// range errors of core's Validate functions, mapped back to the key that set the field (or the
// table that holds it, when the value was defaulted). Array elements are written with 0-based
// indices, as toml++ paths are: program.segment[2].duration.
#pragma once

#include <filesystem>
#include <functional>
#include <cstdint>
#include <map>
#include <optional>
#include <span>
#include <stdexcept>
#include <string>
#include <string_view>
#include <vector>

#include <Eigen/Core>

#include "bumpless/commissioning/settings.h"
#include "bumpless/core/simulator.h"
#include "bumpless/core/validation.h"

namespace bumpless::io {

/// Where a value of a scenario was set: the file (display name, as given, includes
/// normalised; empty: the command line), the 1-based line (0 when none applies) and the key as
/// the user wrote it ("plant.pP", "program.segment[2].duration", "--plant-step").
using SourceLocation = FieldLocation;

/// An invalid configuration: core's FieldError at the key that set the field, what() being
/// FormatLocated(where(), detail()), "file:line: key: what was expected".
using ConfigError = FieldError;

/// A seed as text: decimal digits only (no sign, no blanks), a value in [0, 2^64); nullopt
/// otherwise. Scenario files take an integer >= 0 or such a string (for seeds >= 2^63, which a
/// TOML integer cannot hold); flags take the text.
std::optional<std::uint64_t> ParseSeed(std::string_view text);

/// "must be an integer in [0, 18446744073709551615] (got <text>)".
std::string DescribeSeedError(std::string_view text);

/// The [commission] table: the specification `bumpless commission` checks the commissioned
/// rig against, and its pipeline settings (bumpless/commissioning/settings.h). Absent keys keep
/// its defaults.
using commissioning::CommissionSettings;

/// The [uncertainty] table: the free parameters of an identified bench, their standard errors
/// and their correlation. The covariance is D R D, D = diag(std_error) (CovarianceOf).
struct PlantUncertainty {
  std::vector<std::string> names;  // PlantParams fields (ForEachField keys), each once
  std::vector<double> std_error;   // one per name [unit of the field], finite, >= 0
  Eigen::MatrixXd correlation;     // n x n, symmetric, unit diagonal, PSD [1]
};

/// @throws FieldError "uncertainty.names" (not a plant field, or twice),
/// "uncertainty.std_error" (count, not finite, < 0), "uncertainty.correlation" (not n x n, not
/// finite, not symmetric, diagonal not 1, |r| > 1, not positive semi-definite).
void Validate(const PlantUncertainty& u);

/// D R D [unit_i unit_j]: the covariance of the fields named.
Eigen::MatrixXd CovarianceOf(const PlantUncertainty& u);

/// A parsed scenario and where each of its values came from.
struct ScenarioFile {
  Scenario scenario;
  /// The [commission] table (defaults when absent); its keys are in `sources` as
  /// "commission.<key>".
  CommissionSettings commission;
  /// The [uncertainty] table, validated (Validate(PlantUncertainty)); its keys are in `sources`
  /// as "uncertainty.<key>".
  std::optional<PlantUncertainty> uncertainty;
  /// Core field path -> location of the key that set it. Paths are the ones core's Validate
  /// functions name: "plant.M", "model.k", "controller.position.c1", "controller.Ts",
  /// "program.segments[2].duration", "switching.hysteresis.release",
  /// "simulation.noise.sigma_y". Tables are entered too ("plant", "program.segments[2]"), at
  /// their header line, for values that were defaulted.
  std::map<std::string, SourceLocation, std::less<>> sources;
  /// Every file read: the file itself, then its includes (for refusing to overwrite them).
  std::vector<std::filesystem::path> inputs;
  /// Display name of the file itself.
  std::string name;
};

/// Reads and parses `file` and its includes. Checks syntax, keys, types, units and required
/// segment fields; does not check value ranges (see CheckScenario).
/// @throws ConfigError
ScenarioFile ReadScenarioFile(const std::filesystem::path& file);

/// The same over `base`: what the files do not say keeps base's values instead of
/// DefaultScenario()'s (e.g. a bench file's [switching] keys over a run's scenario).
/// @throws ConfigError
ScenarioFile ReadScenarioFile(const std::filesystem::path& file, const Scenario& base);

/// The same from text; `file_name` names it in messages and resolves its includes.
/// @throws ConfigError
ScenarioFile ReadScenarioString(std::string_view toml, const std::filesystem::path& file_name);

/// A range check of a whole scenario that throws std::invalid_argument("<field path>: <what>"),
/// like core's Validate functions.
using ScenarioValidator = std::function<void(const Scenario&)>;

/// Runs `validate` on file.scenario and turns its std::invalid_argument into a ConfigError at
/// the location that set the named field (the nearest enclosing table that is in the file when
/// the field was defaulted; no line when none is).
/// @throws ConfigError
void CheckScenario(const ScenarioFile& file, const ScenarioValidator& validate);

/// Translates a core field path to the file's key: "controller.position.c1" ->
/// "controller.c1", "program.segments[2].duration" -> "program.segment[2].duration".
std::string FileKeyOf(std::string_view core_path);

/// ReadScenarioFile + CheckScenario(Validate(const Scenario&)): a scenario ready to simulate.
/// @throws ConfigError
Scenario LoadScenario(const std::filesystem::path& file);

/// The scenario as a TOML file that ReadScenarioFile reads back to the same values, bit for bit
/// (SI numbers in shortest round-trip form, the unit in a comment). `comment` (may span lines)
/// heads the file, e.g. where the values came from. It begins with FormatBenchToml(plant,
/// comment).
std::string FormatScenarioToml(const Scenario& scenario, std::string_view comment = {});

/// A bench file: `comment` as in FormatScenarioToml, then the [plant] table alone (every
/// PlantParams field and the valve model), read back bit for bit; a scenario file includes it
/// (`include = "bench.toml"`).
std::string FormatBenchToml(const PlantParams& plant, std::string_view comment = {});

/// The same with the [uncertainty] table after [plant] (values round-trip bit for bit).
std::string FormatBenchToml(const PlantParams& plant, const PlantUncertainty& uncertainty,
                            std::string_view comment = {});

/// ReadScenarioString + CheckScenario(Validate(const Scenario&)).
/// @throws ConfigError
Scenario LoadScenarioFromString(std::string_view toml, const std::filesystem::path& file_name);

}  // namespace bumpless::io
