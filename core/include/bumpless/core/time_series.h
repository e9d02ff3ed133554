// A time series with named, unit-carrying columns ("y [m]"), stored column-wise. A copy keeps the
// room its original has (Reserve), so that appending to a copy (a simulation resumed from a
// checkpoint) does not reallocate every column.
#pragma once

#include <cstddef>
#include <span>
#include <string>
#include <string_view>
#include <vector>

namespace bumpless {

class TimeSeries {
 public:
  TimeSeries() = default;
  /// `headers` are "name [unit]" strings, e.g. "t [s]"; names must be unique.
  explicit TimeSeries(std::vector<std::string> headers);
  /// Copies keep the capacity of every column of `other` (std::vector's copy would drop it).
  TimeSeries(const TimeSeries& other);
  TimeSeries& operator=(const TimeSeries& other);
  TimeSeries(TimeSeries&&) noexcept = default;
  TimeSeries& operator=(TimeSeries&&) noexcept = default;
  ~TimeSeries() = default;

  /// Reserves room for `rows` rows so that Append does not allocate.
  void Reserve(std::size_t rows);
  /// Appends one row; `row.size()` must equal columns().
  void Append(std::span<const double> row);

  std::size_t rows() const { return columns_.empty() ? 0 : columns_.front().size(); }
  std::size_t columns() const { return headers_.size(); }
  const std::vector<std::string>& headers() const { return headers_; }
  /// Column by index.
  const std::vector<double>& column(std::size_t i) const { return columns_.at(i); }
  /// Column by name (the part before " ["), e.g. "F". Throws std::out_of_range if absent.
  const std::vector<double>& column(std::string_view name) const;
  /// Index of a column by name, or -1.
  int IndexOf(std::string_view name) const;

  /// The name ("F") and the unit ("N") of a header "F [N]".
  static std::string_view NameOf(std::string_view header);
  static std::string_view UnitOf(std::string_view header);

 private:
  std::vector<std::string> headers_;
  std::vector<std::vector<double>> columns_;
};

}  // namespace bumpless
