// Ipopt against the friction time-to-rest bound (issue 14, deliver 3; verifier_friction.h) on a
// box that includes F_C and F_S: the bound of friction.h is not falsified, and a deliberately
// weakened one (a third of it) is. Slow: every evaluation integrates the stiff friction law at
// 0.2 ms over up to a few seconds, and the gradient is by central differences.
#include "bumpless/optim/verifier_friction.h"

#include <iostream>
#include <stdexcept>
#include <string>

#include <gtest/gtest.h>

namespace bumpless::optim {
namespace {

// Loads of the bench's size with up to 7 N of dry friction (F_S up to 2 N above F_C) and a
// residual motion that the friction does not stop at once (|k y0| up to 100 N), under-damped.
FrictionBox TestBox() {
  FrictionBox box;
  box.name = "friction, under-damped";
  box.k = {1e3, 1e4};
  box.M = {4.0, 8.0};
  box.zeta = {0.2, 0.9};
  box.F_C = {0.0, 5.0};
  box.static_excess = {0.0, 2.0};
  box.y0 = {-0.01, 0.01};
  box.v0 = {-0.1, 0.1};
  box.v_t = 2e-3;
  box.eps_v = 1e-2;  // 5 v_t: above the creep inside the band (friction.h)
  box.eps_y = 0.5e-3;
  box.eps_F = 0.05;
  box.horizon = 0.5;
  return box;
}

FrictionVerifierOptions TestOptions() {
  FrictionVerifierOptions o;
  o.starts = 2;
  o.seed = 14;
  o.intervals = 8;
  o.max_iterations = 15;
  o.max_step = 2e-4;
  return o;
}

// Every solve ends on a convergence criterion (Ipopt's, or the derivative-free polish's after
// it: Ipopt alone converged 0 of 8 here, and the verdict was kInconclusive), and none finds a
// violation above rounding: the bound holds. Its worst point is the frictionless corner, where
// the bound is attained.
TEST(FrictionVerifierTest, TheTimeToRestBandHolds) {
  const FrictionVerification v =
      VerifyFrictionRestBound(TestBox(), TimeToRestBandBound(), TestOptions());
  EXPECT_EQ(v.verdict, Verdict::kHolds) << v.message;
  EXPECT_EQ(v.solves, 8);
  EXPECT_EQ(v.solves_converged, v.solves) << v.message;
  EXPECT_GT(v.solves_polished, 0) << v.message;
  // Within rounding of the limit (1e-9 of it; the smaller limit is eps_y = 0.5 mm).
  EXPECT_GE(v.resimulated_margin, -1e-9 * TestBox().eps_y) << v.message;
  EXPECT_EQ(v.starts_total, 2);
  EXPECT_EQ(v.options.seed, 14u);
  RecordProperty("verdict", std::string(ToString(v.verdict)));
  RecordProperty("message", v.message);
  RecordProperty("margin_y_m", std::to_string(v.margin_y));
  RecordProperty("margin_v_m_per_s", std::to_string(v.margin_v));
  std::cout << v.message << "\n";
}

// Away from the frictionless corner (F_C >= 2 N, so the load always ends in a band of at least
// 0.2 mm and sticks there): the bound holds on the friction it is about.
TEST(FrictionVerifierTest, TheTimeToRestBandHoldsWhereTheFrictionStopsTheLoad) {
  FrictionBox box = TestBox();
  box.name = "friction >= 2 N, under-damped";
  box.F_C = {2.0, 5.0};
  const FrictionVerification v = VerifyFrictionRestBound(box, TimeToRestBandBound(), TestOptions());
  EXPECT_EQ(v.verdict, Verdict::kHolds) << v.message;
  EXPECT_EQ(v.solves_converged, v.solves) << v.message;
  EXPECT_GE(v.worst.F_C, 2.0);
  RecordProperty("message", v.message);
  std::cout << v.message << "\n";
}

TEST(FrictionVerifierTest, AWeakenedBoundIsFalsified) {
  const FrictionVerification v = VerifyFrictionRestBound(
      TestBox(), ScaledFrictionBound(TimeToRestBandBound(), 1.0 / 3.0), TestOptions());
  EXPECT_EQ(v.verdict, Verdict::kFalsified) << v.message;
  EXPECT_LT(v.resimulated_margin, 0.0);
  EXPECT_GE(v.worst.tau, v.worst.T_bound);
  EXPECT_GE(v.worst.F_S, v.worst.F_C);
  RecordProperty("message", v.message);
  std::cout << v.message << "\n";
}

TEST(FrictionVerifierTest, InvalidBoxesNameTheirField) {
  FrictionBox box = TestBox();
  box.F_C = {-1.0, 5.0};
  try {
    Validate(box);
    FAIL() << "a negative F_C was accepted";
  } catch (const std::invalid_argument& e) {
    EXPECT_NE(std::string(e.what()).find("box.F_C.lo"), std::string::npos) << e.what();
  }
  FrictionVerifierOptions o = TestOptions();
  o.max_step = 0.0;
  EXPECT_THROW(Validate(o), std::invalid_argument);
}

}  // namespace
}  // namespace bumpless::optim
