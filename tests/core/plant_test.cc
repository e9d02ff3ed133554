#include "bumpless/core/plant.h"

#include <cmath>

#include <gtest/gtest.h>

namespace bumpless {
namespace {

TEST(PlantTest, EquilibriumHasZeroDerivative) {
  const PlantParams p = DefaultPlant();
  const State x = EquilibriumState(p, 0.0);
  EXPECT_NEAR((x[kP1] - x[kP2]) * p.S, p.M * p.g, 1e-9 * p.M * p.g);
  const State dx = PlantDerivative(p, x, 0.0);
  EXPECT_NEAR(dx[kY], 0.0, 1e-12);
  EXPECT_NEAR(dx[kV], 0.0, 1e-9 * p.g);
  EXPECT_NEAR(dx[kP1], 0.0, 1e-9 * p.pP);
  EXPECT_NEAR(dx[kP2], 0.0, 1e-9 * p.pP);
}

TEST(PlantTest, DefaultBenchHydraulicFrequencyIs250Hz) {
  EXPECT_NEAR(HydraulicNaturalFrequency(DefaultPlant()), 250.0, 2.5);
}

}  // namespace
}  // namespace bumpless
