// A log as it comes (issue 16): a raw DAQ export or a MAT file read through a mapping given as
// text, the way `bumpless identify` and `bumpless commission` take it as flags and the Python
// functions as keywords. One parser for all of them: ReadMappedLog turns the text into the
// readers' LogReadOptions / MatReadOptions (log_reader.h, where the units are converted to SI)
// and reads the file.
//
//   skip N             text logs: lines before the header row (or before the data with
//                      no_header)
//   no_header          text logs: no header row; the columns are mapped by number
//   delimiter NAME     text logs: auto, comma, semicolon, tab or whitespace
//   map CH=COL[:SCALE[:OFFSET[:UNIT]]],...
//                      channel CH (t, u, y, v, p1, p2, F, y_d) from field COL (a 1-based
//                      number, or a header name): CH [UNIT] = SCALE * raw + OFFSET, UNIT
//                      defaulting to the SI unit of CH; only the mapped channels are read.
//                      In a MAT file a number COL is column COL of its matrix variable
//                      (mat_matrix, default the file's only matrix), a name a vector variable.
//   mat_var CH=VAR[:SCALE[:OFFSET[:UNIT]]],...
//                      MAT files: one vector variable per channel (instead of map)
//   mat_matrix NAME    MAT files: the matrix whose columns map numbers
//   dt                 > 0: the uniform sampling interval [s] (log_reader.h)
//
// A file is a MAT file when its name ends in .mat (any case) or mat_var is given. Every error
// is a ConfigError (core's FieldError) at the setting's name as the caller calls it
// (LogMappingNames: "--map" on the command line, "map" in Python), e.g.
// "--map: 'y=0': field numbers start at 1"; a log that does not fit is the reader's LogError.
#pragma once

#include <cstddef>
#include <string>
#include <string_view>
#include <vector>

#include "bumpless/io/log_reader.h"

namespace bumpless::io {

/// A log's mapping as text (the items of map and mat_var may also be comma-separated lists).
struct LogMapping {
  int skip = 0;                      // [lines], >= 0
  bool no_header = false;            // no "name [unit]" header row (needs map)
  std::string delimiter = "auto";    // auto | comma | semicolon | tab | whitespace
  std::vector<std::string> map;      // "CH=COL[:SCALE[:OFFSET[:UNIT]]]"
  std::vector<std::string> mat_var;  // "CH=VAR[:SCALE[:OFFSET[:UNIT]]]"
  std::string mat_matrix;            // matrix variable of map's column numbers (MAT files)
  double dt = 0.0;                   // > 0: uniform sampling interval [s]; 0: the logged t
  std::size_t max_bytes = kDefaultMaxLogBytes;  // larger files are refused [bytes], > 0
};

/// How the caller names each setting in messages.
struct LogMappingNames {
  std::string skip = "--skip";
  std::string no_header = "--no-header";
  std::string delimiter = "--delimiter";
  std::string map = "--map";
  std::string mat_var = "--mat-var";
  std::string mat_matrix = "--mat-matrix";
  std::string dt = "--dt";
  std::string max_bytes = "--max-log-mib";
};

/// The names of the Python keywords (skip, no_header, delimiter, map, mat_var, mat_matrix, dt,
/// max_bytes).
LogMappingNames PythonLogMappingNames();

/// One setting of a mapping as its caller gave it, for a report's provenance (the CLI's
/// " --skip 7", Python's ", skip=7": each writes it in its own syntax from these).
struct LogSetting {
  enum class Kind { kFlag, kNumber, kText };
  std::string name;   // as the caller names it (LogMappingNames): "--skip", "skip"
  std::string value;  // "7"; map / mat_var: the items joined by commas (how both callers take
                      // them back); "" for the flag no_header
  Kind kind = Kind::kText;
};

/// The settings of `mapping` that differ from LogMapping{}'s, in the order of LogMapping, named
/// as in `names`: how the log was read. dt [s] and max_bytes [bytes] as numbers ("{}": the
/// shortest text that reads back the same double).
std::vector<LogSetting> ChangedLogSettings(const LogMapping& mapping,
                                           const LogMappingNames& names = {});

/// A sampling interval given as text, a plain number [s] or "<number> <unit>" (e.g. "1 ms").
/// @throws ConfigError "<name>: '<text>': ..." unless it is a quantity of time > 0 s.
double ParseLogInterval(std::string_view text, std::string_view name = "--dt");

/// Whether `path` is read as a MAT file with `mapping` (a .mat name, or mat_var given).
bool IsMatLog(const std::string& path, const LogMapping& mapping);

/// The text reader's options for `mapping`. @throws ConfigError at the setting's name.
LogReadOptions TextLogOptions(const LogMapping& mapping, const LogMappingNames& names = {});

/// The MAT reader's options for `mapping` (`path` names the file in the message that asks for
/// a mapping). @throws ConfigError at the setting's name.
MatReadOptions MatLogOptions(const std::string& path, const LogMapping& mapping,
                             const LogMappingNames& names = {});

/// Reads `path` (a text log, or a MAT file: IsMatLog) with `mapping`.
/// @throws ConfigError (a bad setting, named), LogError (the log).
Log ReadMappedLog(const std::string& path, const LogMapping& mapping,
                  const LogMappingNames& names = {});

}  // namespace bumpless::io
