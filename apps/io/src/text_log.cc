// CSV / delimited text and raw DAQ exports into identification's Log (log_reader.h).
#include "bumpless/io/log_reader.h"

#include <algorithm>
#include <array>
#include <charconv>
#include <cmath>
#include <deque>
#include <filesystem>
#include <system_error>
#include <optional>
#include <stdexcept>
#include <utility>

#include <fmt/format.h>

#include "bumpless/core/bounded_read.h"
#include "bumpless/core/validation.h"

namespace bumpless::io {
namespace {

using identification::Channel;
using identification::ChannelFromName;
using identification::ChannelName;
using identification::ChannelUnit;
using identification::ChannelUnitDef;
using identification::kNumChannels;
using identification::PutOnUniformGrid;
using identification::ValidateLog;

std::string AcceptedUnits(Channel c) {
  return DescribeUnitsOf(ChannelUnit(c));
}

std::string_view Trim(std::string_view s) {
  const auto first = s.find_first_not_of(" \t\r\n");
  if (first == std::string_view::npos) return {};
  const auto last = s.find_last_not_of(" \t\r\n");
  return s.substr(first, last - first + 1);
}

/// The longest line a text log may have [bytes]: any real record is far shorter; a binary file
/// or an endless source (/dev/zero) stops here.
constexpr std::size_t kMaxLogLineBytes = 1024 * 1024;

/// The lines of a text, one at a time (1-based numbers; "\r\n" and "\n" both end a line). A
/// text ending with a line break has no empty line after it.
class LineReader {
 public:
  explicit LineReader(std::string_view text) : text_(text) { Find(); }
  bool AtEnd() const { return pos_ >= text_.size(); }
  /// The current line, without its line break.
  std::string_view line() const { return line_; }
  int number() const { return number_; }
  /// Whether the current line ends with a line break.
  bool terminated() const { return end_ < text_.size(); }
  void Advance() {
    pos_ = end_ + 1;
    ++number_;
    Find();
  }

 private:
  void Find() {
    if (AtEnd()) {
      line_ = {};
      end_ = text_.size();
      return;
    }
    end_ = text_.find('\n', pos_);
    if (end_ == std::string_view::npos) end_ = text_.size();
    line_ = text_.substr(pos_, end_ - pos_);
    if (!line_.empty() && line_.back() == '\r') line_.remove_suffix(1);
  }

  std::string_view text_;
  std::size_t pos_ = 0;
  std::size_t end_ = 0;
  std::string_view line_;
  int number_ = 1;
};

/// The separator chosen by Delimiter::kAuto on `line`: the most frequent of tab, semicolon and
/// comma outside double quotes (ties in that order), else blanks.
Delimiter DetectDelimiter(std::string_view line) {
  int tabs = 0, semicolons = 0, commas = 0;
  bool quoted = false;
  for (char c : line) {
    if (c == '"') quoted = !quoted;
    if (quoted) continue;
    tabs += c == '\t';
    semicolons += c == ';';
    commas += c == ',';
  }
  if (tabs > 0 && tabs >= semicolons && tabs >= commas) return Delimiter::kTab;
  if (semicolons > 0 && semicolons >= commas) return Delimiter::kSemicolon;
  if (commas > 0) return Delimiter::kComma;
  return Delimiter::kWhitespace;
}

/// The fields of a line, trimmed, with double quotes removed from quoted fields ("" inside is
/// a quote; the separator inside quotes does not split). A field with "" is unescaped into
/// `scratch`, which the returned views may point into.
void Split(std::string_view line, Delimiter d, std::deque<std::string>& scratch,
           std::vector<std::string_view>* fields) {
  std::vector<std::string_view>& out = *fields;
  out.clear();
  const bool blanks = d == Delimiter::kWhitespace;
  const char sep = d == Delimiter::kSemicolon ? ';' : d == Delimiter::kTab ? '\t' : ',';
  auto is_blank = [](char c) { return c == ' ' || c == '\t' || c == '\r'; };
  std::size_t i = 0;
  while (true) {
    while (i < line.size() && is_blank(line[i]) && !(line[i] == sep && !blanks)) ++i;
    if (blanks && i >= line.size()) break;
    std::string_view field;
    if (i < line.size() && line[i] == '"') {  // a quoted field
      std::size_t j = i + 1;
      bool escaped = false;
      while (j < line.size()) {
        if (line[j] == '"') {
          if (j + 1 < line.size() && line[j + 1] == '"') {
            escaped = true;
            j += 2;
            continue;
          }
          break;
        }
        ++j;
      }
      field = line.substr(i + 1, std::min(j, line.size()) - i - 1);
      if (escaped) {
        std::string unescaped;
        for (std::size_t k = 0; k < field.size(); ++k) {
          unescaped += field[k];
          if (field[k] == '"') ++k;  // the second quote of ""
        }
        scratch.push_back(std::move(unescaped));
        field = scratch.back();
      }
      i = std::min(j + 1, line.size());
      // Up to the separator (anything after the closing quote is ignored but blanks).
      while (i < line.size() && !(blanks ? is_blank(line[i]) : line[i] == sep)) ++i;
    } else {
      std::size_t j = i;
      while (j < line.size() && !(blanks ? is_blank(line[j]) : line[j] == sep)) ++j;
      field = Trim(line.substr(i, j - i));
      i = j;
    }
    out.push_back(field);
    if (i >= line.size()) break;
    if (!blanks) ++i;  // past the separator
  }
}

std::vector<std::string_view> Split(std::string_view line, Delimiter d,
                                    std::deque<std::string>& scratch) {
  std::vector<std::string_view> out;
  Split(line, d, scratch, &out);
  return out;
}

// Parses a number; nullopt if the text is not one (NaN and inf parse and are caught later).
std::optional<double> ParseNumber(std::string_view s) {
  if (!s.empty() && s.front() == '+') s.remove_prefix(1);
  double value = 0.0;
  const auto [ptr, ec] = std::from_chars(s.data(), s.data() + s.size(), value);
  if (ec != std::errc() || ptr != s.data() + s.size() || s.empty()) return std::nullopt;
  return value;
}

struct ResolvedColumn {
  Channel channel;
  int field = 0;                  // 0-based field index
  const UnitDef* unit = nullptr;  // the unit of the (scaled) values, converted to SI
  double scale = 1.0;
  double offset = 0.0;
};

int Index(Channel c) {
  return static_cast<int>(c);
}

// Throws unless y (and t, unless `need_t` is false) are present and p1, p2 come together.
// `where` names the header line (or the mapping) and `present` the channels found.
void CheckRequired(const std::array<bool, kNumChannels>& present, bool need_t,
                   const std::string& where, const std::string& columns) {
  for (Channel c : {Channel::kT, Channel::kY}) {
    if (c == Channel::kT && !need_t) continue;
    if (!present[Index(c)]) {
      throw LogError(fmt::format("{}: missing required column '{}' (columns: {}){}", where,
                                 ChannelName(c), columns,
                                 c == Channel::kT ? "; a log without time stamps needs a "
                                                    "sampling interval (dt)"
                                                  : ""));
    }
  }
  if (present[Index(Channel::kP1)] != present[Index(Channel::kP2)]) {
    const Channel missing = present[Index(Channel::kP1)] ? Channel::kP2 : Channel::kP1;
    throw LogError(
        fmt::format("{}: missing required column '{}' (p1 and p2 go together; "
                    "columns: {})",
                    where, ChannelName(missing), columns));
  }
}

}  // namespace

void Validate(const LogReadOptions& o, std::string_view prefix) {
  const auto field = [&](std::string_view name) { return fmt::format("{}.{}", prefix, name); };
  const auto column = [&](std::size_t i, std::string_view name) {
    return fmt::format("{}.columns[{}]{}", prefix, i, name);
  };
  if (o.skip_lines < 0) {
    throw FieldError(field("skip_lines"), "must be >= 0", std::to_string(o.skip_lines));
  }
  if (!(o.sampling_tolerance > 0.0) || !std::isfinite(o.sampling_tolerance)) {
    throw FieldError(field("sampling_tolerance"), "must be a finite number > 0",
                     fmt::format("{}", o.sampling_tolerance));
  }
  if (o.min_samples < 2) {
    throw FieldError(field("min_samples"), "must be >= 2", fmt::format("{}", o.min_samples));
  }
  if (!(o.dt >= 0.0) || !std::isfinite(o.dt)) {
    throw FieldError(field("dt"), "must be a finite number >= 0 s", fmt::format("{}", o.dt));
  }
  for (std::size_t i = 0; i < o.columns.size(); ++i) {
    const ColumnMapping& m = o.columns[i];
    const auto c = ChannelFromName(m.channel);
    if (!c) throw FieldError(column(i, ".channel"), fmt::format("unknown channel '{}'", m.channel));
    if (m.column < 0) throw FieldError(column(i, ".column"), "must be >= 0");
    if (m.column == 0 && m.name.empty()) {
      throw FieldError(column(i, ""), "give a column number or a header name");
    }
    if (m.column == 0 && !o.header_row) {
      throw FieldError(column(i, ".name"), "mapping by name needs header_row = true");
    }
    if (!std::isfinite(m.scale) || m.scale == 0.0 || !std::isfinite(m.offset)) {
      throw FieldError(column(i, ".scale/offset"), "must be finite, scale != 0");
    }
    if (!ChannelUnitDef(*c, m.unit)) {
      throw FieldError(column(i, ".unit"), fmt::format("unknown unit '{}' for {} (accepted: {})",
                                                       m.unit, m.channel, AcceptedUnits(*c)));
    }
    for (std::size_t j = 0; j < i; ++j) {
      if (o.columns[j].channel == m.channel) {
        throw FieldError(column(i, ".channel"), fmt::format("'{}' is mapped twice", m.channel));
      }
    }
  }
  if (!o.header_row && o.columns.empty()) {
    throw FieldError(field("columns"), "a file without a header row needs a column mapping");
  }
  if (o.max_bytes == 0) throw FieldError(field("max_bytes"), "must be > 0");
}

namespace {

/// The parser of a text log, fed one line at a time (so that a file is parsed as it is read and
/// never held whole): Line() for each line in order, then Finish().
class TextLogParser {
 public:
  TextLogParser(std::string_view source, const LogReadOptions& options)
      : o_(options), src_(source) {
    log_.source = src_;
  }

  /// Samples expected (an upper bound, e.g. the lines of the file): the channels' storage is
  /// reserved once, so that no vector doubles past the log's size.
  void Reserve(std::size_t samples) { reserve_ = samples; }

  /// One line without its line break ("\r\n" or "\n"), its 1-based number, whether a line
  /// break ended it.
  void Line(std::string_view l, int number, bool terminated) {
    next_line_ = number + 1;
    if (number == 1) {
      // The encoding: UTF-8 (or ASCII), its byte order mark skipped.
      if (l.starts_with("\xEF\xBB\xBF")) {
        l.remove_prefix(3);
      } else if (l.starts_with("\xFF\xFE") || l.starts_with("\xFE\xFF")) {
        throw LogError(
            fmt::format("{}:1: the file is UTF-16 text; save it as UTF-8 (or ASCII)", src_));
      } else if (l.starts_with("MATLAB 5.0 MAT-file") || l.starts_with("MATLAB 7.3 MAT-file")) {
        throw LogError(fmt::format(
            "{}:1: a MATLAB MAT file, not a text log: read it as a MAT file (ReadMatLog, with "
            "its variables or its matrix's columns mapped to the channels)",
            src_));
      }
    }
    // A binary file (a MAT v4 file, a DAQ's raw format, a spreadsheet) has NUL bytes, which no
    // text log holds: say so rather than report its bytes as a header or a number.
    if (l.find('\0') != std::string_view::npos) {
      throw LogError(fmt::format(
          "{}:{}: a NUL byte (offset {} in the line): a binary file, not a text log (UTF-8 or "
          "ASCII text, one sample per line); a MAT file is read as a MAT file (ReadMatLog)",
          src_, number, l.find('\0')));
    }
    if (skipped_ < o_.skip_lines) {
      ++skipped_;
      return;
    }
    if (!resolved_) {
      if (Trim(l).empty()) return;
      // Delimiter: decided on the header row or on the first data line.
      delim_ = o_.delimiter == Delimiter::kAuto ? DetectDelimiter(l) : o_.delimiter;
      if (o_.header_row) {
        header_line_ = number;
        header_text_ = std::string(l);
        Resolve();
        return;
      }
      Resolve();
    }
    Data(l, number, terminated);
  }

  Log Finish() {
    if (!resolved_) {
      if (o_.header_row) {
        throw LogError(fmt::format("{}:{}: missing header row", src_, next_line_));
      }
      delim_ = o_.delimiter == Delimiter::kAuto ? DetectDelimiter({}) : o_.delimiter;
      Resolve();
    }
    if (o_.dt > 0.0) PutOnUniformGrid(log_, o_.dt, o_.sampling_tolerance);
    ValidateLog(log_, o_.sampling_tolerance, o_.min_samples);
    return std::move(log_);
  }

 private:
  void Resolve() {
    resolved_ = true;
    std::vector<std::string_view> header;
    std::array<bool, kNumChannels> present{};
    std::string column_list;
    std::deque<std::string> header_scratch;
    if (o_.header_row) {
      header = Split(header_text_, delim_, header_scratch);
      for (std::size_t i = 0; i < header.size(); ++i) {
        if (i > 0) column_list += ", ";
        column_list += Trim(header[i]);
      }
    }
    if (o_.columns.empty()) {
      for (std::size_t i = 0; i < header.size(); ++i) {
        const std::string_view h = Trim(header[i]);
        const auto open = h.find('[');
        const std::string_view name = Trim(h.substr(0, open));
        const auto c = ChannelFromName(name);
        if (!c) continue;  // columns of no channel are ignored
        if (present[Index(*c)]) {
          throw LogError(fmt::format("{}:{}: column {} '{}': channel '{}' appears twice", src_,
                                     header_line_, i + 1, h, name));
        }
        const auto close = h.find(']');
        if (open == std::string_view::npos || close == std::string_view::npos || close < open) {
          throw LogError(
              fmt::format("{}:{}: column {} '{}': no unit; expected '{} [unit]' "
                          "with a unit among: {}",
                          src_, header_line_, i + 1, h, name, AcceptedUnits(*c)));
        }
        const std::string_view unit = Trim(h.substr(open + 1, close - open - 1));
        const UnitDef* unit_def = unit.empty() ? nullptr : ChannelUnitDef(*c, unit);
        if (unit_def == nullptr) {
          throw LogError(
              fmt::format("{}:{}: column {} '{}': unknown unit '{}' for {} "
                          "(accepted: {})",
                          src_, header_line_, i + 1, h, unit, name, AcceptedUnits(*c)));
        }
        present[Index(*c)] = true;
        resolved_columns_.push_back({*c, static_cast<int>(i), unit_def, 1.0, 0.0});
        log_.column_label[static_cast<std::size_t>(Index(*c))] =
            fmt::format("column {} ({})", i + 1, name);
      }
      CheckRequired(present, !(o_.dt > 0.0), fmt::format("{}:{}", src_, header_line_), column_list);
    } else {
      for (const ColumnMapping& m : o_.columns) {
        const Channel c = *ChannelFromName(m.channel);
        int field = m.column - 1;
        if (m.column == 0) {
          for (std::size_t i = 0; i < header.size(); ++i) {
            const std::string_view h = Trim(header[i]);
            if (Trim(h.substr(0, h.find('['))) == m.name || h == m.name) {
              field = static_cast<int>(i);
              break;
            }
          }
          if (field < 0) {
            throw LogError(
                fmt::format("{}:{}: column mapping for '{}': no column named '{}' "
                            "(columns: {})",
                            src_, header_line_, m.channel, m.name, column_list));
          }
        }
        present[Index(c)] = true;
        resolved_columns_.push_back({c, field, ChannelUnitDef(c, m.unit), m.scale, m.offset});
        log_.column_label[static_cast<std::size_t>(Index(c))] =
            fmt::format("column {} ({})", field + 1, m.channel);
      }
      std::string mapped;
      for (const ColumnMapping& m : o_.columns) {
        if (!mapped.empty()) mapped += ", ";
        mapped += m.channel;
      }
      CheckRequired(present, !(o_.dt > 0.0),
                    o_.header_row ? fmt::format("{}:{}: column mapping", src_, header_line_)
                                  : fmt::format("{}: column mapping", src_),
                    mapped);
    }
    for (const ResolvedColumn& r : resolved_columns_) {
      needed_fields_ = std::max(needed_fields_, r.field + 1);
    }
    if (reserve_ > 0) {
      for (const ResolvedColumn& r : resolved_columns_) log_.data(r.channel).reserve(reserve_);
      log_.line.reserve(reserve_);
    }
  }

  void Data(std::string_view l, int line_no, bool terminated) {
    const std::string_view trimmed = Trim(l);
    if (trimmed.empty() || trimmed.front() == '#') return;
    if (!terminated) {
      throw LogError(
          fmt::format("{}:{}: the last line has no line break: the file looks cut "
                      "while it was written (perhaps inside a number); complete the "
                      "line or delete it",
                      src_, line_no));
    }
    scratch_.clear();
    Split(l, delim_, scratch_, &fields_);
    if (static_cast<int>(fields_.size()) < needed_fields_) {
      // Name the first column that the row lacks.
      const ResolvedColumn* lacking = nullptr;
      for (const ResolvedColumn& r : resolved_columns_) {
        if (r.field >= static_cast<int>(fields_.size()) &&
            (lacking == nullptr || r.field < lacking->field)) {
          lacking = &r;
        }
      }
      throw LogError(fmt::format("{}:{}: column {} ({}): missing value (the row has {} fields)",
                                 src_, line_no, lacking->field + 1, ChannelName(lacking->channel),
                                 fields_.size()));
    }
    for (const ResolvedColumn& r : resolved_columns_) {
      const std::string_view f = Trim(fields_[static_cast<std::size_t>(r.field)]);
      const auto value = ParseNumber(f);
      if (!value) {
        std::string pointed(f);
        std::replace(pointed.begin(), pointed.end(), ',', '.');
        const bool decimal_comma = delim_ != Delimiter::kComma &&
                                   f.find(',') != std::string_view::npos &&
                                   ParseNumber(pointed).has_value();
        throw LogError(fmt::format("{}:{}: column {} ({}): cannot parse '{}' as a number{}", src_,
                                   line_no, r.field + 1, ChannelName(r.channel), f,
                                   decimal_comma ? " (a decimal comma? write numbers with a "
                                                   "decimal point)"
                                                 : ""));
      }
      if (!std::isfinite(*value)) {
        throw LogError(fmt::format("{}:{}: column {} ({}): non-finite value '{}'", src_, line_no,
                                   r.field + 1, ChannelName(r.channel), f));
      }
      log_.data(r.channel).push_back(r.unit->ToSi(r.scale * *value + r.offset));
    }
    log_.line.push_back(line_no);
  }

  const LogReadOptions& o_;
  std::string src_;
  Log log_;
  std::size_t reserve_ = 0;
  int skipped_ = 0;
  int next_line_ = 1;
  bool resolved_ = false;
  Delimiter delim_ = Delimiter::kWhitespace;
  int header_line_ = 0;
  std::string header_text_;
  std::vector<ResolvedColumn> resolved_columns_;
  int needed_fields_ = 0;
  std::deque<std::string> scratch_;  // unescaped quoted fields
  std::vector<std::string_view> fields_;
};

}  // namespace

Log ReadTextLog(const std::string& path, const LogReadOptions& options) {
  Validate(options);
  TextLogParser parser(path, options);
  const ReadLimits limits{options.max_bytes, kMaxLogLineBytes,
                          "raise it with " + options.max_bytes_name};
  // First pass (a regular file only: a FIFO cannot be read twice): count the lines, so that the
  // channels are reserved once.
  std::size_t size = 0;
  std::size_t lines = 0;
  std::error_code ec;
  try {
    if (std::filesystem::is_regular_file(path, ec)) {
      ReadBoundedFileChunks(
          path, limits,
          [&](std::string_view piece) {
            lines += static_cast<std::size_t>(std::count(piece.begin(), piece.end(), '\n'));
          },
          &size);
    }
  } catch (const FileReadError& e) {
    throw LogError(fmt::format("{}: {}", path, e.what()));
  }
  if (size > 0) parser.Reserve(lines + 1);
  // Second pass: the lines as they come; a line cut by a chunk's end is completed in `pending`.
  std::string pending;
  int number = 0;
  try {
    ReadBoundedFileChunks(path, limits, [&](std::string_view piece) {
      while (!piece.empty()) {
        const std::size_t nl = piece.find('\n');
        if (nl == std::string_view::npos) {
          pending.append(piece);
          return;
        }
        std::string_view line = piece.substr(0, nl);
        if (!pending.empty()) {
          pending.append(line);
          line = pending;
        }
        if (!line.empty() && line.back() == '\r') line.remove_suffix(1);
        parser.Line(line, ++number, true);
        pending.clear();
        piece.remove_prefix(nl + 1);
      }
    });
  } catch (const FileReadError& e) {
    throw LogError(fmt::format("{}: {}", path, e.what()));
  }
  if (!pending.empty()) {
    std::string_view line = pending;
    if (line.back() == '\r') line.remove_suffix(1);
    parser.Line(line, ++number, false);
  }
  return parser.Finish();
}

Log ParseTextLog(std::string_view text, std::string_view source, const LogReadOptions& options) {
  Validate(options);
  TextLogParser parser(source, options);
  for (LineReader lines(text); !lines.AtEnd(); lines.Advance()) {
    parser.Line(lines.line(), lines.number(), lines.terminated());
  }
  return parser.Finish();
}

}  // namespace bumpless::io
