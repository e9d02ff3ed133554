// The robust dead zone (issue 18, deliver 2): the shortest width whose interval of
// P(switch-back peak > F_tol) stays <= the target keeps the exceedance measured on a fresh
// sample set (another seed) <= the target, and one control period less does not meet the
// target on the samples it was found on. Labelled slow: about 12 sample sets of 100 runs.
#include <cstddef>
#include <cstdio>
#include <vector>

#include <gtest/gtest.h>

#include "bumpless/optim/robustness.h"
#include "robustness_test_util.h"

namespace bumpless::optim {
namespace {

std::size_t SwitchBackBumps(RobustnessOptions o, double width) {
  o.scenario.switching.policy = SwitchPolicy::kSupplied;
  o.scenario.switching.supplied_widths = {width};
  return StudyRobustness(o).switches.at(1).exceedances;
}

TEST(RobustDeadZoneTest, KeepsTheExceedanceOfAFreshSampleSetBelowTheTarget) {
  RobustnessOptions o = testing::ShortStudy(100);
  o.scenario = testing::ShortScenarioContinuousLaw();  // its calibration (robustness_test_util.h)
  o.threads = 2;
  const double target = 0.05;
  RobustDeadZoneOptions search;
  search.target = target;
  search.max_width = 2.0;
  const std::vector<RobustWidth> widths = RobustDeadZone(o, search);
  ASSERT_EQ(widths.size(), 1u);
  const RobustWidth& w = widths[0];
  ASSERT_TRUE(w.found) << w.message;
  EXPECT_LE(w.interval.hi, target);
  // The short width of the other tests exceeds on most samples; the robust one is longer.
  EXPECT_GT(w.width, testing::kShortWidth);
  // Shortest on the control-period grid: one period less misses the target on these samples.
  const std::size_t allowed = *AllowedExceedances(o.samples, target, o.confidence, o.interval);
  EXPECT_EQ(SwitchBackBumps(o, w.width), w.exceedances);
  EXPECT_GT(SwitchBackBumps(o, w.width - o.scenario.controller.Ts), allowed);

  // A fresh sample set.
  RobustnessOptions fresh = o;
  fresh.seed = o.seed + 1000;
  fresh.samples = 200;
  const std::size_t bumps = SwitchBackBumps(fresh, w.width);
  EXPECT_LE(static_cast<double>(bumps) / 200.0, target)
      << bumps << " of 200 at width " << w.width << " s";
  std::printf("robust width %.3f s (%d sample sets); fresh set: %zu of 200 exceed F_tol\n", w.width,
              w.evaluations, bumps);
}

}  // namespace
}  // namespace bumpless::optim
