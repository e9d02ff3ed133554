#include <cstdio>

#include <gtest/gtest.h>

#include "bumpless/identification/estimation.h"
#include "synthetic_log.h"

namespace bumpless::identification {
namespace {

TEST(ShootingTest, Explore) {
  testing::SyntheticOptions so;
  so.plant = testing::AcceptanceBench();
  const Log log = testing::MakeSyntheticLog(so);
  ShootingOptions o;
  o.initial = DefaultPlant();
  o.static_equals_coulomb = true;
  o.free = {"k", "b", "F_C", "ra"};
  const IdentificationResult r = EstimateByShooting(log, o);
  std::printf("%s\n", r.BriefReport().c_str());
}

}  // namespace
}  // namespace bumpless::identification
