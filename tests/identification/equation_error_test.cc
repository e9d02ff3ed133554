// Equation-error method: exact recovery on a noise-free log, identifiability diagnosis, options.
#include <algorithm>
#include <cmath>
#include <memory>
#include <numbers>
#include <stop_token>

#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include <Eigen/Dense>

#include "../validation_test_util.h"
#include "bumpless/core/validation.h"
#include "bumpless/identification/estimation.h"
#include "bumpless/io/log_reader.h"
#include "synthetic_log.h"

namespace bumpless::identification {
namespace {

// Acceptance: 0.5 %. The method's own error on this log is about 0.25 % on M (the remaining
// intersample ripple of the 10 kHz zero-order hold and the friction term evaluated on the
// filtered velocity); the other parameters are better than 0.1 %.
constexpr double kRelTol = 5e-3;

testing::SyntheticOptions NoiseFreeBench() {
  testing::SyntheticOptions so;
  so.plant = testing::AcceptanceBench();
  so.plant.F_offset = 50.0;  // a preload, so that its relative error means something
  so.sigma_y = 0.0;
  so.sigma_p = 0.0;
  so.duration = 10.0;
  // A 10 kHz loop logged at 1 kHz: with a 1 kHz ZOH loop the 250 Hz hydraulic mode makes the
  // force between samples differ from its samples and no equation-error method on point
  // samples can recover M (differentiator.h, "Limitation").
  so.control_per_sample = 10;
  return so;
}

TEST(EquationErrorTest, RecoversMassDampingStiffnessAndOffsetOnANoiseFreeLog) {
  const testing::SyntheticOptions so = NoiseFreeBench();
  const Log log = testing::MakeSyntheticLog(so);
  EquationErrorOptions o;
  o.initial = so.plant;  // friction F_C = F_S = 20 N, v_s, g and S: bench settings, fixed
  o.initial.M = 1.0;
  o.initial.b = 10.0;
  o.initial.k = 100.0;
  o.initial.F_offset = 0.0;
  o.free = {"M", "b", "k", "F_offset"};
  const IdentificationResult r = EstimateMechanical(log, o);
  ASSERT_EQ(r.status, IdentificationStatus::kConverged) << r.BriefReport();
  EXPECT_NEAR(r.Parameter("M").value, 5.9, kRelTol * 5.9) << r.BriefReport();
  EXPECT_NEAR(r.Parameter("b").value, 140.0, kRelTol * 140.0) << r.BriefReport();
  EXPECT_NEAR(r.Parameter("k").value, 2500.0, kRelTol * 2500.0) << r.BriefReport();
  EXPECT_NEAR(r.Parameter("F_offset").value, 50.0, kRelTol * 50.0) << r.BriefReport();
  EXPECT_LT(r.Channel("F").nrmse, 0.05);
  EXPECT_EQ(r.Parameter("k").unit, "N/m");
  EXPECT_DOUBLE_EQ(r.Parameter("k").initial, 100.0);
}

// The filter-window check (estimation.h) raises no false alarm where the filtered equation is
// consistent: sensor noise that is not fed back (the stand-in loop's controller reads the true
// state), a 10 kHz loop logged at 1 kHz, friction free. The estimate at m = 40 agrees with the one
// at m = 10 on every parameter, and the verdict is not moved by it.
TEST(EquationErrorTest, TheFilterCheckAgreesWhereTheNoiseIsNotFedBack) {
  testing::SyntheticOptions so = NoiseFreeBench();
  so.plant.F_C = so.plant.F_S = 0.0;
  so.sigma_y = 1e-6;
  so.sigma_p = 1e4;
  const Log log = testing::MakeSyntheticLog(so);
  EquationErrorOptions o;
  o.initial = so.plant;
  o.free = {"M", "b", "k", "F_offset"};
  const IdentificationResult r = EstimateMechanical(log, o);
  ASSERT_EQ(r.status, IdentificationStatus::kConverged) << r.BriefReport();
  const FilterCheck& c = r.filter_check;
  EXPECT_EQ(c.half_window, 40) << c.message;
  EXPECT_TRUE(c.consistent) << c.message;
  ASSERT_EQ(c.names.size(), 4u) << c.message;
  for (std::size_t j = 0; j < c.names.size(); ++j) {
    EXPECT_GT(c.limit[j], 0.0) << c.names[j];
    EXPECT_LE(std::abs(r.Parameter(c.names[j]).value - c.value[j]), c.limit[j]) << c.names[j];
    EXPECT_TRUE(r.Parameter(c.names[j]).filter_agree) << c.names[j];
  }
  EXPECT_THAT(r.adequacy.verdict, ::testing::Not(::testing::HasSubstr("filter window")));
  std::printf("filter check: %s\n", c.message.c_str());
  // Off with factor 0; a factor of 1 is refused naming the field.
  o.filter_check_factor = 0;
  EXPECT_EQ(EstimateMechanical(log, o).filter_check.half_window, 0);
  o.filter_check_factor = 1;
  EXPECT_THAT([&] { EstimateMechanical(log, o); },
              ::testing::ThrowsMessage<std::invalid_argument>(
                  ::testing::HasSubstr("EquationErrorOptions.filter_check_factor")));
}

TEST(EquationErrorTest, RecoversCoulombFrictionWithTheNonlinearStage) {
  testing::SyntheticOptions so = NoiseFreeBench();
  // A smoother friction sign (v_t = 5 mm/s). Friction is evaluated on the filtered velocity and
  // near reversals h(v_f) differs from the filtered h(v), which trades F_C against b (measured:
  // -4.5 % F_C, +4.6 % b here; -8 % / +8 % with the default 1 mm/s). This method is the
  // initial guess; multiple shooting recovers F_C within 0.1 % on such logs (shooting_test).
  so.plant.v_t = 5e-3;
  const Log log = testing::MakeSyntheticLog(so);
  EquationErrorOptions o;
  o.initial = DefaultPlant();
  o.initial.v_t = 5e-3;
  o.initial.F_offset = 0.0;
  o.free = {"M", "b", "k", "F_offset", "F_C"};
  o.static_equals_coulomb = true;
  const IdentificationResult r = EstimateMechanical(log, o);
  ASSERT_TRUE(r.ok()) << r.BriefReport();
  EXPECT_NEAR(r.Parameter("F_C").value, 20.0, 0.08 * 20.0) << r.BriefReport();
  EXPECT_NEAR(r.Parameter("b").value, 140.0, 0.08 * 140.0) << r.BriefReport();
  EXPECT_NEAR(r.Parameter("k").value, 2500.0, 0.005 * 2500.0) << r.BriefReport();
  EXPECT_NEAR(r.Parameter("M").value, 5.9, 0.005 * 5.9) << r.BriefReport();
}

TEST(EquationErrorTest, AStopRequestEndsTheEstimationCancelled) {
  // As shooting (shooting_test): a stop request before the call gives kCancelled and no
  // estimate, not a converged linear stage. (The stop_source on the heap: GCC 12 sanitize.)
  const testing::SyntheticOptions so = NoiseFreeBench();
  const Log log = testing::MakeSyntheticLog(so);
  EquationErrorOptions o;
  o.initial = DefaultPlant();
  o.free = {"M", "b", "k", "F_offset", "F_C"};
  o.static_equals_coulomb = true;
  ASSERT_TRUE(EstimateMechanical(log, o).ok());
  auto source = std::make_unique<std::stop_source>();
  source->request_stop();
  o.stop = source->get_token();
  const IdentificationResult r = EstimateMechanical(log, o);
  EXPECT_EQ(r.status, IdentificationStatus::kCancelled) << r.BriefReport();
  EXPECT_TRUE(r.parameters.empty());
  EXPECT_FALSE(r.ok());
}

TEST(EquationErrorTest, ReportsMassAndStiffnessAsNotIdentifiableOnAPureSine) {
  // y = A sin(w t): a = -w^2 y, so M a + k y = (k - M w^2) y and only k - M w^2 is determined.
  Log log;
  log.source = "sine";
  const double w = 2.0 * std::numbers::pi * 3.0;
  for (int i = 0; i < 4000; ++i) {
    const double t = 1e-3 * i;
    const double y = 0.01 * std::sin(w * t);
    log.t.push_back(t);
    log.u.push_back(0.0);
    log.y.push_back(y);
    log.F.push_back((2500.0 - 5.9 * w * w) * y + 140.0 * 0.01 * w * std::cos(w * t));
  }
  ValidateLog(log, 1e-6, 10);
  EquationErrorOptions o;
  o.initial.g = 0.0;
  o.free = {"M", "b", "k"};
  const IdentificationResult r = EstimateMechanical(log, o);
  EXPECT_EQ(r.status, IdentificationStatus::kNotIdentifiable) << r.BriefReport();
  EXPECT_EQ(r.not_identifiable, (std::vector<std::string>{"M", "k"})) << r.BriefReport();
  EXPECT_TRUE(r.Parameter("b").identifiable);
  EXPECT_EQ(r.message, "the log cannot resolve M, k (information matrix rank 2 of 3)");
  EXPECT_FALSE(r.adequacy.fits);
  EXPECT_THAT(r.adequacy.verdict, ::testing::HasSubstr("the log cannot resolve M, k"));
  EXPECT_THAT(r.adequacy.hint, ::testing::StartsWith("no excitation of M, k"));
}

TEST(EquationErrorTest, InvalidOptionsNameTheField) {
  EquationErrorOptions o;
  o.free = {"k", "ra"};
  EXPECT_EQ(FieldErrorOf(o),
            "EquationErrorOptions.free[1] | 'ra' cannot be estimated by this method (allowed: M, "
            "b, k, F_offset, F_C, "
            "F_S, v_s)");
  o.free = {"k"};
  o.sigma_F = -1.0;
  EXPECT_EQ(FieldErrorOf(o),
            "EquationErrorOptions.sigma_F | must be a finite number > 0 N (got -1)");
  Log log;
  EXPECT_THROW(EstimateMechanical(log, o), FieldError);
}

TEST(EquationErrorTest, RejectsALogTooShortForTheFreeParameters) {
  testing::SyntheticOptions so = NoiseFreeBench();
  so.duration = 0.05;
  so.control_per_sample = 1;
  const Log log = testing::MakeSyntheticLog(so);
  EquationErrorOptions o;
  o.free = {"M", "b", "k", "F_offset"};
  try {
    EstimateMechanical(log, o);
    FAIL() << "no error";
  } catch (const LogError& e) {
    EXPECT_STREQ(e.what(),
                 "synthetic: lines 1-50: 50 samples, but at least 103 are required for the "
                 "equation-error method with 4 free parameters and a 23-sample window");
  }
}

// Instrumental variables (issue 16, deliver 3) on data/logs/rig.csv: the project's 1 kHz closed
// loop with 1 um / 0.1 bar sensor noise fed back (truth in data/logs/rig.toml: M = 5.9 kg,
// b = 140 N s/m, k = 2500 N/m). Least squares takes the noise for motion: b +18 %, and the truth
// outside its robust interval. The reference y_d (logged by `bumpless simulate`) as instrument
// removes that bias: b +1.0 %, k +0.03 %, every truth inside its robust 95 % interval. M is not
// within 1 %: the reference's slow moves carry little information on M (robust interval about
// +-30 %; multiple shooting gets it from the hydraulic mode with beta and V0 known, 5.908 kg
// [5.882, 5.935], `bumpless identify data/logs/rig.csv --free M,b,k,F_offset,ra`).
TEST(EquationErrorTest, TheReferenceAsInstrumentRemovesTheNoiseBiasOnANoisyClosedLoopLog) {
  const Log log = io::ReadTextLog(BUMPLESS_DATA_DIR "/logs/rig.csv");
  io::LogReadOptions ro;
  ro.columns = {{"t", "t", 0, 1.0, 0.0, "s"}, {"y", "y_d", 0, 1.0, 0.0, "m"}};
  const Log reference = io::ReadTextLog(BUMPLESS_DATA_DIR "/logs/rig.csv", ro);
  EquationErrorOptions o;
  o.initial = DefaultPlant();
  o.free = {"M", "b", "k", "F_offset"};
  o.uncertainty.windows = 0;
  const IdentificationResult ls = EstimateMechanical(log, o);
  o.reference = reference.y;
  const IdentificationResult iv = EstimateMechanical(log, o);
  ASSERT_EQ(ls.status, IdentificationStatus::kConverged) << ls.BriefReport();
  ASSERT_EQ(iv.status, IdentificationStatus::kConverged) << iv.BriefReport();
  const double truth_M = 5.9, truth_b = 140.0, truth_k = 2500.0;
  auto inside = [](const ParameterEstimate& p, double truth) {
    return p.robust_ci_lower <= truth && truth <= p.robust_ci_upper;
  };
  // The bias is there without the instrument.
  EXPECT_GT(ls.Parameter("b").value, 1.1 * truth_b) << ls.BriefReport();
  EXPECT_FALSE(inside(ls.Parameter("b"), truth_b)) << ls.BriefReport();
  EXPECT_FALSE(inside(ls.Parameter("M"), truth_M)) << ls.BriefReport();
  // And gone with it.
  EXPECT_NEAR(iv.Parameter("b").value, truth_b, 0.015 * truth_b) << iv.BriefReport();
  EXPECT_NEAR(iv.Parameter("k").value, truth_k, 0.01 * truth_k) << iv.BriefReport();
  EXPECT_TRUE(inside(iv.Parameter("b"), truth_b)) << iv.BriefReport();
  EXPECT_TRUE(inside(iv.Parameter("k"), truth_k)) << iv.BriefReport();
  EXPECT_TRUE(inside(iv.Parameter("M"), truth_M)) << iv.BriefReport();
  std::printf(
      "least squares: M %.4g b %.4g k %.5g; reference IV: M %.4g [%.4g, %.4g] b %.4g k %.5g\n",
      ls.Parameter("M").value, ls.Parameter("b").value, ls.Parameter("k").value,
      iv.Parameter("M").value, iv.Parameter("M").robust_ci_lower, iv.Parameter("M").robust_ci_upper,
      iv.Parameter("b").value, iv.Parameter("k").value);
}

// The instrumental-variable estimates stream their rows (equation_error.cc: a blocked QR of
// [Z J rhs], then a second pass for the residual; no N x n matrix, issue 16 long logs). Against
// the two-stage least squares written out densely here on data/logs/rig.csv (no dry friction,
// so the model is M (a + g) + b v + k y + F_offset, linear; the force filtered like y): the same
// estimates (relative to the larger of value and standard error) and classical standard errors
// to 1e-9 relative, for the reference and the lagged
// instruments. (Against the dense implementation this replaced, on rig.csv through the CLI:
// estimates within 3e-10, robust standard errors within 6e-10, --iv-reference --zoh and
// --iv-lag 60.)
TEST(EquationErrorTest, TheStreamedInstrumentalEstimateIsTheDenseTwoStageLeastSquares) {
  const Log log = io::ReadTextLog(BUMPLESS_DATA_DIR "/logs/rig.csv");
  io::LogReadOptions ro;
  ro.columns = {{"t", "t", 0, 1.0, 0.0, "s"}, {"y", "y_d", 0, 1.0, 0.0, "m"}};
  const std::vector<double> reference = io::ReadTextLog(BUMPLESS_DATA_DIR "/logs/rig.csv", ro).y;
  ASSERT_EQ(log.F.size(), log.size());
  EquationErrorOptions o;
  o.initial = DefaultPlant();
  o.free = {"M", "b", "k", "F_offset"};
  o.uncertainty.windows = 0;
  o.filter_check_factor = 0;
  o.sampling_check = false;
  o.discontinuities.detect = false;
  const double g = o.initial.g;
  const Derivatives y = Differentiate(log.y, log.dt, o.differentiator);
  const Derivatives f = Differentiate(log.F, log.dt, o.differentiator);
  const Derivatives r = Differentiate(reference, log.dt, o.differentiator);
  for (const int lag : {0, 60}) {
    SCOPED_TRACE(lag == 0 ? "reference instrument" : "instruments lagged by 60 samples");
    EquationErrorOptions iv = o;
    if (lag == 0) {
      iv.reference = reference;
    } else {
      iv.instrument_lag = lag;
    }
    const IdentificationResult streamed = EstimateMechanical(log, iv);
    ASSERT_EQ(streamed.status, IdentificationStatus::kConverged) << streamed.BriefReport();
    const std::size_t first = y.first + static_cast<std::size_t>(lag), last = y.last;
    const auto N = static_cast<Eigen::Index>(last - first);
    Eigen::MatrixXd X(N, 4), Z(N, 4);
    Eigen::VectorXd F(N);
    for (Eigen::Index row = 0; row < N; ++row) {
      const std::size_t i = first + static_cast<std::size_t>(row);
      X.row(row) << y.ddx[i] + g, y.dx[i], y.x[i], 1.0;
      if (lag == 0) {
        Z.row(row) << r.ddx[i] + g, r.dx[i], r.x[i], 1.0;
      } else {
        const std::size_t j = i - static_cast<std::size_t>(lag);
        Z.row(row) << y.ddx[j] + g, y.dx[j], y.x[j], 1.0;
      }
      F[row] = f.x[i];
    }
    const Eigen::MatrixXd Xh = Z * (Z.transpose() * Z).ldlt().solve(Z.transpose() * X);
    const Eigen::MatrixXd A = Xh.transpose() * X;
    const Eigen::VectorXd theta = A.fullPivLu().solve(Xh.transpose() * F);
    const Eigen::VectorXd e = F - X * theta;
    const double s2 = e.squaredNorm() / static_cast<double>(N - 4);
    const Eigen::MatrixXd C = s2 * (Xh.transpose() * Xh).inverse();
    ASSERT_EQ(streamed.samples_used, static_cast<std::size_t>(N));
    const char* names[] = {"M", "b", "k", "F_offset"};
    for (int j = 0; j < 4; ++j) {
      const ParameterEstimate& p = streamed.Parameter(names[j]);
      // Relative to the larger of the value and its standard error: F_offset under the lagged
      // instruments is 2.9 N with a standard error of about 13 N (differences of 8e-9 N, the
      // dense normal equations' rounding).
      const double scale = std::max(std::abs(theta[j]), std::sqrt(C(j, j)));
      EXPECT_NEAR(p.value, theta[j], 1e-9 * scale) << names[j];
      EXPECT_NEAR(p.std_error, std::sqrt(C(j, j)), 1e-9 * std::sqrt(C(j, j))) << names[j];
      EXPECT_GT(p.robust_std_error, 0.0) << names[j];
    }
  }
}

// The window check of the reference IV: each window gets the reference's samples of that window.
// It got the whole record's, and the estimate threw "EquationErrorOptions.reference: 8026
// samples, the log .../rig.csv has 2006" under the default 4 windows. A window's estimate is the
// estimate on that window alone.
// The floor of any estimate that regresses the logged force on the motion of data/logs/rig.csv
// (8 s at 1 kHz, 0.1 bar pressure noise: about 14 N of white noise on F = S (p1 - p2)), measured
// with the motion known exactly: the raw force samples against the log's true a and v columns
// (`bumpless simulate` logs them), F_i = M (a_i + g) + b v_i + k y_i + c. Least squares is
// unbiased and efficient here (white noise, regressors exact and not answering the noise at
// t_i), and its 95 % half-width on M is +-3.6 %: M within 1 % on this log cannot be promised
// by the equation-error method (any estimator of it carries this noise and more). The
// Cramer-Rao bound with the stated sensor noise, with the motion known and as logged, is
// cramer_rao_test: 1.82 % and 1.96 % standard deviation, 118 s of log for a 95 % half-width of
// 1 %. Multiple shooting gets below it from the pressure dynamics and the logged command, with
// beta and V0 known (M 5.908 kg [5.882, 5.935] on this log, `bumpless identify
// data/logs/rig.csv --free M,b,k,F_offset,ra`; with beta free its bound is the same floor).
TEST(EquationErrorTest, TheForceNoiseOfTheRigLogLeavesMassAFloorAbove1Percent) {
  io::LogReadOptions ro;
  ro.columns = {{"t", "t", 0, 1.0, 0.0, "s"},
                {"y", "y", 0, 1.0, 0.0, "m"},
                {"v", "v", 0, 1.0, 0.0, "m/s"},
                {"F", "F", 0, 1.0, 0.0, "N"},
                {"u", "a", 0, 1.0, 0.0, "V"}};  // the true acceleration [m/s^2], in u's place
  const Log log = io::ReadTextLog(BUMPLESS_DATA_DIR "/logs/rig.csv", ro);
  const auto n = static_cast<Eigen::Index>(log.size());
  ASSERT_GT(n, 8000);
  const double g = DefaultPlant().g;
  Eigen::MatrixXd X(n, 4);
  Eigen::VectorXd F(n);
  for (Eigen::Index i = 0; i < n; ++i) {
    const auto j = static_cast<std::size_t>(i);
    X.row(i) << log.u[j] + g, log.v[j], log.y[j], 1.0;
    F[i] = log.F[j];
  }
  const Eigen::VectorXd theta = X.colPivHouseholderQr().solve(F);
  const double s2 = (F - X * theta).squaredNorm() / static_cast<double>(n - 4);
  const Eigen::MatrixXd C = s2 * (X.transpose() * X).inverse();
  const double M = theta[0], half_width = 1.959963984540054 * std::sqrt(C(0, 0));
  const double truth_M = 5.9;  // data/logs/rig.toml
  std::printf(
      "raw F on the true a, v of rig.csv: M %.4g kg +- %.3g (%.2f %%), F noise %.3g N; "
      "M within 1 %% needs about %.0f s of log\n",
      M, half_width, 100.0 * half_width / truth_M, std::sqrt(s2),
      8.0 * std::pow(half_width / (0.01 * truth_M), 2.0));
  EXPECT_LE(std::abs(M - truth_M), half_width);                       // the truth inside
  EXPECT_GT(half_width, 0.03 * truth_M);                              // the floor: well above 1 %
  EXPECT_NEAR(std::sqrt(s2), 1.2566e-3 * std::sqrt(2.0) * 1e4, 1.5);  // S sqrt(2) sigma_p
}

TEST(EquationErrorTest, TheReferenceIVWindowCheckGivesEachWindowItsPartOfTheReference) {
  const Log log = io::ReadTextLog(BUMPLESS_DATA_DIR "/logs/rig.csv");
  io::LogReadOptions ro;
  ro.columns = {{"t", "t", 0, 1.0, 0.0, "s"}, {"y", "y_d", 0, 1.0, 0.0, "m"}};
  EquationErrorOptions o;
  o.initial = DefaultPlant();
  o.free = {"M", "b", "k", "F_offset"};
  o.reference = io::ReadTextLog(BUMPLESS_DATA_DIR "/logs/rig.csv", ro).y;
  o.uncertainty.windows = 4;
  IdentificationResult iv;
  ASSERT_NO_THROW(iv = EstimateMechanical(log, o));
  ASSERT_EQ(iv.status, IdentificationStatus::kConverged) << iv.BriefReport();
  const WindowCheck& w = iv.window_check;
  ASSERT_EQ(w.windows, 4) << w.message;
  ASSERT_EQ(w.estimates.size(), 4u) << w.message;
  // Window 2 by hand: its samples, its part of the reference, started from the full estimate.
  const WindowEstimate& e = w.estimates[2];
  Log part = log;
  auto cut = [&](auto& v) {
    if (v.empty()) return;
    v.assign(v.begin() + static_cast<long>(e.first), v.begin() + static_cast<long>(e.last));
  };
  cut(part.t), cut(part.u), cut(part.y), cut(part.v), cut(part.p1), cut(part.p2), cut(part.F);
  cut(part.line);
  EquationErrorOptions alone = o;
  cut(alone.reference);
  alone.uncertainty.windows = 0;
  alone.initial = iv.plant;
  for (const ParameterEstimate& p : iv.parameters) {
    if (p.free) alone.bounds[p.name] = p.bounds;
  }
  const IdentificationResult direct = EstimateMechanical(part, alone);
  EXPECT_EQ(e.status, direct.status);
  for (std::size_t j = 0; j < w.names.size(); ++j) {
    EXPECT_EQ(e.value[j], direct.Parameter(w.names[j]).value) << w.names[j];
  }
  std::printf("reference IV, 4 windows: %s\n", w.message.c_str());
}

TEST(EquationErrorTest, AReferenceOfTheWrongLengthIsRejectedNamingTheField) {
  const Log log = io::ReadTextLog(BUMPLESS_DATA_DIR "/logs/rig.csv");
  EquationErrorOptions o;
  o.initial = DefaultPlant();
  o.reference.assign(log.size() - 1, 0.0);
  EXPECT_THAT([&] { EstimateMechanical(log, o); },
              ::testing::ThrowsMessage<std::invalid_argument>(
                  ::testing::HasSubstr("EquationErrorOptions.reference")));
  o.reference.assign(log.size(), 0.0);
  o.free = {"M", "b", "k", "v_s"};
  EXPECT_THAT([&] { EstimateMechanical(log, o); }, ::testing::ThrowsMessage<std::invalid_argument>(
                                                       ::testing::HasSubstr("v_s cannot be free")));
}

// Past-sample instruments (estimation.h, "Past-sample instruments"): on the noise-free bench
// log they estimate what least squares does (no noise to remove), and their options are checked
// naming the field. The noisy fed-back loop: ClosedLoopTest.PastSampleInstrumentsOverSeeds.
TEST(EquationErrorTest, PastSampleInstrumentsRecoverTheNoiseFreeBench) {
  const testing::SyntheticOptions so = NoiseFreeBench();
  const Log log = testing::MakeSyntheticLog(so);
  EquationErrorOptions o;
  o.initial = so.plant;
  o.free = {"M", "b", "k", "F_offset"};
  o.past_instruments = 8;
  o.uncertainty.windows = 0;
  // A noise-free log has a zero MAD, so its second differences read as joints (log.h): one record.
  o.discontinuities.detect = false;
  const IdentificationResult r = EstimateMechanical(log, o);
  ASSERT_EQ(r.status, IdentificationStatus::kConverged) << r.BriefReport();
  EXPECT_NEAR(r.Parameter("M").value, so.plant.M, 2.0 * kRelTol * so.plant.M) << r.BriefReport();
  EXPECT_NEAR(r.Parameter("b").value, so.plant.b, kRelTol * so.plant.b) << r.BriefReport();
  EXPECT_NEAR(r.Parameter("k").value, so.plant.k, kRelTol * so.plant.k) << r.BriefReport();

  EquationErrorOptions bad = o;
  bad.past_instruments = -1;
  EXPECT_EQ(FieldErrorOf(bad),
            "EquationErrorOptions.past_instruments | must be >= 0 lags (got -1)");
  bad.past_instruments = 65;
  EXPECT_EQ(FieldErrorOf(bad), "EquationErrorOptions.past_instruments | at most 64 lags (got 65)");
  bad.past_instruments = 8;
  bad.instrument_lag = 30;
  EXPECT_EQ(FieldErrorOf(bad),
            "EquationErrorOptions.past_instruments | give one instrument: the reference, a lag or "
            "the past samples");
}

}  // namespace
}  // namespace bumpless::identification
