// The exact step of the residual model, on any scalar (double, Eigen::AutoDiffScalar, nested).
//
// The residual model (DESIGN.md section 4, residual.h): x = (y - y_sp [m], v [m/s]),
//
//   dx/dt = A x + B e_F,   A = [[0, 1], [-k/M, -b/M]],   B = (0, 1/M),
//
// with the force error e_F [N] held over the step. Over a time t,
//
//   x(t) = Phi(t) x(0) + Gamma(t) e_F,   Phi(t) = exp(A t),   Gamma(t) = int_0^t exp(A s) B ds.
//
// With sigma = b / (2M), w_n^2 = k/M, mu = sigma^2 - w_n^2 and N = A + sigma I, N^2 = mu I, so
//
//   exp(A t) = e^{-sigma t} (C I + Sn N),
//   C  = sum_n z^n / (2n)!,   Sn = t sum_n z^n / (2n + 1)!,   z = mu t^2,
//
// i.e. C = cosh(r), Sn = t sinh(r) / r for z = r^2 > 0 (real roots), C = cos(r),
// Sn = t sin(r) / r for z = -r^2 < 0 (complex roots), C = 1, Sn = t at the double root. Hence
//
//   Phi = [[e (C + sigma Sn), e Sn], [-w_n^2 e Sn, e (C - sigma Sn)]],   e = e^{-sigma t},
//
// and, as A is invertible (det A = k/M > 0), Gamma = A^{-1} (Phi - I) B with
// A^{-1} = [[-b/k, -M/k], [1, 0]]:
//
//   Gamma = ((1 - e (C + sigma Sn)) / k,  e Sn / M).
//
// Numerics. |z| < 0.1: the series (nine terms, truncation below 1e-20), smooth across the double
// root, so that derivatives through it exist and are continuous (the verifier differentiates
// twice through it). Real roots with r > 0.5: the exponentials of the two roots
// l_s = -w_n^2 / (sigma + w) (no cancellation), l_f = -sigma - w, w = sqrt(mu), so that long
// steps neither overflow cosh nor multiply inf by 0:
//   e C = (e^{l_s t} + e^{l_f t}) / 2,   e Sn = (e^{l_s t} - e^{l_f t}) / (2 w),
//   e (C + sigma Sn) = (-l_f e^{l_s t} + l_s e^{l_f t}) / (2 w),
//   e (C - sigma Sn) = (l_s e^{l_s t} - l_f e^{l_f t}) / (2 w).
// Gamma_y = (1 - e (C + sigma Sn)) / k = O(t^2 / M) loses eps / (w_n t)^2 to cancellation, so:
//  - short steps, (sigma + w_n) t < 0.1: Gamma from its Taylor series sum_n A^n B t^(n+1) / (n+1)!
//    (||A t|| <= (sigma + w_n) t: thirteen terms, truncation below 1e-24 relative);
//  - over-damped loads past that with (w_n t)^2 < 0.01 and z = (w t)^2 >= 0.0025 (real roots):
//    Gamma_y = int_0^t e Sn / M = t (E(l_s t) - E(l_f t)) / (2 w M), E(x) = (e^x - 1) / x
//    (ExpRelative), the two terms 2 w t >= 0.1 apart relative: a loss of at most eps / 0.1;
//  - otherwise the closed form. There (w_n t)^2 >= 0.0014: with (sigma + w_n) t >= 0.1 and
//    w t < 0.05, sigma t <= sqrt(0.05^2 + (w_n t)^2) forces w_n t >= 0.0375; a loss of at most
//    eps / 0.0014 ~ 2e-13.
// Written once: the residual analysis (residual.cc) and the verifier's discretised problems
// (optim/src/verifier.cc) both step with it; tests/core/residual_step_test.cc checks it against
// the matrix exponential and quadrature.
#pragma once

#include <cmath>

#include "bumpless/core/scalar.h"

namespace bumpless {

/// Phi(t) = exp(A t) [[1, s], [1/s, 1]] and Gamma(t) [m/N, m s^-1 N^-1] of the residual model.
template <typename T>
struct ResidualStep {
  T phi[2][2];
  T gamma[2];
};

/// E(x) = (e^x - 1) / x, E(0) = 1, without cancellation near 0 (x <= 0 here) [1].
template <typename T>
T ExpRelative(const T& x) {
  using std::exp;
  constexpr double kSeries = 0.1;  // |x| below: sum x^n / (n + 1)!, 14 terms (< 1e-26)
  if (std::abs(ValueOf(x)) < kSeries) {
    T term(1.0), sum(1.0);
    for (int n = 1; n <= 14; ++n) {
      term = term * x / (n + 1.0);
      sum = sum + term;
    }
    return sum;
  }
  return T((exp(x) - 1.0) / x);
}

/// The exact step of length t [s] >= 0 of the residual load (k [N/m], b [N s/m], M [kg], all
/// > 0; not checked here: this runs inside solvers).
template <typename T>
ResidualStep<T> ExactResidualStep(const T& k, const T& b, const T& M, const T& t) {
  using std::cos;
  using std::cosh;
  using std::exp;
  using std::sin;
  using std::sinh;
  using std::sqrt;
  constexpr double kSeriesBand = 0.1;        // |z| below: the series
  constexpr int kSeriesTerms = 8;            // terms after the first
  constexpr double kRootExponentials = 0.5;  // r above (real roots): the roots' exponentials
  constexpr double kShortStep = 0.1;         // (sigma + w_n) t below: Gamma by its Taylor series
  constexpr int kShortStepTerms = 12;        // truncation below 0.1^13 / 14! ~ 1e-24 relative
  constexpr double kStrongDamping = 0.01;    // (w_n t)^2 below, past the short step: see below
  constexpr double kRootsApart = 0.0025;     // and (w t)^2 = z above: real roots, w t >= 0.05
  const T sigma = b / (2.0 * M);
  const T wn2 = k / M;
  const T mu = sigma * sigma - wn2;
  const T z = mu * t * t;
  T eC, eSn, plus, minus;  // e C, e Sn, e (C + sigma Sn), e (C - sigma Sn)
  if (std::abs(ValueOf(z)) < kSeriesBand) {
    T term_c(1.0), term_s(1.0);
    T C = term_c, S1 = term_s;
    for (int n = 1; n <= kSeriesTerms; ++n) {
      const double two_n = 2.0 * n;
      term_c = term_c * z / ((two_n - 1.0) * two_n);
      term_s = term_s * z / (two_n * (two_n + 1.0));
      C = C + term_c;
      S1 = S1 + term_s;
    }
    const T e = exp(-sigma * t);
    eC = e * C;
    eSn = e * (t * S1);
    plus = eC + sigma * eSn;
    minus = eC - sigma * eSn;
  } else if (ValueOf(z) > 0.0 && sqrt(ValueOf(z)) > kRootExponentials) {
    const T w = sqrt(mu);
    const T ls = -wn2 / (sigma + w), lf = -sigma - w;
    const T es = exp(ls * t), ef = exp(lf * t);
    const T two_w = 2.0 * w;
    eC = (es + ef) / 2.0;
    eSn = (es - ef) / two_w;
    plus = (-lf * es + ls * ef) / two_w;
    minus = (ls * es - lf * ef) / two_w;
  } else {
    const T e = exp(-sigma * t);
    T C, S1;
    if (ValueOf(z) > 0.0) {
      const T r = sqrt(z);
      C = cosh(r);
      S1 = sinh(r) / r;
    } else {
      const T r = sqrt(-z);
      C = cos(r);
      S1 = sin(r) / r;
    }
    eC = e * C;
    eSn = e * (t * S1);
    plus = eC + sigma * eSn;
    minus = eC - sigma * eSn;
  }
  ResidualStep<T> out;
  out.phi[0][0] = plus;
  out.phi[0][1] = eSn;
  out.phi[1][0] = -(wn2 * eSn);
  out.phi[1][1] = minus;
  if (ValueOf((sigma + sqrt(wn2)) * t) < kShortStep) {
    // Short steps: 1 - plus = O(w_n^2 t^2) would cancel; Gamma = sum_n A^n B t^(n+1) / (n+1)!.
    T v0 = T(0.0), v1 = 1.0 / M;  // A^n B
    T power = t;                  // t^(n+1) / (n+1)!
    out.gamma[0] = T(0.0);
    out.gamma[1] = v1 * power;
    for (int n = 1; n <= kShortStepTerms; ++n) {
      const T next0 = v1;
      const T next1 = -(wn2 * v0) - 2.0 * sigma * v1;
      v0 = next0;
      v1 = next1;
      power = power * t / (n + 1.0);
      out.gamma[0] = out.gamma[0] + v0 * power;
      out.gamma[1] = out.gamma[1] + v1 * power;
    }
  } else if (ValueOf(wn2 * t * t) < kStrongDamping && ValueOf(z) >= kRootsApart) {
    // Strongly over-damped (w_n t < 0.1 <= (sigma + w_n) t, so w ~ sigma): 1 - plus would lose
    // eps / (w_n t)^2; from the roots instead, Gamma_y = t (E(l_s t) - E(l_f t)) / (2 w M).
    const T w = sqrt(mu);
    const T ls = -wn2 / (sigma + w), lf = -sigma - w;
    out.gamma[0] = t * (ExpRelative(T(ls * t)) - ExpRelative(T(lf * t))) / (2.0 * w * M);
    out.gamma[1] = eSn / M;
  } else {
    out.gamma[0] = (1.0 - plus) / k;
    out.gamma[1] = eSn / M;
  }
  return out;
}

}  // namespace bumpless
