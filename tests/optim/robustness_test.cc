// Robustness study (issue 18): the estimate against a brute-force loop, thread-count
// independence, the intervals' coverage, bad input.
#include "bumpless/optim/robustness.h"

#include <array>
#include <barrier>
#include <chrono>
#include <memory>
#include <stop_token>
#include <cmath>
#include <cstdint>
#include <cstdio>
#include <optional>
#include <thread>
#include <random>
#include <string>
#include <vector>

#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include "bumpless/core/metrics.h"
#include "bumpless/core/model_margin.h"
#include "bumpless/core/plant_fields.h"
#include "bumpless/core/switch_floor.h"
#include "bumpless/core/validation.h"
#include "robustness_test_util.h"

namespace bumpless::optim {
namespace {

using ::testing::HasSubstr;

TEST(RobustnessTest, ParameterUnitsAreThePlantFieldsUnits) {
  EXPECT_EQ(PlantFieldUnit("k"), "N/m");
  EXPECT_EQ(PlantFieldUnit("M"), "kg");
  EXPECT_EQ(PlantFieldUnit("no_such_field"), "");
}

TEST(RobustnessTest, EstimateEqualsABruteForceLoopOverTheSameSamples) {
  // A deliberately short fixed dead zone: some loads of the box have come to rest, others not.
  RobustnessOptions o = testing::ShortStudy(24);
  o.threads = 2;
  const RobustnessResult r = StudyRobustness(o);
  ASSERT_EQ(r.runs.size(), o.samples);
  ASSERT_EQ(r.switches.size(), 2u);  // phase 0 to force, phase 0 switch back
  const SwitchRobustness& back = r.switches[1];
  EXPECT_EQ(back.id.to, Mode::kPosition);

  // Brute force: the plant from each sample's echoed parameters, the controllers' model the
  // nominal plant, the full log (decimation 1), the core's definition of the switch-back peak.
  std::size_t bumps = 0;
  for (const RobustnessSample& sample : r.runs) {
    Scenario s = o.scenario;
    s.model = o.scenario.plant;
    s.simulation.decimation = 1;
    for (std::size_t j = 0; j < r.parameter_names.size(); ++j) {
      ForEachField(s.plant, [&](std::string_view name, double& field, std::string_view) {
        if (name == r.parameter_names[j]) field = sample.parameters[j];
      });
    }
    const SimulationResult run = Simulate(s);
    const std::optional<double> peak = SwitchBackPeak(run.switches, 0);
    if (!peak || *peak > s.switching.F_tol) ++bumps;
    ASSERT_TRUE(peak.has_value()) << "sample " << sample.index << ": " << run.message;
    EXPECT_EQ(*peak, sample.peaks[1]) << "sample " << sample.index;
  }
  EXPECT_EQ(back.exceedances, bumps);
  EXPECT_DOUBLE_EQ(back.probability, static_cast<double>(bumps) / 24.0);
  // The case is not trivial: some samples bump, some do not.
  EXPECT_GT(bumps, 0u);
  EXPECT_LT(bumps, 24u);
  EXPECT_LE(back.interval.lo, back.probability);
  EXPECT_GE(back.interval.hi, back.probability);
  EXPECT_EQ(r.seed, o.seed);
  // The worst case is the sample of the smallest margin, and reproduces.
  ASSERT_FALSE(r.worst.empty());
  double smallest = INFINITY;
  for (const RobustnessSample& sample : r.runs) {
    for (std::size_t i = 0; i < sample.peaks.size(); ++i) {
      smallest =
          std::min(smallest, o.scenario.switching.F_tol - (sample.peaks[i] - sample.floors[i]));
    }
  }
  EXPECT_EQ(r.worst[0].margin, smallest);
  EXPECT_EQ(
      back.margin.min, o.scenario.switching.F_tol - [&] {
        double m = 0.0;
        for (const RobustnessSample& sample : r.runs) m = std::max(m, sample.peaks[1]);
        return m;
      }());
}

// The switch to force is judged as compare, tune, verify and commission judge it (issue 14,
// bumpless/core/switch_floor.h): its peak above its hold-ripple floor, not its raw peak. The
// short study's 2 Hz phase at k ~ 1e3 N/m accelerates the load near its resonance, so its raw
// peaks exceed F_tol while what it adds to the floor does not; a study that counted the raw
// peak would count those samples.
TEST(RobustnessTest, ASwitchToForceIsJudgedAboveItsHoldRippleFloor) {
  RobustnessOptions o = testing::ShortStudy(8);
  // Loads near the model: a damping error moves the force phase's F itself (the short study's
  // b on [50, 200] N s/m gives switch-to-force excesses of 6 to 78 N), and this test is about
  // the floor.
  o.box = {{"k", 995.0, 1005.0}, {"b", 97.0, 103.0}};
  o.threads = 2;
  const RobustnessResult r = StudyRobustness(o);
  ASSERT_EQ(r.switches.size(), 2u);
  const SwitchRobustness& to_force = r.switches[0];
  ASSERT_EQ(to_force.id.to, Mode::kForce);
  const double F_tol = o.scenario.switching.F_tol;
  std::size_t over_floor = 0, raw_over = 0;
  double worst_excess = -INFINITY;
  for (const RobustnessSample& sample : r.runs) {
    Scenario s = o.scenario;
    s.model = o.scenario.plant;
    for (std::size_t j = 0; j < r.parameter_names.size(); ++j) {
      ForEachField(s.plant, [&](std::string_view name, double& field, std::string_view) {
        if (name == r.parameter_names[j]) field = sample.parameters[j];
      });
    }
    const SimulationResult run = Simulate(s);
    const std::optional<ToForceExcess> e = WorstToForceExcess(run);  // the one rule
    ASSERT_TRUE(e.has_value()) << "sample " << sample.index << ": " << run.message;
    EXPECT_EQ(sample.peaks[0], e->peak) << "sample " << sample.index;
    EXPECT_EQ(sample.floors[0], e->floor) << "sample " << sample.index;
    EXPECT_GT(sample.floors[0], 0.0) << "sample " << sample.index;
    EXPECT_EQ(sample.floors[1], 0.0) << "sample " << sample.index;  // a switch back has none
    std::printf("sample %zu: to-force peak %.4g N, floor %.4g N, excess %.4g N\n", sample.index,
                e->peak, e->floor, e->excess);
    if (e->excess > F_tol) ++over_floor;
    if (e->peak > F_tol) ++raw_over;
    worst_excess = std::max(worst_excess, e->excess);
  }
  EXPECT_EQ(to_force.exceedances, over_floor);
  EXPECT_EQ(to_force.margin.min, F_tol - worst_excess);
  // Not trivial: the raw peak exceeds F_tol where the excess does not (measured: peaks 5.6 to
  // 6.4 N over floors 5.2 to 5.3 N, excesses 0.31 to 1.26 N, 3 of 8 above F_tol).
  EXPECT_GT(raw_over, over_floor);
}

TEST(RobustnessTest, ResultsAreIdenticalFor1And2And4Threads) {
  RobustnessOptions o = testing::ShortStudy(12);
  o.scenario.simulation.noise.sigma_y = 1e-6;  // the noise seeds enter too
  o.scenario.simulation.noise.sigma_p = 1e3;
  std::optional<RobustnessResult> first;
  for (int threads : {1, 2, 4}) {
    o.threads = threads;
    const RobustnessResult r = StudyRobustness(o);
    if (!first) {
      first = r;
      continue;
    }
    ASSERT_EQ(r.runs.size(), first->runs.size());
    for (std::size_t i = 0; i < r.runs.size(); ++i) {
      EXPECT_EQ(r.runs[i].seed, first->runs[i].seed);
      EXPECT_EQ(r.runs[i].parameters, first->runs[i].parameters) << threads << " threads";
      EXPECT_EQ(r.runs[i].peaks, first->runs[i].peaks) << threads << " threads";
    }
    for (std::size_t s = 0; s < r.switches.size(); ++s) {
      EXPECT_EQ(r.switches[s].exceedances, first->switches[s].exceedances);
      EXPECT_EQ(r.switches[s].margin.q50, first->switches[s].margin.q50);
    }
  }
  // Noise does enter: the seeds differ between samples.
  EXPECT_NE(first->runs[0].seed, first->runs[1].seed);
}

TEST(RobustnessTest, SamplesArePiecewiseTheSame) {
  // An MPI rank runs a slice; the slices joined equal the whole.
  RobustnessOptions o = testing::ShortStudy(6);
  std::vector<RobustnessSample> joined = RunRobustnessSamples(o, 0, 2);
  for (RobustnessSample& s : RunRobustnessSamples(o, 2, 6)) joined.push_back(std::move(s));
  const std::vector<RobustnessSample> whole = RunRobustnessSamples(o, 0, 6);
  ASSERT_EQ(joined.size(), whole.size());
  for (std::size_t i = 0; i < whole.size(); ++i) {
    EXPECT_EQ(joined[i].index, i);
    EXPECT_EQ(joined[i].peaks, whole[i].peaks);
  }
}

// Exact coverage of a two-sided interval for X ~ Binomial(n, p): sum of P(X = x) over the x
// whose interval holds p.
double Coverage(std::size_t n, double p, IntervalMethod m) {
  double coverage = 0.0;
  for (std::size_t x = 0; x <= n; ++x) {
    const Interval ci = BinomialInterval(x, n, 0.95, m);
    const double nd = static_cast<double>(n), xd = static_cast<double>(x);
    const double pmf =
        std::exp(std::lgamma(nd + 1) - std::lgamma(xd + 1) - std::lgamma(nd - xd + 1) +
                 xd * std::log(p) + (nd - xd) * std::log1p(-p));
    if (ci.lo <= p && p <= ci.hi) coverage += pmf;
  }
  return coverage;
}

TEST(RobustnessTest, IntervalsCoverAKnownProbability) {
  // Clopper-Pearson is exact: coverage >= 95 % for every p. Wilson's coverage oscillates about
  // 95 % (Brown, Cai & DasGupta 2001): its minimum over these p stays above 92 % and its mean
  // near 95 %.
  double wilson_min = 1.0, wilson_sum = 0.0;
  int cases = 0;
  for (std::size_t n : {20u, 100u, 400u}) {
    for (double p : {0.01, 0.02, 0.05, 0.1, 0.2, 0.3, 0.5}) {
      EXPECT_GE(Coverage(n, p, IntervalMethod::kClopperPearson), 0.95) << n << " " << p;
      const double w = Coverage(n, p, IntervalMethod::kWilson);
      wilson_min = std::min(wilson_min, w);
      wilson_sum += w;
      ++cases;
    }
  }
  EXPECT_GT(wilson_min, 0.92);
  EXPECT_NEAR(wilson_sum / cases, 0.95, 0.01);
  // Known values: Wilson 0/100 -> [0, 0.0370]; Clopper-Pearson 0/100 -> upper 1 - 0.025^(1/100).
  EXPECT_NEAR(BinomialInterval(0, 100, 0.95, IntervalMethod::kWilson).hi, 3.8415 / 103.8415, 1e-4);
  EXPECT_NEAR(BinomialInterval(0, 100, 0.95, IntervalMethod::kClopperPearson).hi,
              1.0 - std::pow(0.025, 0.01), 1e-9);
}

TEST(RobustnessTest, ABernoulliSampleOfKnownPIsCovered) {
  // Seeded Bernoulli draws of p = 0.1, n = 200, 400 repetitions: the Clopper-Pearson interval
  // holds p in at least 95 % of them less 3 standard errors of the count.
  std::mt19937_64 rng(7);
  std::bernoulli_distribution bump(0.1);
  int covered = 0;
  const int repetitions = 400;
  for (int rep = 0; rep < repetitions; ++rep) {
    std::size_t x = 0;
    for (int i = 0; i < 200; ++i) x += bump(rng) ? 1 : 0;
    const Interval ci = BinomialInterval(x, 200, 0.95, IntervalMethod::kClopperPearson);
    covered += (ci.lo <= 0.1 && 0.1 <= ci.hi) ? 1 : 0;
  }
  EXPECT_GE(covered, static_cast<int>(repetitions * (0.95 - 3 * std::sqrt(0.95 * 0.05 / 400))));
}

TEST(RobustnessTest, TheSlicesOfASplitStudyCoverEverySampleOnceInOrder) {
  for (const std::size_t n : {std::size_t{1}, std::size_t{7}, std::size_t{12}, std::size_t{100}}) {
    for (int parts = 1; parts <= 5; ++parts) {
      std::size_t next = 0, smallest = n, largest = 0;
      for (int r = 0; r < parts; ++r) {
        const SampleSlice s = SliceOfSamples(n, r, parts);
        EXPECT_EQ(s.begin, next) << n << " samples, part " << r << " of " << parts;
        EXPECT_LE(s.begin, s.end);
        smallest = std::min(smallest, s.end - s.begin);
        largest = std::max(largest, s.end - s.begin);
        next = s.end;
      }
      EXPECT_EQ(next, n) << n << " samples, " << parts << " parts";
      EXPECT_LE(largest - smallest, 1u) << n << " samples, " << parts << " parts";
    }
  }
  EXPECT_EQ(SliceOfSamples(12, 1, 2).begin, 6u);
  EXPECT_THROW(SliceOfSamples(12, 2, 2), std::invalid_argument);
  EXPECT_THROW(SliceOfSamples(12, -1, 2), std::invalid_argument);
  EXPECT_THROW(SliceOfSamples(12, 0, 0), std::invalid_argument);
}

TEST(RobustnessTest, TheRobustWidthSplitOverProcessesIsTheOneProcessWidth) {
  // Two "processes" (threads with a barrier-based all-reduce, as the MPI ranks do with
  // MPI_Allreduce) each run their slice of every sample set: both follow the same bisection
  // and return the one-process result; the slices' counts add up to the whole set's.
  const RobustnessOptions o = testing::ShortStudy(12);
  RobustDeadZoneOptions whole;
  whole.target = 0.4;
  const std::vector<RobustWidth> one = RobustDeadZone(o, whole);
  ASSERT_EQ(one.size(), 1u);

  std::array<std::size_t, 2> counts{};
  std::array<int, 2> calls{};
  std::barrier sync(2);
  std::array<std::vector<RobustWidth>, 2> split;
  const std::array<std::size_t, 3> slices{0, 5, 12};
  const auto process = [&](int r) {
    RobustDeadZoneOptions part = whole;
    part.begin = slices[static_cast<std::size_t>(r)];
    part.end = slices[static_cast<std::size_t>(r) + 1];
    part.sum = [&, r](std::size_t mine) {
      ++calls[static_cast<std::size_t>(r)];
      counts[static_cast<std::size_t>(r)] = mine;
      sync.arrive_and_wait();
      const std::size_t total = counts[0] + counts[1];
      sync.arrive_and_wait();  // both have read before the next set writes
      return total;
    };
    split[static_cast<std::size_t>(r)] = RobustDeadZone(o, part);
  };
  std::thread first(process, 0), second(process, 1);
  first.join();
  second.join();
  for (const std::vector<RobustWidth>& w : split) {
    ASSERT_EQ(w.size(), 1u);
    EXPECT_EQ(w[0].found, one[0].found);
    EXPECT_EQ(w[0].width, one[0].width);
    EXPECT_EQ(w[0].exceedances, one[0].exceedances);
    EXPECT_EQ(w[0].evaluations, one[0].evaluations);
    EXPECT_EQ(w[0].interval.hi, one[0].interval.hi);
  }
  EXPECT_EQ(calls[0], one[0].evaluations);
  EXPECT_EQ(calls[1], one[0].evaluations);
  EXPECT_GT(one[0].evaluations, 2);  // a bisection ran, not only the two ends

  RobustDeadZoneOptions bad = whole;
  bad.begin = 5;
  bad.end = 13;
  try {
    RobustDeadZone(o, bad);
    ADD_FAILURE() << "no exception for a slice past the samples";
  } catch (const FieldError& e) {
    EXPECT_EQ(e.path(), "robust_dead_zone.end");
  }
}

std::string ErrorPath(const RobustnessOptions& o) {
  try {
    Validate(o);
  } catch (const FieldError& e) {
    return e.path();
  }
  return "no error";
}

TEST(RobustnessTest, BadInputNamesTheField) {
  RobustnessOptions o = testing::ShortStudy(4);
  o.box[0].lo = o.box[0].hi + 1.0;
  EXPECT_EQ(ErrorPath(o), "robustness.box[0].lo");

  o = testing::ShortStudy(4);
  o.scenario.plant.valve = ValveModel::kFirstOrder;
  o.scenario.plant.valve_bandwidth = 200.0;
  o.box.push_back({"valve_bandwidth", -10.0, 200.0});
  EXPECT_EQ(ErrorPath(o), "robustness.box[3].lo");

  o = testing::ShortStudy(4);  // a static valve has no bandwidth to sample
  o.box.push_back({"valve_bandwidth", 100.0, 200.0});
  EXPECT_EQ(ErrorPath(o), "robustness.box[3].name");

  o = testing::ShortStudy(4);
  o.box[1].name = "stiffness";
  EXPECT_EQ(ErrorPath(o), "robustness.box[1].name");

  for (double c : {0.0, 1.0, 1.5}) {
    o = testing::ShortStudy(4);
    o.confidence = c;
    EXPECT_EQ(ErrorPath(o), "robustness.confidence");
  }
  o = testing::ShortStudy(4);
  o.samples = 0;
  EXPECT_EQ(ErrorPath(o), "robustness.samples");

  o = testing::ShortStudy(4);
  o.gaussian = ParameterGaussian{
      {"k"}, Eigen::VectorXd::Constant(1, 1000.0), Eigen::MatrixXd::Constant(1, 1, -1.0)};
  EXPECT_EQ(ErrorPath(o), "robustness.gaussian.covariance");
  o.gaussian->covariance(0, 0) = 100.0;
  EXPECT_EQ(ErrorPath(o), "robustness.parameters");  // k in the box and the gaussian

  o = testing::ShortStudy(4);
  for (double target : {0.0, 1.0, -0.1, 2.0}) {
    try {
      RobustDeadZoneOptions search;
      search.target = target;
      RobustDeadZone(o, search);
      ADD_FAILURE() << "no exception for target " << target;
    } catch (const FieldError& e) {
      EXPECT_EQ(e.path(), "robust_dead_zone.target");
      EXPECT_THAT(e.what(), HasSubstr("]0, 1["));
    }
  }
}

TEST(RobustnessTest, GaussianDrawsFollowTheCovariance) {
  // Mean and covariance of 4000 draws of (k, b) with a correlation of 0.8, against the given
  // ones within 4 standard errors; no simulation runs (SampleScenario only).
  RobustnessOptions o = testing::ShortStudy(4000);
  o.box.clear();
  Eigen::MatrixXd c(2, 2);
  c << 100.0 * 100.0, 0.8 * 100.0 * 10.0, 0.8 * 100.0 * 10.0, 10.0 * 10.0;
  o.gaussian = ParameterGaussian{{"k", "b"}, Eigen::Vector2d(1000.0, 100.0), c};
  Validate(o);
  Eigen::Vector2d sum = Eigen::Vector2d::Zero();
  Eigen::Matrix2d sum2 = Eigen::Matrix2d::Zero();
  for (std::size_t i = 0; i < o.samples; ++i) {
    std::vector<double> p;
    SampleScenario(o, i, &p);
    const Eigen::Vector2d x(p[0], p[1]);
    sum += x;
    sum2 += x * x.transpose();
  }
  const double n = static_cast<double>(o.samples);
  const Eigen::Vector2d mean = sum / n;
  const Eigen::Matrix2d cov = sum2 / n - mean * mean.transpose();
  EXPECT_NEAR(mean[0], 1000.0, 4 * 100.0 / std::sqrt(n));
  EXPECT_NEAR(mean[1], 100.0, 4 * 10.0 / std::sqrt(n));
  EXPECT_NEAR(cov(0, 0) / c(0, 0), 1.0, 4 * std::sqrt(2.0 / n));
  EXPECT_NEAR(cov(1, 1) / c(1, 1), 1.0, 4 * std::sqrt(2.0 / n));
  EXPECT_NEAR(cov(0, 1) / std::sqrt(cov(0, 0) * cov(1, 1)), 0.8, 4 * (1 - 0.64) / std::sqrt(n));
}

TEST(RobustnessTest, TheControlDelayIsDrawnPerSampleFromItsOwnStream) {
  // delay_probability q: each sample draws its one-sample delay after its parameters and noise
  // seed, so those stay as without it; the runs are the core's with that delay, and the result
  // does not depend on the thread count.
  RobustnessOptions o = testing::ShortStudy(16);
  o.scenario.simulation.noise.sigma_y = 1e-6;
  const RobustnessResult plain = StudyRobustness(o);
  o.delay_probability = 0.5;
  o.threads = 1;
  const RobustnessResult one = StudyRobustness(o);
  o.threads = 2;
  const RobustnessResult two = StudyRobustness(o);
  ASSERT_EQ(one.runs.size(), 16u);
  std::size_t delayed = 0;
  for (std::size_t i = 0; i < one.runs.size(); ++i) {
    const RobustnessSample& r = one.runs[i];
    EXPECT_EQ(r.parameters, plain.runs[i].parameters) << i;
    EXPECT_EQ(SampleScenario(o, i).simulation.noise.seed, [&] {
      RobustnessOptions q0 = o;
      q0.delay_probability = 0.0;
      return SampleScenario(q0, i).simulation.noise.seed;
    }()) << i;
    EXPECT_EQ(r.control_delay, SampleScenario(o, i).simulation.control_delay) << i;
    EXPECT_EQ(r.control_delay, two.runs[i].control_delay) << i;
    EXPECT_EQ(r.peaks, two.runs[i].peaks) << i;
    delayed += static_cast<std::size_t>(r.control_delay);
    // The run is the core's with the drawn delay.
    const SimulationResult run = Simulate(SampleScenario(o, i));
    EXPECT_EQ(SwitchPeak(run.switches, StudiedSwitches(o.scenario)[1]), r.peaks[1]) << i;
    if (r.control_delay == 0) {
      EXPECT_EQ(r.peaks, plain.runs[i].peaks) << i;
    }
  }
  EXPECT_EQ(one.delayed, delayed);
  EXPECT_EQ(one.delay_probability, 0.5);
  EXPECT_GT(delayed, 0u);  // both kinds drawn (16 draws at q = 0.5)
  EXPECT_LT(delayed, 16u);
  for (const WorstCase& w : one.worst) EXPECT_EQ(w.control_delay, one.runs[w.index].control_delay);
  // q = 1: every sample delayed; q outside [0, 1] names the field.
  o.samples = 3;
  o.delay_probability = 1.0;
  for (std::size_t i = 0; i < 3; ++i) EXPECT_EQ(SampleScenario(o, i).simulation.control_delay, 1);
  for (double q : {-0.1, 1.5}) {
    o.delay_probability = q;
    EXPECT_EQ(ErrorPath(o), "robustness.delay_probability") << q;
  }
}

TEST(RobustnessTest, ASampleWhoseForceLoopIsLostCountsAsABumpNotABumplessSwitch) {
  // Issue 14: under the sampled-data force law the short program's loop is lost beyond b = 2.2
  // b_model (bumpless/core/model_margin.h: the cycle reaches the stroke's end, where the force
  // loop is unstable at 1 kHz), not monotonically in b (model_margin_test.cc, kLost: from
  // 2.215 most ratios leave the physical domain, some complete saturated), but every ratio on a
  // 0.001 grid over [2.470, 2.527] does. Such a sample leaves the physical domain before its
  // switch back: the switch is unknown and counts as an exceedance, never as a bumpless switch.
  RobustnessOptions o = testing::ShortStudy(2);
  ASSERT_TRUE(o.scenario.controller.force.sampled_force_law);
  o.scenario.switching.policy = SwitchPolicy::kSupplied;
  o.scenario.switching.supplied_widths = {2.0};
  o.box = {{"k", 997.83, 997.83}, {"b", 248.0, 252.0}, {"M", 5.9127, 5.9127}};
  const RobustnessResult r = StudyRobustness(o);
  ASSERT_EQ(r.runs.size(), 2u);
  for (const RobustnessSample& s : r.runs) {
    EXPECT_EQ(s.status, SimulationStatus::kLeftPhysicalDomain);
    EXPECT_TRUE(std::isnan(s.peaks.at(1)));
  }
  EXPECT_EQ(r.failed_runs, 2u);
  const SwitchRobustness& back = r.switches.at(1);
  EXPECT_EQ(back.id.to, Mode::kPosition);
  EXPECT_EQ(back.exceedances, 2u);
  EXPECT_EQ(back.unknown, 2u);
  EXPECT_EQ(back.interval.hi, 1.0);
  // The margin had said so before any run: b / b_model >= 2.48 lies beyond its upper end.
  ModelMarginOptions margin;
  margin.cycles = ProgramForceCycles(o.scenario.program);
  const ModelMargin m = ForceLoopModelMargin(o.scenario.plant, o.scenario.controller, margin);
  EXPECT_LT(m.upper, 248.0 / o.scenario.plant.b);
}

TEST(RobustnessTest, AStopRequestEndsTheStudyAndTheSearchCancelled) {
  // A stop requested once the first sample is done (from the progress callback, as a Ctrl-C
  // handler's thread would): the samples not started are cancelled at once, and so is the
  // robust width's search after its first sample.
  const auto source = std::make_unique<std::stop_source>();  // on the heap: see commissioning_test
  RobustnessOptions o = testing::ShortStudy(8);
  o.threads = 1;
  o.stop = source->get_token();
  o.progress = [&](std::size_t done, std::size_t) {
    if (done == 1) source->request_stop();
  };
  const auto start = std::chrono::steady_clock::now();
  const RobustnessResult r = StudyRobustness(o);
  EXPECT_TRUE(r.cancelled);
  EXPECT_EQ(r.runs[0].status, SimulationStatus::kCompleted);
  for (std::size_t i = 1; i < r.runs.size(); ++i) {
    EXPECT_EQ(r.runs[i].status, SimulationStatus::kCancelled) << i;
    EXPECT_TRUE(std::isnan(r.runs[i].peaks[1])) << i;
  }
  EXPECT_EQ(r.failed_runs, 7u);

  const auto search_source = std::make_unique<std::stop_source>();
  o.stop = search_source->get_token();
  o.progress = [&](std::size_t done, std::size_t) {
    if (done == 1) search_source->request_stop();
  };
  RobustDeadZoneOptions search;
  search.target = 0.4;
  const std::vector<RobustWidth> w = RobustDeadZone(o, search);
  const double seconds =
      std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
  ASSERT_EQ(w.size(), 1u);
  EXPECT_TRUE(w[0].cancelled);
  EXPECT_FALSE(w[0].found);
  EXPECT_EQ(w[0].evaluations, 1);  // no sample set after the stop
  EXPECT_THAT(w[0].message, HasSubstr("cancelled"));
  // Promptly: two samples run (0.08 s in a release build on 2 loaded cores), where the search
  // alone runs 8 samples per set over a bisection's sets (TheRobustWidthSplitOverProcesses...
  // runs it on 12 samples in about 7 s).
  EXPECT_LT(seconds, 3.0);
}

TEST(RobustnessTest, TheStaticForceStepIsCountedAndNamedWhereNoWidthHelps) {
  // Rigs 10-12 % stiffer than the controllers' model: at the switch back the load rests at
  // y_sp = 50 mm where the rig pushes k y_sp + M g against the model's F0, a static step of
  // (k - k_m) y_sp = 5-6 N > F_tol that no dead zone removes. The study counts it per rig, and
  // the robust width, not found, says why.
  RobustnessOptions o = testing::ShortStudy(3);
  o.box = {{"k", 1100.0, 1120.0}};
  const RobustnessResult r = StudyRobustness(o);
  const SwitchRobustness& back = r.switches[1];
  ASSERT_EQ(back.id.to, Mode::kPosition);
  EXPECT_EQ(back.static_exceedances, 3u);
  EXPECT_EQ(r.switches[0].static_exceedances, 0u);  // a switch to force has none
  double largest = 0.0;
  for (const RobustnessSample& s : r.runs) {
    const double step = (s.parameters[0] - o.scenario.plant.k) * 0.05;  // [N]
    EXPECT_NEAR(StaticForceStep(SampleScenario(o, s.index), 0), step, 1e-9 * step);
    EXPECT_GE(s.peaks[1], step - 1e-6) << s.index;  // the metric reads at least the step
    largest = std::max(largest, step);
  }
  EXPECT_NEAR(back.static_step_max, largest, 1e-9 * largest);
  RobustDeadZoneOptions search;
  search.target = 0.7;  // 3 samples: 0 exceedances allowed (Wilson upper end 0.56)
  search.max_width = 2.0;
  const std::vector<RobustWidth> w = RobustDeadZone(o, search);
  ASSERT_EQ(w.size(), 1u);
  EXPECT_FALSE(w[0].found);
  EXPECT_THAT(w[0].message, HasSubstr("3 of 3 rigs have a static force step"));
}

}  // namespace
}  // namespace bumpless::optim

namespace bumpless::optim {
namespace {

TEST(RobustnessGaussianTest, TheBenchsNormalIsCentredOnItsPlantAndTheNormalsFollowIt) {
  PlantParams plant = DefaultPlant();
  plant.k = 1234.0;
  plant.M = 5.5;
  Eigen::MatrixXd c(2, 2);
  c << 4.0, -1.0, -1.0, 9.0;
  const ParameterGaussian bench = GaussianAround(plant, {"M", "k"}, c);
  EXPECT_EQ(bench.names, (std::vector<std::string>{"M", "k"}));
  EXPECT_EQ(bench.mean[0], 5.5);
  EXPECT_EQ(bench.mean[1], 1234.0);
  EXPECT_EQ(bench.covariance, c);
  // The bench's block first, then one independent variance per --normal: block-diagonal.
  const std::optional<ParameterGaussian> g =
      CombineGaussians(bench, {{"b", 80.0, 3.0}, {"F_C", 2.0, 0.5}});
  ASSERT_TRUE(g.has_value());
  EXPECT_EQ(g->names, (std::vector<std::string>{"M", "k", "b", "F_C"}));
  EXPECT_EQ(g->mean, (Eigen::Vector4d(5.5, 1234.0, 80.0, 2.0)));
  Eigen::MatrixXd expected = Eigen::MatrixXd::Zero(4, 4);
  expected.topLeftCorner(2, 2) = c;
  expected(2, 2) = 9.0;
  expected(3, 3) = 0.25;
  EXPECT_EQ(g->covariance, expected);
  const std::optional<ParameterGaussian> alone = CombineGaussians(std::nullopt, {{"k", 1e3, 2.0}});
  ASSERT_TRUE(alone.has_value());
  EXPECT_EQ(alone->names, std::vector<std::string>{"k"});
  EXPECT_EQ(alone->covariance(0, 0), 4.0);
  EXPECT_FALSE(CombineGaussians(std::nullopt, {}).has_value());
  EXPECT_FALSE(CombineGaussians(GaussianAround(plant, {}, Eigen::MatrixXd(0, 0)), {}).has_value());
}

TEST(RobustnessGaussianTest, BadInputNamesTheField) {
  const auto path = [](const auto& call) {
    try {
      call();
    } catch (const FieldError& e) {
      return e.path();
    }
    return std::string("(no error)");
  };
  EXPECT_EQ(path([] {
              CombineGaussians(std::nullopt, {{"k", 1e3, 1.0}, {"b", 80.0, -1.0}});
            }),
            "normal[1].sd");
  EXPECT_EQ(path([] {
              CombineGaussians(std::nullopt, {{"k", 1e3, std::nan("")}});
            }),
            "normal[0].sd");
  EXPECT_EQ(path([] {
              GaussianAround(DefaultPlant(), {"k", "stiffness"}, Eigen::Matrix2d::Identity());
            }),
            "names[1]");
  EXPECT_EQ(path([] { GaussianAround(DefaultPlant(), {"k"}, Eigen::Matrix2d::Identity()); }),
            "covariance");
}

TEST(UsedWidthsTest, TheRobustWidthWhereFoundElseTheFallback) {
  std::vector<RobustWidth> robust(3);
  robust[0].found = true;
  robust[0].width = 0.42;
  robust[1].found = false;
  robust[1].width = 0.99;  // the largest width searched: not used
  robust[2].found = true;
  robust[2].width = 0.17;
  EXPECT_EQ(UsedWidths(robust, {0.3, 0.5, 0.2}), (std::vector<double>{0.42, 0.5, 0.17}));
  EXPECT_EQ(UsedWidths({}, {0.3}), std::vector<double>{0.3});
  EXPECT_THROW(UsedWidths(robust, {0.3, 0.5}), FieldError);
}

}  // namespace
}  // namespace bumpless::optim
