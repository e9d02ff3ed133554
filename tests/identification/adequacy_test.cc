// The robust interval (HAC), the window-consistency check, estimates at a bound and the
// adequacy verdict, on synthetic logs whose truth is known.
#include <cmath>
#include <cstdio>
#include <random>
#include <string>
#include <vector>

#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include "../validation_test_util.h"
#include "bumpless/core/validation.h"
#include "bumpless/identification/estimation.h"
#include "synthetic_log.h"
#include "checks.h"
#include "uncertainty.h"

namespace bumpless::identification {
namespace {

using ::testing::HasSubstr;
using ::testing::Not;
using ::testing::StartsWith;

// Scores of T blocks, n = 2 components, AR(1) with coefficient rho, unit innovations.
Eigen::MatrixXd Ar1Scores(int T, double rho, std::uint64_t seed) {
  std::mt19937_64 rng(seed);
  std::normal_distribution<double> z(0.0, 1.0);
  Eigen::MatrixXd g(T, 2);
  Eigen::RowVector2d x(0.0, 0.0);
  for (int t = 0; t < T; ++t) {
    x = rho * x + Eigen::RowVector2d(z(rng), z(rng));
    g.row(t) = x;
  }
  return g;
}

TEST(HacTest, MatchesTheLongRunVarianceOfIidAndAr1Scores) {
  // With information I = 1 the sandwich is the long-run variance of the summed scores:
  // T / (1 - rho^2) * (1 + rho) / (1 - rho) ... per block, i.e. T (1 + rho) / ((1 - rho)
  // (1 - rho^2)) = T / (1 - rho)^2 for unit innovations. Bartlett with an estimated bandwidth
  // is biased low by O(S / T) and O(1 / S); 25 % covers both at T = 4000.
  constexpr int T = 4000;
  const Eigen::MatrixXd I = Eigen::MatrixXd::Identity(2, 2);
  for (double rho : {0.0, 0.5, 0.8}) {
    double sum = 0.0;
    int S = 0;
    for (std::uint64_t seed = 1; seed <= 20; ++seed) {
      const Eigen::MatrixXd C = internal::HacCovariance(I, Ar1Scores(T, rho, seed), 0, &S);
      sum += 0.5 * (C(0, 0) + C(1, 1));
    }
    const double expected = T / ((1.0 - rho) * (1.0 - rho));
    EXPECT_NEAR(sum / 20.0 / expected, 1.0, 0.25) << "rho " << rho << ", bandwidth " << S;
    if (rho == 0.0) {
      EXPECT_LE(S, 20);
    }
    if (rho == 0.8) {
      EXPECT_GE(S, 10);
    }
  }
  // A given bandwidth is used as given.
  int used = 0;
  internal::HacCovariance(I, Ar1Scores(100, 0.5, 1), 7, &used);
  EXPECT_EQ(used, 7);
}

testing::SyntheticOptions Bench(double k, double duration, std::uint64_t seed) {
  testing::SyntheticOptions so;
  so.plant = testing::AcceptanceBench();
  so.plant.F_C = so.plant.F_S = 0.0;
  so.plant.k = k;
  so.duration = duration;
  so.sigma_y = 1e-6;
  so.sigma_p = 1e3;
  so.seed = seed;
  so.control_per_sample = 10;  // no sampled-data effect: this file tests the checks
  return so;
}

EquationErrorOptions MechanicalOptions(const PlantParams& plant) {
  EquationErrorOptions o;
  o.initial = plant;
  o.initial.k = 1000.0;
  o.initial.b = 100.0;
  o.free = {"M", "b", "k", "F_offset"};
  o.differentiator.half_window = 25;
  // A 10 kHz loop logged at 1 kHz: the sample kernel is right and the ZOH average is not (M +21
  // %), so the force-sampling check does not apply (estimation.h).
  o.sampling_check = false;
  return o;
}

TEST(WindowCheckTest, AStationaryLogAgreesAndAStiffnessStepDoesNot) {
  // Stationary logs: the check is a 95 % test (Bonferroni over the 4 parameters), so a false
  // alarm is allowed now and then; over 8 noise realisations at most 2 (P about 6 % at 5 %).
  int alarms = 0;
  for (std::uint64_t seed = 1; seed <= 8; ++seed) {
    const Log steady = testing::MakeSyntheticLog(Bench(2500.0, 16.0, seed));
    const IdentificationResult r =
        EstimateMechanical(steady, MechanicalOptions(Bench(2500.0, 1, 1).plant));
    ASSERT_EQ(r.status, IdentificationStatus::kConverged) << r.BriefReport();
    EXPECT_EQ(r.window_check.windows, 4);
    ASSERT_EQ(r.window_check.estimates.size(), 4u);
    for (const ParameterEstimate& p : r.parameters) {
      EXPECT_GE(p.robust_std_error, p.std_error) << p.name;
      EXPECT_LE(p.robust_ci_lower, p.value) << p.name;
    }
    if (!r.window_check.consistent) {
      ++alarms;
      EXPECT_FALSE(r.adequacy.fits);
      continue;
    }
    EXPECT_EQ(r.window_check.message, "the 4 windows agree within their robust intervals");
    EXPECT_TRUE(r.adequacy.fits) << r.adequacy.verdict;
    EXPECT_TRUE(r.trusted());
    for (const ParameterEstimate& p : r.parameters) EXPECT_TRUE(p.windows_agree) << p.name;
  }
  EXPECT_LE(alarms, 2);

  // The same run, its second half on a load 60 % stiffer (a joined record).
  Log step = testing::MakeSyntheticLog(Bench(2500.0, 8.0, 3));
  const Log stiff = testing::MakeSyntheticLog(Bench(4000.0, 8.0, 4));
  const double t0 = step.t.back() + step.dt;
  const std::size_t first_of_stiff = step.size();
  for (std::size_t i = 0; i < stiff.size(); ++i) {
    step.t.push_back(t0 + stiff.t[i]);
    step.u.push_back(stiff.u[i]);
    step.y.push_back(stiff.y[i]);
    step.p1.push_back(stiff.p1[i]);
    step.p2.push_back(stiff.p2[i]);
    step.y_d.push_back(stiff.y_d[i]);
  }
  ValidateLog(step, 1e-6, 10);
  // The joint is found (the second run starts at rest where the first moves: log.h,
  // "Discontinuities"); equation error would refuse the log for it. This test is about the
  // window check on a parameter step, so the log is taken as one record here.
  const std::vector<Discontinuity> joints = FindDiscontinuities(step);
  ASSERT_EQ(joints.size(), 1u);
  EXPECT_EQ(joints[0].sample, first_of_stiff);
  EquationErrorOptions o = MechanicalOptions(Bench(2500.0, 1, 1).plant);
  o.discontinuities.detect = false;
  o.uncertainty.windows = 2;
  const IdentificationResult s = EstimateMechanical(step, o);
  ASSERT_EQ(s.window_check.estimates.size(), 2u) << s.window_check.message;
  EXPECT_FALSE(s.window_check.consistent);
  // k's halves disagree; and the whole record's M and F_offset, which the joined record bends,
  // are disjoint from both halves' intervals (estimation.h, "Intervals the windows contradict").
  EXPECT_THAT(s.window_check.message, StartsWith("the windows disagree on M (the whole record's "
                                                 "robust 95 % ["));
  EXPECT_THAT(s.window_check.message, HasSubstr(", k (Q = "));
  EXPECT_FALSE(s.Parameter("k").windows_agree);
  EXPECT_THAT(s.Parameter("k").robust_ci_contradicted, StartsWith("windows disagree: "));
  EXPECT_EQ(s.Parameter("k").ci_contradicted, s.Parameter("k").robust_ci_contradicted);
  EXPECT_FALSE(s.Parameter("M").windows_agree);
  EXPECT_NEAR(s.window_check.estimates[0].value[2], 2500.0, 50.0);  // k of the first half
  EXPECT_NEAR(s.window_check.estimates[1].value[2], 4000.0, 80.0);
  EXPECT_FALSE(s.adequacy.fits);
  EXPECT_THAT(s.adequacy.verdict, HasSubstr("the windows disagree on M ("));
  EXPECT_THAT(s.adequacy.verdict, HasSubstr(", k (Q = "));
  EXPECT_THAT(s.adequacy.hint, StartsWith("the record is not stationary"));
  EXPECT_FALSE(s.trusted());
}

// A window that does not resolve a parameter (no robust error: a hold, say) cannot contradict
// the others: it is listed and left out of Q_j, whose limit then has K_j - 1 degrees of freedom;
// a failed window still fails the check.
TEST(WindowCheckTest, AWindowThatDoesNotResolveAParameterIsNotCompared) {
  auto window = [](double k, double s_k, double b, double s_b, IdentificationStatus status) {
    WindowEstimate e;
    e.status = status;
    e.value = {k, b};
    e.robust_std_error = {s_k, s_b};
    return e;
  };
  IdentificationResult r;
  r.parameters.resize(2);
  r.parameters[0].name = "k";
  r.parameters[1].name = "b";
  WindowCheck c;
  c.windows = 3;
  c.names = {"k", "b"};
  c.estimates = {window(2500.0, 10.0, 140.0, 2.0, IdentificationStatus::kConverged),
                 window(0.0, 0.0, 141.0, 2.0, IdentificationStatus::kNotIdentifiable),
                 window(2510.0, 10.0, 139.0, 2.0, IdentificationStatus::kConverged)};
  internal::CompareWindows(&c, &r);
  EXPECT_TRUE(c.consistent) << c.message;
  EXPECT_EQ(c.compared, (std::vector<int>{2, 3}));
  EXPECT_NEAR(c.q[0], 0.5, 1e-12);          // (10 / sqrt(2 * 100))^2
  EXPECT_NEAR(c.q_limit[0], 5.0239, 1e-3);  // chi^2_1 quantile at 1 - 0.05 / 2
  EXPECT_THAT(c.message, HasSubstr("not resolved (not compared): k (window 2)"));
  // The same window with k far off but no interval still does not count; with an interval it
  // does.
  c.estimates[1] = window(4000.0, 10.0, 141.0, 2.0, IdentificationStatus::kConverged);
  internal::CompareWindows(&c, &r);
  EXPECT_FALSE(c.consistent);
  EXPECT_FALSE(r.Parameter("k").windows_agree);
  EXPECT_THAT(c.message, StartsWith("the windows disagree on k (Q = "));
  // A window that puts k outside its bounds has not identified it, however wide its interval
  // (rig.csv, --iv-reference --zoh, window 4: k -9211 +- 56682): inconclusive, not "agree".
  r.parameters[0].bounds = {0.0, 1e6};
  c.estimates[1] = window(-9211.0, 56682.0, 141.0, 2.0, IdentificationStatus::kNotIdentifiable);
  internal::CompareWindows(&c, &r);
  EXPECT_FALSE(c.consistent) << c.message;
  EXPECT_EQ(c.compared, (std::vector<int>{2, 3}));
  EXPECT_THAT(c.message, HasSubstr("inconclusive: window 2 (0-0 s) puts k at -9211, outside its "
                                   "bounds [0, 1e+06]"));
  EXPECT_THAT(c.message, Not(HasSubstr("agree")));
  // Inside the bounds the same wide interval is compared (and agrees).
  c.estimates[1] = window(9211.0, 56682.0, 141.0, 2.0, IdentificationStatus::kNotIdentifiable);
  internal::CompareWindows(&c, &r);
  EXPECT_TRUE(c.consistent) << c.message;
  EXPECT_EQ(c.compared, (std::vector<int>{3, 3}));
  // Windows that agree with each other but not with the whole record's robust interval (MTS
  // 0A, b: 3105 +- 206 N s/m over the record, 3546 +- 600 and 4135 +- 43 in its halves).
  {
    IdentificationResult whole;
    whole.parameters.resize(1);
    whole.parameters[0].name = "b";
    whole.parameters[0].value = 3104.8;
    whole.parameters[0].robust_std_error = 205.7;
    const auto interval = [&whole] {
      ParameterEstimate& b = whole.parameters[0];
      b.robust_ci_lower = b.value - 1.96 * b.robust_std_error;
      b.robust_ci_upper = b.value + 1.96 * b.robust_std_error;
    };
    interval();
    WindowCheck halves;
    halves.windows = 2;
    halves.names = {"b"};
    WindowEstimate w1, w2;
    w1.status = w2.status = IdentificationStatus::kConverged;
    w1.value = {3546.2};
    w1.robust_std_error = {599.8 / 1.96};
    w2.value = {4134.6};
    w2.robust_std_error = {43.4 / 1.96};
    halves.estimates = {w1, w2};
    internal::CompareWindows(&halves, &whole);
    EXPECT_FALSE(halves.consistent);
    EXPECT_FALSE(whole.Parameter("b").windows_agree);
    EXPECT_THAT(halves.message,
                HasSubstr("b (the whole record's 3105 against the windows' pooled"));
    EXPECT_THAT(whole.Parameter("b").robust_ci_contradicted,
                StartsWith("windows disagree: 3546.2 [2946.4, 4146] at 0-0 s, 4134.6 ["));
    // Near the pooled value it agrees.
    whole.parameters[0].value = 4100.0;
    interval();
    whole.parameters[0].windows_agree = true;
    internal::CompareWindows(&halves, &whole);
    EXPECT_TRUE(halves.consistent) << halves.message;
    EXPECT_EQ(whole.Parameter("b").robust_ci_contradicted, "");
    // The same, but a robust interval that misses the second half's, [4091.2, 4178]: it is
    // contradicted, though the pooled test passes; and a covariance interval that misses it is
    // withheld alone, the check still consistent.
    // (4088.7 +- 1.96: within the pooled 4131.5 +- 43.3, below the second half's 4091.2.)
    whole.parameters[0].value = 4088.7;
    whole.parameters[0].robust_std_error = 1.0;
    interval();
    internal::CompareWindows(&halves, &whole);
    EXPECT_FALSE(halves.consistent) << halves.message;
    EXPECT_THAT(halves.message,
                HasSubstr("the windows disagree on b (the whole record's robust 95 % [4086.7, "
                          "4090.7] is disjoint from window 2's 4134.6 [4091.2, 4178] at 0-0 s)"));
    EXPECT_FALSE(whole.Parameter("b").windows_agree);
    whole.parameters[0].value = 4050.0;
    whole.parameters[0].robust_std_error = 60.0;
    interval();
    whole.parameters[0].std_error = 20.0;
    whole.parameters[0].ci_lower = 4050.0 - 1.96 * 20.0;
    whole.parameters[0].ci_upper = 4050.0 + 1.96 * 20.0;
    internal::CompareWindows(&halves, &whole);
    EXPECT_TRUE(halves.consistent) << halves.message;
    EXPECT_TRUE(whole.Parameter("b").windows_agree);
    EXPECT_EQ(whole.Parameter("b").robust_ci_contradicted, "");
    EXPECT_THAT(whole.Parameter("b").ci_contradicted,
                StartsWith("disjoint from window 2's 4134.6 [4091.2, 4178] at 0-0 s"));
  }
  // A window whose solver failed fails the check.
  c.estimates[1] = window(2505.0, 10.0, 141.0, 2.0, IdentificationStatus::kFailed);
  r.parameters[0].windows_agree = true;
  internal::CompareWindows(&c, &r);
  EXPECT_FALSE(c.consistent);
  EXPECT_THAT(c.message, HasSubstr("window 2 (0-0 s): failed"));
}

TEST(BoundsTest, AnEstimateAtABoundIsNotIdentified) {
  const Log log = testing::MakeSyntheticLog(Bench(2500.0, 8.0, 5));
  EquationErrorOptions o = MechanicalOptions(Bench(2500.0, 1, 1).plant);
  o.bounds["k"] = {0.0, 2000.0};  // the truth, 2500 N/m, is outside
  const IdentificationResult r = EstimateMechanical(log, o);
  EXPECT_EQ(r.status, IdentificationStatus::kAtBound) << r.BriefReport();
  EXPECT_EQ(r.at_bound, std::vector<std::string>{"k"});
  EXPECT_TRUE(r.Parameter("k").at_bound);
  EXPECT_DOUBLE_EQ(r.Parameter("k").bounds.upper, 2000.0);
  EXPECT_THAT(r.message, StartsWith("k = 2000 N/m (upper bound): an estimate at a bound is not "
                                    "identified"));
  EXPECT_EQ(ToString(r.status), "not identified (at a bound)");
  EXPECT_FALSE(r.adequacy.fits);
  EXPECT_THAT(r.adequacy.verdict, HasSubstr("k at a bound (not identified)"));
  EXPECT_FALSE(r.trusted());
  // With the truth inside the bounds: identified.
  o.bounds["k"] = {0.0, 1e5};
  const IdentificationResult ok = EstimateMechanical(log, o);
  EXPECT_EQ(ok.status, IdentificationStatus::kConverged) << ok.BriefReport();
  EXPECT_TRUE(ok.at_bound.empty());
}

TEST(BoundsTest, AStartBelowTheDefaultBoundsIsAcceptedInsideTheGivenOnes) {
  // A start value that the given bounds admit but the default ones do not ([M / 100, 100 M]
  // from the start, so [0.01, 100] kg for M = 0.005 kg): the linear stage is unbounded and
  // must not refuse it. This is what each window of the check gets when the whole record's
  // estimate is that small (the FASTER record with --bound M=0:10: M = 0.0066 "kg").
  const Log log = testing::MakeSyntheticLog(Bench(2500.0, 8.0, 5));
  EquationErrorOptions o = MechanicalOptions(Bench(2500.0, 1, 1).plant);
  o.initial.M = 0.005;
  o.bounds["M"] = {0.0, 10.0};
  const IdentificationResult r = EstimateMechanical(log, o);
  EXPECT_EQ(r.status, IdentificationStatus::kConverged) << r.BriefReport();
  EXPECT_EQ(r.window_check.windows, 4) << r.window_check.message;
  EXPECT_NEAR(r.Parameter("M").value, Bench(2500.0, 1, 1).plant.M,
              4.0 * r.Parameter("M").robust_std_error)
      << r.BriefReport();
  // Without the bounds the default ones apply and the start value is outside them.
  o.bounds.clear();
  EXPECT_THAT([&] { Validate(o); },
              ::testing::ThrowsMessage<FieldError>(HasSubstr(
                  "EquationErrorOptions.initial.M: 0.005 kg is outside its bounds [0.01, 100]")));
}

TEST(GravityTest, AHorizontalAxisFittedWithGravityIsWarnedAbout) {
  testing::SyntheticOptions so = Bench(2500.0, 8.0, 6);
  so.plant.g = 0.0;  // a horizontal axis
  const Log log = testing::MakeSyntheticLog(so);
  EquationErrorOptions o = MechanicalOptions(so.plant);
  o.initial.g = 9.81;  // the bench's vertical assumption
  const IdentificationResult r = EstimateMechanical(log, o);
  ASSERT_EQ(r.status, IdentificationStatus::kConverged) << r.BriefReport();
  EXPECT_NEAR(r.Parameter("F_offset").value, -5.9 * 9.81, 1.0);  // M g went into F_offset
  ASSERT_EQ(r.adequacy.warnings.size(), 1u);
  EXPECT_THAT(r.adequacy.warnings[0], HasSubstr("cancels the gravity load M g = 57."));
  EXPECT_THAT(r.adequacy.warnings[0], HasSubstr("the axis looks horizontal; fix g = 0"));
  o.initial.g = 0.0;
  const IdentificationResult h = EstimateMechanical(log, o);
  EXPECT_TRUE(h.adequacy.warnings.empty()) << h.adequacy.warnings.front();
  EXPECT_NEAR(h.Parameter("F_offset").value, 0.0, 1.0);
}

// A log without motion or force (constant columns: a rig at rest, or a channel mapped wrong)
// resolves neither M nor F_offset, and F_offset = F - M g then "cancels" M g at M's lower
// bound: the hint and the warning were "wrong g / orientation: F_offset = -0.5788 N cancels
// the gravity load M g = 0.5788 N ..." (identify --method equation-error on rig.csv's first 3
// s with y, v, p1 = p2, F and u constant); the cause is the missing excitation.
TEST(GravityTest, ALogWithoutMotionIsNotBlamedOnGravity) {
  Log log = testing::MakeSyntheticLog(Bench(2500.0, 8.0, 6));
  for (double& y : log.y) y = 1e-3;
  for (double& p : log.p1) p = 1e7;
  log.p2 = log.p1;
  const IdentificationResult r = EstimateMechanical(log, MechanicalOptions(DefaultPlant()));
  ASSERT_FALSE(r.at_bound.empty()) << r.BriefReport();  // M at its lower bound, as on the CLI
  EXPECT_FALSE(r.adequacy.fits) << r.BriefReport();
  EXPECT_FALSE(r.not_identifiable.empty()) << r.BriefReport();
  EXPECT_TRUE(r.adequacy.warnings.empty()) << r.adequacy.warnings.front();
  EXPECT_THAT(r.adequacy.hint, Not(HasSubstr("gravity"))) << r.adequacy.hint;
  EXPECT_THAT(r.adequacy.hint, StartsWith("no excitation of ")) << r.adequacy.hint;
}

TEST(AdequacyTest, AValveInputOfTheWrongSignDoesNotFitAndSaysWhy) {
  Log log = testing::SimulatedLog(testing::CommissioningScenario(4, 3.0));
  for (double& u : log.u) u = -u;
  ShootingOptions o;
  o.initial = DefaultPlant();
  o.static_equals_coulomb = true;
  o.uncertainty.windows = 0;
  const IdentificationResult r = EstimateByShooting(log, o);
  EXPECT_FALSE(r.adequacy.fits) << r.BriefReport();
  EXPECT_THAT(r.adequacy.verdict, StartsWith("the model does not fit this log: "));
  EXPECT_THAT(r.adequacy.verdict, HasSubstr("position NRMSE"));
  EXPECT_THAT(r.adequacy.hint, StartsWith("the model does not follow the log at all"));
  EXPECT_GT(r.Channel("y").nrmse, 0.5);
  EXPECT_FALSE(r.Channel("y").white);
  EXPECT_FALSE(r.trusted());
}

// The whiteness test over records joined in a log (FitOf with the records' lengths): the lag
// products stay within each record, each record's mean removed, and the records'
// autocorrelations are pooled on one record's scale (estimation.h, ChannelFit).
std::vector<double> WhiteNoise(std::size_t n, std::uint64_t seed) {
  std::mt19937_64 rng(seed);
  std::normal_distribution<double> z(0.0, 1.0);
  std::vector<double> e(n);
  for (double& x : e) x = z(rng);
  return e;
}

// A joint does not create a failure: 4 records of white residuals, each about its own level
// (the offset of each run, -2 ... +2 times the noise; a discontinuity is such a jump). Within the
// records the residual is white, as each record alone; joined as one record (the test before),
// the levels about the common mean made every lag's product positive: "correlated".
TEST(WhitenessTest, AJointDoesNotCreateAFailure) {
  constexpr std::size_t kRecord = 3000;
  const double level[] = {2.0, -2.0, 1.0, -1.0};
  std::vector<double> model, measured;
  for (std::size_t r = 0; r < 4; ++r) {
    const std::vector<double> e = WhiteNoise(kRecord, 10 + r);
    for (std::size_t i = 0; i < kRecord; ++i) {
      measured.push_back(std::sin(0.01 * static_cast<double>(i)));
      model.push_back(measured.back() + level[r] + e[i]);
    }
  }
  const std::vector<std::size_t> records(4, kRecord);
  const ChannelFit split = internal::FitOf("F", "N", model, measured, 1, 20, records);
  const ChannelFit joined = internal::FitOf("F", "N", model, measured, 1, 20);
  std::printf(
      "4 records, levels -2 ... 2: within the records Q %.4g (limit %.4g), max |rho| %.3g "
      "(bound %.3g); joined Q %.4g, max |rho| %.3g\n",
      split.ljung_box, split.ljung_box_limit, split.max_autocorrelation,
      split.autocorrelation_bound, joined.ljung_box, joined.max_autocorrelation);
  EXPECT_TRUE(split.white) << split.ljung_box;
  EXPECT_LE(split.lags_outside, 3);
  EXPECT_LT(split.max_autocorrelation, 3.0 * split.autocorrelation_bound);
  EXPECT_FALSE(joined.white);
  EXPECT_GT(joined.max_autocorrelation, 0.5);
  // Each record alone is white too.
  for (std::size_t r = 0; r < 4; ++r) {
    const auto first = model.begin() + static_cast<std::ptrdiff_t>(r * kRecord);
    const auto m_first = measured.begin() + static_cast<std::ptrdiff_t>(r * kRecord);
    const ChannelFit one = internal::FitOf("F", "N", std::vector<double>(first, first + kRecord),
                                           std::vector<double>(m_first, m_first + kRecord), 1, 20);
    EXPECT_TRUE(one.white) << r << " " << one.ljung_box;
  }
  // The lengths must add up to the samples.
  EXPECT_THROW(internal::FitOf("F", "N", model, measured, 1, 20, {kRecord}), std::logic_error);
}

// A joint does not hide a failure: a residual correlated at lag 15 within each record (e_i = (w_i
// + w_{i-15}) / sqrt(2), rho_15 = 0.5) in 1000 records of 30 samples (a log of many short
// records). Half of the lag-15 pairs a record would have in a row are inside it; pooled on one
// record's scale, rho_15 is the records' 0.5 and the test fails. Joined as one record, the pairs
// across the joints (of independent records) diluted it to about 0.25. One record of the same
// residual (30000 samples) gives the same rho_15 as the records, and one record tiled twice
// (a joint between identical halves) the same verdict as once.
TEST(WhitenessTest, AJointDoesNotHideAFailure) {
  constexpr std::size_t kRecord = 30, kRecords = 1000, kLag = 15;
  const auto ma = [&](std::size_t n, std::uint64_t seed) {
    const std::vector<double> w = WhiteNoise(n + kLag, seed);
    std::vector<double> e(n);
    for (std::size_t i = 0; i < n; ++i) e[i] = (w[i + kLag] + w[i]) / std::sqrt(2.0);
    return e;
  };
  std::vector<double> model, measured;
  for (std::size_t r = 0; r < kRecords; ++r) {
    const std::vector<double> e = ma(kRecord, 100 + r);
    for (std::size_t i = 0; i < kRecord; ++i) {
      measured.push_back(0.0);
      model.push_back(e[i]);
    }
  }
  const std::vector<std::size_t> records(kRecords, kRecord);
  const ChannelFit split = internal::FitOf("F", "N", model, measured, 1, 20, records);
  const ChannelFit joined = internal::FitOf("F", "N", model, measured, 1, 20);
  const std::vector<double> long_e = ma(kRecord * kRecords, 7);
  const ChannelFit one =
      internal::FitOf("F", "N", long_e, std::vector<double>(long_e.size(), 0.0), 1, 20);
  std::printf(
      "lag-15 correlation, 1000 records of 30: within the records max |rho| %.3g (Q %.4g), "
      "joined %.3g (Q %.4g), one record of 30000 %.3g (Q %.4g)\n",
      split.max_autocorrelation, split.ljung_box, joined.max_autocorrelation, joined.ljung_box,
      one.max_autocorrelation, one.ljung_box);
  EXPECT_FALSE(split.white);
  EXPECT_FALSE(one.white);
  EXPECT_NEAR(split.max_autocorrelation, 0.5, 0.05);
  EXPECT_NEAR(one.max_autocorrelation, 0.5, 0.05);
  EXPECT_LT(joined.max_autocorrelation, 0.3);  // diluted by the pairs across the joints
  // The bound of the records' lags: wider where fewer pairs are inside the records (the last
  // lag's, 10 of 30 pairs: sqrt(3) times one record's bound).
  EXPECT_NEAR(
      split.autocorrelation_bound,
      1.959963984540054 / std::sqrt(30000.0) * std::sqrt((30000.0 - 20.0) / (1000.0 * 10.0)),
      1e-12);
  EXPECT_DOUBLE_EQ(one.autocorrelation_bound, 1.959963984540054 / std::sqrt(30000.0));

  // One record tiled twice: the same correlation, Q about twice (twice the evidence).
  std::vector<double> tiled = long_e;
  tiled.insert(tiled.end(), long_e.begin(), long_e.end());
  const ChannelFit twice = internal::FitOf("F", "N", tiled, std::vector<double>(tiled.size(), 0.0),
                                           1, 20, {long_e.size(), long_e.size()});
  EXPECT_FALSE(twice.white);
  EXPECT_NEAR(twice.max_autocorrelation, one.max_autocorrelation, 1e-3);
  EXPECT_NEAR(twice.ljung_box / one.ljung_box, 2.0, 0.01);
}

TEST(AdequacyTest, OptionsAreValidated) {
  UncertaintyOptions u;
  EXPECT_EQ(FieldErrorOf(u), "valid");
  u.windows = 1;
  EXPECT_EQ(FieldErrorOf(u),
            "UncertaintyOptions.windows | must be 0 (no check) or 2 ... 100 (got 1)");
  u = {};
  u.max_nrmse = 0.0;
  EXPECT_EQ(FieldErrorOf(u), "UncertaintyOptions.max_nrmse | must be a finite number > 0 (got 0)");
  EquationErrorOptions o;
  o.uncertainty.hac_bandwidth = -1;
  EXPECT_EQ(
      FieldErrorOf(o),
      "EquationErrorOptions.uncertainty.hac_bandwidth | must be >= 0 (0: automatic) (got -1)");
}

}  // namespace
}  // namespace bumpless::identification
