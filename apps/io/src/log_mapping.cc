#include "bumpless/io/log_mapping.h"

#include <algorithm>
#include <cctype>
#include <charconv>
#include <cmath>
#include <filesystem>
#include <string>
#include <string_view>
#include <utility>
#include <vector>

#include <fmt/format.h>

#include "bumpless/core/validation.h"
#include "bumpless/io/config.h"
#include "bumpless/io/setting_text.h"

namespace bumpless::io {
namespace {

namespace id = identification;

constexpr const char* kChannelList = "t, u, y, v, p1, p2, F or y_d";

/// One item of map or mat_var.
struct Mapping {
  std::string channel;
  std::string source;  // field number or header name / MAT variable
  double scale = 1.0;
  double offset = 0.0;
  std::string unit;
};

Mapping ParseMapping(std::string_view name, const std::string& item, std::string_view what) {
  const std::string syntax = fmt::format("expected CH={}[:SCALE[:OFFSET[:UNIT]]]", what);
  const auto eq = item.find('=');
  if (eq == std::string::npos) FailSetting(name, item, syntax);
  Mapping m;
  m.channel = std::string(TrimBlanks(std::string_view(item).substr(0, eq)));
  if (!id::ChannelFromName(m.channel)) {
    FailSetting(name, item,
                fmt::format("unknown channel '{}' (expected {})", m.channel, kChannelList));
  }
  std::vector<std::string> parts;
  std::string_view rest = std::string_view(item).substr(eq + 1);
  while (true) {
    const auto colon = rest.find(':');
    parts.emplace_back(TrimBlanks(rest.substr(0, colon)));
    if (colon == std::string_view::npos) break;
    rest = rest.substr(colon + 1);
  }
  if (parts.size() > 4 || parts[0].empty()) FailSetting(name, item, syntax);
  m.source = parts[0];
  if (parts.size() > 1) {
    const auto s = PlainNumber(parts[1]);
    if (!s || !std::isfinite(*s) || *s == 0.0) {
      FailSetting(name, item, fmt::format("scale '{}' is not a finite nonzero number", parts[1]));
    }
    m.scale = *s;
  }
  if (parts.size() > 2) {
    const auto o = PlainNumber(parts[2]);
    if (!o || !std::isfinite(*o)) {
      FailSetting(name, item, fmt::format("offset '{}' is not a finite number", parts[2]));
    }
    m.offset = *o;
  }
  if (parts.size() > 3) {
    m.unit = parts[3];
    // The reader's own check gives the list of accepted units (one unit table, log_reader.h).
    LogReadOptions probe;
    probe.columns = {{m.channel, "", 1, 1.0, 0.0, m.unit}};
    try {
      Validate(probe);
    } catch (const FieldError& e) {
      FailSetting(name, item, e.detail());
    }
  }
  return m;
}

std::vector<Mapping> ParseMappings(std::string_view name, const std::vector<std::string>& values,
                                   std::string_view what) {
  std::vector<Mapping> out;
  for (const std::string& item : SettingItems(values)) {
    Mapping m = ParseMapping(name, item, what);
    for (const Mapping& other : out) {
      if (other.channel == m.channel) {
        FailSetting(name, item, fmt::format("channel '{}' is mapped twice", m.channel));
      }
    }
    out.push_back(std::move(m));
  }
  return out;
}

bool AllDigits(std::string_view s) {
  return !s.empty() && std::all_of(s.begin(), s.end(), [](char c) { return c >= '0' && c <= '9'; });
}

/// The 1-based number `source` (AllDigits), >= 1. @throws ConfigError at `name` for 0.
int ColumnNumber(std::string_view name, const Mapping& m, std::string_view what) {
  int column = 0;
  const auto [end, ec] =
      std::from_chars(m.source.data(), m.source.data() + m.source.size(), column);
  if (ec != std::errc() || end != m.source.data() + m.source.size()) {
    FailSetting(name, fmt::format("{}={}", m.channel, m.source), "is not a column number");
  }
  if (column < 1) {
    FailSetting(name, fmt::format("{}={}", m.channel, m.source),
                fmt::format("{} numbers start at 1", what));
  }
  return column;
}

Delimiter ParseDelimiter(std::string_view name, std::string_view text) {
  if (text == "auto") return Delimiter::kAuto;
  if (text == "comma") return Delimiter::kComma;
  if (text == "semicolon") return Delimiter::kSemicolon;
  if (text == "tab") return Delimiter::kTab;
  if (text == "whitespace") return Delimiter::kWhitespace;
  FailSetting(name, text, "expected auto, comma, semicolon, tab or whitespace");
}

/// The settings both readers take: dt and max_bytes, checked at their names.
void CheckCommon(const LogMapping& m, const LogMappingNames& names) {
  if (!(m.dt >= 0.0) || !std::isfinite(m.dt)) {
    FailSetting(names.dt, fmt::format("{}", m.dt), "must be > 0 s (0: the logged time)");
  }
  if (m.max_bytes == 0) FailSetting(names.max_bytes, "must be > 0");
}

}  // namespace

LogMappingNames PythonLogMappingNames() {
  return {.skip = "skip",
          .no_header = "no_header",
          .delimiter = "delimiter",
          .map = "map",
          .mat_var = "mat_var",
          .mat_matrix = "mat_matrix",
          .dt = "dt",
          .max_bytes = "max_bytes"};
}

std::vector<LogSetting> ChangedLogSettings(const LogMapping& mapping,
                                           const LogMappingNames& names) {
  using Kind = LogSetting::Kind;
  const LogMapping defaults;
  const auto joined = [](const std::vector<std::string>& items) {
    std::string out;
    for (const std::string& item : items) out += (out.empty() ? "" : ",") + item;
    return out;
  };
  std::vector<LogSetting> out;
  if (mapping.skip != defaults.skip) {
    out.push_back({names.skip, fmt::format("{}", mapping.skip), Kind::kNumber});
  }
  if (mapping.no_header) out.push_back({names.no_header, "", Kind::kFlag});
  if (mapping.delimiter != defaults.delimiter) {
    out.push_back({names.delimiter, mapping.delimiter, Kind::kText});
  }
  if (!mapping.map.empty()) out.push_back({names.map, joined(mapping.map), Kind::kText});
  if (!mapping.mat_var.empty()) {
    out.push_back({names.mat_var, joined(mapping.mat_var), Kind::kText});
  }
  if (!mapping.mat_matrix.empty()) {
    out.push_back({names.mat_matrix, mapping.mat_matrix, Kind::kText});
  }
  if (mapping.dt != defaults.dt) {
    out.push_back({names.dt, fmt::format("{}", mapping.dt), Kind::kNumber});
  }
  if (mapping.max_bytes != defaults.max_bytes) {
    out.push_back({names.max_bytes, fmt::format("{}", mapping.max_bytes), Kind::kNumber});
  }
  return out;
}

double ParseLogInterval(std::string_view text, std::string_view name) {
  const double dt = SettingQuantity(name, text, text, "s");
  if (!(dt > 0.0)) FailSetting(name, text, "must be > 0 s");
  return dt;
}

bool IsMatLog(const std::string& path, const LogMapping& mapping) {
  std::string ext = std::filesystem::path(path).extension().string();
  std::transform(ext.begin(), ext.end(), ext.begin(),
                 [](unsigned char c) { return static_cast<char>(std::tolower(c)); });
  return ext == ".mat" || !mapping.mat_var.empty();
}

MatReadOptions MatLogOptions(const std::string& path, const LogMapping& mapping,
                             const LogMappingNames& names) {
  CheckCommon(mapping, names);
  if (mapping.skip != 0) FailSetting(names.skip, "not used with MAT files");
  if (mapping.no_header) FailSetting(names.no_header, "not used with MAT files");
  if (mapping.delimiter != "auto") FailSetting(names.delimiter, "not used with MAT files");
  if (!mapping.map.empty() && !mapping.mat_var.empty()) {
    FailSetting(names.map, fmt::format("give {} (matrix columns, variable names) or {}, not both",
                                       names.map, names.mat_var));
  }
  MatReadOptions options;
  options.dt = mapping.dt;
  options.max_bytes = mapping.max_bytes;
  options.max_bytes_name = names.max_bytes;
  options.matrix = mapping.mat_matrix;
  if (!mapping.mat_var.empty()) {
    for (const Mapping& m : ParseMappings(names.mat_var, mapping.mat_var, "VAR")) {
      options.variables.push_back({m.channel, m.source, m.scale, m.offset, m.unit, 0});
    }
  } else if (!mapping.map.empty()) {
    // The text logs' mapping: a number is a column of the matrix variable (mat_matrix, or the
    // file's only matrix), a name a vector variable.
    for (const Mapping& m : ParseMappings(names.map, mapping.map, "COL")) {
      int column = 0;
      std::string variable = m.source;
      if (AllDigits(m.source)) {
        column = ColumnNumber(names.map, m, "column");
        variable = mapping.mat_matrix;
      }
      options.variables.push_back({m.channel, variable, m.scale, m.offset, m.unit, column});
    }
  } else {
    FailSetting(names.mat_var,
                fmt::format("'{}' is a MAT file: name its variables, e.g. {} "
                            "t=time,u=valve,y=pos,p1=pA,p2=pB, or map the columns of its matrix, "
                            "e.g. {} t=1:0.001:0:s,y=3:10:0:mm",
                            path, names.mat_var, names.map));
  }
  try {
    Validate(options);
  } catch (const FieldError& e) {
    // Only "variables: missing required channel ..." remains possible here.
    FailSetting(mapping.mat_var.empty() ? names.map : names.mat_var, e.detail());
  }
  return options;
}

LogReadOptions TextLogOptions(const LogMapping& mapping, const LogMappingNames& names) {
  CheckCommon(mapping, names);
  if (!mapping.mat_matrix.empty()) FailSetting(names.mat_matrix, "used with MAT files only");
  LogReadOptions options;
  options.skip_lines = mapping.skip;
  options.header_row = !mapping.no_header;
  options.delimiter = ParseDelimiter(names.delimiter, mapping.delimiter);
  options.dt = mapping.dt;
  options.max_bytes = mapping.max_bytes;
  options.max_bytes_name = names.max_bytes;
  for (const Mapping& m : ParseMappings(names.map, mapping.map, "COL")) {
    ColumnMapping c;
    c.channel = m.channel;
    if (AllDigits(m.source)) {
      c.column = ColumnNumber(names.map, m, "field");
    } else {
      if (mapping.no_header) {
        FailSetting(names.map, fmt::format("{}={}", m.channel, m.source),
                    fmt::format("a header name needs a header row (drop {}, or give a field "
                                "number)",
                                names.no_header));
      }
      c.name = m.source;
    }
    c.scale = m.scale;
    c.offset = m.offset;
    c.unit = m.unit;
    options.columns.push_back(c);
  }
  if (mapping.no_header && options.columns.empty()) {
    FailSetting(names.no_header,
                fmt::format("a log without a header row needs {} for y, t (or {}) and p1, p2 or "
                            "F (u for the shooting method)",
                            names.map, names.dt));
  }
  try {
    Validate(options);  // the reader's own checks, a field the settings set named by its name
  } catch (const FieldError& e) {
    if (e.path() == "LogReadOptions.skip_lines") FailSetting(names.skip, e.detail());
    throw;
  }
  return options;
}

Log ReadMappedLog(const std::string& path, const LogMapping& mapping,
                  const LogMappingNames& names) {
  if (IsMatLog(path, mapping)) return ReadMatLog(path, MatLogOptions(path, mapping, names));
  return ReadTextLog(path, TextLogOptions(mapping, names));
}

}  // namespace bumpless::io
