// Private: the equation-error estimate with past-sample instruments (estimation.h,
// "Past-sample instruments"; equation_error.cc calls it).
#pragma once

#include <chrono>
#include <cstddef>
#include <vector>

#include "bumpless/identification/differentiator.h"
#include "bumpless/identification/estimation.h"

namespace bumpless::identification::internal {

/// The estimate on samples [first, last) of the equation M a + L(y, v) = force, `y` the
/// filtered position, `force` the filtered force side; options.past_instruments > 0.
IdentificationResult PastInstrumentEstimate(const Log& log, const EquationErrorOptions& options,
                                            const Derivatives& y, const std::vector<double>& force,
                                            std::size_t first, std::size_t last,
                                            std::chrono::steady_clock::time_point start);

/// The first sample lag L of the instruments (m + 2, or 2 m + 3 with zoh_force) [samples].
std::size_t PastInstrumentGap(const EquationErrorOptions& options);

}  // namespace bumpless::identification::internal
