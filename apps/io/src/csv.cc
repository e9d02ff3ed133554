#include "bumpless/io/csv.h"

#include <algorithm>
#include <stdexcept>
#include <type_traits>
#include <utility>

#include <fmt/compile.h>
#include <fmt/format.h>

namespace bumpless::io {
namespace {

void AppendField(fmt::memory_buffer& out, std::string_view text) {
  if (text.find_first_of(",\"\r\n") == std::string_view::npos) {
    out.append(text);
    return;
  }
  out.push_back('"');
  for (char c : text) {
    if (c == '"') out.push_back('"');
    out.push_back(c);
  }
  out.push_back('"');
}

void AppendHeaderRow(fmt::memory_buffer& out, std::span<const std::string> headers) {
  for (std::size_t c = 0; c < headers.size(); ++c) {
    if (c > 0) out.push_back(',');
    AppendField(out, headers[c]);
  }
  out.push_back('\n');
}

/// Room for the longest "{}" text of a double: "-1.2345678901234567e-308" (24 characters; the
/// fixed form is used for decimal exponents -4 to 15 only, at most "-0.00012345678901234567").
constexpr std::size_t kMaxDoubleText = 25;

/// One data row; `value(c)` returns the row's c-th value. The format string is compiled
/// (FMT_COMPILE): the same shortest round-trip text as "{}" at run time, without parsing it for
/// every value (issue 15: a default `simulate` formats 211,549 values). Each value goes through
/// a plain pointer into room reserved at the buffer's end rather than through the buffer's
/// appender: the same text, without a capacity check per character (0.9x the time).
template <typename ValueFn>
void AppendRow(fmt::memory_buffer& out, std::size_t count, ValueFn&& value) {
  for (std::size_t c = 0; c < count; ++c) {
    // kMaxDoubleText bounds the text of a double only: any other type must not reach here.
    static_assert(std::is_same_v<std::decay_t<decltype(value(c))>, double>);
    const std::size_t at = out.size();
    out.resize(at + 1 + kMaxDoubleText);
    char* text = out.data() + at;
    if (c > 0) *text++ = ',';
    const char* const end = fmt::format_to(text, FMT_COMPILE("{}"), value(c));
    out.resize(static_cast<std::size_t>(end - out.data()));
  }
  out.push_back('\n');
}

/// `column(c)` returns the c-th column as a const std::vector<double>&.
template <typename ColumnFn>
std::string FormatColumns(std::span<const std::string> headers, std::size_t count,
                          ColumnFn&& column) {
  if (headers.size() != count) {
    throw std::invalid_argument(
        fmt::format("FormatCsv: {} headers for {} columns", headers.size(), count));
  }
  const std::size_t rows = count == 0 ? 0 : column(0).size();
  for (std::size_t c = 0; c < count; ++c) {
    if (column(c).size() != rows) {
      throw std::invalid_argument(fmt::format("FormatCsv: column {} ({}) has {} rows, not {}", c,
                                              headers[c], column(c).size(), rows));
    }
  }
  fmt::memory_buffer out;
  AppendHeaderRow(out, headers);
  for (std::size_t r = 0; r < rows; ++r) {
    AppendRow(out, count, [&](std::size_t c) { return column(c)[r]; });
  }
  return fmt::to_string(out);
}

}  // namespace

std::string FormatCsv(std::span<const std::string> headers,
                      std::span<const std::vector<double>> columns) {
  return FormatColumns(headers, columns.size(),
                       [&](std::size_t c) -> const std::vector<double>& { return columns[c]; });
}

std::string FormatCsv(const TimeSeries& series) {
  return FormatColumns(
      series.headers(), series.columns(),
      [&](std::size_t c) -> const std::vector<double>& { return series.column(c); });
}

CsvSink::CsvSink(std::function<void(std::string_view)> write, std::size_t chunk_bytes)
    : write_(std::move(write)), chunk_bytes_(std::max<std::size_t>(chunk_bytes, 1)) {
  if (!write_) throw std::invalid_argument("CsvSink: write must be callable");
}

void CsvSink::Headers(std::span<const std::string> headers) {
  columns_ = headers.size();
  AppendHeaderRow(buffer_, headers);
  FlushIfFull();
}

void CsvSink::Append(std::span<const double> row) {
  if (row.size() != columns_) {
    throw std::invalid_argument(
        fmt::format("CsvSink: a row of {} values for {} columns", row.size(), columns_));
  }
  AppendRow(buffer_, row.size(), [&](std::size_t c) { return row[c]; });
  ++rows_;
  FlushIfFull();
}

void CsvSink::Flush() {
  if (buffer_.size() == 0) return;
  write_(std::string_view(buffer_.data(), buffer_.size()));
  buffer_.clear();
}

void CsvSink::FlushIfFull() {
  if (buffer_.size() >= chunk_bytes_) Flush();
}

}  // namespace bumpless::io
