// Equation error on a long noisy closed loop (issue 16, "identification whose intervals can be
// trusted"): the rig of data/logs/rig.toml (no dry friction, k = 2500 N/m, b = 140 N s/m,
// M = 5.9 kg, ra 10 % below the controllers' model), its program repeated 15 times (120 s at
// 1 kHz), 1 um / 0.1 bar sensor noise fed back to the controllers (another seed than the log).
//
// Measured here (printed): least squares M 8.06 kg, with --zoh 8.94, both far outside their
// robust intervals (+-0.07 kg): the noise fed back through the loop; the filter check
// (estimation.h) finds it (M 8.06 -> 5.63 kg at half window 40). The reference y_d as instrument:
// with the sample kernel M 4.81 kg [4.30, 5.33] and F_offset about 10.6 N, both excluding the
// truth: the kernel's sampled-data bias (-21.5 % on the same loop without noise, by least
// squares and the IV alike; it does not depend on the filter window, so the filter check does
// not see it), found by the force-sampling check (M 4.81 -> 6.09 kg with the ZOH average), which
// withholds those intervals; with zoh_force M 6.09 kg [5.57, 6.61] (+3 %, the truth inside).
// No variant of the equation-error method is within 1 % here; what this test holds is that no
// variant prints a robust interval that excludes the truth.
#include <cmath>
#include <cstdlib>
#include <cstdint>
#include <cstdio>
#include <string>
#include <vector>

#include <gtest/gtest.h>

#include <Eigen/Dense>

#include "bumpless/core/simulator.h"
#include "bumpless/core/plant.h"
#include "bumpless/identification/differentiator.h"
#include "bumpless/identification/estimation.h"
#include "sampled_force.h"
#include "synthetic_log.h"

namespace bumpless::identification {
namespace {

struct Truth {
  const char* name;
  double value;
};
constexpr Truth kTruth[] = {{"M", 5.9}, {"b", 140.0}, {"k", 2500.0}, {"F_offset", 0.0}};

// One parameter's estimates over seeds: their mean, their spread (sample standard deviation) and
// the root-mean-square of their robust standard errors, in the parameter's unit.
struct SeedSpread {
  double sum = 0.0, sum2 = 0.0, se2 = 0.0;
  double n = 0.0;
  void Add(const ParameterEstimate& p) {
    sum += p.value;
    sum2 += p.value * p.value;
    se2 += p.robust_std_error * p.robust_std_error;
    n += 1.0;
  }
  double mean() const { return sum / n; }
  double spread() const { return std::sqrt((sum2 - n * mean() * mean()) / (n - 1.0)); }
  double se() const { return std::sqrt(se2 / n); }
};

TEST(ClosedLoopTest, EquationErrorPrintsNoRobustIntervalThatExcludesTheTruthOnA120sNoisyLoop) {
  // The controllers' model is the nominal bench (DefaultPlant: no dry friction either).
  const SimulationResult sim = Simulate(testing::RigLoopScenario(7));
  ASSERT_TRUE(sim.ok()) << sim.message;
  const Log log = testing::LogOf(sim, "closed loop, 120 s");
  ASSERT_GT(log.size(), 119000u);
  const std::vector<double> reference = sim.series.column("y_d");

  struct Variant {
    const char* label;
    bool zoh;
    bool instrument;
  };
  for (const Variant v :
       {Variant{"least squares", false, false}, Variant{"--zoh", true, false},
        Variant{"reference IV", false, true}, Variant{"reference IV, zoh", true, true}}) {
    EquationErrorOptions o;
    o.initial = DefaultPlant();
    o.free = {"M", "b", "k", "F_offset"};
    o.zoh_force = v.zoh;
    if (v.instrument) o.reference = reference;
    const IdentificationResult r = EstimateMechanical(log, o);
    ASSERT_EQ(r.status, IdentificationStatus::kConverged) << v.label << r.BriefReport();
    const ParameterEstimate& M = r.Parameter("M");
    std::printf("%-18s M %.4g kg robust [%.4g, %.4g]%s; %s; %s\n", v.label, M.value,
                M.robust_ci_lower, M.robust_ci_upper,
                M.filter_agree && M.windows_agree && M.sampling_agree ? "" : " (contradicted)",
                r.filter_check.message.c_str(), r.sampling_check.message.c_str());
    int shown = 0;
    for (const Truth& t : kTruth) {
      const ParameterEstimate& p = r.Parameter(t.name);
      if (!(p.has_robust() && p.identifiable && p.windows_agree && p.filter_agree &&
            p.sampling_agree)) {
        continue;
      }
      ++shown;
      EXPECT_LE(p.robust_ci_lower, t.value) << v.label << " " << t.name << "\n" << r.BriefReport();
      EXPECT_GE(p.robust_ci_upper, t.value) << v.label << " " << t.name << "\n" << r.BriefReport();
    }
    if (r.trusted()) {
      EXPECT_EQ(shown, 4) << v.label;
    }
    if (!v.instrument) {
      // The bias of least squares is found, not printed as an interval.
      EXPECT_FALSE(M.filter_agree) << v.label << " " << r.filter_check.message;
      EXPECT_FALSE(r.trusted()) << v.label;
    }
    if (v.instrument && !v.zoh) {
      // The kernel's sampled-data bias is found by the force-sampling check (the filter check
      // cannot see it), not printed as an interval.
      EXPECT_FALSE(M.sampling_agree) << v.label << " " << r.sampling_check.message;
      EXPECT_FALSE(r.trusted()) << v.label;
    }
  }
}

}  // namespace
}  // namespace bumpless::identification

namespace bumpless::identification {
namespace {

// The reference IV with zoh_force over noise seeds (issue 16: "--zoh gives a +5-7 % M bias
// under fed-back noise"). Seed 7's 6.09 kg above (and about 6.3 on 480 s of the same loop, the
// truth outside) is one draw: over seeds 100 ... 109 of the same 120 s loop, the noise fed back,
// the mean M is within 3 standard errors of the mean of the noise-free estimate (5.926 kg: the
// bench's nominal ra, 10 % above the plant's, in the rates, +0.44 %), and the robust standard
// error it reports is not smaller than the seeds' spread. No bias of the ZOH average under
// fed-back noise: the instrument is independent of the noise, and the force average is linear in
// the pressure samples (the rates' square roots barely bend 0.1 bar of noise).
TEST(ClosedLoopTest, TheZohReferenceIVIsUnbiasedOverNoiseSeedsOfTheFedBackLoop) {
  auto loop = [](std::uint64_t seed, bool noise) {
    Scenario s = testing::RigLoopScenario(seed);
    if (!noise) s.simulation.noise.sigma_y = s.simulation.noise.sigma_p = 0.0;
    return Simulate(s);
  };
  auto estimate = [](const SimulationResult& sim) {
    EquationErrorOptions o;
    o.initial = DefaultPlant();
    o.free = {"M", "b", "k", "F_offset"};
    o.zoh_force = true;
    o.reference = sim.series.column("y_d");
    o.uncertainty.windows = 0;
    o.filter_check_factor = 0;
    return EstimateMechanical(testing::LogOf(sim, "closed loop, 120 s"), o);
  };
  const SimulationResult clean = loop(7, false);
  ASSERT_TRUE(clean.ok()) << clean.message;
  const IdentificationResult r0 = estimate(clean);
  ASSERT_EQ(r0.status, IdentificationStatus::kConverged) << r0.BriefReport();
  const double M0 = r0.Parameter("M").value;
  constexpr int kSeeds = 10;
  SeedSpread spread_of_M;
  for (int k = 0; k < kSeeds; ++k) {
    const SimulationResult sim = loop(100 + static_cast<std::uint64_t>(k), true);
    ASSERT_TRUE(sim.ok()) << sim.message;
    const IdentificationResult r = estimate(sim);
    ASSERT_EQ(r.status, IdentificationStatus::kConverged) << r.BriefReport();
    spread_of_M.Add(r.Parameter("M"));
  }
  const double mean = spread_of_M.mean(), spread = spread_of_M.spread(), se = spread_of_M.se();
  std::printf(
      "reference IV, zoh: noise free M %.4f kg; %d seeds fed back: mean %.4f kg, spread %.4f, "
      "mean robust standard error %.4f\n",
      M0, kSeeds, mean, spread, se);
  EXPECT_NEAR(M0, 5.9, 0.01 * 5.9);
  EXPECT_LE(std::abs(mean - M0), 3.0 * spread / std::sqrt(kSeeds));
  EXPECT_GE(se, spread);
}

}  // namespace
}  // namespace bumpless::identification

namespace bumpless::identification {
namespace {

// The log length that the Cramer-Rao bound of data/logs/rig.csv asks for (cramer_rao_test: a 95 %
// half-width of 1 % on M needs 119 s of the same program at its noise, with the motion as
// logged), checked on that length: the program of rig.toml 15 times (120.4 s), the noise fed
// back (seed 7, as above). The regression that attains the bound with the motion known (the raw
// force samples against the simulator's true a and v, the measured y) gives M within 1 % with
// the truth inside its 95 % interval, and a half-width of at most 1.02 %. Measured (printed,
// ctest -R MassIsWithin1Percent -V): M 5.8957 kg +- 0.0537 (0.91 %), F noise 17.8 N. The shipped equation-error estimates on the same
// log are printed by the first test of this file (reference IV with zoh_force: 6.09 kg
// [5.57, 6.61]): they carry the noise of the differentiated position and a weak instrument, far
// above this floor.
TEST(ClosedLoopTest, MassIsWithin1PercentAtTheLogLengthTheBoundAsksFor) {
  const SimulationResult sim = Simulate(testing::RigLoopScenario(7));
  ASSERT_TRUE(sim.ok()) << sim.message;
  const Log log = testing::LogOf(sim, "closed loop, 120 s", true);
  ASSERT_GT(log.size(), 120000u);
  const std::vector<double>& a = sim.series.column("a");  // true [m/s^2]
  const std::vector<double>& v = sim.series.column("v");  // true [m/s]
  const auto n = static_cast<Eigen::Index>(log.size());
  const double g = DefaultPlant().g;
  Eigen::MatrixXd X(n, 4);
  Eigen::VectorXd F(n);
  for (Eigen::Index i = 0; i < n; ++i) {
    const auto j = static_cast<std::size_t>(i);
    X.row(i) << a[j] + g, v[j], log.y[j], 1.0;
    F[i] = log.F[j];
  }
  const Eigen::VectorXd theta = X.colPivHouseholderQr().solve(F);
  const double s2 = (F - X * theta).squaredNorm() / static_cast<double>(n - 4);
  const double M = theta[0];
  const double half_width = 1.959963984540054 * std::sqrt(s2 * (X.transpose() * X).inverse()(0, 0));
  const double truth_M = 5.9;
  std::printf("raw F on the true a, v, %.1f s: M %.4f kg +- %.3g (%.2f %%), F noise %.3g N\n",
              log.t.back() - log.t.front(), M, half_width, 100.0 * half_width / truth_M,
              std::sqrt(s2));
  EXPECT_NEAR(M, truth_M, 0.01 * truth_M);
  EXPECT_LE(std::abs(M - truth_M), half_width);  // the truth inside
  EXPECT_LE(half_width, 0.0102 * truth_M);
}

}  // namespace
}  // namespace bumpless::identification

namespace bumpless::identification {
namespace {

// The shipped equation-error estimator WITHOUT an instrument, zoh_force on, on the 120 s
// fed-back loop above, against the Savitzky-Golay half window m (issue 16, point 3). The bias is
// the fed-back noise in the filtered regressors, not the filter's lag (the filter has none): M
// falls monotonically with the bandwidth, seed 7: +51.6 % at m = 10 (51 Hz), +32.1 % at 20,
// +12.8 % at 40, +5.0 % at 80, +0.8 % at 160 (3.3 Hz), -4.6 % at 320; seed 100: +51.4, +31.1,
// +10.2, +0.7, +0.2, +0.3 %. The narrower band buys the bias with precision: the robust 95 %
// half-width grows 1.1 -> 3.1 -> 5.8 -> 8.0 -> 9.7 -> 14 % (seed 7). M within 1 % at m = 160 on
// seeds 7 and 100 is a draw, not the bound: over seeds 100 ... 109 at m = 160 M ranges over
// 5.36 ... 6.31 kg (-9.2 ... +6.9 %; mean 5.876, spread 0.307 kg: 5.2 %), as the robust interval
// (+-9-12 %) says (it misses the truth on one of the ten), and the classical one (+-0.9 %: the
// residuals are correlated over the 321-sample window) excludes it on seven. At m = 80: mean
// 6.069 kg (+2.9 %), spread 0.181 kg. So no documented configuration reaches the Cramer-Rao
// bound (+-1 %, MassIsWithin1PercentAtTheLogLengthTheBoundAsksFor above) on this log. Without
// zoh_force M goes from +36.6 % (m = 10) to -18.7 % (m = 160): the noise bias gone, the sample
// kernel's sampled-data bias (-21.5 %) is left. What this test holds: the bias falls with the
// window, and at m = 160 the robust interval holds the truth and is far wider than the bound.
// Figures: ctest -R WithoutInstrumentTheFilterWindow -V (seeds 7, 100); the seed sweep was a
// scratch run of the same estimate, not kept.
TEST(ClosedLoopTest, WithoutInstrumentTheFilterWindowTradesTheNoiseBiasOfMForPrecision) {
  for (const std::uint64_t seed : {std::uint64_t{7}, std::uint64_t{100}}) {
    const SimulationResult sim = Simulate(testing::RigLoopScenario(seed));
    ASSERT_TRUE(sim.ok()) << sim.message;
    const Log log = testing::LogOf(sim, "closed loop, 120 s");
    std::vector<double> bias;
    for (const int m : {10, 40, 160}) {
      EquationErrorOptions o;
      o.initial = DefaultPlant();
      o.free = {"M", "b", "k", "F_offset"};
      o.zoh_force = true;
      o.differentiator.half_window = m;
      o.uncertainty.windows = 0;
      o.filter_check_factor = 0;
      const IdentificationResult r = EstimateMechanical(log, o);
      ASSERT_EQ(r.status, IdentificationStatus::kConverged) << r.BriefReport();
      const ParameterEstimate& M = r.Parameter("M");
      std::printf(
          "seed %d, no instrument, zoh, m %d: M %.4f kg [%.4f, %.4f] robust [%.4f, %.4f] "
          "(%+.2f %%, robust half-width %.2f %%)\n",
          static_cast<int>(seed), m, M.value, M.ci_lower, M.ci_upper, M.robust_ci_lower,
          M.robust_ci_upper, 100.0 * (M.value / 5.9 - 1.0),
          100.0 * 1.959963984540054 * M.robust_std_error / 5.9);
      bias.push_back(M.value - 5.9);
      if (m == 160) {
        EXPECT_LE(M.robust_ci_lower, 5.9) << seed;
        EXPECT_GE(M.robust_ci_upper, 5.9) << seed;
        EXPECT_GT(1.959963984540054 * M.robust_std_error, 0.05 * 5.9) << seed;
      }
    }
    EXPECT_GT(bias[0], 0.4 * 5.9) << seed;  // the noise bias at the default window
    EXPECT_GT(bias[0], bias[1]) << seed;
    EXPECT_GT(bias[1], std::abs(bias[2])) << seed;
  }
}

}  // namespace
}  // namespace bumpless::identification

namespace bumpless::identification {
namespace {

// Past-sample instruments (estimation.h, "Past-sample instruments"; identify --iv-past K) on the
// 120 s fed-back loop above, half window 2, zoh_force, K = 8 lags of y, u, p1, p2, over seeds 7,
// 100 ... 105 and 200 ... 212. Where the other estimators lose (the first lines printed, seed 7):
// least squares with the measured regressors and with the simulator's TRUE acceleration through
// the same filter; the second is worse, so the bias is the force noise fed back into the motion
// inside the window, not the position noise in a. Then per seed: the estimate, its robust 95 %
// interval, and on the first 7 the reference IV's (zoh_force, default window) for comparison.
// What this test holds: every estimate within 3 % (not the 1 % the issue asks: the robust
// standard error is about 1.2 %, the bound with the motion known 0.46 %), an interval at least 3
// times narrower than the reference IV's, and over the 20 seeds the mean within 1 % of the
// truth, the robust interval holding the truth on at least 17 (95 % coverage: 19 expected,
// P(<= 16) = 1.6 %) and the seeds' spread within 1.5 times the rms robust standard error (an
// honest interval: 1; P(> 1.5) = 0.14 % for 19 degrees of freedom). The first 7 seeds alone
// spread 1.90 % against a robust standard error of 1.21 % and hold the truth on 5: the interval
// looked 1.5 times too narrow there, which the 13 more do not bear out (figures: ctest -R
// PastSampleInstruments -V; estimation.h has 40 more seeds, BUMPLESS_PAST_SEEDS=239, and the
// plant's ra, BUMPLESS_PAST_RA=plant).
TEST(ClosedLoopTest, PastSampleInstrumentsOverSeeds) {
  auto loop = [](std::uint64_t seed) { return Simulate(testing::RigLoopScenario(seed)); };
  auto options = []() {
    EquationErrorOptions o;
    o.initial = DefaultPlant();
    o.free = {"M", "b", "k", "F_offset"};
    o.zoh_force = true;
    o.uncertainty.windows = 0;
    o.filter_check_factor = 0;
    return o;
  };
  {
    // Where least squares loses (seed 7): the force side of --zoh (the hat average of F) against
    // the filtered measured regressors, then with the filtered TRUE acceleration (and velocity)
    // of the simulator in their place, same filter.
    const SimulationResult sim = loop(7);
    ASSERT_TRUE(sim.ok()) << sim.message;
    const Log log = testing::LogOf(sim, "closed loop, 120 s");
    const PlantParams bench = DefaultPlant();
    std::vector<double> F(log.size());
    for (std::size_t i = 0; i < log.size(); ++i) {
      State x;
      x << log.y[i], 0.0, log.p1[i], log.p2[i];
      F[i] = HydraulicForce(bench, x);
    }
    for (const int m : {2, 10}) {
      DifferentiatorOptions d;
      d.half_window = m;
      const Derivatives y = Differentiate(log.y, log.dt, d);
      PlantParams at_truth = bench;
      at_truth.M = 5.9;
      at_truth.k = 2500.0;
      const std::vector<double> force =
          Smooth(internal::ZohForceAverage(at_truth, log, F, y.dx, y.first, y.last), d);
      const std::vector<double> a = Smooth(sim.series.column("a"), d);
      const std::vector<double> v = Smooth(sim.series.column("v"), d);
      const std::size_t first = y.first + 1 + static_cast<std::size_t>(m);
      const std::size_t last = y.last - 1 - static_cast<std::size_t>(m);
      const auto rows = static_cast<Eigen::Index>(last - first);
      Eigen::MatrixXd X(rows, 4), Xt(rows, 4);
      Eigen::VectorXd f(rows);
      double a_err = 0.0;
      for (std::size_t i = first; i < last; ++i) {
        const auto r = static_cast<Eigen::Index>(i - first);
        X.row(r) << y.ddx[i] + bench.g, y.dx[i], y.x[i], 1.0;
        Xt.row(r) << a[i] + bench.g, v[i], y.x[i], 1.0;
        f[r] = force[i];
        a_err += (y.ddx[i] - a[i]) * (y.ddx[i] - a[i]);
      }
      const double M_measured = X.colPivHouseholderQr().solve(f)[0];
      const double M_true = Xt.colPivHouseholderQr().solve(f)[0];
      std::printf(
          "seed 7, m %d, least squares: M %.4f kg (%+.1f %%); with the true a, v: %.4f kg "
          "(%+.1f %%); rms error of the filtered a %.3f m/s^2\n",
          m, M_measured, 100.0 * (M_measured / 5.9 - 1.0), M_true, 100.0 * (M_true / 5.9 - 1.0),
          std::sqrt(a_err / static_cast<double>(rows)));
      // The true motion does not remove the bias: it is not the position noise in a.
      EXPECT_GT(M_measured, 1.1 * 5.9) << m;
      EXPECT_GT(M_true, M_measured) << m;
    }
  }
  std::vector<std::uint64_t> seeds = {7, 100, 101, 102, 103, 104, 105};
  const std::size_t compared = seeds.size();  // with the reference IV
  // BUMPLESS_PAST_SEEDS=N runs the seeds 200 ... N after the first 7 (default 212, 20 seeds in
  // all; 239 gives the 40 seeds 200 ... 239 of estimation.h's figures, summarised alone too).
  // BUMPLESS_PAST_RA=plant gives the force average the plant's ra (10 % below the bench's
  // nominal one, which the test uses as a rig's user would), to measure what the nominal ra
  // costs in M.
  std::uint64_t last_seed = 212;
  if (const char* env = std::getenv("BUMPLESS_PAST_SEEDS")) last_seed = std::stoull(env);
  ASSERT_GE(last_seed, 212u);
  for (std::uint64_t seed = 200; seed <= last_seed; ++seed) seeds.push_back(seed);
  const char* ra_env = std::getenv("BUMPLESS_PAST_RA");
  const bool plant_ra = ra_env != nullptr && std::string(ra_env) == "plant";
  std::printf("force average with the %s ra\n", plant_ra ? "plant's" : "bench's nominal");
  SeedSpread spread_of_M, spread_after;
  int covered = 0, covered_after = 0;
  for (std::size_t s = 0; s < seeds.size(); ++s) {
    const std::uint64_t seed = seeds[s];
    const SimulationResult sim = loop(seed);
    ASSERT_TRUE(sim.ok()) << sim.message;
    const Log log = testing::LogOf(sim, "closed loop, 120 s");
    EquationErrorOptions o = options();
    o.differentiator.half_window = 2;
    o.past_instruments = 8;
    if (plant_ra) o.initial.ra = testing::RigLoopScenario(seed).plant.ra;
    const IdentificationResult r = EstimateMechanical(log, o);
    ASSERT_EQ(r.status, IdentificationStatus::kConverged) << r.BriefReport();
    const ParameterEstimate& M = r.Parameter("M");
    std::printf(
        "seed %3d past samples: M %.4f kg (%+.2f %%) robust [%.4f, %.4f] (se %.2f %%), b %.2f, k "
        "%.1f",
        static_cast<int>(seed), M.value, 100.0 * (M.value / 5.9 - 1.0), M.robust_ci_lower,
        M.robust_ci_upper, 100.0 * M.robust_std_error / 5.9, r.Parameter("b").value,
        r.Parameter("k").value);
    EXPECT_NEAR(M.value, 5.9, 0.03 * 5.9) << seed;
    if (s < compared) {
      EquationErrorOptions ref = options();
      ref.reference = log.y_d;
      const IdentificationResult rr = EstimateMechanical(log, ref);
      ASSERT_EQ(rr.status, IdentificationStatus::kConverged) << rr.BriefReport();
      const ParameterEstimate& Mr = rr.Parameter("M");
      std::printf("; reference IV %.4f [%.4f, %.4f]", Mr.value, Mr.robust_ci_lower,
                  Mr.robust_ci_upper);
      EXPECT_LT(3.0 * (M.robust_ci_upper - M.robust_ci_lower),
                Mr.robust_ci_upper - Mr.robust_ci_lower)
          << seed;
    }
    std::printf("\n");
    const int holds = M.robust_ci_lower <= 5.9 && 5.9 <= M.robust_ci_upper ? 1 : 0;
    covered += holds;
    spread_of_M.Add(M);
    if (s >= compared) {
      covered_after += holds;
      spread_after.Add(M);
    }
    if (s + 1 == compared || s + 1 == seeds.size()) {
      std::printf(
          "past samples over %zu seeds: mean M %.4f kg (%+.2f %%), spread %.4f (%.2f %%), rms "
          "robust se %.4f (%.2f %%), spread / se %.2f, robust interval holds 5.9 on %d\n",
          s + 1, spread_of_M.mean(), 100.0 * (spread_of_M.mean() / 5.9 - 1.0), spread_of_M.spread(),
          100.0 * spread_of_M.spread() / 5.9, spread_of_M.se(), 100.0 * spread_of_M.se() / 5.9,
          spread_of_M.spread() / spread_of_M.se(), covered);
    }
  }
  std::printf(
      "past samples over the %zu seeds 200 ... %d: mean M %.4f kg (%+.2f %%), spread %.2f %%, rms "
      "robust se %.2f %%, robust interval holds 5.9 on %d\n",
      seeds.size() - compared, static_cast<int>(last_seed), spread_after.mean(),
      100.0 * (spread_after.mean() / 5.9 - 1.0), 100.0 * spread_after.spread() / 5.9,
      100.0 * spread_after.se() / 5.9, covered_after);
  EXPECT_NEAR(spread_of_M.mean(), 5.9, 0.01 * 5.9);
  // Coverage: at least c of the n seeds, c the smallest with P(Binomial(n, 0.95) < c) <= 2 %
  // (17 of 20: P(<= 16) = 1.6 %).
  const int n = static_cast<int>(seeds.size());
  double below = 0.0;  // P(X < c)
  int c = 0;
  for (; c < n; ++c) {
    const double p =
        std::exp(std::lgamma(n + 1.0) - std::lgamma(c + 1.0) - std::lgamma(n - c + 1.0) +
                 c * std::log(0.95) + (n - c) * std::log(0.05));
    if (below + p > 0.02) break;
    below += p;
  }
  EXPECT_GE(covered, c) << "of " << n;
  EXPECT_LE(spread_of_M.spread(), 1.5 * spread_of_M.se());
}

}  // namespace
}  // namespace bumpless::identification
