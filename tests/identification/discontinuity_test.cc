// Discontinuities in a log (log.h, "Discontinuities"; issue 16, "a discontinuity inside a log is
// not detected"): the detector on the project's clean logs (no joint) and on joined records, and
// what the estimators do with the joints (both estimate over the records jointly: shooting's
// segments, equation error's filter stencils inside one record).
#include <algorithm>
#include <cmath>
#include <limits>
#include <string>
#include <string_view>
#include <vector>

#include <fmt/format.h>
#include <gtest/gtest.h>

#include "bumpless/core/validation.h"
#include "bumpless/identification/estimation.h"
#include "bumpless/identification/identify.h"
#include "bumpless/identification/log.h"
#include "bumpless/io/config.h"
#include "bumpless/io/log_reader.h"
#include "synthetic_log.h"

namespace bumpless::identification {
namespace {

// The ground truth of data/logs/rig.csv (data/logs/rig.toml).
constexpr double kTrueK = 2500.0;  // [N/m]
constexpr double kTrueB = 140.0;   // [N s/m]

Log Rig() {
  return io::ReadTextLog(BUMPLESS_DATA_DIR "/logs/rig.csv");
}

PlantParams RigBench() {
  return io::LoadScenario(BUMPLESS_DATA_DIR "/logs/rig.toml").plant;
}

// Every channel of a log, t first (Log::data).
constexpr Channel kChannels[] = {Channel::kT,  Channel::kU,  Channel::kY, Channel::kV,
                                 Channel::kP1, Channel::kP2, Channel::kF, Channel::kYd};

// Samples [first, last) of `b` appended to `a`; the appended times shifted by `shift` [s].
void Append(Log& a, const Log& b, std::size_t first, std::size_t last, double shift) {
  const std::size_t n = a.size();
  for (Channel c : kChannels) {
    const std::vector<double>& from = b.data(c);
    if (from.empty()) continue;
    a.data(c).insert(a.data(c).end(), from.begin() + static_cast<std::ptrdiff_t>(first),
                     from.begin() + static_cast<std::ptrdiff_t>(last));
  }
  for (std::size_t i = n; i < a.t.size(); ++i) a.t[i] += shift;
  a.line.resize(a.t.size());
  for (std::size_t i = 0; i < a.line.size(); ++i) a.line[i] = static_cast<int>(i) + 2;
}

// `rig` with samples [from, to) not logged: the rig ran on, t keeps its true values.
Log WithGap(const Log& rig, std::size_t from, std::size_t to, std::string source) {
  Log gap = rig;
  gap.source = std::move(source);
  for (Channel c : kChannels) gap.data(c).clear();
  Append(gap, rig, 0, from, 0.0);
  Append(gap, rig, to, rig.size(), 0.0);
  return gap;
}

// rig.csv tiled twice, the second copy's t shifted so that t stays uniform: the state jumps at
// the joint (the first copy ends at v = -3.9 mm/s, the second starts at rest).
Log TiledRig() {
  const Log rig = Rig();
  Log log = rig;
  log.source = "tiled rig.csv";
  Append(log, rig, 0, rig.size(), static_cast<double>(rig.size()) * rig.dt);
  ValidateLog(log, 0.01, 10);
  return log;
}

// The estimate over TiledRig (r) against rig.csv's own (one): two records, both used, twice the
// rows, the verdict not "not one continuous record", each free parameter's value within
// value_tol of rig.csv's standard error, the classical error 1 / sqrt(2) of rig.csv's (1e-3),
// the robust one about that (5 %: its bandwidth is chosen from both records).
void ExpectTheTiledEstimateIsTheRigs(const IdentificationResult& one, const IdentificationResult& r,
                                     double value_tol, std::string_view label) {
  ASSERT_EQ(r.discontinuities.size(), 1u);
  EXPECT_TRUE(r.records_split);
  ASSERT_EQ(r.records.size(), 2u);
  EXPECT_TRUE(r.records[0].used && r.records[1].used);
  EXPECT_EQ(r.samples_used, 2 * one.samples_used);
  EXPECT_EQ(r.adequacy.verdict.find("not one continuous record"), std::string::npos)
      << r.adequacy.verdict;
  for (const ParameterEstimate& p : one.parameters) {
    if (!p.free) continue;
    const ParameterEstimate& q = r.Parameter(p.name);
    fmt::print(
        "{}{}: rig.csv {:.9g} +- {:.4g} (robust {:.4g}); tiled {:.9g} +- {:.4g} (robust {:.4g})\n",
        label, p.name, p.value, p.std_error, p.robust_std_error, q.value, q.std_error,
        q.robust_std_error);
    EXPECT_NEAR(q.value, p.value, value_tol * p.std_error) << p.name;
    EXPECT_NEAR(q.std_error * std::sqrt(2.0), p.std_error, 1e-3 * p.std_error) << p.name;
    ASSERT_TRUE(q.has_robust() && p.has_robust()) << p.name;
    EXPECT_NEAR(q.robust_std_error * std::sqrt(2.0), p.robust_std_error, 0.05 * p.robust_std_error)
        << p.name;
  }
}

TEST(DiscontinuityTest, NoJointInTheProjectsCleanLogs) {
  const auto expect_none = [](const Log& log) {
    const std::vector<Discontinuity> d = FindDiscontinuities(log);
    EXPECT_TRUE(d.empty()) << log.source << ": " << (d.empty() ? "" : d.front().message);
  };
  expect_none(Rig());
  expect_none(io::ReadTextLog(BUMPLESS_DATA_DIR "/logs/commissioning.csv"));
  io::LogReadOptions mts;  // data/logs/mts/README.md
  mts.skip_lines = 7;
  mts.header_row = false;
  mts.columns = {{"t", "", 1, 1e-3, 0.0, "s"},
                 {"y", "", 3, 10.0, 0.0, "mm"},
                 {"F", "", 4, 9806.65, 0.0, "N"},
                 {"u", "", 5, 1.0, 0.0, "V"}};
  for (const char* f : {"0A.txt", "1A.txt", "0A_chirp_slice.txt"}) {
    expect_none(io::ReadTextLog(std::string(BUMPLESS_DATA_DIR "/logs/mts/") + f, mts));
  }
  io::LogReadOptions faster;  // data/logs/faster/README.md
  faster.columns = {{"t", "t", 0, 1.0, 0.0, "s"},
                    {"u", "u", 0, 1.0, 0.0, "V"},
                    {"y", "d", 0, 1.0, 0.0, "mm"},
                    {"F", "y", 0, 1.0, 0.0, "N"}};
  faster.dt = 0.007753125881357526;
  const Log f = io::ReadTextLog(BUMPLESS_DATA_DIR "/logs/faster/faster.csv", faster);
  expect_none(f);
  // The FASTER force rings at the sampling rate: its jump statistic reaches 15.6, within the
  // threshold 20 (log.h); the test is not blind there.
  DiscontinuityOptions tight;
  tight.jump_threshold = 15.0;
  EXPECT_FALSE(FindDiscontinuities(f, tight).empty());
}

TEST(DiscontinuityTest, ALongContinuousLogHasNoJoint) {
  // 120 s of the commissioning loop (a 1 kHz closed loop with the noise fed back), with v.
  Scenario s = testing::CommissioningScenario(11);
  Program long_program = s.program;
  for (int k = 0; k < 14; ++k) {
    long_program.segments.insert(long_program.segments.end(), s.program.segments.begin(),
                                 s.program.segments.end());
  }
  s.program = long_program;
  const SimulationResult r = Simulate(s);
  Log log = testing::LogOf(r);
  log.v = r.series.column("v");
  ASSERT_GT(log.size(), 100000u);
  const std::vector<Discontinuity> d = FindDiscontinuities(log);
  EXPECT_TRUE(d.empty()) << d.front().message;
}

TEST(DiscontinuityTest, TheTiledRigLogHasOneJointAtTheCopy) {
  const Log log = TiledRig();
  const std::vector<Discontinuity> d = FindDiscontinuities(log);
  ASSERT_EQ(d.size(), 1u);
  EXPECT_EQ(d[0].sample, 8026u);
  EXPECT_NEAR(d[0].t, 8.026, 1e-9);
  EXPECT_EQ(d[0].channel, "y, v");
  EXPECT_GT(d[0].z, 20.0);
  EXPECT_TRUE(d[0].message.starts_with(
      "tiled rig.csv:8028: the log has a discontinuity at t = 8.026 s: position moves 38.6 um"))
      << d[0].message;
  // Without the logged velocity, the position step alone (11.5 sigma) is within what real
  // records make (log.h): not found, and said so in the header.
  Log no_v = log;
  no_v.v.clear();
  EXPECT_TRUE(FindDiscontinuities(no_v).empty());
}

TEST(DiscontinuityTest, AGapInTimeAndTimeGoingBackAreJoints) {
  const Log rig = Rig();
  // 100 samples not logged: the rig ran on, t keeps its true values.
  Log gap = WithGap(rig, 4000, 4100, "gap.csv");
  std::vector<Discontinuity> d = FindDiscontinuities(gap);
  ASSERT_EQ(d.size(), 1u);
  EXPECT_EQ(d[0].sample, 4000u);
  EXPECT_EQ(d[0].channel, "t");
  EXPECT_NEAR(d[0].jump, 0.101, 1e-9);
  EXPECT_EQ(d[0].message,
            "gap.csv:4002: the log has a discontinuity at t = 4.1 s: a time gap of 0.101 s after "
            "t = 3.999 s (about 100 samples missing at the median step 0.001 s)");
  // Detection off: the time column's joints are joints still (no uniform model runs across a
  // gap).
  DiscontinuityOptions off;
  off.detect = false;
  ASSERT_EQ(FindDiscontinuities(gap, off).size(), 1u);
  EXPECT_EQ(FindDiscontinuities(gap, off)[0].channel, "t");
  // Two records concatenated without re-stamping: time goes back.
  Log back = rig;
  back.source = "back.csv";
  Append(back, rig, 0, 100, 0.0);
  d = FindDiscontinuities(back);
  ASSERT_FALSE(d.empty());
  EXPECT_EQ(d[0].sample, rig.size());
  EXPECT_EQ(d[0].channel, "t");
  EXPECT_TRUE(d[0].message.find("time goes back from 8.025 s") != std::string::npos)
      << d[0].message;
}

// A log built in memory need not come through a reader's ValidateLog (issue 16): a time
// repeated is invalid input there too, not a joint (before: FindDiscontinuities reported a step of
// 0 as "time goes back", and the estimators split the log there). Refused naming the line, the
// time column and the sample, as the readers refuse it; so is a time that is not finite.
TEST(DiscontinuityTest, ARepeatedTimeInALogBuiltInMemoryIsRefusedNotAJoint) {
  Log log;
  log.source = "memory";
  for (int i = 0; i < 50; ++i) {
    log.t.push_back(1e-3 * i);
    log.y.push_back(1e-4 * std::sin(0.1 * i));
  }
  ASSERT_TRUE(FindDiscontinuities(log).empty());
  Log repeated = log;
  repeated.t[5] = repeated.t[4];
  const auto expect_refused = [](const Log& l, std::string_view message) {
    try {
      const std::vector<Discontinuity> d = FindDiscontinuities(l);
      ADD_FAILURE() << "not refused; joints found: " << d.size()
                    << (d.empty() ? "" : ": " + d.front().message);
    } catch (const LogError& e) {
      EXPECT_EQ(std::string_view(e.what()), message);
    }
  };
  expect_refused(repeated,
                 "memory:6: column (t): time 0.004 s is not after the previous sample's 0.004 s "
                 "(sample 5, from 0): a time repeated is two samples at one instant, not a joint");
  // With the reader's line numbers and column label, the reader's words (log_reader_test).
  Log from_file = repeated;
  from_file.source = "bench.csv";
  from_file.column_label[0] = "column 1 (t)";
  for (int i = 0; i < 50; ++i) from_file.line.push_back(i + 2);
  expect_refused(
      from_file,
      "bench.csv:7: column 1 (t): time 0.004 s is not after the previous sample's 0.004 "
      "s (sample 5, from 0): a time repeated is two samples at one instant, not a joint");
  try {
    ValidateLog(from_file, 0.01, 10);
    ADD_FAILURE() << "ValidateLog read a repeated time";
  } catch (const LogError& e) {
    EXPECT_STREQ(e.what(),
                 "bench.csv:7: column 1 (t): time 0.004 s is not after the previous sample's "
                 "0.004 s");
  }
  Log nan = log;
  nan.t[7] = std::nan("");
  expect_refused(nan, "memory:8: column (t): non-finite value 'nan' (sample 7, from 0)");
  // A step back is still a joint (records joined).
  Log back = log;
  for (std::size_t i = 25; i < back.size(); ++i) back.t[i] -= 0.02;
  const std::vector<Discontinuity> d = FindDiscontinuities(back);
  ASSERT_EQ(d.size(), 1u);
  EXPECT_EQ(d[0].sample, 25u);
  EXPECT_EQ(d[0].channel, "t");
  // The estimators (which call FindDiscontinuities on the log they are given) refuse it too.
  ShootingOptions o;
  o.free = {"k"};
  o.segment_samples = 10;
  repeated.u.assign(repeated.size(), 0.0);
  try {
    EstimateByShooting(repeated, o);
    ADD_FAILURE() << "shooting ran over a repeated time";
  } catch (const LogError& e) {
    EXPECT_TRUE(std::string_view(e.what()).ends_with("not a joint")) << e.what();
  }
}

// A bad value in any channel of a log built in memory (a NaN, an overload marker) is refused
// as ValidateLog refuses it for a file's log, in the readers' words, with the sample (before:
// only a non-finite t was; a NaN in y went into the search, whose statistics it poisons).
TEST(DiscontinuityTest, ABadValueInALogBuiltInMemoryIsRefusedAsTheReadersRefuseIt) {
  Log log;
  log.source = "memory";
  for (int i = 0; i < 50; ++i) {
    const double y = 1e-4 * std::sin(0.1 * i);
    log.t.push_back(1e-3 * i);
    log.u.push_back(0.1);
    log.y.push_back(y);
    log.v.push_back(1e-2 * std::cos(0.1 * i));
    log.p1.push_back(1e7 + 1e5 * y);
    log.p2.push_back(1e7 - 1e5 * y);
    log.F.push_back(100.0 * y);
    log.y_d.push_back(y);
  }
  ASSERT_TRUE(FindDiscontinuities(log).empty());
  for (Channel c : kChannels) {
    for (const double bad : {std::nan(""), -std::numeric_limits<double>::infinity(), 9.9e37}) {
      Log l = log;
      l.data(c)[7] = bad;
      // ValidateLog's message for the same log (it numbers the lines as FindDiscontinuities does).
      std::string reader;
      try {
        Log validated = l;
        ValidateLog(validated, 0.01, 10);
        ADD_FAILURE() << "ValidateLog read " << bad << " in " << ChannelName(c);
      } catch (const LogError& e) {
        reader = e.what();
      }
      ASSERT_TRUE(reader.starts_with(fmt::format("memory:8: column ({}): ", ChannelName(c))))
          << reader;
      try {
        const std::vector<Discontinuity> d = FindDiscontinuities(l);
        ADD_FAILURE() << bad << " in " << ChannelName(c)
                      << " not refused; joints found: " << d.size();
      } catch (const LogError& e) {
        EXPECT_EQ(std::string(e.what()), reader + " (sample 7, from 0)");
      }
    }
  }
  Log nan = log;
  nan.y[7] = std::nan("");
  try {
    FindDiscontinuities(nan);
    ADD_FAILURE() << "a NaN in y not refused";
  } catch (const LogError& e) {
    EXPECT_STREQ(e.what(), "memory:8: column (y): non-finite value 'nan' (sample 7, from 0)");
  }
}

// The median step is one definition (ValidateLog's): the median of the steps forward; a step
// back is a joint, not a sampling interval. Four records joined (three steps back), steps of 1.0
// and 1.1 ms (10 and 9) and one of 1.6 ms: the median forward is 1.1 ms, so 1.6 ms is jitter
// (below 1.5 x 1.1 ms), not a gap. Before, FindDiscontinuities took the median over every step,
// the three back included (1.0 ms): it called the 1.6 ms step a time gap, and its z (step /
// median) of the joints was against 1.0 ms, where ValidateLog's dt is 1.1 ms.
TEST(DiscontinuityTest, TheMedianStepIsOverTheStepsForwardAsValidateLogTakesIt) {
  const std::vector<std::vector<double>> records = {{1.0, 1.1, 1.0, 1.1, 1.0, 1.1},
                                                    {1.0, 1.1, 1.0, 1.6, 1.1, 1.0},
                                                    {1.1, 1.0, 1.1, 1.0, 1.1},
                                                    {1.0, 1.0, 1.1}};  // [ms]
  Log log;
  log.source = "memory";
  std::vector<std::size_t> starts;
  for (const std::vector<double>& steps : records) {
    starts.push_back(log.t.size());
    double t = 0.0;  // each record's clock starts at 0 s
    log.t.push_back(t);
    for (const double step : steps) log.t.push_back(t += 1e-3 * step);
  }
  log.y.assign(log.t.size(), 0.0);
  Log validated = log;
  ValidateLog(validated, 0.5, 10);  // 1.6 ms is 45 % off 1.1 ms: jitter within 50 %
  ASSERT_NEAR(validated.dt, 1.1e-3, 1e-12);
  DiscontinuityOptions o;
  o.detect = false;  // the time column's joints only
  const std::vector<Discontinuity> d = FindDiscontinuities(log, o);
  ASSERT_EQ(d.size(), 3u) << d.back().message;
  for (std::size_t k = 0; k < d.size(); ++k) {
    EXPECT_EQ(d[k].sample, starts[k + 1]);
    EXPECT_EQ(d[k].channel, "t");
    EXPECT_LT(d[k].jump, 0.0);
    EXPECT_NEAR(d[k].jump / d[k].z, validated.dt, 1e-12 * validated.dt) << d[k].message;
    EXPECT_NE(d[k].message.find("median 0.0011 s"), std::string::npos) << d[k].message;
  }
}

TEST(DiscontinuityTest, ASpikeIsNotAJoint) {
  Log log = Rig();
  log.y[3000] += 100e-6;  // one sample 100 um off (about 100 sigma)
  EXPECT_TRUE(FindDiscontinuities(log).empty()) << FindDiscontinuities(log).front().message;
  log.p1[5000] += 5e5;  // and a 5 bar spike
  EXPECT_TRUE(FindDiscontinuities(log).empty()) << FindDiscontinuities(log).front().message;
  // A step of the same 100 um at sample 3000 is one.
  for (std::size_t i = 3001; i < log.size(); ++i) log.y[i] += 100e-6;
  const std::vector<Discontinuity> d = FindDiscontinuities(log);
  ASSERT_EQ(d.size(), 1u);
  EXPECT_EQ(d[0].sample, 3000u);
}

TEST(DiscontinuityTest, InvalidOptionsNameTheField) {
  DiscontinuityOptions o;
  o.time_gap = 1.0;
  try {
    Validate(o);
    ADD_FAILURE();
  } catch (const FieldError& e) {
    EXPECT_EQ(e.path(), "DiscontinuityOptions.time_gap");
  }
  ShootingOptions s;
  s.joints = {100, 50};
  try {
    Validate(s);
    ADD_FAILURE();
  } catch (const FieldError& e) {
    EXPECT_EQ(e.path(), "ShootingOptions.joints[1]");
  }
  EquationErrorOptions ee;  // the same rule (ValidateJoints), under its own name
  ee.joints = {0};
  try {
    Validate(ee);
    ADD_FAILURE();
  } catch (const FieldError& e) {
    EXPECT_EQ(e.path(), "EquationErrorOptions.joints[0]");
  }
}

// The repro of the issue: shooting over the tiled rig.csv took 18 iterations and gave k = 1860
// N/m, "fits", with a classical interval that excluded the truth. Split at the joint, the two
// records are estimated jointly: the truth inside both intervals, the records reported.
TEST(DiscontinuityTest, ShootingOverTheTiledRigLogEstimatesOverBothRecords) {
  const Log log = TiledRig();
  IdentifyOptions o;
  o.bench = RigBench();
  const Identification id = Identify(log, o);
  const IdentificationResult& r = id.result;
  ASSERT_EQ(r.status, IdentificationStatus::kConverged) << r.message;
  ASSERT_EQ(r.discontinuities.size(), 1u);
  EXPECT_TRUE(r.records_split);
  ASSERT_EQ(r.records.size(), 2u);
  EXPECT_EQ(r.records[0].last, 8026u);
  EXPECT_EQ(r.records[1].first, 8026u);
  EXPECT_EQ(r.samples_used, log.size());
  for (const auto& [name, truth] : {std::pair{"k", kTrueK}, std::pair{"b", kTrueB}}) {
    const ParameterEstimate& p = r.Parameter(name);
    EXPECT_LE(p.ci_lower, truth) << name << " " << p.value;
    EXPECT_GE(p.ci_upper, truth) << name << " " << p.value;
    EXPECT_LE(p.robust_ci_lower, truth) << name;
    EXPECT_GE(p.robust_ci_upper, truth) << name;
  }
  EXPECT_LE(r.iterations, 6);
  EXPECT_TRUE(r.adequacy.fits) << r.adequacy.verdict;

  // The control: the same log as one record (detection off) is the bias.
  o.bench = RigBench();
  IdentifyPlan plan = PlanIdentification(o);
  plan.shooting.discontinuities.detect = false;
  const IdentificationResult joined = RunIdentification(log, plan).result;
  EXPECT_TRUE(joined.discontinuities.empty());
  EXPECT_FALSE(joined.Parameter("k").ci_lower <= kTrueK && kTrueK <= joined.Parameter("k").ci_upper)
      << joined.Parameter("k").value;
}

// The first `samples` of rig.csv, and that record twice with a joint between (the second copy's
// t shifted so that t stays uniform; the joint given, not searched for).
struct TwoCopies {
  Log one, two;
};
TwoCopies CopiesOfRig(std::size_t samples) {
  const Log rig = Rig();
  TwoCopies c;
  c.one = rig;
  for (Channel ch : kChannels) c.one.data(ch).clear();
  Append(c.one, rig, 0, samples, 0.0);
  c.one.source = "rig.csv, first 8 s";
  c.two = c.one;
  c.two.source = "rig.csv, first 8 s twice";
  Append(c.two, c.one, 0, samples, static_cast<double>(samples) * rig.dt);
  ValidateLog(c.one, 0.01, 10);
  ValidateLog(c.two, 0.01, 10);
  return c;
}

// Shooting's robust (HAC) interval over records joined in a log (issue 16): the kernel pairs the
// segments of one record only, the records being independent runs. On rig.csv's first 8000
// samples (80 segments of 100) and the same record twice (a joint at 8000, 160 segments, the
// copies cut alike), with a model error (M 20 % high) so that the residuals are correlated and
// the sandwich is 7 to 13 times the classical error: the estimates are the record's, the
// classical errors the record's over sqrt(2), and at a fixed bandwidth the robust variance the
// record's over 2 times the ratio of the small-sample factors T / (T - n) of 160 and 80 blocks
// (n = 4 free: robust ratio 0.6980), to 1e-4: the sums over the blocks double, nothing pairs
// across the joint. Before (the kernel over the 160 segments in a row, the first copy's last
// segments paired with the second's first), the ratios were 0.6970 (k) and 0.6974 (b) at
// bandwidth 8, 0.6944 (k) and 0.6892 (b) at 20 (printed by this test on c672c60's library).
// With the automatic bandwidth (Andrews' AR(1) fit within each record; T doubled, so 11 -> 14
// blocks) the ratio is about 1 / sqrt(2). The whiteness verdicts are the record's (the lag
// products within each record).
TEST(DiscontinuityTest, ShootingsRobustIntervalPairsNoSegmentsAcrossAJoint) {
  constexpr std::size_t kSamples = 8000;
  const TwoCopies c = CopiesOfRig(kSamples);
  IdentifyOptions io;
  io.bench = RigBench();
  ShootingOptions o = PlanIdentification(io).shooting;
  ASSERT_EQ(o.segment_samples, 100u);
  // A model error, so that the residuals are correlated over segments and the sandwich is well
  // above the classical interval: M (not free) 50 % above rig.csv's 5.9 kg.
  o.initial.M *= 1.2;
  o.uncertainty.windows = 0;
  o.discontinuities.detect = false;
  for (const int bandwidth : {8, 20, 0}) {
    o.uncertainty.hac_bandwidth = bandwidth;
    o.joints.clear();
    const IdentificationResult one = EstimateByShooting(c.one, o);
    o.joints = {kSamples};
    const IdentificationResult two = EstimateByShooting(c.two, o);
    ASSERT_EQ(one.status, IdentificationStatus::kConverged) << one.message;
    ASSERT_EQ(two.status, IdentificationStatus::kConverged) << two.message;
    ASSERT_EQ(two.records.size(), 2u);
    const double n = static_cast<double>(o.free.size());
    // T / (T - n) of 160 blocks over that of 80.
    const double small_sample = (160.0 / (160.0 - n)) / (80.0 / (80.0 - n));
    int sandwiches = 0;  // parameters whose robust error is the sandwich's, not the floor
    for (const ParameterEstimate& p : one.parameters) {
      if (!p.free) continue;
      const ParameterEstimate& q = two.Parameter(p.name);
      fmt::print(
          "bandwidth {} -> {} / {}: {} one record {:.9g} +- {:.4g} (robust {:.4g}); twice "
          "{:.9g} +- {:.4g} (robust {:.4g}); robust ratio {:.4f} (1 / sqrt(2) = 0.7071)\n",
          bandwidth, one.hac_bandwidth, two.hac_bandwidth, p.name, p.value, p.std_error,
          p.robust_std_error, q.value, q.std_error, q.robust_std_error,
          q.robust_std_error / p.robust_std_error);
      EXPECT_NEAR(q.value, p.value, 1e-3 * p.std_error) << p.name;
      EXPECT_NEAR(q.std_error * std::sqrt(2.0), p.std_error, 1e-3 * p.std_error) << p.name;
      // The sandwich itself, not the classical floor (robust_std_error = max of the two: F_C,
      // whose sandwich is below its classical error here).
      if (!(p.robust_std_error > 1.01 * p.std_error)) continue;
      ASSERT_GT(q.robust_std_error, 1.01 * q.std_error) << p.name;
      ++sandwiches;
      const double ratio2 =
          q.robust_std_error * q.robust_std_error / (p.robust_std_error * p.robust_std_error);
      if (bandwidth > 0) {
        EXPECT_EQ(two.hac_bandwidth, bandwidth);
        EXPECT_NEAR(ratio2 / (0.5 * small_sample), 1.0, 1e-4) << p.name;
      } else {
        EXPECT_NEAR(std::sqrt(ratio2), 1.0 / std::sqrt(2.0), 0.05) << p.name;
      }
    }
    if (bandwidth > 0) {
      EXPECT_GE(sandwiches, 2);  // k and b
    }
    for (const ChannelFit& f : one.channels) {
      const ChannelFit& g = two.Channel(f.name);
      EXPECT_EQ(g.white, f.white) << f.name;
      EXPECT_NEAR(g.max_autocorrelation, f.max_autocorrelation, 0.01 * f.max_autocorrelation)
          << f.name;
      EXPECT_NEAR(g.ljung_box / f.ljung_box, 2.0, 0.02) << f.name;
    }
  }
}

// Equation error over the tiled rig.csv: a row is used only where its filter stencil lies inside
// one record, so the rows are rig.csv's own, twice, and the estimates are rig.csv's (before: "does
// not fit", refused). The classical and robust errors shrink as for twice the data (the robust
// blocks and their kernel within a record). The control: detection off, the stencils across the
// joint move the estimates by many of those tolerances.
TEST(DiscontinuityTest, EquationErrorOverTheTiledRigLogUsesTheRowsInsideEachRecord) {
  const Log rig = Rig();
  const Log log = TiledRig();
  IdentifyOptions o;
  o.method = IdentifyMethod::kEquationError;
  o.bench = RigBench();
  const IdentificationResult one = Identify(rig, o).result;
  const Identification id = Identify(log, o);
  const IdentificationResult& r = id.result;
  ASSERT_EQ(one.status, IdentificationStatus::kConverged) << one.message;
  ASSERT_EQ(r.status, IdentificationStatus::kConverged) << r.message;
  ExpectTheTiledEstimateIsTheRigs(one, r, 1e-3, "");

  // The control: the same log as one record, the stencils across the joint.
  IdentifyPlan plan = PlanIdentification(o);
  plan.equation_error.discontinuities.detect = false;
  const IdentificationResult joined = RunIdentification(log, plan).result;
  ASSERT_EQ(joined.status, IdentificationStatus::kConverged) << joined.message;
  EXPECT_TRUE(joined.discontinuities.empty());
  double moved = 0.0;  // the largest move, in rig.csv's standard errors
  for (const ParameterEstimate& p : one.parameters) {
    if (!p.free) continue;
    const double d = std::abs(joined.Parameter(p.name).value - p.value) / p.std_error;
    fmt::print("across the joint: {} {:.9g} ({:.3g} standard errors from rig.csv's)\n", p.name,
               joined.Parameter(p.name).value, d);
    moved = std::max(moved, d);
  }
  EXPECT_GT(moved, 0.25);  // 250 x the tolerance the split meets
}

// The past-sample instruments (estimation.h, "Past-sample instruments") over the tiled rig.csv:
// a row only where its stencil and its instruments' samples (L + K - 1 = 14 samples before it,
// --zoh, m = 2, K = 8) lie inside one record, each record's rows dealt to the cross-fitting
// folds from its own first row, the HAC blocks and their kernel within a record. So the rows,
// the folds and the first stages are rig.csv's, twice: the estimates are rig.csv's to many
// digits, the classical errors 1 / sqrt(2) of rig.csv's, the robust ones about that (the
// bandwidth is chosen from both records).
TEST(DiscontinuityTest, PastSampleInstrumentsOverTheTiledRigLogAreTheRigsEstimate) {
  const Log rig = Rig();
  const Log log = TiledRig();
  IdentifyOptions o;
  o.method = IdentifyMethod::kEquationError;
  o.bench = RigBench();
  o.free = {"M", "b", "k", "F_offset"};
  o.zoh_force = true;
  o.half_window = 2;
  o.past_instruments = 8;
  const IdentificationResult one = Identify(rig, o).result;
  const IdentificationResult r = Identify(log, o).result;
  ASSERT_TRUE(one.ok()) << one.message;
  ASSERT_TRUE(r.ok()) << r.message;
  ExpectTheTiledEstimateIsTheRigs(one, r, 1e-6, "past samples, ");
}

// Many short records (rig.csv cut by given joints into 16 records of about 500 samples, shorter
// than one cross-fitting block of 2048 rows): every record's rows are dealt to all five folds,
// so each fold's first stage is fitted on the other four fifths of every record, and the
// estimate is made (the rows: each record's own, less its stencil and the instruments' reach).
TEST(DiscontinuityTest, PastSampleInstrumentsTakeManyShortRecords) {
  const Log rig = Rig();
  EquationErrorOptions o;
  o.initial = RigBench();
  o.free = {"M", "b", "k", "F_offset"};
  o.zoh_force = true;
  o.differentiator.half_window = 2;
  o.past_instruments = 8;
  o.uncertainty.windows = 0;
  o.filter_check_factor = 0;
  const IdentificationResult whole = EstimateMechanical(rig, o);
  ASSERT_EQ(whole.status, IdentificationStatus::kConverged) << whole.message;
  for (std::size_t j = 500; j < rig.size(); j += 500) o.joints.push_back(j);
  const IdentificationResult r = EstimateMechanical(rig, o);
  ASSERT_EQ(r.status, IdentificationStatus::kConverged) << r.message;
  ASSERT_EQ(r.records.size(), o.joints.size() + 1);
  // Rows: the stencil's 2 m + 1 + 1 = 6 samples at each end of a record, and the instruments'
  // 14 before the first row instead of 6.
  std::size_t rows = 0;
  for (const LogRecord& rec : r.records) rows += rec.last - rec.first - 14 - 6;
  EXPECT_EQ(r.samples_used, rows);
  const ParameterEstimate& M = r.Parameter("M");
  const ParameterEstimate& M_whole = whole.Parameter("M");
  fmt::print("past samples, {} records: M {:.5g} +- {:.3g} (robust); one record {:.5g} +- {:.3g}\n",
             r.records.size(), M.value, M.robust_std_error, M_whole.value,
             M_whole.robust_std_error);
  ASSERT_TRUE(M.has_robust());
  EXPECT_LT(std::abs(M.value - M_whole.value),
            2.0 * std::hypot(M.robust_std_error, M_whole.robust_std_error));
}

// Records too short for the equation-error stencil (2 m + 3 = 23 samples at m = 10) are left
// out; too few rows in all is a LogError naming the file, the rows and the records left out.
TEST(DiscontinuityTest, EquationErrorLeavesOutRecordsShorterThanItsStencil) {
  const Log rig = Rig();
  Log log;
  log.source = "short.csv";
  Append(log, rig, 0, 400, 0.0);
  log.dt = rig.dt;
  EquationErrorOptions o;
  o.initial = RigBench();
  o.free = {"M", "b", "k", "F_offset"};
  o.uncertainty.windows = 0;
  o.filter_check_factor = 0;
  o.joints = {10, 200};  // records of 10, 190 and 200 samples: the first too short
  const IdentificationResult r = EstimateMechanical(log, o);
  ASSERT_EQ(r.records.size(), 3u);
  EXPECT_FALSE(r.records[0].used);
  EXPECT_TRUE(r.records[1].used && r.records[2].used);
  EXPECT_EQ(r.samples_used, (190u - 22u) + (200u - 22u));
  o.joints.clear();
  for (std::size_t j = 20; j < 400; j += 20) o.joints.push_back(j);  // 20 records of 20
  try {
    EstimateMechanical(log, o);
    ADD_FAILURE();
  } catch (const LogError& e) {
    EXPECT_STREQ(e.what(),
                 "short.csv: 20 continuous records (19 joints): 0 rows whose 23-sample window "
                 "lies inside one record, but at least 80 are required for the equation-error "
                 "method with 4 free parameters; records shorter than the window, left out: "
                 "short.csv:2-21 (20 samples), short.csv:22-41 (20 samples), short.csv:42-61 (20 "
                 "samples), short.csv:62-81 (20 samples), short.csv:82-101 (20 samples) and 15 "
                 "more");
  }
}

// A test-bench DAQ's pause (issue 16): a file with a time gap is read (before: refused, naming
// the gap), the gap is a joint, and both estimators split there. What cannot be handled is
// refused naming the file, the line and what was expected: a uniform grid (dt) across the gap,
// a step that is jitter rather than a gap.
TEST(DiscontinuityTest, AFileWithATimeGapIsReadAsTwoRecords) {
  const Log rig = Rig();
  const Log cut = WithGap(rig, 4000, 4100, "gap.csv");
  std::string text = "t [s],u [V],y [m],v [m/s],p1 [Pa],p2 [Pa]\n";
  for (std::size_t i = 0; i < cut.size(); ++i) {
    text += fmt::format("{},{},{},{},{},{}\n", cut.t[i], cut.u[i], cut.y[i], cut.v[i], cut.p1[i],
                        cut.p2[i]);
  }
  const Log gap = io::ParseTextLog(text, "gap.csv");
  EXPECT_EQ(gap.size(), rig.size() - 100);
  EXPECT_NEAR(gap.dt, rig.dt, 1e-12);
  EXPECT_LT(gap.jitter, 0.01 * gap.dt);  // measured over the steps that are not the gap
  for (IdentifyMethod method : {IdentifyMethod::kShooting, IdentifyMethod::kEquationError}) {
    IdentifyOptions o;
    o.method = method;
    o.bench = RigBench();
    o.discontinuity_check = false;  // the gap is a joint without the search for state jumps
    const IdentificationResult r = Identify(gap, o).result;
    ASSERT_TRUE(r.ok()) << r.message;
    ASSERT_EQ(r.discontinuities.size(), 1u);
    EXPECT_EQ(r.discontinuities[0].message,
              "gap.csv:4002: the log has a discontinuity at t = 4.1 s: a time gap of 0.101 s "
              "after t = 3.999 s (about 100 samples missing at the median step 0.001 s)");
    ASSERT_EQ(r.records.size(), 2u);
    EXPECT_TRUE(r.records_split);
    EXPECT_EQ(r.records[0].last, 4000u);
    EXPECT_TRUE(r.records[0].used && r.records[1].used);
    EXPECT_EQ(r.adequacy.verdict.find("not one continuous record"), std::string::npos);
  }
  // A uniform grid through the gap would join the records: refused, naming the line.
  io::LogReadOptions grid;
  grid.dt = 0.001;
  try {
    io::ParseTextLog(text, "gap.csv", grid);
    ADD_FAILURE() << "a grid across a gap";
  } catch (const LogError& e) {
    EXPECT_STREQ(e.what(),
                 "gap.csv:4002: column 1 (t): a time gap of 0.101 s after t = 3.999 s (about "
                 "100 samples missing at the median step 0.001 s): a uniform grid (dt = 0.001 s) "
                 "cannot run across it; read the log with its own time column (no dt): the gap "
                 "is then a joint between two records, and the estimators split there");
  }
  // A step of 1.3 median steps is jitter, not samples missing: refused as before.
  std::string jitter = "t [s],y [m]\n";
  for (int i = 0; i < 200; ++i) {
    jitter += fmt::format("{},{}\n", 0.001 * i + (i >= 100 ? 0.0003 : 0.0), 1e-3 * i);
  }
  try {
    io::ParseTextLog(jitter, "jitter.csv");
    ADD_FAILURE() << "jitter was read";
  } catch (const LogError& e) {
    EXPECT_TRUE(std::string(e.what()).starts_with(
        "jitter.csv:102: column 1 (t): sampling interval 0.0013 s deviates from the median "
        "0.001 s by 30 %"))
        << e.what();
  }
}

TEST(DiscontinuityTest, ShootingOverAGapSplitsTheRecords) {
  // An in-memory log with 200 samples missing (t keeps its true values): two records, each
  // segment inside one.
  const Log rig = Rig();
  Log gap = WithGap(rig, 4050, 4250, "gap");
  IdentifyOptions o;
  o.bench = RigBench();
  const IdentificationResult r = Identify(gap, o).result;
  ASSERT_EQ(r.status, IdentificationStatus::kConverged) << r.message;
  ASSERT_EQ(r.records.size(), 2u);
  EXPECT_EQ(r.discontinuities.at(0).channel, "t");
  const ParameterEstimate& k = r.Parameter("k");
  EXPECT_LE(k.robust_ci_lower, kTrueK);
  EXPECT_GE(k.robust_ci_upper, kTrueK);
}

}  // namespace
}  // namespace bumpless::identification
