// Zero-phase smoothing differentiator: central Savitzky-Golay smoothing, then central
// differences, with the matching sample-average kernel for point-sampled signals.
//
// DESIGN.md section 7 (equation-error method). Three linear, time-invariant, non-causal
// filters with **zero delay** (every kernel is symmetric about the sample; the derivative
// kernels are exactly anti-symmetric / symmetric):
//
//   xs_i  = sum_{j=-m..m} c0_j x_{i+j}           Savitzky-Golay smoothing, degree d, N = 2m+1
//   dx_i  = (xs_{i+1} - xs_{i-1}) / (2 dt)       central first difference        [unit/s]
//   ddx_i = (xs_{i+1} - 2 xs_i + xs_{i-1}) / dt^2  central second difference     [unit/s^2]
//   x_i   = (xs_{i-1} + 4 xs_i + xs_{i+1}) / 6   sample-average kernel            [unit]
//
// Why the last one: the second difference of y equals the hat-weighted average of the
// acceleration over [t_{i-1}, t_{i+1}], which for an acceleration linear between samples is
// exactly (a_{i-1} + 4 a_i + a_{i+1}) / 6 (the cubic-spline identity). Applying the same kernel
// to the point-sampled force and position keeps M a + b v + k y = F consistent sample by
// sample, whatever the smoothing window (measured on a noise-free 10 kHz closed loop: M within
// 0.25 % for m = 3 ... 20, against 0.06 ... 2.4 % with plain Savitzky-Golay derivatives).
//
// Bandwidth: xs has the Savitzky-Golay -3 dB frequency, approximately
//   f_c ~ (d + 1) / (3.2 m - 4.6) * f_s / 2          (Schafer, IEEE SP Magazine 2011, m >= 25)
// and CutoffFrequency() computes it exactly from c0; the sample-average kernel adds a gentle
// roll-off (-0.9 dB at f_s / 10, -9.5 dB at f_s / 2). Defaults d = 3, m = 10 at 1 kHz give
// f_c = 72 Hz; use a wider window for noisy logs. The first and last m + 1 samples have no
// centred window and are not produced.
//
// Limitation (measured): with a 1 kHz zero-order-hold controller the hydraulic mode
// (250 Hz, a quarter period per sample) makes the force between samples differ
// systematically from its samples: the point samples of a are ~0.78 of their interval average,
// and any equation-error method on such point samples under-estimates M by ~20 %. Multiple
// shooting, which integrates the model between samples, does not have this bias; nor does the
// equation-error method with EquationErrorOptions::zoh_force (the hat average of the force from
// its samples and pressure rates, src/sampled_force.h).
//
// Symbols: x signal [unit], dt sampling interval [s], m half window [-], d degree [-].
#pragma once

#include <cstddef>
#include <string>
#include <string_view>
#include <vector>

namespace bumpless::identification {

struct DifferentiatorOptions {
  int half_window = 10;      // m: the window has 2 m + 1 samples [-]
  int polynomial_order = 3;  // d, 2 <= d < 2 m (d >= 2 for a second derivative) [-]
};

/// @throws FieldError "<prefix>.<field>: ..." (core/validation.h) if an option is invalid.
void Validate(const DifferentiatorOptions& o, std::string_view prefix = "DifferentiatorOptions");

/// Filtered signal and its derivatives on samples [first, last) of the input.
struct Derivatives {
  std::size_t first = 0;    // first valid sample (= m + 1)
  std::size_t last = 0;     // one past the last valid sample (= n - m - 1)
  std::vector<double> x;    // sample-averaged smoothed signal, size n (0 outside) [unit]
  std::vector<double> dx;   // first derivative [unit/s]
  std::vector<double> ddx;  // second derivative [unit/s^2]
};

/// Coefficients c0, c1, c2 (each 2 m + 1 long, index j + m for offset j).
struct SavitzkyGolayCoefficients {
  std::vector<double> c0, c1, c2;
};
SavitzkyGolayCoefficients SavitzkyGolay(const DifferentiatorOptions& options);

/// The Savitzky-Golay smoothing alone, xs_i = sum_j c0_j x_{i+j}, on [m, n - m) (0 elsewhere).
/// @throws std::invalid_argument if options are invalid or n < 2 m + 1.
std::vector<double> Smooth(const std::vector<double>& x, const DifferentiatorOptions& options);

/// Applies the filters. @throws std::invalid_argument if options are invalid or n < 2 m + 3.
Derivatives Differentiate(const std::vector<double>& x, double dt,
                          const DifferentiatorOptions& options);

/// -3 dB frequency of the smoothing filter c0 for sampling interval dt [Hz].
double CutoffFrequency(const DifferentiatorOptions& options, double dt);

}  // namespace bumpless::identification
