// Tests of the sampled-data residual model (DESIGN.md section 3): the apparent added mass in
// the paper's configuration, its removal by the half-sample velocity prediction, the
// continuous limit, the exactness of the (y, v, F) reduction, and the automatic derivatives
// against finite differences.
#include "bumpless/core/sampled_model.h"

#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <limits>
#include <stdexcept>
#include <string>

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
