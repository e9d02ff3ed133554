#include "bumpless/io/csv.h"

#include <iterator>
#include <stdexcept>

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
  for (std::size_t c = 0; c < headers.size(); ++c) {
    if (c > 0) out.push_back(',');
    AppendField(out, headers[c]);
  }
  out.push_back('\n');
  for (std::size_t r = 0; r < rows; ++r) {
    for (std::size_t c = 0; c < count; ++c) {
      if (c > 0) out.push_back(',');
      fmt::format_to(std::back_inserter(out), "{}", column(c)[r]);
    }
    out.push_back('\n');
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

}  // namespace bumpless::io
