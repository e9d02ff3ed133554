// The Cramer-Rao lower bound on the standard deviation of M that data/logs/rig.csv allows
// (issue 16, acceptance "Equation error on data/logs/rig.csv: M within 1 %, the truth inside the
// CI"). rig.csv is 8 s at 1 kHz of the rig of data/logs/rig.toml (M = 5.9 kg, b = 140 N s/m,
// k = 2500 N/m, no dry friction, ra 0.9 x the rating) under position control, with the
// simulator's sensor model (core/simulator.h): white Gaussian noise, sigma_y = 1 um on the
// position, sigma_p = 0.1 bar on each chamber pressure, so the force F = S (p1 - p2) carries
// sigma_F = S sqrt(2) sigma_p = 17.8 N per sample. The bounds use these stated levels, not
// the residuals, and the excitation actually in the log (its true a and v columns, which
// `bumpless simulate` logs).
//
// 1. Equation-error data, the motion known exactly: F_i = M (a_i + g) + b v_i + k y_i + c +
//    e_i, e_i ~ N(0, sigma_F^2). Linear Gaussian, so the Fisher information is X^T X / sigma_F^2
//    and least squares attains the bound. No estimator that uses the mechanical equation alone
//    can do better: not knowing the motion only removes information.
// 2. Equation-error data as logged (errors in variables): the true position samples z are n
//    unknown nuisances, observed as y_i = z_i + n_i (sigma_y) and through the force,
//    F_i = M (D2 z)_i + b (D1 z)_i + k z_i + M g + c + e_i (D2, D1 central differences). The
//    bound on theta = (M, b, k, c) is the inverse of the Schur complement
//      I_theta = A_tt - A_tz A_zz^-1 A_zt,  A_zz = I / sigma_y^2 + L^T L / sigma_F^2,
//      A_tz = X^T L / sigma_F^2,  L = M D2 + b D1 + k I  (banded: a sparse LDL^T).
// 3. The full output-error problem (all channels y, p1, p2 and the full model driven by the
//    logged u): the Fisher information of multiple shooting with the stated sigmas, not scaled
//    by the residual variance (the (theta, theta) block of (J^T J)^-1 with the segment states
//    profiled out) at its solution. The soft continuity of multiple shooting leaves the segment
//    states a little freedom, so this is an upper estimate of the single-shooting bound, and it
//    is attained: it is the estimator's own classical interval.
//
// Measured (ctest -R CramerRao -V): SE(M) = 0.1073 kg (1.82 %) with the motion known, 0.1156 kg
// (1.96 %) as logged: both far above the 0.5 % at which "within 1 %" stops being a coin toss
// (95 % half-widths of 3.6 and 3.8 %). So M within 1 % on rig.csv is out of reach of any
// equation-error estimator: a measured floor of the log's force noise and excitation, not of
// the method. The bound scales as 1 / sqrt(T) (first half of the log: 1.408 x the whole's): a
// 95 % half-width of 1 % needs 8.03 s x (1.96 x 1.96 / 1)^2 = 118 s of the same program, 15
// repetitions of it (closed_loop_test checks M there: 5.896 kg +- 0.91 %). The full model does
// better only where it knows what the equation-error data does not: with the bulk modulus known
// (M, b, k, F_offset, ra free) SE(M) = 0.0135 kg (0.23 %), the hydraulic mode
// (omega^2 = 4 beta S^2 / (V M)) telling M; with beta free too it tells beta / M only, and
// SE(M) = 0.1039 kg (1.76 %), the equation-error floor (a little below it: the model predicts
// the motion from u); with V0 free instead of beta 0.1035 kg (1.75 %). Shooting's M within
// 0.2 % on this log rests on knowing beta and V0.
#include <cmath>
#include <cstddef>
#include <cstdio>
#include <string>
#include <vector>

#include <gtest/gtest.h>

#include <Eigen/Dense>
#include <Eigen/Sparse>

#include "bumpless/core/params.h"
#include "bumpless/identification/estimation.h"
#include "bumpless/io/log_reader.h"

namespace bumpless::identification {
namespace {

constexpr double kTruthM = 5.9;   // [kg] data/logs/rig.toml
constexpr double kSigmaY = 1e-6;  // [m] data/logs/rig.toml [simulation.noise]
constexpr double kSigmaP = 1e4;   // [Pa] data/logs/rig.toml [simulation.noise]
constexpr double kZ95 = 1.959963984540054;

// The rig of data/logs/rig.toml.
PlantParams RigPlant() {
  PlantParams p = DefaultPlant();
  p.k = 2500.0;
  p.b = 140.0;
  p.F_C = p.F_S = 0.0;
  p.ra = 3.0467781578016387e-8;
  return p;
}

struct RigLog {
  std::vector<double> t, y, v, a, F;  // [s], [m], [m/s] true, [m/s^2] true, [N] noisy
};

RigLog ReadRig() {
  io::LogReadOptions ro;
  // The true v and a in the places of v and u (the log struct has no acceleration).
  ro.columns = {{"t", "t", 0, 1.0, 0.0, "s"},
                {"y", "y", 0, 1.0, 0.0, "m"},
                {"v", "v", 0, 1.0, 0.0, "m/s"},
                {"F", "F", 0, 1.0, 0.0, "N"},
                {"u", "a", 0, 1.0, 0.0, "V"}};
  const Log log = io::ReadTextLog(BUMPLESS_DATA_DIR "/logs/rig.csv", ro);
  return {log.t, log.y, log.v, log.u, log.F};
}

// Regressor rows (a + g, v, y, 1) of samples [first, last).
Eigen::MatrixXd Regressors(const RigLog& r, std::size_t first, std::size_t last) {
  const double g = DefaultPlant().g;
  Eigen::MatrixXd X(static_cast<Eigen::Index>(last - first), 4);
  for (std::size_t i = first; i < last; ++i) {
    X.row(static_cast<Eigen::Index>(i - first)) << r.a[i] + g, r.v[i], r.y[i], 1.0;
  }
  return X;
}

double SigmaF() {
  return DefaultPlant().S * std::sqrt(2.0) * kSigmaP;
}

// Bound 1: the standard deviation of M with the motion known [kg].
double KnownMotionBound(const RigLog& r) {
  const Eigen::MatrixXd X = Regressors(r, 0, r.t.size());
  const Eigen::MatrixXd info = X.transpose() * X / (SigmaF() * SigmaF());
  return std::sqrt(info.inverse()(0, 0));
}

// Bound 2: errors in variables, the position samples as nuisances [kg].
double LoggedMotionBound(const RigLog& r, double M, double b, double k) {
  const auto n = static_cast<Eigen::Index>(r.t.size());
  const double dt = (r.t.back() - r.t.front()) / static_cast<double>(n - 1);
  const Eigen::Index m = n - 2;  // equations at the interior samples 1 ... n - 2
  std::vector<Eigen::Triplet<double>> entries;
  entries.reserve(static_cast<std::size_t>(3 * m));
  for (Eigen::Index i = 0; i < m; ++i) {
    entries.emplace_back(i, i, M / (dt * dt) - b / (2.0 * dt));
    entries.emplace_back(i, i + 1, -2.0 * M / (dt * dt) + k);
    entries.emplace_back(i, i + 2, M / (dt * dt) + b / (2.0 * dt));
  }
  Eigen::SparseMatrix<double> L(m, n);
  L.setFromTriplets(entries.begin(), entries.end());
  const double wF = 1.0 / (SigmaF() * SigmaF());
  Eigen::SparseMatrix<double> I(n, n);
  I.setIdentity();
  const Eigen::SparseMatrix<double> Azz =
      I * (1.0 / (kSigmaY * kSigmaY)) + Eigen::SparseMatrix<double>(L.transpose() * L) * wF;
  const Eigen::MatrixXd X = Regressors(r, 1, r.t.size() - 1);
  const Eigen::MatrixXd Azt = (L.transpose() * X) * wF;  // n x 4
  const Eigen::SimplicialLDLT<Eigen::SparseMatrix<double>> ldlt(Azz);
  EXPECT_EQ(ldlt.info(), Eigen::Success);
  const Eigen::MatrixXd schur = X.transpose() * X * wF - Azt.transpose() * ldlt.solve(Azt);
  return std::sqrt(schur.inverse()(0, 0));
}

TEST(CramerRaoTest, NoEquationErrorEstimatorCanPromiseMassWithin1PercentOnTheRigLog) {
  const RigLog r = ReadRig();
  ASSERT_GT(r.t.size(), 8000u);
  const double T = r.t.back() - r.t.front();
  const double known = KnownMotionBound(r);
  const double logged = LoggedMotionBound(r, kTruthM, 140.0, 2500.0);
  // The length of the same program for a 95 % half-width of 1 % (the bound ~ 1 / sqrt(T)).
  const double needed = T * std::pow(kZ95 * logged / (0.01 * kTruthM), 2.0);
  std::printf(
      "Cramer-Rao bound on M, rig.csv (%.2f s): motion known %.4f kg (%.2f %%), as logged "
      "(errors in variables) %.4f kg (%.2f %%); a 95 %% half-width of 1 %% needs %.0f s\n",
      T, known, 100.0 * known / kTruthM, logged, 100.0 * logged / kTruthM, needed);
  // Knowing the motion can only add information.
  EXPECT_GE(logged, known);
  // The floor: even with the motion known, the standard deviation of M is over 3 times the
  // 0.5 % at which a 1 % tolerance is two standard deviations.
  EXPECT_GT(known, 3.0 * 0.005 * kTruthM);
  EXPECT_NEAR(100.0 * known / kTruthM, 1.82, 0.02);
  EXPECT_NEAR(100.0 * logged / kTruthM, 1.96, 0.03);
  // 15 repetitions of the program (120.4 s, closed_loop_test) reach it, 14 do not.
  EXPECT_GT(needed, 14.0 * T);
  EXPECT_LT(needed, 15.0 * T);
}

// The bound is a property of the information, not of a particular estimator: on the log's
// first half it is sqrt(2) times larger (the excitation is spread evenly enough), the scaling
// the log-length figure above relies on.
TEST(CramerRaoTest, TheBoundScalesAsOneOverTheSquareRootOfTheLogLength) {
  const RigLog r = ReadRig();
  RigLog half;
  const std::size_t n = r.t.size() / 2;
  for (auto [from, to] :
       {std::pair{&r.t, &half.t}, std::pair{&r.y, &half.y}, std::pair{&r.v, &half.v},
        std::pair{&r.a, &half.a}, std::pair{&r.F, &half.F}}) {
    to->assign(from->begin(), from->begin() + static_cast<long>(n));
  }
  const double ratio = KnownMotionBound(half) / KnownMotionBound(r);
  std::printf("bound on M, first half / whole log: %.3f (sqrt 2 = 1.414)\n", ratio);
  EXPECT_NEAR(ratio, std::sqrt(2.0), 0.25);
}

// Bound 3: the full output-error problem on the same log (what the best estimator can do), with
// the bulk modulus known (the bench's value, which is the truth here) and free.
TEST(CramerRaoTest, TheFullModelResolvesMassWithin1PercentOnlyWhereTheBulkModulusIsKnown) {
  const Log log = io::ReadTextLog(BUMPLESS_DATA_DIR "/logs/rig.csv");
  auto bound = [&](std::vector<std::string> free) {
    ShootingOptions o;
    o.initial = RigPlant();
    o.free = std::move(free);
    o.sigma_y = kSigmaY;
    o.sigma_p = kSigmaP;
    o.scale_covariance_by_residual_variance = false;  // the stated noise: the Fisher information
    o.uncertainty.windows = 0;
    const IdentificationResult r = EstimateByShooting(log, o);
    EXPECT_TRUE(r.ok()) << r.BriefReport();
    const ParameterEstimate& M = r.Parameter("M");
    std::string names;
    for (const std::string& f : o.free) names += " " + f;
    std::printf(
        "Fisher bound on M, full model (multiple shooting,%s free): %.4f kg (%.3f %%); "
        "M %.4f\n",
        names.c_str(), M.std_error, 100.0 * M.std_error / kTruthM, M.value);
    EXPECT_LE(std::abs(M.value - kTruthM), kZ95 * M.std_error);  // the truth inside
    return M.std_error;
  };
  const RigLog r = ReadRig();
  const double known_motion = KnownMotionBound(r);
  // beta known: the hydraulic mode (omega^2 = 4 beta S^2 / (V M)) tells M.
  const double beta_known = bound({"M", "b", "k", "F_offset", "ra"});
  EXPECT_GT(beta_known, 0.0);
  EXPECT_LT(beta_known, 0.005 * kTruthM / 2.0);  // a 95 % half-width below 0.5 %
  // beta free: the mode tells beta / M only, and M is left with the force-against-motion
  // information, the equation-error floor (a little less: the model predicts the motion).
  const double beta_free = bound({"M", "b", "k", "F_offset", "ra", "beta"});
  EXPECT_GT(beta_free, 0.005 * kTruthM);
  EXPECT_NEAR(beta_free, known_motion, 0.1 * known_motion);
  // V0 free instead (the dead volumes of a real rig are not known either): the same.
  const double volume_free = bound({"M", "b", "k", "F_offset", "ra", "V0"});
  EXPECT_GT(volume_free, 0.005 * kTruthM);
}

}  // namespace
}  // namespace bumpless::identification
