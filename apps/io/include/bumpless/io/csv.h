// CSV text of a time series (bumpless_io; apps/ writes it to files, atomic_file.h).
//
// Format: one header row with the column headers exactly as the series names them
// ("t [s],y [m],..."), then one row per sample; fields separated by ',', rows ended by '\n'.
// Numbers are written in the shortest form that reads back to the same double (fmt's "{}"),
// e.g. 0.1, 1e-05, 2100000; non-finite values as nan, inf, -inf. A header that contains ',',
// '"' or a line break is quoted as RFC 4180 says (none of core's headers does).
#pragma once

#include <span>
#include <string>
#include <vector>

#include "bumpless/core/time_series.h"

namespace bumpless::io {

/// The CSV text of columns given as headers and equally long value vectors.
/// @throws std::invalid_argument if the counts or lengths disagree.
std::string FormatCsv(std::span<const std::string> headers,
                      std::span<const std::vector<double>> columns);

/// The CSV text of a time series.
std::string FormatCsv(const TimeSeries& series);

}  // namespace bumpless::io
