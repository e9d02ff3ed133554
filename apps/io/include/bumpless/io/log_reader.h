// Log readers (bumpless_io, the file boundary): CSV / delimited text, raw DAQ exports and MATLAB
// MAT files, read into identification's Log (bumpless/identification/log.h: the log model and
// its checks).
//
//
// DESIGN.md section 7 (identification input). A log is a uniformly sampled record of
//
//   symbol  channel  unit (SI, inside)  accepted units in files     required
//   t       t        s                  s, ms, us, min              yes, unless `dt` is given
//   u       u        V                  V, mV, kV                   no (held from sample i to i+1;
//                                                                   the shooting method needs it)
//   y       y        m                  m, cm, mm, um               yes
//   v       v        m/s                m/s, mm/s                   no
//   p1, p2  p1, p2   Pa                 Pa, kPa, bar, MPa, GPa      no (both or neither)
//   F       F        N                  N, daN, kN                  no (hydraulic force S dP)
//   y_d     y_d      m                  m, cm, mm, um               no (reference position: the
//                                                                   command the controller
//                                                                   tracked, e.g. an MTS or Moog
//                                                                   controller's command channel)
//
// The accepted units are those of core's one unit table (bumpless/core/units.h) for the
// channel's SI unit, the same as in scenario files and flags. Every value read is converted
// once from the file's unit to SI, one correctly rounded operation (UnitDef::ToSi):
//
//   x_SI = ToSi(scale * x_raw + offset)
//
// where (scale, offset) come from an optional ColumnMapping (for raw DAQ exports in volts:
// "CHANNEL0 x 10 -> mm") and default to (1, 0). The offset is in the mapped unit.
//
// Text files (UTF-8 or ASCII, at most LogReadOptions::max_bytes, lines of at most 1 MiB): a
// UTF-8 byte order mark is skipped (Excel's "CSV UTF-8"); UTF-16 is refused with a message. The
// first `skip_lines` lines are ignored; then, if `header_row`, one row names the columns
// "name [unit]" (e.g. "y [mm]"); then one sample per line. Fields are separated by commas,
// semicolons, tabs or runs of blanks (Delimiter); kAuto decides on the header row (or the first
// data line): the most frequent of tab, semicolon and comma outside double quotes (ties in that
// order), else blanks, so "t [s];y [mm]" and "t [s]<TAB>y [mm]" keep the blank inside their
// headers. A field may be quoted ("y [mm]", "1.5"), with "" for a quote inside. Columns that no
// channel uses are never parsed (a date column is fine), and extra trailing fields are ignored.
// The last line must end with a line break: a last line without one is taken as a file cut
// while it was written (possibly inside a number) and refused naming its line.
//
// A uniform grid (`dt` > 0 in the read options): the samples are put on t_i = t_0 + i dt, with
// t_0 the first logged time (0 without a t column). A log without a time column (a MAT file
// without a time vector, a DAQ export of samples only) needs it; a logged t is then replaced, and
// Log::grid_deviation reports max |t_logged,i - t_i| (a record whose time stamps are rounded, for
// instance to 5 significant digits, is read on its true uniform grid this way).
//
// Validation (every reader; all messages name the file, the line or MAT variable, and the column):
//   missing required column, unknown unit, unparsable or non-finite value (NaN, inf),
//   a time repeated (two samples at one t), sampling interval deviating from the median by more than
//   `sampling_tolerance` (relative; the message reports the jitter max |dt_i - dt_med|),
//   fewer than `min_samples` samples. The readers never write anything.
//   A time gap (a step over 1.5 x the median: a DAQ paused, a buffer dropped) and time going
//   back (logs concatenated, a re-armed trigger) are read: each is a joint between two records,
//   where the estimators split the log (identification/log.h, ValidateLog); with `dt` > 0 a gap
//   or a step back in the logged t is refused naming its line, since a grid through it would
//   join the records.
//
// @throws LogError (identification::LogError, a std::runtime_error) with the messages
// documented in tests/io/log_reader_test.cc.
#pragma once

#include <cstddef>
#include <string>
#include <string_view>
#include <vector>

#include "bumpless/identification/log.h"

namespace bumpless::io {

using identification::kDefaultMaxLogBytes;
using identification::Log;
using identification::LogError;

/// Maps one source column (by header name, or by its 1-based field number when `column > 0`)
/// to a channel, with x = scale * raw + offset in `unit`, then converted to SI.
struct ColumnMapping {
  std::string channel;  // "t", "u", "y", "v", "p1", "p2", "F" or "y_d"
  std::string name;     // header name of the source column (used when column == 0)
  int column = 0;       // 1-based field number in the row (takes precedence over name)
  double scale = 1.0;   // [unit per raw unit]
  double offset = 0.0;  // [unit]
  std::string unit;     // unit after scaling; empty: SI unit of the channel
};

enum class Delimiter { kAuto, kComma, kWhitespace, kSemicolon, kTab };

struct LogReadOptions {
  int skip_lines = 0;      // lines ignored before the header row / data [-]
  bool header_row = true;  // a row naming the columns follows the skipped lines
  Delimiter delimiter = Delimiter::kAuto;
  /// When not empty, only these columns are read, with their scale/offset/unit; a header's own
  /// units are then ignored. When empty, the header row must name every column "name [unit]".
  std::vector<ColumnMapping> columns;
  double sampling_tolerance = 0.01;  // max |dt_i - dt_med| / dt_med accepted [-]
  int min_samples = 10;              // fewer samples are rejected [-]
  double dt = 0.0;                   // > 0: uniform grid t_i = t_0 + i dt (above); 0: use t [s]
  /// A larger file is refused (ReadTextLog) [bytes], > 0. An endless source (/dev/zero) stops
  /// at its first 1 MiB without a line break.
  std::size_t max_bytes = kDefaultMaxLogBytes;
  /// How the caller lets the user raise max_bytes, named in the message ("--max-log-mib").
  std::string max_bytes_name = "max_bytes";
};

/// @throws FieldError "<prefix>.<field>: ..." (core/validation.h) if an option is invalid.
void Validate(const LogReadOptions& o, std::string_view prefix = "LogReadOptions");

/// Reads a CSV / delimited text log. @throws LogError, std::invalid_argument (bad options).
Log ReadTextLog(const std::string& path, const LogReadOptions& options = {});

/// Parses a log held in memory (the text of a file); `source` names it in messages.
Log ParseTextLog(std::string_view text, std::string_view source,
                 const LogReadOptions& options = {});

/// One MAT variable (a real numeric vector) per channel, or one column of a matrix variable.
struct MatVariableMapping {
  std::string channel;   // "t", "u", ...
  std::string variable;  // MATLAB variable name (a vector, or with `column` > 0 a matrix;
                         // empty with `column` > 0: MatReadOptions::matrix)
  double scale = 1.0;    // [unit per stored unit]
  double offset = 0.0;   // [unit]
  std::string unit;      // unit after scaling; empty: SI unit of the channel
  int column = 0;        // > 0: 1-based column of a matrix variable (samples x columns, as
                         // a DAQ export: the same mapping as ColumnMapping::column)
};

struct MatReadOptions {
  std::vector<MatVariableMapping> variables;    // must include y, and t unless dt > 0
  double sampling_tolerance = 0.01;             // as in LogReadOptions [-]
  int min_samples = 10;                         // [-]
  double dt = 0.0;                              // > 0: uniform grid, as in LogReadOptions [s]
  std::size_t max_bytes = kDefaultMaxLogBytes;  // larger files are refused [bytes], > 0; also
                                                // bounds a variable's declared size
  std::string max_bytes_name = "max_bytes";     // as in LogReadOptions
  /// The matrix of the column mappings without a variable name; empty: the file's only real
  /// numeric matrix (rows and columns > 1).
  std::string matrix;
};

/// @throws FieldError "<prefix>.<field>: ..." if an option is invalid (a required channel
/// unmapped included).
void Validate(const MatReadOptions& o, std::string_view prefix = "MatReadOptions");

/// Reads a MATLAB v5 or v7.3 (HDF5) MAT file through matio. @throws LogError.
Log ReadMatLog(const std::string& path, const MatReadOptions& options);

}  // namespace bumpless::io
