// The interval's coverage on a case of known p, by simulation (issue 18, acceptance "the
// interval"): on the robustness tests' short program with its deliberately short dead zone,
// only the load's stiffness k varies, uniform on [993, 1012] N/m around the controllers' model
// (1000 N/m). Over that range the switch-back peak grows with k (0.89 N at 993, 1.0003 N at
// 1000, 1.25 N at 1012; its minimum is near 991 N/m, `bumpless robustness
// tests/apps/data/robustness_short.toml --vary k=K:K --samples 1`), so a sample bumps exactly
// when its k is above a threshold k*, found by bisection on single
// runs: a Bernoulli model of known p = (hi - k*) / (hi - lo). The test checks the model on a
// grid of k (each run's outcome is k > k*), then runs many seeded studies of n samples: each
// study's estimate is the fraction of Bernoulli outcomes of its samples, and its interval holds
// p about as often as its confidence says. Labelled slow: about 2000 short runs.
#include <cmath>
#include <cstddef>
#include <cstdio>
#include <vector>

#include <gtest/gtest.h>

#include "bumpless/optim/robustness.h"
#include "robustness_test_util.h"

namespace bumpless::optim {
namespace {

constexpr double kLo = 993.0;   // [N/m]
constexpr double kHi = 1012.0;  // [N/m]

/// The switch-back peak of the short program at stiffness k [N].
double SwitchBackPeak(double k) {
  Scenario s = testing::ShortScenarioContinuousLaw();
  s.model = s.plant;  // the controllers keep the nominal load
  s.plant.k = k;
  const SimulationResult r = Simulate(s);
  return SwitchPeak(r.switches, {0, Mode::kPosition, ""});
}

TEST(RobustnessCoverageTest, TheIntervalsHoldAKnownProbabilityOfSimulatedBumps) {
  const double F_tol = testing::ShortScenarioContinuousLaw().switching.F_tol;
  // k*: the peak is within F_tol at lo and above it at hi (checked), bisected to 1e-6 N/m.
  ASSERT_LE(SwitchBackPeak(kLo), F_tol);
  ASSERT_GT(SwitchBackPeak(kHi), F_tol);
  double within = kLo, above = kHi;
  while (above - within > 1e-6) {
    const double mid = 0.5 * (within + above);
    (SwitchBackPeak(mid) > F_tol ? above : within) = mid;
  }
  const double threshold = 0.5 * (within + above);
  const double p = (kHi - threshold) / (kHi - kLo);
  std::printf("k* = %.6f N/m, p = %.4f\n", threshold, p);
  ASSERT_GT(p, 0.05);
  ASSERT_LT(p, 0.95);

  // The Bernoulli model: a run bumps exactly when k > k*.
  for (int i = 0; i <= 19; ++i) {
    const double k = kLo + (kHi - kLo) * i / 19.0;
    if (std::abs(k - threshold) < 1e-3) continue;
    EXPECT_EQ(SwitchBackPeak(k) > F_tol, k > threshold) << "k = " << k;
  }

  // Seeded studies of n samples: each one's count is its samples' outcomes k_i > k*, and its
  // interval holds p at about the confidence.
  constexpr std::size_t kSamples = 20;
  constexpr int kStudies = 100;
  RobustnessOptions o;
  o.scenario = testing::ShortScenarioContinuousLaw();
  o.box = {{"k", kLo, kHi}};
  o.samples = kSamples;
  o.threads = 2;
  int wilson = 0, clopper_pearson = 0;
  double mean = 0.0;
  for (int study = 0; study < kStudies; ++study) {
    o.seed = 1000 + static_cast<std::uint64_t>(study);
    const RobustnessResult r = StudyRobustness(o);
    const SwitchRobustness& back = r.switches.at(1);
    std::size_t bernoulli = 0;
    for (const RobustnessSample& sample : r.runs) bernoulli += sample.parameters[0] > threshold;
    ASSERT_EQ(back.exceedances, bernoulli) << "seed " << o.seed;
    mean += back.probability / kStudies;
    const Interval w = BinomialInterval(back.exceedances, kSamples, 0.95, IntervalMethod::kWilson);
    const Interval cp =
        BinomialInterval(back.exceedances, kSamples, 0.95, IntervalMethod::kClopperPearson);
    EXPECT_EQ(w.lo, back.interval.lo);
    EXPECT_EQ(w.hi, back.interval.hi);
    wilson += w.lo <= p && p <= w.hi;
    clopper_pearson += cp.lo <= p && p <= cp.hi;
  }
  std::printf("mean estimate %.4f (p %.4f); coverage over %d studies: Wilson %d, CP %d\n", mean, p,
              kStudies, wilson, clopper_pearson);
  // The mean of the estimates is p within 4 standard errors of the mean.
  EXPECT_NEAR(mean, p, 4.0 * std::sqrt(p * (1.0 - p) / (kSamples * kStudies)));
  // 95 % coverage less 3 standard errors of a count over kStudies: 88.5 of 100.
  const double floor = kStudies * (0.95 - 3.0 * std::sqrt(0.95 * 0.05 / kStudies));
  EXPECT_GE(wilson, floor);
  EXPECT_GE(clopper_pearson, floor);
}

}  // namespace
}  // namespace bumpless::optim
