#include "bumpless/optim/solvers.h"

#include <gtest/gtest.h>

namespace bumpless::optim {
namespace {

TEST(SolversTest, ReportsTheVersionsBuiltAgainst) {
  EXPECT_EQ(NloptVersion().rfind("NLopt 2.", 0), 0u) << NloptVersion();
  EXPECT_EQ(IpoptVersion().rfind("Ipopt 3.", 0), 0u) << IpoptVersion();
}

}  // namespace
}  // namespace bumpless::optim
