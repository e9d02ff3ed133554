#include "bumpless/core/time_series.h"

#include <stdexcept>
#include <string>

namespace bumpless {

TimeSeries::TimeSeries(std::vector<std::string> headers) : headers_(std::move(headers)) {
  for (std::size_t i = 0; i < headers_.size(); ++i) {
    for (std::size_t j = 0; j < i; ++j) {
      if (NameOf(headers_[i]) == NameOf(headers_[j])) {
        throw std::invalid_argument("TimeSeries: duplicate column name '" +
                                    std::string(NameOf(headers_[i])) + "'");
      }
    }
  }
  columns_.resize(headers_.size());
}

TimeSeries::TimeSeries(const TimeSeries& other) : headers_(other.headers_) {
  columns_.resize(other.columns_.size());
  for (std::size_t i = 0; i < columns_.size(); ++i) {
    columns_[i].reserve(other.columns_[i].capacity());
    columns_[i].assign(other.columns_[i].begin(), other.columns_[i].end());
  }
}

TimeSeries& TimeSeries::operator=(const TimeSeries& other) {
  if (this != &other) *this = TimeSeries(other);  // copy, then move: unchanged if it throws
  return *this;
}

void TimeSeries::Reserve(std::size_t rows) {
  for (auto& c : columns_) c.reserve(rows);
}

void TimeSeries::Append(std::span<const double> row) {
  if (row.size() != columns_.size()) {
    throw std::invalid_argument("TimeSeries::Append: row has " + std::to_string(row.size()) +
                                " values, expected " + std::to_string(columns_.size()));
  }
  for (std::size_t i = 0; i < row.size(); ++i) columns_[i].push_back(row[i]);
}

int TimeSeries::IndexOf(std::string_view name) const {
  for (std::size_t i = 0; i < headers_.size(); ++i) {
    if (NameOf(headers_[i]) == name) return static_cast<int>(i);
  }
  return -1;
}

const std::vector<double>& TimeSeries::column(std::string_view name) const {
  const int i = IndexOf(name);
  if (i < 0) throw std::out_of_range("TimeSeries: no column '" + std::string(name) + "'");
  return columns_[static_cast<std::size_t>(i)];
}

std::string_view TimeSeries::NameOf(std::string_view header) {
  const auto bracket = header.find(" [");
  return bracket == std::string_view::npos ? header : header.substr(0, bracket);
}

std::string_view TimeSeries::UnitOf(std::string_view header) {
  const auto open = header.find(" [");
  const auto close = header.rfind(']');
  if (open == std::string_view::npos || close == std::string_view::npos || close < open) {
    return {};
  }
  return header.substr(open + 2, close - open - 2);
}

}  // namespace bumpless
