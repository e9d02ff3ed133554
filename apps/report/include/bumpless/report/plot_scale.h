// Axis scaling for the SVG charts: "nice" 1-2-5 ticks, compact tick labels and per-pixel-column
// min/max decimation. Used by svg_plot.cc; public so that the tests (and other writers) can
// check them directly.
//
// Ticks: for a range [lo, hi] and a target count n, the raw step (hi - lo) / n is rounded to
// the nearest (on a log scale) m * 10^e with m in {1, 2, 5}: the mantissa f = raw / 10^e in
// [1, 10) becomes 1 below sqrt(2), 2 below sqrt(10), 5 below sqrt(50), else 10. So
// 0.63 raw < step < 1.59 raw. The ticks are the multiples k * step inside [lo, hi] (a tolerance
// of 1e-9 step plus the rounding of lo / step admits the end points). If that gives fewer than
// 2 ticks (e.g. [0.1, 0.9] with step 1), the next smaller 1-2-5 step is taken until there are
// 2. Callers that need a minimum spacing (labels) lower n until it holds. Values are computed as
// (k m) / 10^-e for e < 0 so that 0.1, 0.3, ... are the closest doubles to the decimals, and
// |value| < 1e-9 step is snapped to exactly 0 (no "-0").
//
// Labels: one format per axis. Fixed notation with max(0, -e) decimals, the same for every
// label of the axis ("0.0", "0.5", "1.0"), unless the longest fixed label exceeds 6 characters
// and scientific notation is shorter; then each label is written as mantissa "e" exponent with
// trailing mantissa zeros removed ("2.5e-6", "1e7"). ASCII '-' for minus. Formatting uses
// std::to_chars: independent of the C and C++ locales.
//
// Decimation: the x range [x_lo, x_hi] is cut into `columns` equal columns (one per pixel);
// points left of / right of the range fall into one extra column on each side. Walking the
// points in order, each maximal run of consecutive points in the same column is reduced to its
// first, minimum-y, maximum-y and last points (in index order, duplicates removed), so every
// local extreme that is visible at pixel resolution survives, and a monotonic-x series yields at
// most 4 (columns + 2) points. A point whose x or y is NaN, infinite or of magnitude above
// kMaxPlottableMagnitude ends the current polyline; it is never emitted.
#pragma once

#include <cstddef>
#include <span>
#include <string>
#include <vector>

namespace bumpless::report {

/// Coordinates of larger magnitude are treated like NaN by the charts (their differences would
/// overflow) [axis unit].
inline constexpr double kMaxPlottableMagnitude = 1e300;

/// True if v is finite and |v| <= kMaxPlottableMagnitude.
bool IsPlottable(double v);

/// Ticks of one axis: step = mantissa * 10^exponent, mantissa in {1, 2, 5}.
struct TickSet {
  std::vector<double> values;  // ascending, all inside [lo, hi]
  double step = 1.0;           // spacing between consecutive ticks [axis unit]
  int mantissa = 1;            // 1, 2 or 5
  int exponent = 0;            // decimal exponent of the step
};

/// Nice ticks for [lo, hi], about `target_count` intervals (at least 2 ticks).
/// @throws std::invalid_argument if lo or hi is not plottable, lo >= hi, target_count < 1, or
///         hi - lo <= 1e-12 max(|lo|, |hi|) or < 1e-200 (too narrow to label).
TickSet NiceTicks(double lo, double hi, int target_count);

/// One label per tick of `ticks`, formatted as described above (deterministic, locale-free).
std::vector<std::string> FormatTickLabels(const TickSet& ticks);

/// Fixed-point text of `value` with at most `decimals` decimals: trailing zeros and a trailing
/// '.' removed, "-0" written "0" (12.30 -> "12.3", -0.04 with 1 decimal -> "0"). Locale-free.
/// Non-finite values are written "0" (callers skip them before).
std::string FormatFixed(double value, int decimals);

/// Kept point indices of (x, y), one vector per polyline (see the header comment).
/// @throws std::invalid_argument if x and y differ in size, columns == 0, or the range is not
///         finite with x_lo < x_hi.
std::vector<std::vector<std::size_t>> DecimateMinMax(std::span<const double> x,
                                                     std::span<const double> y, double x_lo,
                                                     double x_hi, std::size_t columns);

}  // namespace bumpless::report
