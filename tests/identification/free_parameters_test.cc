#include "bumpless/identification/free_parameters.h"

#include <string>
#include <vector>

#include <gtest/gtest.h>

#include "bumpless/identification/estimation.h"

namespace bumpless::identification {
namespace {

TEST(FreeParametersTest, TheEstimatorsDefaultToTheOneListEach) {
  EXPECT_EQ(ShootingOptions{}.free, (std::vector<std::string>{"k", "b", "F_C", "ra"}));
  EXPECT_EQ(ShootingOptions{}.free, DefaultShootingFree());
  EXPECT_EQ(EquationErrorOptions{}.free, (std::vector<std::string>{"M", "b", "k", "F_offset"}));
  EXPECT_EQ(EquationErrorOptions{}.free, DefaultEquationErrorFree());
}

TEST(FreeParametersTest, StaticFrictionIsTiedOnlyWhenCoulombIsFreeAndStaticNeitherFreeNorGiven) {
  EXPECT_TRUE(TiesStaticToCoulomb(DefaultShootingFree()));
  EXPECT_TRUE(TiesStaticToCoulomb({"F_C"}));
  EXPECT_FALSE(TiesStaticToCoulomb({"F_C"}, /*static_given=*/true));
  EXPECT_FALSE(TiesStaticToCoulomb({"k", "F_C", "F_S"}));
  EXPECT_FALSE(TiesStaticToCoulomb({"k", "b", "ra"}));
  EXPECT_FALSE(TiesStaticToCoulomb(DefaultEquationErrorFree()));
}

}  // namespace
}  // namespace bumpless::identification
