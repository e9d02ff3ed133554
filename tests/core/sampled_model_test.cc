// Tests of the sampled-data residual model (DESIGN.md section 3): the apparent added mass in
// the paper's configuration, its removal by the half-sample velocity prediction, the
// continuous limit, the exactness of the (y, v, F) reduction, and the automatic derivatives
// against finite differences.
#include "bumpless/core/sampled_model.h"

#include <algorithm>
#include <array>
#include <cmath>
#include <complex>
#include <cstdio>
#include <cstdlib>
#include <limits>
#include <stdexcept>
#include <string>
#include <vector>

#include <boost/multiprecision/cpp_bin_float.hpp>
#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include "bumpless/core/validation.h"

#if defined(__SANITIZE_ADDRESS__)
#include <sanitizer/asan_interface.h>
#endif

namespace bumpless {
namespace {

using ::testing::HasSubstr;

constexpr double kYsp = 0.05;  // static phase of the default scenario [m]

// Kh = beta S^2 (1/V1 + 1/V2) at y [N/m].
double HydraulicStiffness(const PlantParams& p, double y) {
  return VelocityPressureGain(p, y) * p.S;
}

TEST(SampledModelTest, PaperConfigurationShowsTheAddedMass) {
  // DESIGN.md section 3: m_a ~ Kh Ts / (2 K_f), about 25 kg at K_f = 300 1/s. The estimate is
  // first order in Kh Ts / (2 K_f M_eff) ~ 0.1; 20 % covers the higher-order terms.
  constexpr double kEstimateTol = 0.2;
  const PlantParams plant = DefaultPlant();
  const ControllerOptions paper = PaperControllerOptions();
  const SampledResidualModel m = AnalyseSampledForceLoop(plant, plant, paper, kYsp);
  ASSERT_TRUE(m.stable);
  const double m_a = HydraulicStiffness(plant, kYsp) * paper.Ts / (2.0 * paper.force.K_f);
  EXPECT_NEAR(m.load.M, plant.M + m_a, kEstimateTol * (plant.M + m_a));
  EXPECT_GT(m.load.M, 4.0 * plant.M);  // "several times M"
  EXPECT_GT(m.load.M, 25.0);
  EXPECT_LT(m.load.M, 35.0);
  EXPECT_DOUBLE_EQ(m.added_mass, m.load.M - plant.M);
  EXPECT_EQ(m.load.k, plant.k);
  EXPECT_GT(m.load.b, 0.0);
  const ResidualLoad paper_load = PaperResidualLoad(plant);
  EXPECT_EQ(paper_load.M, plant.M);
  EXPECT_EQ(paper_load.b, plant.b);
  EXPECT_EQ(paper_load.k, plant.k);
}

TEST(SampledModelTest, VelocityPredictionRemovesMostOfTheAddedMass) {
  constexpr double kMassTol = 0.15;  // relative to M, the acceptance criterion
  const PlantParams plant = DefaultPlant();
  const SampledResidualModel m = AnalyseSampledForceLoop(plant, plant, ControllerOptions{}, kYsp);
  ASSERT_TRUE(m.stable);
  EXPECT_NEAR(m.load.M, plant.M, kMassTol * plant.M);
  EXPECT_NEAR(m.load.b, plant.b, kMassTol * plant.b);
}

TEST(SampledModelTest, AddedMassScalesAsKhTsOver2KfForSmallTs) {
  // Without prediction and Ts -> 0 the first-order estimate becomes exact: at Ts = 1e-5 s the
  // correction Kh Ts / (2 K_f M) is 4.5 %, so the estimate holds to about 10 %.
  constexpr double kRelTol = 0.1;
  const PlantParams plant = DefaultPlant();
  ControllerOptions o = PaperControllerOptions();
  o.Ts = 1e-5;
  const SampledResidualModel m = AnalyseSampledForceLoop(plant, plant, o, kYsp);
  const double m_a = HydraulicStiffness(plant, kYsp) * o.Ts / (2.0 * o.force.K_f);
  EXPECT_NEAR(m.added_mass, m_a, kRelTol * m_a);
}

TEST(SampledModelTest, TendsToTheContinuousModelAsTsGoesToZero) {
  // With the prediction the sampling error is O((omega Ts)^2): at Ts = 1e-5 s the mechanical
  // poles are the roots of M s^2 + b s + k to 1e-4, and the force pole is -K_f to O(K_f Ts).
  constexpr double kMechanicalTol = 1e-4;  // relative
  constexpr double kForcePoleTol = 0.02;   // relative, K_f Ts / 2 = 0.5 %
  const PlantParams plant = DefaultPlant();
  ControllerOptions o;
  o.Ts = 1e-5;
  const SampledResidualModel m = AnalyseSampledForceLoop(plant, plant, o, kYsp);
  ASSERT_TRUE(m.stable);
  EXPECT_NEAR(m.load.M, plant.M, kMechanicalTol * plant.M);
  EXPECT_NEAR(m.load.b, plant.b, kMechanicalTol * plant.b);
  const double sigma = plant.b / (2.0 * plant.M);
  const double wd = std::sqrt(plant.k / plant.M - sigma * sigma);
  EXPECT_NEAR(m.poles_s[0].real(), -sigma, kMechanicalTol * sigma);
  EXPECT_NEAR(std::abs(m.poles_s[0].imag()), wd, kMechanicalTol * wd);
  EXPECT_NEAR(m.poles_s[2].real(), -o.force.K_f, kForcePoleTol * o.force.K_f);
  EXPECT_NEAR(m.poles_s[2].imag(), 0.0, 1e-9);
}

TEST(SampledModelTest, ReductionToYVFIsExact) {
  // The sum mode p1 + p2 decouples at the operating point: the 3x3 block keeps three of the
  // four eigenvalues of Phi and the fourth is z = 1.
  constexpr double kEigenTol = 1e-9;  // eigenvalues of a balanced 4x4 at |z| <= 1
  const PlantParams plant = DefaultPlant();
  for (const ControllerOptions& o : {PaperControllerOptions(), ControllerOptions{}}) {
    const SampledResidualModel m = AnalyseSampledForceLoop(plant, plant, o, kYsp);
    EXPECT_LT(m.reduction_error, kEigenTol);
    EXPECT_NEAR(m.sum_mode_z.real(), 1.0, 1e-12);
    EXPECT_EQ(m.sum_mode_z.imag(), 0.0);
    // And in continuous time: the plant Jacobian has no column along Sigma.
    const Eigen::Matrix4d& J = m.plant_jacobian.J;
    const Eigen::Vector4d sigma_direction(0.0, 0.0, 0.5, 0.5);  // dx / dSigma
    EXPECT_EQ((J * sigma_direction).cwiseAbs().maxCoeff(), 0.0);
    EXPECT_NEAR(m.K[kP1] + m.K[kP2], 0.0, 1e-12 * std::abs(m.K[kP1]));
    // The operating point is a rest point of the loop.
    EXPECT_NEAR(m.u_op, 0.0, 1e-12);
    EXPECT_NEAR(m.F0, HydraulicForce(plant, m.x_op), 1e-9 * m.F0);
  }
}

TEST(SampledModelTest, PolesAreOrderedSlowestFirstAndConsistent) {
  const PlantParams plant = DefaultPlant();
  const SampledResidualModel m =
      AnalyseSampledForceLoop(plant, plant, PaperControllerOptions(), kYsp);
  EXPECT_LE(std::abs(m.poles_s[0]), std::abs(m.poles_s[2]));
  EXPECT_LE(std::abs(m.poles_s[1]), std::abs(m.poles_s[2]));
  for (int i = 0; i < 3; ++i) {
    EXPECT_NEAR(std::abs(std::exp(m.poles_s[i] * m.Ts) - m.poles_z[i]), 0.0, 1e-12);
  }
  // M_eff s^2 + b_eff s + k vanishes at the slow poles.
  const std::complex<double> s = m.poles_s[0];
  EXPECT_NEAR(std::abs(m.load.M * s * s + m.load.b * s + m.load.k), 0.0, 1e-9 * m.load.k);
}

// Central differences of PlantDerivative, step cbrt(eps) times the state's scale (the optimum
// for an O(h^2) formula); the error is then about eps^(2/3) ~ 4e-11 relative.
TEST(SampledModelTest, AutoDiffJacobianMatchesCentralFiniteDifferences) {
  const double kFdTol = 1e-6;  // relative to each row's largest entry
  const double cbrt_eps = std::cbrt(std::numeric_limits<double>::epsilon());
  const PlantParams plant = DefaultPlant();
  State away = EquilibriumState(plant, kYsp);
  away[kV] = 0.03;
  away[kP1] += 4e5;
  away[kP2] -= 2e5;
  struct Point {
    State x;
    double u;
  };
  for (const Point& pt : {Point{EquilibriumState(plant, kYsp), 0.0}, Point{away, 2.0}}) {
    const PlantLinearisation lin = LinearisePlant(plant, pt.x, pt.u);
    const Eigen::Vector4d scale(0.1, 0.1, plant.pP, plant.pP);
    Eigen::Matrix<double, 4, 5> fd;
    for (int j = 0; j < 4; ++j) {
      const double h = cbrt_eps * scale[j];
      State xp = pt.x, xm = pt.x;
      xp[j] += h;
      xm[j] -= h;
      fd.col(j) = (PlantDerivative(plant, xp, pt.u) - PlantDerivative(plant, xm, pt.u)) / (2 * h);
    }
    // u: one-sided at u = 0 (the u >= 0 branch); the flows are linear in u on each branch.
    const double hu = cbrt_eps;
    fd.col(4) =
        pt.u == 0.0
            ? State((PlantDerivative(plant, pt.x, hu) - PlantDerivative(plant, pt.x, 0.0)) / hu)
            : State((PlantDerivative(plant, pt.x, pt.u + hu) -
                     PlantDerivative(plant, pt.x, pt.u - hu)) /
                    (2 * hu));
    Eigen::Matrix<double, 4, 5> ad;
    ad << lin.J, lin.Bu;
    for (int i = 0; i < 4; ++i) {
      const double row_scale = ad.row(i).cwiseAbs().maxCoeff();
      EXPECT_LE((ad.row(i) - fd.row(i)).cwiseAbs().maxCoeff(), kFdTol * row_scale)
          << "row " << i << "\nAD " << ad.row(i) << "\nFD " << fd.row(i);
    }
  }
}

// LineariseForceLaw's AutoDiff row against central differences of the double-valued law.
void ExpectForceLawGainMatchesFiniteDifferences(const PlantParams& plant) {
  const double kFdTol = 1e-6;  // relative to the largest entry
  const double cbrt_eps = std::cbrt(std::numeric_limits<double>::epsilon());
  const ControllerOptions o;
  State x = EquilibriumState(plant, kYsp);
  x[kV] = 0.02;  // num_F > 0 well away from 0: one branch of InvertValve
  const ForceReference r{LoadForce(plant, kYsp, 0.0), 5.0};
  double u = 0.0;
  const Eigen::RowVector4d K = LineariseForceLaw(plant, o, x, r, &u);
  EXPECT_GT(u, 0.0);
  const Eigen::Vector4d scale(0.1, 0.1, plant.pP, plant.pP);
  const auto law = [&](const State& s) {
    return InvertValve(plant, s, ForceLawNumerator(plant, o, s, r));
  };
  Eigen::RowVector4d fd;
  for (int j = 0; j < 4; ++j) {
    const double h = cbrt_eps * scale[j];
    State xp = x, xm = x;
    xp[j] += h;
    xm[j] -= h;
    fd[j] = (law(xp) - law(xm)) / (2 * h);
  }
  const double Kscale = K.cwiseAbs().maxCoeff();
  for (int j = 0; j < 4; ++j) {
    EXPECT_NEAR(K[j], fd[j], kFdTol * Kscale) << "column " << j << " (F_S = " << plant.F_S << " N)";
  }
}

TEST(SampledModelTest, ForceLawGainMatchesCentralFiniteDifferences) {
  ExpectForceLawGainMatchesFiniteDifferences(DefaultPlant());
}

// With friction in the model the sampled law's nonlinear period prediction (RK4, secant) is
// differentiated too. Its residual lambda once deduced its return type: with T an AutoDiffScalar
// that is an expression referencing the lambda's dead locals, so K was read from freed stack
// (ASan with ASAN_OPTIONS=detect_stack_use_after_return=1: stack-use-after-return; in release K
// depended on what had used the stack before: NaN force gains in `bumpless verify` once every
// model took this path, issue 14).
TEST(SampledModelTest, ForceLawGainWithFrictionMatchesCentralFiniteDifferences) {
  PlantParams plant = DefaultPlant();
  plant.F_C = 20.0;
  plant.F_S = 25.0;
  ExpectForceLawGainMatchesFiniteDifferences(plant);
}

#if defined(__SANITIZE_ADDRESS__)
// The test above finds that bug only with ASan's fake stacks on: the sanitize build runs this
// executable's tests with detect_stack_use_after_return=1 (tests/CMakeLists.txt,
// STACK_USE_AFTER_RETURN, a test property over the sanitize test preset's ASAN_OPTIONS). The
// thread has a fake stack exactly when the option is on.
TEST(SampledModelTest, TheSanitizeBuildRunsTheseTestsWithAsanFakeStacks) {
  EXPECT_NE(__asan_get_current_fake_stack(), nullptr)
      << "ASAN_OPTIONS=" << (std::getenv("ASAN_OPTIONS") ? std::getenv("ASAN_OPTIONS") : "")
      << ": run through ctest, whose ASAN_OPTIONS has detect_stack_use_after_return=1";
}
#endif

TEST(SampledModelTest, InvalidInputThrowsNamingTheField) {
  PlantParams plant = DefaultPlant();
  plant.k = 0.0;
  try {
    AnalyseSampledForceLoop(plant, DefaultPlant(), ControllerOptions{}, kYsp);
    ADD_FAILURE() << "k = 0 accepted";
  } catch (const std::invalid_argument& e) {
    EXPECT_THAT(e.what(), HasSubstr("plant.k"));
  }
  ControllerOptions bad;
  bad.Ts = -1e-3;
  try {
    AnalyseSampledForceLoop(DefaultPlant(), DefaultPlant(), bad, kYsp);
    ADD_FAILURE() << "Ts < 0 accepted";
  } catch (const std::invalid_argument& e) {
    EXPECT_THAT(e.what(), HasSubstr("controller.Ts"));
  }
  try {
    AnalyseSampledForceLoop(DefaultPlant(), DefaultPlant(), ControllerOptions{}, 0.2);
    ADD_FAILURE() << "y_sp outside the stroke accepted";
  } catch (const std::invalid_argument& e) {
    EXPECT_THAT(e.what(), HasSubstr("y_sp"));
  }
  PlantParams bad_model = DefaultPlant();
  bad_model.M = -1.0;
  try {
    AnalyseSampledForceLoop(DefaultPlant(), bad_model, ControllerOptions{}, kYsp);
    ADD_FAILURE() << "model.M < 0 accepted";
  } catch (const std::invalid_argument& e) {
    EXPECT_THAT(e.what(), HasSubstr("model.M"));
  }
}

// Fields each valid, a loop the analysis cannot represent: b = 1e50 N s/m on M = 5.9 kg at Ts =
// 1 ms, a mode that decays within one period below double precision (its z pole is 0, s =
// -inf). Before, AnalyseSampledForceLoop returned "stable" with a NaN residual damping. Now both
// analyses throw a FieldError naming the plant and Phi_r. (b = 1e12 N s/m made Phi_r inf or NaN
// while the force law's linear solution was a Taylor series on Ts, which lost every digit past
// |A Ts| ~ 10; the law's scaling and squaring, controllers.h, decomposes it now.)
TEST(SampledModelTest, ALoopTheSamplingCannotRepresentThrowsNamingThePlant) {
  PlantParams plant = DefaultPlant();
  plant.b = 1e50;
  Validate(plant);  // each field is valid
  const auto expect_refused = [&](const auto& analyse, const char* what) {
    try {
      analyse();
      ADD_FAILURE() << what << ": b = 1e50 N s/m accepted";
    } catch (const FieldError& e) {
      EXPECT_EQ(e.path(), "plant") << what;
      EXPECT_THAT(e.what(), HasSubstr("poles are finite")) << what;
      EXPECT_THAT(e.what(), HasSubstr("Phi_r")) << what;
      std::printf("%s: %s\n", what, e.what());
    }
  };
  expect_refused([&] { AnalyseSampledForceLoop(plant, plant, ControllerOptions{}, kYsp); },
                 "AnalyseSampledForceLoop");
  expect_refused(
      [&] { AnalyseSampledLoop(plant, plant, ControllerOptions{}, kYsp, SampledLoop::kForce); },
      "AnalyseSampledLoop(force)");
}

// The reference of the conditioning sweep: the same J, Bu, K and Ts (the analysis's inputs), the
// ZOH and the poles in 100 decimal digits by another route: exp by a Taylor series on X / 2^q
// with |X / 2^q| <= 2^-10 (40 terms) and q squarings, unbalanced; Phi_r - I from it; its
// characteristic polynomial's real root by bisection, the other two from the deflated quadratic;
// s = log(1 + w) / Ts. Static valve (3 reduced poles).
using Real = boost::multiprecision::cpp_bin_float_100;
struct Cx {
  Real re, im;
};
struct ReferencePoles {
  std::array<std::complex<double>, 3> s;  // [1/s], slowest first
  double M_eff = 0.0, b_eff = 0.0;        // the header's pair rule [kg], [N s/m]
  bool pair = false;
};

ReferencePoles HighPrecisionPoles(const SampledLoopModel& m, const PlantParams& plant) {
  using Mat = std::array<std::array<Real, 5>, 5>;
  const auto multiply = [](const Mat& a, const Mat& b) {
    Mat c{};
    for (int i = 0; i < 5; ++i)
      for (int j = 0; j < 5; ++j)
        for (int k = 0; k < 5; ++k) c[i][j] += a[i][k] * b[k][j];
    return c;
  };
  const Real Ts = m.Ts;
  Mat X{};
  for (int i = 0; i < 4; ++i) {
    for (int j = 0; j < 4; ++j) X[i][j] = Real(m.plant_jacobian.J(i, j)) * Ts;
    X[i][4] = Real(m.plant_jacobian.Bu[i]) * Ts;
  }
  Real norm = 0;
  for (int i = 0; i < 5; ++i) {
    Real row = 0;
    for (int j = 0; j < 5; ++j) row += abs(X[i][j]);
    norm = std::max(norm, row);
  }
  int q = 10;
  while (norm > ldexp(Real(1), q - 10)) ++q;
  for (auto& row : X)
    for (Real& x : row) x = ldexp(x, -q);
  Mat E{}, term{};
  for (int i = 0; i < 5; ++i) term[i][i] = 1;
  for (int n = 1; n <= 40; ++n) {
    term = multiply(term, X);
    for (auto& row : term)
      for (Real& x : row) x /= n;
    for (int i = 0; i < 5; ++i)
      for (int j = 0; j < 5; ++j) E[i][j] += term[i][j];
  }
  for (int k = 0; k < q; ++k) {  // E <- E^2 + 2 E (E = exp - I)
    Mat sq = multiply(E, E);
    for (int i = 0; i < 5; ++i)
      for (int j = 0; j < 5; ++j) E[i][j] = sq[i][j] + 2 * E[i][j];
  }
  // Phi - I = (Ad - I) + Bd K in (y, v, p1, p2), reduced to (y, v, F): rows y, v, S (p1 - p2);
  // columns y, v and (d/dp1 - d/dp2) / (2 S) (Sigma held).
  Real Wf[4][4];
  for (int i = 0; i < 4; ++i)
    for (int j = 0; j < 4; ++j) Wf[i][j] = E[i][j] + E[i][4] * Real(m.K[j]);
  const Real S = plant.S;
  Real W[3][3];
  for (int j = 0; j < 3; ++j) {
    const auto col = [&](int i) { return j < 2 ? Wf[i][j] : (Wf[i][2] - Wf[i][3]) / (2 * S); };
    W[0][j] = col(0);
    W[1][j] = col(1);
    W[2][j] = S * (col(2) - col(3));
  }
  // det(w I - W) = w^3 + a2 w^2 + a1 w + a0.
  const Real a2 = -(W[0][0] + W[1][1] + W[2][2]);
  const Real a1 = W[0][0] * W[1][1] - W[0][1] * W[1][0] + W[0][0] * W[2][2] - W[0][2] * W[2][0] +
                  W[1][1] * W[2][2] - W[1][2] * W[2][1];
  const Real a0 = -(W[0][0] * (W[1][1] * W[2][2] - W[1][2] * W[2][1]) -
                    W[0][1] * (W[1][0] * W[2][2] - W[1][2] * W[2][0]) +
                    W[0][2] * (W[1][0] * W[2][1] - W[1][1] * W[2][0]));
  const auto p = [&](const Real& w) { return ((w + a2) * w + a1) * w + a0; };
  Real lo = -(1 + abs(a0) + abs(a1) + abs(a2)), hi = -lo;
  for (int it = 0; it < 1200; ++it) {
    const Real mid = (lo + hi) / 2;
    (p(mid) < 0 ? lo : hi) = mid;
  }
  const Real r = (lo + hi) / 2;
  const Real B = a2 + r, C = a1 + r * B;  // w^2 + B w + C
  const Real disc = B * B - 4 * C;
  std::array<Cx, 3> w;
  w[0] = Cx{r, 0};
  if (disc >= 0) {
    const Real big = -(B + (B >= 0 ? sqrt(disc) : -sqrt(disc))) / 2;
    w[1] = Cx{big, 0};
    w[2] = Cx{C / big, 0};
  } else {
    w[1] = Cx{-B / 2, sqrt(-disc) / 2};
    w[2] = Cx{-B / 2, -sqrt(-disc) / 2};
  }
  ReferencePoles out;
  std::array<Cx, 3> s;
  for (int i = 0; i < 3; ++i) {
    const Real re = 1 + w[i].re, im = w[i].im;
    s[i] = Cx{log(re * re + im * im) / 2 / Ts, atan2(im, re) / Ts};
  }
  std::sort(s.begin(), s.end(), [](const auto& x, const auto& y) {
    return x.re * x.re + x.im * x.im < y.re * y.re + y.im * y.im;
  });
  for (int i = 0; i < 3; ++i) {
    out.s[static_cast<std::size_t>(i)] = {static_cast<double>(s[static_cast<std::size_t>(i)].re),
                                          static_cast<double>(s[static_cast<std::size_t>(i)].im)};
  }
  // The pair: the slowest with its conjugate, or with the next real pole.
  int partner = -1;
  for (int i = 1; i < 3 && partner < 0; ++i) {
    const Cx& si = s[static_cast<std::size_t>(i)];
    if (s[0].im != 0 ? abs(si.im + s[0].im) <= 1e-30 * abs(s[0].im) : si.im == 0) {
      partner = i;
    }
  }
  out.pair = partner > 0;
  if (out.pair) {
    const Cx& s1 = s[0];
    const Cx& s2 = s[static_cast<std::size_t>(partner)];
    const Real product = s1.re * s2.re - s1.im * s2.im;
    const Real M = Real(plant.k) / product;
    out.M_eff = static_cast<double>(M);
    out.b_eff = static_cast<double>(-(s1.re + s2.re) * M);
  }
  return out;
}

// Issue 14: from b = 1e12 N s/m the analysis returned finite but meaningless figures (the slow
// pole -3.7e-6 1/s against the true -1.0e-9 at b = 1e12; M_eff 0.0013 kg at b = 1e20). Over b = 1
// ... 1e20 N s/m and extremes of k and M, every figure it returns holds kSampledPoleTolerance
// (each pole, relative) against the 100-digit reference, 3 kSampledPoleTolerance for M_eff and
// b_eff, or it throws a FieldError naming the plant. Its own error estimate bounds the error.
TEST(SampledModelTest, ConditioningSweepIsAccurateOrRefused) {
  struct Case {
    double b, k, M;
  };
  std::vector<Case> cases;
  for (double b : {1.0, 10.0, 100.0, 153.6, 1e3, 1e4, 3e4, 1e5, 1e6, 1e8, 1e10, 1e12, 1e13, 1e14,
                   1e15, 1e16, 1e17, 1e18, 1e20}) {
    cases.push_back({b, 1000.0, 5.9});
  }
  for (double k : {1e-3, 1.0, 1e6, 1e8}) {
    for (double b : {100.0, 1e12}) cases.push_back({b, k, 5.9});
  }
  for (double M : {1e-2, 1e4}) {
    for (double b : {100.0, 1e12}) cases.push_back({b, 1000.0, M});
  }
  int refused = 0;
  for (const Case& c : cases) {
    PlantParams plant = DefaultPlant();
    plant.b = c.b;
    plant.k = c.k;
    plant.M = c.M;
    SCOPED_TRACE(testing::Message()
                 << "b = " << c.b << " N s/m, k = " << c.k << " N/m, M = " << c.M << " kg");
    SampledResidualModel m;
    try {
      m = AnalyseSampledForceLoop(plant, plant, ControllerOptions{}, kYsp);
    } catch (const FieldError& e) {
      EXPECT_EQ(e.path(), "plant");
      EXPECT_THAT(e.what(), HasSubstr("resolved to"));
      std::printf("b = %g N s/m, k = %g N/m, M = %g kg: refused: %s\n", c.b, c.k, c.M, e.what());
      ++refused;
      // What the analysis resolves on the default bench (the header, "Conditioning").
      if (c.k == 1000.0 && c.M == 5.9) {
        EXPECT_GT(c.b, 1e15) << e.what();
      }
      continue;
    }
    const ReferencePoles ref = HighPrecisionPoles(m, plant);
    double worst = 0.0, worst_estimate = 0.0;
    for (int i = 0; i < 3; ++i) {
      const double error = std::abs(m.poles_s[i] - ref.s[static_cast<std::size_t>(i)]) /
                           std::abs(ref.s[static_cast<std::size_t>(i)]);
      EXPECT_LE(error, kSampledPoleTolerance) << "pole " << i << ": " << m.poles_s[i] << " against "
                                              << ref.s[static_cast<std::size_t>(i)];
      EXPECT_LE(error, std::max(m.poles_s_error[i], 1e-14))
          << "pole " << i << ": the estimate " << m.poles_s_error[i] << " is below the error";
      worst = std::max(worst, error);
      worst_estimate = std::max(worst_estimate, m.poles_s_error[i]);
    }
    ASSERT_EQ(m.mechanical_pair, ref.pair);
    if (ref.pair) {
      EXPECT_NEAR(m.load.M, ref.M_eff, 3.0 * kSampledPoleTolerance * std::abs(ref.M_eff));
      EXPECT_NEAR(m.load.b, ref.b_eff, 3.0 * kSampledPoleTolerance * std::abs(ref.b_eff));
    }
    std::printf(
        "b = %g N s/m, k = %g N/m, M = %g kg: s = %.6g%+.6gi, %.6g%+.6gi, %.6g%+.6gi 1/s, worst "
        "relative error %.2g (estimate %.2g), M_eff = %.6g kg (reference %.6g)\n",
        c.b, c.k, c.M, m.poles_s[0].real(), m.poles_s[0].imag(), m.poles_s[1].real(),
        m.poles_s[1].imag(), m.poles_s[2].real(), m.poles_s[2].imag(), worst, worst_estimate,
        m.load.M, ref.M_eff);
  }
  EXPECT_LT(refused, static_cast<int>(cases.size()));
}

TEST(SampledModelTest, SampledLoadGivesALongerDeadZoneThanThePaperModel) {
  // DESIGN.md section 3: a T_res computed from M is too short at 1 kHz without prediction.
  const PlantParams plant = DefaultPlant();
  const SampledResidualModel m =
      AnalyseSampledForceLoop(plant, plant, PaperControllerOptions(), kYsp);
  const ResidualTolerances tol{1e-5, 1e-4, 1e-3};
  const ResidualState x0{1e-3, 1e-2};
  const ConvergenceTime sampled = ExactConvergenceTime(m.load, tol, x0);
  const ConvergenceTime paper = ExactConvergenceTime(PaperResidualLoad(plant), tol, x0);
  ASSERT_TRUE(sampled.ok()) << sampled.message;
  ASSERT_TRUE(paper.ok()) << paper.message;
  EXPECT_GT(sampled.T, 2.0 * paper.T);
}

}  // namespace
}  // namespace bumpless
