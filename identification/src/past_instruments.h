// Private: the equation-error estimate with past-sample instruments (estimation.h,
// "Past-sample instruments"; equation_error.cc calls it).
#pragma once

#include <chrono>
#include <cstddef>
#include <vector>

#include "bumpless/identification/differentiator.h"
#include "bumpless/identification/estimation.h"

namespace bumpless::identification::internal {

/// The rows of an equation-error estimate in one continuous record (log.h, "Discontinuities"):
/// [first, last), every filter stencil of a row (and its instruments') inside the record.
struct RowRange {
  std::size_t first = 0, last = 0;
  int record = 0;  // index into the log's records
};

/// The rows of all the ranges.
std::size_t CountRows(const std::vector<RowRange>& ranges);

/// The rows of each record, for the whiteness test (FitOf): consecutive ranges of one record
/// that meet are one run of rows.
std::vector<std::size_t> RecordLengths(const std::vector<RowRange>& ranges);

/// The force channel's fit of an equation-error estimate over `ranges` (equation_error.cc): the
/// model side M a + L(y, v) of `plant` against `force`, whiteness beyond the filter window
/// (2 m + 2 lags on), its lag products inside each record (RecordLengths).
ChannelFit ForceChannelFit(const PlantParams& plant, const Derivatives& y,
                           const std::vector<double>& force, const std::vector<RowRange>& ranges,
                           const EquationErrorOptions& options);

/// The samples before a record's first row that the past-sample instruments reach, L + K - 1
/// (PastInstrumentLag) [samples].
std::size_t PastInstrumentReach(const EquationErrorOptions& options);

/// The estimate over the rows `ranges` (each inside one record, its instruments' samples too)
/// of the equation M a + L(y, v) = force, `y` the filtered position, `force` the filtered force
/// side; options.past_instruments > 0.
IdentificationResult PastInstrumentEstimate(const Log& log, const EquationErrorOptions& options,
                                            const Derivatives& y, const std::vector<double>& force,
                                            const std::vector<RowRange>& ranges,
                                            std::chrono::steady_clock::time_point start);

}  // namespace bumpless::identification::internal
