// `bumpless identify`: estimate plant parameters from a recorded run (DESIGN.md section 7).
//
// Reads a log (CSV / delimited text with "name [unit]" headers, a raw DAQ export through a
// column mapping, or a MATLAB MAT file), runs the equation-error method (mechanics only) or
// multiple shooting (full 4-state model) of bumpless_identification, prints the estimates with
// their 95 % confidence intervals and the fit per channel, and optionally writes them as JSON
// and as a bench TOML file that `bumpless simulate` accepts.
//
// Flags are parsed here, at the file boundary, into identification::IdentifyOptions
// (bumpless/identification/identify.h), which decides what is free, fixed, tied and bounded,
// the verdict and whether a bench may be written; its errors are mapped back to the flag and
// the item. Every error names the flag and the value:
//
//   --free NAME[=INITIAL],...   ForEachField names (params.h) the method can estimate
//                               (EquationErrorParameters(), ShootingParameters()); INITIAL
//                               overrides the bench's start value
//   --fix NAME=VALUE,...        any ForEachField name; VALUE a plain SI number or
//                               "<number> <unit>" (units.h)
//   --map, --mat-var, --skip, ...   the log's mapping (log_flags.h; bumpless/io/log_mapping.h,
//                               shared with `bumpless commission`)
//
// Friction: when F_C is free and F_S is neither free nor fixed by --fix, F_S = F_C is imposed
// (static_equals_coulomb, no Stribeck peak); the output reports it.
//
// Exit status (command.h): 0 converged; 1 the estimation did not converge, a parameter is not
// identifiable, the solver failed, or an output could not be written; 2 bad input (flag, bench
// file, log) or an output over an input.
#pragma once

#include <filesystem>
#include <optional>
#include <ostream>
#include <string>
#include <vector>

#include "bumpless/app/command.h"
#include "bumpless/app/log_flags.h"
#include "bumpless/core/params.h"

namespace bumpless::app {

struct IdentifyArgs {
  std::filesystem::path log;
  std::optional<std::filesystem::path> bench;  // absent: DefaultPlant()
  std::string method = "shooting";             // "equation-error" | "shooting"
  std::vector<std::string> free;               // empty: the method's default set
  std::vector<std::string> fix;                // "name=value"
  std::optional<std::filesystem::path> json;
  std::optional<std::filesystem::path> out_bench;
  // The log's mapping: --skip, --no-header, --delimiter, --map, --mat-var, --mat-matrix, --dt,
  // --max-log-mib (log_flags.h, the same as `bumpless commission`'s).
  LogFlags log_flags;
  // Estimator settings (quantities as "<number> <unit>" or SI numbers).
  std::optional<std::string> sigma_y;  // [m]
  std::optional<std::string> sigma_p;  // [Pa]
  std::optional<std::string> sigma_F;  // [N]
  std::optional<int> segment;          // shooting segment length [samples]
  std::optional<int> max_iterations;   // [-]
  std::optional<int> half_window;      // equation-error Savitzky-Golay half window
  std::string loss = "none";           // none | huber | cauchy
  std::vector<std::string> bound;      // "NAME=LO:HI"
  std::optional<int> windows;          // windows of the consistency check (0: none)
  bool zoh_force = false;              // equation-error: u held over each sample
  int iv_lag = 0;  // equation-error: instruments = the regressors this many samples earlier
  bool iv_reference = false;            // equation-error: instrument = the log's reference y_d
  std::optional<int> iv_past;           // equation-error: K lags of past raw samples (1 ... 64)
  std::optional<int> filter_check;      // equation-error: filter-check factor (0: none; default 4)
  bool no_sampling_check = false;       // equation-error: no force-sampling check (a faster loop)
  bool no_discontinuity_check = false;  // the log taken as one continuous record (no joints)
  bool force_bench = false;             // write --out-bench even when not trusted
};

/// Runs the command. Prints the report on `out` and "bumpless: <message>" lines on `err`;
/// returns one of the exit statuses of command.h. Never throws.
int RunIdentify(const IdentifyArgs& args, std::ostream& out, std::ostream& err);

}  // namespace bumpless::app
