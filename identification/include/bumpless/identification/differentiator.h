// Zero-phase smoothing differentiator: central Savitzky-Golay filter.
//
// DESIGN.md section 7 (equation-error method). For each sample i with m <= i < n - m, a
// polynomial of degree d is fitted by least squares to x[i-m .. i+m] (window N = 2m + 1); its
// value, first and second derivative at the centre are
//
//   xs_i = sum_j c0_j x_{i+j},  v_i = sum_j c1_j x_{i+j} / dt,  a_i = sum_j c2_j x_{i+j} / dt^2
//
// with fixed coefficient vectors c0 (symmetric), c1, c2 (anti-symmetric / symmetric), so the
// filters are linear, time-invariant and non-causal with **zero delay** (the symmetric window is
// centred on the sample; c1 has an exact 90 degree phase). They are exact for polynomials of
// degree <= d. The first and last m samples have no centred window and are not produced.
//
// Bandwidth: the smoothing filter's -3 dB frequency is approximately
//   f_c ~ (d + 1) / (3.2 m - 4.6) * f_s / 2          (Schafer, IEEE SP Magazine 2011, m >= 25)
// and CutoffFrequency() computes it exactly from c0. Defaults d = 3, m = 10 at 1 kHz give
// f_c = 72 Hz; use a wider window for noisy logs (the MTS record uses m = 25: 33 Hz).
//
// Symbols: x signal [unit], dt sampling interval [s], m half window [-], d degree [-].
#pragma once

#include <cstddef>
#include <string>
#include <vector>

namespace bumpless::identification {

struct DifferentiatorOptions {
  int half_window = 10;       // m: the window has 2 m + 1 samples [-]
  int polynomial_order = 3;   // d, 2 <= d < 2 m (d >= 2 for a second derivative) [-]
  bool IsValid(std::string* error) const;
};

/// Filtered signal and its derivatives on samples [first, last) of the input.
struct Derivatives {
  std::size_t first = 0;         // first valid sample (= m)
  std::size_t last = 0;          // one past the last valid sample (= n - m)
  std::vector<double> x;         // smoothed signal, size n (zeros outside [first, last)) [unit]
  std::vector<double> dx;        // first derivative [unit/s]
  std::vector<double> ddx;       // second derivative [unit/s^2]
};

/// Coefficients c0, c1, c2 (each 2 m + 1 long, index j + m for offset j).
struct SavitzkyGolayCoefficients {
  std::vector<double> c0, c1, c2;
};
SavitzkyGolayCoefficients SavitzkyGolay(const DifferentiatorOptions& options);

/// Applies the filters. @throws std::invalid_argument if options are invalid or n < 2 m + 1.
Derivatives Differentiate(const std::vector<double>& x, double dt,
                          const DifferentiatorOptions& options);

/// -3 dB frequency of the smoothing filter c0 for sampling interval dt [Hz].
double CutoffFrequency(const DifferentiatorOptions& options, double dt);

}  // namespace bumpless::identification
