// `bumpless commission` (issue 7): the command's options, its inputs read from files, and what
// it ran. The pipeline itself (identify -> tune -> verify -> simulate -> compare), the
// verification and the specification check are the library bumpless::commissioning
// (optim/commissioning, bumpless/commissioning/commissioning.h); this layer reads the bench
// file and the log (with their SHA-256 for the report's provenance), runs the library, shows its
// progress and writes the report (commission_report.h).
//
// Inputs are read and checked by LoadCommissionInputs before anything runs or is written; a bad
// bench or log is a ConfigError / LogError naming the file, the line and the field.
#pragma once

#include <array>
#include <cstdint>
#include <filesystem>
#include <span>
#include <stdexcept>
#include <stop_token>
#include <functional>
#include <optional>
#include <string>
#include <string_view>
#include <vector>

#include "bumpless/io/config.h"
#include "bumpless/io/log_mapping.h"
#include "bumpless/commissioning/commissioning.h"
#include "bumpless/core/policy_comparison.h"
#include "bumpless/core/simulator.h"
#include "bumpless/identification/estimation.h"
#include "bumpless/identification/log.h"
#include "bumpless/optim/tuner.h"

namespace bumpless::app {

/// The default commissioning log, relative to the current directory (the repository's root):
/// the synthetic log of a rig without dry friction made by `bumpless simulate` with seeded
/// sensor noise, its ground truth next to it (data/logs/rig.toml).
inline constexpr const char* kDefaultCommissioningLog = "data/logs/rig.csv";

/// Where the default log is, so that `bumpless commission` runs from any folder: the first of
/// kDefaultCommissioningLog relative to the current directory (the repository's root: the path
/// the report's provenance has always shown), the installed copy
/// (<bin>/../<datadir>/bumpless/logs/rig.csv beside the running executable), and the copy in
/// the source tree the program was built from. Empty when none exists; `tried` (when given)
/// receives every place looked at, in that order.
std::filesystem::path FindDefaultCommissioningLog(
    std::vector<std::filesystem::path>* tried = nullptr);

/// The default output directory, relative to the current directory.
inline constexpr const char* kDefaultCommissioningDir = "bumpless-commissioning";

/// Names of the files written into the output directory.
inline constexpr const char* kReportHtmlName = "report.html";
inline constexpr const char* kReportJsonName = "report.json";
inline constexpr const char* kRunCsvName = "run.csv";

/// What the user asked for (the command line).
struct CommissionOptions {
  std::optional<std::filesystem::path> file;  // bench/scenario file; absent: the default bench
  std::filesystem::path log = kDefaultCommissioningLog;
  /// How the log is read (a raw export's mapping, a MAT file; the flags of identify, log_flags.h).
  io::LogMapping log_mapping;
  std::filesystem::path out_dir = kDefaultCommissioningDir;
  std::uint64_t seed = 1;                // the tuner's seed (nlopt::srand and multi-start)
  bool tune_gains = false;               // joint gain + dead-zone search instead of dead zones only
  bool quiet = false;                    // no progress display
  std::optional<std::string> timestamp;  // printed in the report only when given
  int threads = 2;                       // tuner, verification and compare threads
  // The robustness study (issue 18), over the bench's [commission] robust_target and
  // robust_samples when given (CommissionSettings).
  std::optional<double> robust_target;  // [1], in ]0, 1[; 0: no study
  std::optional<std::size_t> robust_samples;
};

/// One file read, with its digest taken when it was read.
struct InputFile {
  std::string role;            // "bench", "bench include", "log"
  std::filesystem::path path;  // as given (includes: as resolved from the including file)
  std::string sha256;          // lower-case hex
};

/// The checked inputs: the bench scenario with its [commission] settings, and the log.
struct CommissionInputs {
  io::ScenarioFile bench;  // name "built-in default bench" when no file was given
  identification::Log log;
  /// Every file read, in order: the bench file and its includes, then the log.
  std::vector<InputFile> files;
  /// The paths of `files` (outputs must not overwrite them).
  std::vector<std::filesystem::path> paths() const;
};

/// Reads and checks the bench (ranges included) and the log, runs nothing, writes nothing.
/// @throws ConfigError (bench: "file:line: key: what"; a bad log mapping: "--map: ..."),
///         identification::LogError (log: "file:line: column ...: what").
CommissionInputs LoadCommissionInputs(const CommissionOptions& options);

/// The library's options for these inputs and command-line options.
commissioning::CommissioningOptions CommissioningOptionsFor(const CommissionOptions& options,
                                                            const CommissionInputs& inputs);

/// What the command ran: its options, the inputs it read, and the library's run on them.
struct CommissionRecord {
  CommissionOptions options;
  CommissionInputs inputs;
  commissioning::CommissionRun run;
};

/// Runs the library's pipeline (commissioning::RunCommissioning) on checked inputs; `stop` is
/// CommissioningOptions::stop.
CommissionRecord RunCommissioningOn(
    const CommissionOptions& options, CommissionInputs inputs,
    const commissioning::Verifier& verifier = commissioning::DefaultVerifier(),
    const commissioning::CommissionProgress& progress = {}, std::stop_token stop = {});

/// The report files in `dir`: report.html, report.json, run.csv.
std::array<std::filesystem::path, 3> ReportFiles(const std::filesystem::path& dir);

/// Before any work: creates `dir` (the report is written whatever the outcome) and checks that
/// each report file can be written there and is none of `inputs`. `option` names the setting in
/// the messages ("--out" for the CLI, "out" for Python).
/// @throws std::invalid_argument (no directory name, not a directory, cannot create it),
///         OutputError (a target over an input, or unusable).
void PrepareReportDirectory(const std::filesystem::path& dir,
                            std::span<const std::filesystem::path> inputs, std::string_view option);

/// A report that could not be built (a bug in the report kit: invalid ids or chart specs).
class ReportError : public std::runtime_error {
 public:
  using std::runtime_error::runtime_error;
};

/// Builds the report of `record` (`command` as the provenance's command line) and writes
/// ReportFiles(record.options.out_dir) atomically, all three or none, never over an input.
/// @throws ReportError (building), OutputError (writing).
void WriteCommissionReport(const CommissionRecord& record, const std::string& command);

}  // namespace bumpless::app
