#include "bumpless/identification/solver_info.h"

#include <gtest/gtest.h>

namespace bumpless::identification {
namespace {

TEST(SolverInfoTest, ReportsTheCeresVersionBuiltAgainst) {
  EXPECT_EQ(CeresVersion().rfind("Ceres 2.", 0), 0u) << CeresVersion();
}

}  // namespace
}  // namespace bumpless::identification
