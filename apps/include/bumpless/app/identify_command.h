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
//   --map CH=COL[:SCALE[:OFFSET[:UNIT]]],...   text logs: channel CH (t, u, y, v, p1, p2, F, y_d)
//                               from field COL (1-based number, or a header name):
//                               CH [UNIT] = SCALE * raw + OFFSET; UNIT defaults to the SI unit
//   --mat-var CH=VAR[:SCALE[:OFFSET[:UNIT]]],...   MAT logs, the same per MATLAB variable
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
  // Text logs.
  int skip = 0;                    // lines skipped before the header / data
  bool no_header = false;          // no "name [unit]" header row (needs --map)
  std::string delimiter = "auto";  // auto | comma | semicolon | tab | whitespace
  std::vector<std::string> map;    // "CH=COL[:SCALE[:OFFSET[:UNIT]]]"
  // MAT logs.
  std::vector<std::string> mat_var;  // "CH=VAR[:SCALE[:OFFSET[:UNIT]]]"
  std::string mat_matrix;            // matrix variable of --map columns (MAT logs)
  // Both.
  std::optional<std::string> dt;  // uniform sampling interval [s]
  int max_log_mib = 256;          // larger log files are refused [MiB], >= 1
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
