#include "bumpless/report/plot_scale.h"

#include <algorithm>
#include <array>
#include <charconv>
#include <cmath>
#include <limits>
#include <numbers>
#include <stdexcept>
#include <string_view>
#include <system_error>

namespace bumpless::report {
namespace {

constexpr double kEpsilon = std::numeric_limits<double>::epsilon();

/// 10^n for n >= 0 (exact for n <= 22, correctly rounded by glibc pow beyond).
double Pow10(int n) {
  return std::pow(10.0, n);
}

/// m * 10^e, written so that negative exponents give the double nearest to the decimal.
double ScaledDecimal(double m, int e) {
  return e >= 0 ? m * Pow10(e) : m / Pow10(-e);
}

std::string ToChars(double value, std::chars_format format, int precision) {
  std::array<char, 400> buffer{};
  const auto result =
      std::to_chars(buffer.data(), buffer.data() + buffer.size(), value, format, precision);
  if (result.ec != std::errc()) return "0";  // cannot happen for plottable values
  return std::string(buffer.data(), result.ptr);
}

/// Fixed text with exactly `decimals` decimals, never "-0...".
std::string FixedExact(double value, int decimals) {
  const double half_unit = 0.5 * std::pow(10.0, -decimals);
  if (!std::isfinite(value) || std::abs(value) < half_unit) value = 0.0;
  return ToChars(value, std::chars_format::fixed, decimals);
}

/// "m.mmm" "e" exponent with trailing mantissa zeros, '+' and exponent zeros removed.
std::string Scientific(double value, int step_exponent) {
  if (value == 0.0) return "0";
  const int value_exponent = static_cast<int>(std::floor(std::log10(std::abs(value))));
  const int decimals = std::clamp(value_exponent - step_exponent, 0, 16);
  const std::string raw = ToChars(value, std::chars_format::scientific, decimals);
  const std::size_t e_pos = raw.find('e');
  std::string mantissa = raw.substr(0, e_pos);
  if (mantissa.find('.') != std::string::npos) {
    while (mantissa.back() == '0') mantissa.pop_back();
    if (mantissa.back() == '.') mantissa.pop_back();
  }
  std::string_view exponent = std::string_view(raw).substr(e_pos + 1);
  const bool negative = !exponent.empty() && exponent.front() == '-';
  if (!exponent.empty() && (exponent.front() == '-' || exponent.front() == '+')) {
    exponent.remove_prefix(1);
  }
  while (exponent.size() > 1 && exponent.front() == '0') exponent.remove_prefix(1);
  return mantissa + "e" + (negative ? "-" : "") + std::string(exponent);
}

std::size_t LongestLength(const std::vector<std::string>& labels) {
  std::size_t longest = 0;
  for (const std::string& label : labels) longest = std::max(longest, label.size());
  return longest;
}

}  // namespace

bool IsPlottable(double v) {
  return std::isfinite(v) && std::abs(v) <= kMaxPlottableMagnitude;
}

TickSet NiceTicks(double lo, double hi, int target_count) {
  if (!IsPlottable(lo) || !IsPlottable(hi) || !(lo < hi)) {
    throw std::invalid_argument("NiceTicks: range [" + ToChars(lo, std::chars_format::general, 6) +
                                ", " + ToChars(hi, std::chars_format::general, 6) +
                                "] must be finite with lo < hi");
  }
  if (target_count < 1) throw std::invalid_argument("NiceTicks: target_count must be >= 1");
  const double span = hi - lo;
  if (span <= 1e-12 * std::max(std::abs(lo), std::abs(hi)) || span < 1e-200) {
    throw std::invalid_argument("NiceTicks: range [" + ToChars(lo, std::chars_format::general, 17) +
                                ", " + ToChars(hi, std::chars_format::general, 17) +
                                "] is too narrow for its magnitude");
  }
  const double raw = span / target_count;
  int exponent = static_cast<int>(std::floor(std::log10(raw)));
  const double fraction = raw / ScaledDecimal(1.0, exponent);  // in [1, 10)
  // The 1-2-5 value nearest to raw on a log scale (thresholds sqrt(2), sqrt(10), sqrt(50)).
  int mantissa = 1;
  if (fraction < std::numbers::sqrt2) {
    mantissa = 1;
  } else if (fraction < std::sqrt(10.0)) {
    mantissa = 2;
  } else if (fraction < std::sqrt(50.0)) {
    mantissa = 5;
  } else {
    mantissa = 1;
    ++exponent;
  }
  TickSet ticks;
  for (;;) {
    ticks.mantissa = mantissa;
    ticks.exponent = exponent;
    ticks.step = ScaledDecimal(mantissa, exponent);
    ticks.values.clear();
    // Tolerance in units of k: relative slack plus the rounding of lo / step itself.
    constexpr double kSlack = 1e-9;
    const auto slack = [&](double k) { return kSlack + 4.0 * kEpsilon * std::abs(k); };
    const double k_lo = lo / ticks.step, k_hi = hi / ticks.step;
    const double k_first = std::ceil(k_lo - slack(k_lo));
    const double k_last = std::floor(k_hi + slack(k_hi));
    for (double k = k_first; k <= k_last; k += 1.0) {
      double value = ScaledDecimal(k * mantissa, exponent);
      if (std::abs(value) < kSlack * ticks.step) value = 0.0;
      ticks.values.push_back(value);
    }
    if (ticks.values.size() >= 2) break;
    // Fewer than two ticks (e.g. [0.1, 0.9] with step 1): the next smaller 1-2-5 step.
    if (mantissa == 5) {
      mantissa = 2;
    } else if (mantissa == 2) {
      mantissa = 1;
    } else {
      mantissa = 5;
      --exponent;
    }
  }
  return ticks;
}

std::vector<std::string> FormatTickLabels(const TickSet& ticks) {
  const int decimals = std::max(0, -ticks.exponent);
  std::vector<std::string> fixed;
  fixed.reserve(ticks.values.size());
  for (const double v : ticks.values) fixed.push_back(FixedExact(v, decimals));
  if (LongestLength(fixed) <= 6) return fixed;
  std::vector<std::string> scientific;
  scientific.reserve(ticks.values.size());
  for (const double v : ticks.values) scientific.push_back(Scientific(v, ticks.exponent));
  return LongestLength(scientific) < LongestLength(fixed) ? scientific : fixed;
}

std::string FormatFixed(double value, int decimals) {
  std::string text = FixedExact(value, std::clamp(decimals, 0, 17));
  if (text.find('.') != std::string::npos) {
    while (text.back() == '0') text.pop_back();
    if (text.back() == '.') text.pop_back();
  }
  return text;
}

std::vector<std::vector<std::size_t>> DecimateMinMax(std::span<const double> x,
                                                     std::span<const double> y, double x_lo,
                                                     double x_hi, std::size_t columns) {
  if (x.size() != y.size()) {
    throw std::invalid_argument("DecimateMinMax: x has " + std::to_string(x.size()) +
                                " points, y has " + std::to_string(y.size()));
  }
  if (columns == 0) throw std::invalid_argument("DecimateMinMax: columns must be >= 1");
  if (!IsPlottable(x_lo) || !IsPlottable(x_hi) || !(x_lo < x_hi)) {
    throw std::invalid_argument("DecimateMinMax: x range must be finite with x_lo < x_hi");
  }
  const double scale = static_cast<double>(columns) / (x_hi - x_lo);
  const auto column_of = [&](double xv) -> long {
    const double t = (xv - x_lo) * scale;  // may be +-inf for extreme xv: clamped below
    if (!(t >= 0.0)) return -1;
    if (t >= static_cast<double>(columns)) return static_cast<long>(columns);
    return static_cast<long>(t);
  };

  std::vector<std::vector<std::size_t>> polylines;
  std::vector<std::size_t> current;
  bool run_active = false;
  long run_column = 0;
  std::size_t first = 0, lowest = 0, highest = 0, last = 0;

  const auto flush_run = [&] {
    if (!run_active) return;
    std::array<std::size_t, 4> kept{first, lowest, highest, last};
    std::sort(kept.begin(), kept.end());
    for (std::size_t k = 0; k < kept.size(); ++k) {
      if (k == 0 || kept[k] != kept[k - 1]) current.push_back(kept[k]);
    }
    run_active = false;
  };
  const auto end_polyline = [&] {
    flush_run();
    if (!current.empty()) polylines.push_back(std::move(current));
    current.clear();
  };

  for (std::size_t i = 0; i < x.size(); ++i) {
    if (!IsPlottable(x[i]) || !IsPlottable(y[i])) {
      end_polyline();
      continue;
    }
    const long column = column_of(x[i]);
    if (run_active && column == run_column) {
      if (y[i] < y[lowest]) lowest = i;
      if (y[i] > y[highest]) highest = i;
      last = i;
      continue;
    }
    flush_run();
    run_active = true;
    run_column = column;
    first = lowest = highest = last = i;
  }
  end_polyline();
  return polylines;
}

}  // namespace bumpless::report
