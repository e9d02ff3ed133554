// CSV text of a time series (bumpless_io; apps/ writes it to files, atomic_file.h).
//
// Format: one header row with the column headers exactly as the series names them
// ("t [s],y [m],..."), then one row per sample; fields separated by ',', rows ended by '\n'.
// Numbers are written in the shortest form that reads back to the same double (fmt's "{}"),
// e.g. 0.1, 1e-05, 2100000; non-finite values as nan, inf, -inf. A header that contains ',',
// '"' or a line break is quoted as RFC 4180 says (none of core's headers does).
#pragma once

#include <cstddef>
#include <functional>
#include <span>
#include <string>
#include <string_view>
#include <vector>

#include <fmt/format.h>

#include "bumpless/core/simulator.h"
#include "bumpless/core/time_series.h"

namespace bumpless::io {

/// The CSV text of columns given as headers and equally long value vectors.
/// @throws std::invalid_argument if the counts or lengths disagree.
std::string FormatCsv(std::span<const std::string> headers,
                      std::span<const std::vector<double>> columns);

/// The CSV text of a time series.
std::string FormatCsv(const TimeSeries& series);

/// The CSV text of a run written while it runs (Simulate with a SampleSink): each row is
/// formatted as it is logged and handed to `write` in chunks of about `chunk_bytes`, so a run
/// of any length takes constant memory. The text is, byte for byte, FormatCsv of the series
/// the run would have held. Call Flush after the run for the last chunk. Exceptions of `write`
/// (a full disk) propagate out of Append and Flush.
class CsvSink final : public SampleSink {
 public:
  explicit CsvSink(std::function<void(std::string_view)> write,
                   std::size_t chunk_bytes = std::size_t{1} << 16);
  void Headers(std::span<const std::string> headers) override;
  void Append(std::span<const double> row) override;
  /// Hands what is buffered to `write`.
  void Flush();
  std::size_t rows() const { return rows_; }

 private:
  void FlushIfFull();

  std::function<void(std::string_view)> write_;
  std::size_t chunk_bytes_;
  std::size_t columns_ = 0;
  std::size_t rows_ = 0;
  fmt::memory_buffer buffer_;
};

}  // namespace bumpless::io
