// Coverage at scale (issue 16, deliver 5): over 200 seeded noise realisations of the
// commissioning run (Simulate, the acceptance bench, sensor noise 1 um / 0.1 bar fed back to the
// controllers; synthetic_log.h), how often do the 95 % intervals of k and b from multiple
// shooting contain the truth?
//
// - Matched model: the fitted model is the plant's class (F_S = F_C = 20 N, known); the
//   classical (covariance) interval must cover in >= 90 % of the seeds.
// - Mismatched plant: the log is made with a Stribeck drop, F_S = 1.5 F_C = 30 N (v_s = 10 mm/s)
//   that the fitted model lacks (F_S tied to F_C = 20 N). Both coverages are reported; the
//   robust (HAC) interval must cover in >= 80 %.
//
// Affordable (label slow, about 12 s of one core per case in release): each log is the first
// 1.0 s of the run (hold, then moves of 30, -25 and 10 mm), simulated with the plant's RK4 at
// 10 kHz (omega h = 0.16 at the 250 Hz hydraulic mode; the estimator's own RK4 step is 0.25 ms,
// so the fit does not reuse the generator's discretisation), two free parameters started at the
// default bench (k = 1000 N/m, b = 100 N s/m), 25-sample shooting segments (40 residual blocks
// for the HAC), no window check, one thread. Deterministic: the seeds are fixed, so the counts
// are reproducible. Measured (Debian 12, release, `coverage_test`): matched classical k 189 /
// 200, b 190 / 200 (robust 190, 190); mismatched classical k 183, b 165, robust k 186, b 172.
//
// Why the mismatched case is hard: with v_s = 10 mm/s the Stribeck slope (-1000 N s/m) beats b
// at low speed, so the closed loop sticks and slips, and the fed-back noise changes where. The
// estimate then scatters from seed to seed about 10x more than under the matched model (b:
// about 16 N s/m against 1.7), and a robust interval has to see that scatter in a single record.
#include <gtest/gtest.h>

#include <cstdio>

#include "bumpless/identification/estimation.h"
#include "synthetic_log.h"

namespace bumpless::identification {
namespace {

constexpr int kSeeds = 200;

struct Coverage {
  int usable = 0;
  int classical_k = 0, classical_b = 0;
  int robust_k = 0, robust_b = 0;
};

bool Covers(double lo, double hi, double truth) {
  return lo <= truth && truth <= hi;
}

// The coverage of both intervals over kSeeds logs of the commissioning run whose plant has the
// static friction F_S (the fitted model always has F_S = F_C = 20 N).
Coverage Sweep(double F_S) {
  Coverage c;
  for (int seed = 1; seed <= kSeeds; ++seed) {
    Scenario s = testing::CommissioningScenario(static_cast<std::uint64_t>(seed), 1.0);
    s.plant.F_S = F_S;
    s.simulation.plant_step = 1e-4;
    const Log log = testing::SimulatedLog(s);
    ShootingOptions o;
    o.initial = DefaultPlant();
    o.initial.F_C = s.plant.F_C;
    o.initial.F_S = s.plant.F_C;
    o.initial.ra = s.plant.ra;
    o.static_equals_coulomb = true;
    o.free = {"k", "b"};
    o.segment_samples = 25;
    o.uncertainty.windows = 0;  // the intervals only
    const IdentificationResult r = EstimateByShooting(log, o);
    if (!r.ok()) continue;
    ++c.usable;
    const ParameterEstimate& k = r.Parameter("k");
    const ParameterEstimate& b = r.Parameter("b");
    c.classical_k += Covers(k.ci_lower, k.ci_upper, s.plant.k);
    c.classical_b += Covers(b.ci_lower, b.ci_upper, s.plant.b);
    c.robust_k += Covers(k.robust_ci_lower, k.robust_ci_upper, s.plant.k);
    c.robust_b += Covers(b.robust_ci_lower, b.robust_ci_upper, s.plant.b);
  }
  return c;
}

void Record(const char* name, const Coverage& c) {
  ::testing::Test::RecordProperty(std::string(name) + "_classical_k", c.classical_k);
  ::testing::Test::RecordProperty(std::string(name) + "_classical_b", c.classical_b);
  ::testing::Test::RecordProperty(std::string(name) + "_robust_k", c.robust_k);
  ::testing::Test::RecordProperty(std::string(name) + "_robust_b", c.robust_b);
  std::printf("%s coverage over %d seeds (%d usable): classical k %d b %d, robust k %d b %d\n",
              name, kSeeds, c.usable, c.classical_k, c.classical_b, c.robust_k, c.robust_b);
}

TEST(CoverageTest, ClassicalIntervalsOfKAndBCoverTheTruthUnderTheMatchedModel) {
  const Coverage c = Sweep(20.0);
  Record("matched", c);
  EXPECT_EQ(c.usable, kSeeds);
  EXPECT_GE(c.classical_k, 0.90 * kSeeds);
  EXPECT_GE(c.classical_b, 0.90 * kSeeds);
}

TEST(CoverageTest, RobustIntervalsOfKAndBCoverTheTruthUnderAStribeckDropTheModelLacks) {
  const Coverage c = Sweep(30.0);
  Record("mismatched", c);
  EXPECT_EQ(c.usable, kSeeds);
  EXPECT_GE(c.robust_k, 0.80 * kSeeds);
  EXPECT_GE(c.robust_b, 0.80 * kSeeds);
  // Never narrower than the classical interval, so never less coverage.
  EXPECT_GE(c.robust_k, c.classical_k);
  EXPECT_GE(c.robust_b, c.classical_b);
}

}  // namespace
}  // namespace bumpless::identification
