// The log flags of `bumpless identify` and `bumpless commission` (issue 16, logs as they come):
// a raw DAQ export or a MAT file read through a mapping, the same flags, help and errors in both
// commands. The mapping itself is bumpless_io's (bumpless/io/log_mapping.h); this is its command
// line: --skip N, --no-header, --delimiter NAME, --map LIST, --mat-var LIST, --mat-matrix NAME,
// --dt Q and --max-log-mib N.
#pragma once

#include <optional>
#include <string>

#include "bumpless/io/log_mapping.h"

namespace CLI {
class App;
}  // namespace CLI

namespace bumpless::app {

/// The log flags as typed: the mapping's text settings as they are, --dt and --max-log-mib
/// before they are parsed.
struct LogFlags {
  /// --skip N, --no-header, --delimiter NAME, --map LIST, --mat-var LIST, --mat-matrix NAME
  /// (its dt and max_bytes are set by LogMappingOf).
  io::LogMapping mapping;
  std::optional<std::string> dt;  // --dt Q: uniform sampling interval [s]
  int max_log_mib = 256;          // --max-log-mib N [MiB], >= 1
};

/// Adds the log flags to `command`, bound to `flags` (which must outlive the parse).
void AddLogFlags(CLI::App& command, LogFlags& flags);

/// The mapping the flags give (--dt and --max-log-mib parsed).
/// @throws ConfigError naming the flag ("--dt: '0': must be > 0 s").
io::LogMapping LogMappingOf(const LogFlags& flags);

/// The flags that differ from their defaults, as a command line would give them, each
/// preceded by a space (" --skip 7 --no-header --map 't=1:0.001:0:s'"): a report's provenance.
std::string LogFlagsCommandLine(const LogFlags& flags);

/// The help of the mapping flags for a command's footer, from "A raw DAQ export ..." to the
/// end of --dt's paragraph, ending in a newline.
extern const char* const kLogFlagsHelp;

}  // namespace bumpless::app
