// CI coverage of multiple shooting: over 50 seeded noise realisations of the commissioning run
// (Simulate, the acceptance bench; synthetic_log.h), the 95 % intervals of k and b must contain
// the truth in at least 85 % of the runs (label slow). Logs are cut at 8 s (of 9.2 s) to keep
// the sweep at about a minute on one core; the estimator, options and noise levels are those of
// the accuracy test.
#include <gtest/gtest.h>

#include "bumpless/identification/estimation.h"
#include "synthetic_log.h"

namespace bumpless::identification {
namespace {

TEST(CoverageTest, NinetyFivePercentIntervalsOfKAndBCoverTheTruth) {
  constexpr int kSeeds = 50;
  // With exact 95 % coverage, P(at most 42 of 50 hits) is about 4 %; 85 % (43 of 50) therefore
  // tolerates modest under-coverage but fails on intervals that are too short.
  constexpr double kMinCoverage = 0.85;
  const PlantParams truth = testing::CommissioningScenario().plant;
  int hits_k = 0, hits_b = 0, usable = 0;
  for (int seed = 1; seed <= kSeeds; ++seed) {
    const Log log = testing::SimulatedLog(
        testing::CommissioningScenario(static_cast<std::uint64_t>(seed), 8.0));
    ShootingOptions o;
    o.initial = DefaultPlant();
    o.static_equals_coulomb = true;
    o.free = {"k", "b", "F_C", "ra"};
    o.uncertainty.windows = 0;  // the intervals only
    const IdentificationResult r = EstimateByShooting(log, o);
    if (!r.IsUsable()) continue;
    ++usable;
    const ParameterEstimate& k = r.Parameter("k");
    const ParameterEstimate& b = r.Parameter("b");
    hits_k += k.ci_lower <= truth.k && truth.k <= k.ci_upper;
    hits_b += b.ci_lower <= truth.b && truth.b <= b.ci_upper;
  }
  EXPECT_EQ(usable, kSeeds);
  EXPECT_GE(hits_k, kMinCoverage * kSeeds) << "k coverage " << hits_k << " / " << kSeeds;
  EXPECT_GE(hits_b, kMinCoverage * kSeeds) << "b coverage " << hits_b << " / " << kSeeds;
  RecordProperty("k_coverage", hits_k);
  RecordProperty("b_coverage", hits_b);
  std::printf("coverage: k %d / %d, b %d / %d\n", hits_k, kSeeds, hits_b, kSeeds);
}

}  // namespace
}  // namespace bumpless::identification
