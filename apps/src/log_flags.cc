#include "bumpless/app/log_flags.h"

#include <string>
#include <string_view>

#include <CLI/CLI.hpp>
#include <fmt/format.h>

#include "bumpless/app/command.h"

namespace bumpless::app {

const char* const kLogFlagsHelp = R"(A raw DAQ export is read with a column mapping:
  --skip N         lines before the header row (or before the data with --no-header)
  --no-header      no header row: map the columns by number
  --map CH=COL[:SCALE[:OFFSET[:UNIT]]],...
                   channel CH (t, u, y, v, p1, p2, F, y_d) from field COL (1-based number, or
                   a header name): CH [UNIT] = SCALE * raw + OFFSET; UNIT defaults to the SI
                   unit of CH. With --map only the mapped channels are read.
  e.g. --skip 7 --no-header --map t=1:0.001:0:s,y=3:10:0:mm,F=4:9806.65:0:N,u=5
A MAT file (v4, v5, v7.3) takes the same --map: a number COL is column COL of its matrix
variable (samples x channels, as the DAQ export; --mat-matrix NAME, default the file's only
matrix), a name is a vector variable; or --mat-var CH=VAR[:SCALE[:OFFSET[:UNIT]]],..., e.g.
  --mat-var t=time,u=valve,y=pos:1:0:mm,p1=pA:1:0:bar,p2=pB:1:0:bar
  --dt DT          uniform sampling interval (e.g. "1 ms"): samples are put on t_i = t_0 + i DT
                   (t_0 the first logged time, 0 without a t column). Needed by a log without
                   time stamps; it replaces a logged t (the report gives the largest deviation),
                   e.g. time stamps rounded to a few digits; a DT that the logged t contradicts
                   (its mean step more than 1 % away) is refused (exit 2).
)";

void AddLogFlags(CLI::App& command, LogFlags& flags) {
  io::LogMapping& m = flags.mapping;
  command.add_option("--skip", m.skip, "Text logs: lines before the header row (default 0)")
      ->option_text("N");
  command.add_flag("--no-header", m.no_header,
                   "Text logs: no header row; the columns are mapped with --map by number");
  command
      .add_option("--delimiter", m.delimiter,
                  "Text logs: auto (default: the most frequent of tab, semicolon and "
                  "comma on the header row, else blanks), comma, semicolon, tab or "
                  "whitespace")
      ->option_text("NAME");
  command
      .add_option("--map", m.map,
                  "Text logs: CH=COL[:SCALE[:OFFSET[:UNIT]]],... column mapping (below)")
      ->option_text("LIST")
      ->delimiter(',');
  command
      .add_option("--mat-var", m.mat_var,
                  "MAT logs: CH=VAR[:SCALE[:OFFSET[:UNIT]]],... variable mapping")
      ->option_text("LIST")
      ->delimiter(',');
  command
      .add_option("--mat-matrix", m.mat_matrix,
                  "MAT logs: the matrix variable whose columns --map numbers (default: "
                  "the file's only matrix)")
      ->option_text("NAME");
  AddMaxLogOption(command, flags.max_log_mib);
  command
      .add_option("--dt", flags.dt,
                  "Uniform sampling interval, e.g. \"1 ms\": t_i = t_0 + i DT (a log "
                  "without time stamps, or with rounded ones)")
      ->option_text("Q");
}

io::LogMapping LogMappingOf(const LogFlags& flags) {
  io::LogMapping m = flags.mapping;
  if (flags.dt) m.dt = io::ParseLogInterval(*flags.dt, "--dt");
  m.max_bytes = MaxLogBytes(flags.max_log_mib);
  return m;
}

namespace {

/// `text` quoted for a POSIX shell when it holds anything but [A-Za-z0-9_.,:=/+-].
std::string ShellWord(std::string_view text) {
  const bool plain = !text.empty() && text.find_first_not_of(
                                          "ABCDEFGHIJKLMNOPQRSTUVWXYZabcdefghijklmnopqrstuvwxyz"
                                          "0123456789_.,:=/+-") == std::string_view::npos;
  if (plain) return std::string(text);
  std::string out = "'";
  for (const char c : text) out += c == '\'' ? std::string("'\\''") : std::string(1, c);
  return out + "'";
}

}  // namespace

std::string LogFlagsCommandLine(const LogFlags& flags) {
  // The mapping's text settings as bumpless_io lists them (ChangedLogSettings, also the Python
  // report's); --dt and --max-log-mib as typed (the flags' mapping has neither: LogMappingOf).
  std::string line;
  for (const io::LogSetting& s : io::ChangedLogSettings(flags.mapping)) {
    line += " " + s.name;
    if (s.kind != io::LogSetting::Kind::kFlag) line += " " + ShellWord(s.value);
  }
  if (flags.dt) line += " --dt " + ShellWord(*flags.dt);
  if (flags.max_log_mib != LogFlags{}.max_log_mib) {
    line += fmt::format(" --max-log-mib {}", flags.max_log_mib);
  }
  return line;
}

}  // namespace bumpless::app
