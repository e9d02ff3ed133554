#include "bumpless/identification/differentiator.h"

#include <cmath>
#include <numbers>
#include <stdexcept>
#include <string>

#include <Eigen/Dense>
#include <fmt/format.h>

#include "bumpless/core/validation.h"

namespace bumpless::identification {

void Validate(const DifferentiatorOptions& o, std::string_view prefix) {
  if (o.half_window < 1) {
    throw FieldError(fmt::format("{}.half_window", prefix), "must be >= 1",
                     std::to_string(o.half_window));
  }
  if (o.polynomial_order < 2 || o.polynomial_order >= 2 * o.half_window) {
    throw FieldError(
        fmt::format("{}.polynomial_order", prefix),
        fmt::format("must be in [2, 2 half_window - 1] = [2, {}]", 2 * o.half_window - 1),
        std::to_string(o.polynomial_order));
  }
}

SavitzkyGolayCoefficients SavitzkyGolay(const DifferentiatorOptions& o) {
  Validate(o);
  const int m = o.half_window;
  const int d = o.polynomial_order;
  // Vandermonde A (N x (d+1)), A_jk = j^k; the fit's coefficients are (A^T A)^-1 A^T x, and the
  // polynomial's value / derivatives at 0 are coefficient 0, 1 and 2 (times 2!).
  Eigen::MatrixXd A(2 * m + 1, d + 1);
  for (int j = -m; j <= m; ++j) {
    for (int k = 0; k <= d; ++k) A(j + m, k) = std::pow(static_cast<double>(j), k);
  }
  const Eigen::MatrixXd P = (A.transpose() * A).ldlt().solve(A.transpose());
  SavitzkyGolayCoefficients c;
  c.c0.resize(static_cast<std::size_t>(2 * m + 1));
  c.c1.resize(c.c0.size());
  c.c2.resize(c.c0.size());
  for (int j = 0; j < 2 * m + 1; ++j) {
    const auto u = static_cast<std::size_t>(j);
    c.c0[u] = P(0, j);
    c.c1[u] = P(1, j);
    c.c2[u] = 2.0 * P(2, j);
  }
  return c;
}

std::vector<double> Smooth(const std::vector<double>& x, const DifferentiatorOptions& options) {
  Validate(options);
  const SavitzkyGolayCoefficients c = SavitzkyGolay(options);
  const auto m = static_cast<std::size_t>(options.half_window);
  const std::size_t n = x.size();
  if (n < 2 * m + 1) {
    throw std::invalid_argument(
        fmt::format("Smooth: {} samples, but the window needs at least {}", n, 2 * m + 1));
  }
  std::vector<double> xs(n, 0.0);
  for (std::size_t i = m; i < n - m; ++i) {
    double s0 = 0.0;
    for (std::size_t j = 0; j < 2 * m + 1; ++j) s0 += c.c0[j] * x[i - m + j];
    xs[i] = s0;
  }
  return xs;
}

Derivatives Differentiate(const std::vector<double>& x, double dt,
                          const DifferentiatorOptions& options) {
  Validate(options);
  const auto m = static_cast<std::size_t>(options.half_window);
  const std::size_t n = x.size();
  if (n < 2 * m + 3) {
    throw std::invalid_argument(
        fmt::format("Differentiate: {} samples, but the window needs at least {}", n, 2 * m + 3));
  }
  const std::vector<double> xs = Smooth(x, options);
  Derivatives out;
  out.first = m + 1;
  out.last = n - m - 1;
  out.x.assign(n, 0.0);
  out.dx.assign(n, 0.0);
  out.ddx.assign(n, 0.0);
  const double inv_2dt = 0.5 / dt;
  const double inv_dt2 = 1.0 / (dt * dt);
  for (std::size_t i = out.first; i < out.last; ++i) {
    out.x[i] = (xs[i - 1] + 4.0 * xs[i] + xs[i + 1]) / 6.0;
    out.dx[i] = (xs[i + 1] - xs[i - 1]) * inv_2dt;
    out.ddx[i] = (xs[i + 1] - 2.0 * xs[i] + xs[i - 1]) * inv_dt2;
  }
  return out;
}

double CutoffFrequency(const DifferentiatorOptions& options, double dt) {
  const SavitzkyGolayCoefficients c = SavitzkyGolay(options);
  const int m = options.half_window;
  // |H(w)| of the symmetric filter: c0_0 + 2 sum_{j>0} c0_j cos(j w), w in [0, pi].
  auto gain = [&](double w) {
    double h = c.c0[static_cast<std::size_t>(m)];
    for (int j = 1; j <= m; ++j) h += 2.0 * c.c0[static_cast<std::size_t>(m + j)] * std::cos(j * w);
    return std::abs(h);
  };
  const double target = 1.0 / std::sqrt(2.0);
  // First crossing: scan then bisect.
  double lo = 0.0, hi = std::numbers::pi;
  const int steps = 2000;
  for (int s = 1; s <= steps; ++s) {
    const double w = std::numbers::pi * s / steps;
    if (gain(w) < target) {
      hi = w;
      lo = std::numbers::pi * (s - 1) / steps;
      break;
    }
  }
  for (int it = 0; it < 60; ++it) {
    const double mid = 0.5 * (lo + hi);
    (gain(mid) < target ? hi : lo) = mid;
  }
  return 0.5 * (lo + hi) / (2.0 * std::numbers::pi * dt);
}

}  // namespace bumpless::identification
