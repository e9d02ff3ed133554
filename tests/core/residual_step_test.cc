// ExactResidualStep (residual_step.h), the one exact step of the residual model that the
// residual analysis and the verifier share, against an independent computation: the matrix
// exponential of the augmented system [[A, B], [0, 0]] t (Eigen's Pade / scaling and squaring),
// whose top-right column is Gamma(t), over every root case and step length; and its derivatives
// (automatic differentiation) against central differences across the double root, where the
// series branch must keep them continuous.
#include <gtest/gtest.h>

#include <cmath>
#include <limits>

#include <Eigen/Core>
#include <unsupported/Eigen/AutoDiff>
#include <unsupported/Eigen/MatrixFunctions>

#include "bumpless/core/residual_step.h"

namespace bumpless {
namespace {

struct Reference {
  Eigen::Matrix2d phi;
  Eigen::Vector2d gamma;
  double floor = 0.0;  // its own absolute accuracy: 64 eps_long ||exp([[A, B], [0, 0]] t)||
};

// In long double (64-bit mantissa): scaling and squaring loses about eps ||exp(A t)|| on every
// entry, which in double would hide the tiny entries of long, well-damped steps.
Reference ByMatrixExponential(double k, double b, double M, double t) {
  using Matrix3l = Eigen::Matrix<long double, 3, 3>;
  const long double kl = k, bl = b, Ml = M, tl = t;
  Matrix3l aug = Matrix3l::Zero();
  aug(0, 1) = 1.0L;
  aug(1, 0) = -kl / Ml;
  aug(1, 1) = -bl / Ml;
  aug(1, 2) = 1.0L / Ml;
  const Matrix3l e = (aug * tl).exp();
  const double floor = static_cast<double>(64.0L * std::numeric_limits<long double>::epsilon() *
                                           e.cwiseAbs().maxCoeff());
  return {e.topLeftCorner<2, 2>().cast<double>(), e.topRightCorner<2, 1>().cast<double>(), floor};
}

struct Case {
  const char* what;
  double k, b, M;  // [N/m], [N s/m], [kg]
};

TEST(ResidualStepTest, MatchesTheMatrixExponentialInEveryRootCase) {
  const double M = 6.37;
  const double k = 1000.0;
  const double b_crit = 2.0 * std::sqrt(k * M);
  const Case cases[] = {
      {"complex, light damping", k, 20.0, M},
      {"complex, near the double root", k, b_crit * (1.0 - 1e-6), M},
      {"double root", k, b_crit, M},
      {"real, near the double root", k, b_crit * (1.0 + 1e-6), M},
      {"real, over-damped", k, 5.0 * b_crit, M},
      {"stiff, complex", 1e5, 100.0, M},
      {"soft, strongly over-damped", 10.0, 1e4, M},
  };
  for (const Case& c : cases) {
    for (const double t : {1e-6, 1e-3, 0.02, 0.3, 2.0}) {
      SCOPED_TRACE(testing::Message() << c.what << ", t = " << t << " s");
      const ResidualStep<double> s = ExactResidualStep(c.k, c.b, c.M, t);
      const Reference r = ByMatrixExponential(c.k, c.b, c.M, t);
      // Every entry to 1e-12 of itself, down to the reference's own floor.
      const auto tol = [&](double ref) { return 1e-12 * std::abs(ref) + r.floor; };
      for (int i = 0; i < 2; ++i) {
        EXPECT_NEAR(s.phi[i][0], r.phi(i, 0), tol(r.phi(i, 0))) << "phi(" << i << ", 0)";
        EXPECT_NEAR(s.phi[i][1], r.phi(i, 1), tol(r.phi(i, 1))) << "phi(" << i << ", 1)";
        EXPECT_NEAR(s.gamma[i], r.gamma[i], tol(r.gamma[i])) << "gamma(" << i << ")";
      }
    }
  }
}

TEST(ResidualStepTest, ShortStepSeriesJoinsTheClosedFormAtItsThreshold) {
  // Below (sigma + w_n) t = 0.1, Gamma comes from its Taylor series; just above, from the closed
  // form, whose cancellation costs there eps / (w_n t)^2 < 1e-13. The two must agree; the series'
  // accuracy at shorter steps follows from its convergence (truncation < 1e-24).
  const double M = 6.37;
  for (const double k : {10.0, 1000.0, 1e5}) {
    for (const double b : {1.0, 100.0, 1e4}) {
      const double t_star = 0.1 / (b / (2.0 * M) + std::sqrt(k / M));
      const ResidualStep<double> lo = ExactResidualStep(k, b, M, t_star * (1.0 - 1e-13));
      const ResidualStep<double> hi = ExactResidualStep(k, b, M, t_star * (1.0 + 1e-13));
      for (int i = 0; i < 2; ++i) {
        EXPECT_NEAR(lo.gamma[i], hi.gamma[i], 1e-11 * std::abs(hi.gamma[i]))
            << "k = " << k << " N/m, b = " << b << " N s/m, gamma(" << i << ")";
      }
    }
  }
}

TEST(ResidualStepTest, LongOverDampedStepsNeitherOverflowNorLoseTheSlowMode) {
  // w t ~ 1e4: cosh(w t) alone would overflow; the slow root's mode e^{l_s t} survives.
  const double k = 1000.0, M = 6.37, b = 1e5, t = 50.0;
  const ResidualStep<double> s = ExactResidualStep(k, b, M, t);
  const double sigma = b / (2.0 * M), w = std::sqrt(sigma * sigma - k / M);
  const double ls = -(k / M) / (sigma + w), lf = -sigma - w;
  const double slow = std::exp(ls * t);  // the fast mode is e^{-1e6}: 0
  EXPECT_NEAR(s.phi[0][0], -lf * slow / (2.0 * w), 1e-14);
  EXPECT_NEAR(s.gamma[0], (1.0 - s.phi[0][0]) / k, 1e-18);
  for (const auto& row : s.phi) {
    EXPECT_TRUE(std::isfinite(row[0]) && std::isfinite(row[1]));
  }
}

TEST(ResidualStepTest, DerivativesAreContinuousAcrossTheDoubleRoot) {
  using Ad = Eigen::AutoDiffScalar<Eigen::Vector4d>;
  const double k = 1000.0, M = 6.37, t = 0.05;
  const double b_crit = 2.0 * std::sqrt(k * M);
  for (const double f : {1.0 - 1e-3, 1.0 - 1e-9, 1.0, 1.0 + 1e-9, 1.0 + 1e-3}) {
    const double b = f * b_crit;
    SCOPED_TRACE(testing::Message() << "b = " << f << " b_crit");
    const double x[4] = {k, b, M, t};
    const ResidualStep<Ad> s =
        ExactResidualStep(Ad(k, 4, 0), Ad(b, 4, 1), Ad(M, 4, 2), Ad(t, 4, 3));
    for (int j = 0; j < 4; ++j) {
      double lo[4] = {x[0], x[1], x[2], x[3]}, hi[4] = {x[0], x[1], x[2], x[3]};
      const double h = 1e-6 * x[j];
      lo[j] -= h;
      hi[j] += h;
      const ResidualStep<double> a = ExactResidualStep(lo[0], lo[1], lo[2], lo[3]);
      const ResidualStep<double> c = ExactResidualStep(hi[0], hi[1], hi[2], hi[3]);
      const double fd00 = (c.phi[0][0] - a.phi[0][0]) / (2.0 * h);
      const double fdg1 = (c.gamma[1] - a.gamma[1]) / (2.0 * h);
      EXPECT_NEAR(s.phi[0][0].derivatives()[j], fd00, 1e-6 * std::abs(fd00) + 1e-12)
          << "d phi00 / d x" << j;
      EXPECT_NEAR(s.gamma[1].derivatives()[j], fdg1, 1e-6 * std::abs(fdg1) + 1e-14)
          << "d gamma1 / d x" << j;
    }
  }
}

}  // namespace
}  // namespace bumpless
