// Trajectories: the 7th-order rest-to-rest move and the force sine segment.
#include "bumpless/core/trajectory.h"

#include <cmath>
#include <numbers>

#include <gtest/gtest.h>

#include "bumpless/core/program.h"

namespace bumpless {
namespace {

TEST(TrajectoryTest, RestToRestMoveIsAtRestAtBothEnds) {
  const RestToRestMove m{0.5, 1.5, 0.0, 0.05};
  for (double t : {0.5, 2.0}) {
    const PositionReference r = m.Evaluate(t);
    EXPECT_NEAR(r.v, 0.0, 1e-15);
    EXPECT_NEAR(r.a, 0.0, 1e-13);
    EXPECT_NEAR(r.j, 0.0, 1e-11);
  }
  EXPECT_DOUBLE_EQ(m.Evaluate(0.5).y, 0.0);
  EXPECT_DOUBLE_EQ(m.Evaluate(2.0).y, 0.05);
  EXPECT_NEAR(m.Evaluate(1.25).y, 0.025, 1e-15);  // symmetric about the middle
}

TEST(TrajectoryTest, DerivativesAreConsistent) {
  // Central differences of each level against the next (step sqrt(eps)-ish in time).
  const RestToRestMove m{0.0, 1.0, -0.02, 0.08};
  const double h = 1e-6;
  for (double t : {0.1, 0.37, 0.5, 0.81}) {
    const PositionReference r = m.Evaluate(t), p = m.Evaluate(t + h), n = m.Evaluate(t - h);
    EXPECT_NEAR((p.y - n.y) / (2 * h), r.v, 1e-7);
    EXPECT_NEAR((p.v - n.v) / (2 * h), r.a, 1e-6);
    EXPECT_NEAR((p.a - n.a) / (2 * h), r.j, 1e-5);
  }
}

TEST(TrajectoryTest, ForceSineStartsAndEndsAtF0) {
  const ForceSine f{2.1, 100.0, 50.0, 1.0, 6.0, 0.0};
  EXPECT_DOUBLE_EQ(f.duration(), 6.0);
  EXPECT_NEAR(f.Evaluate(2.1).F, 100.0, 1e-12);
  EXPECT_NEAR(f.Evaluate(8.1).F, 100.0, 1e-9);
  EXPECT_NEAR(f.Evaluate(2.35).F, 150.0, 1e-9);
}

TEST(TrajectoryTest, ForceSineHasItsSlopeAtTheFirstForceSample) {
  // DESIGN.md section 5: dF_d = F_max w at the start of a plain sine, not 0 (issue 14).
  const ForceSine f{2.1, 100.0, 50.0, 1.0, 6.0, 0.0};
  EXPECT_NEAR(f.Evaluate(2.1).dF, 50.0 * 2.0 * std::numbers::pi, 1e-9);
  EXPECT_EQ(f.Evaluate(2.1 - 1e-9).dF, 0.0);  // before the segment: the static F0
}

TEST(TrajectoryTest, RampedForceSineJoinsF0WithZeroSlope) {
  const ForceSine f{0.0, 10.0, 50.0, 2.0, 4.0, 0.5};
  const double h = 1e-7;
  for (double t : {h, f.duration() - h}) EXPECT_NEAR(f.Evaluate(t).dF, 0.0, 1e-3);
  for (double t : {0.1, 0.3, 1.1, 1.9}) {
    const double fd = (f.Evaluate(t + h).F - f.Evaluate(t - h).F) / (2 * h);
    EXPECT_NEAR(f.Evaluate(t).dF, fd, 1e-4 * std::max(1.0, std::abs(fd))) << t;
  }
  EXPECT_NEAR(f.Evaluate(1.125).F, 60.0, 1e-9);  // full amplitude in the middle
}

// The bumpless start of a force phase (trajectory.h): from the measured force and rate at the
// switch to the program's sine, C^1 (the force law's need) and equal to it after T.
TEST(TrajectoryTest, ForceStartBlendStartsAtTheMeasuredForceAndJoinsTheProgram) {
  const ForceSine sine{2.0, 100.0, 50.0, 1.0, 6.0, 0.0};
  const ForceStartBlend blend{2.0, 0.75, 100.0, 102.1, -3.0};
  const ForceReference start = blend.Apply(2.0, sine.Evaluate(2.0));
  EXPECT_NEAR(start.F, 102.1, 1e-12);
  EXPECT_NEAR(start.dF, -3.0, 1e-12);
  for (double t : {2.75, 3.0, 5.0}) {
    const ForceReference program = sine.Evaluate(t);
    const ForceReference r = blend.Apply(t, program);
    EXPECT_EQ(r.F, program.F) << t;
    EXPECT_EQ(r.dF, program.dF) << t;
  }
  // dF is the derivative of F (central differences), and both are continuous at t0 + T.
  const double h = 1e-6;
  for (double t = 2.001; t < 2.75; t += 0.0371) {
    const double numeric =
        (blend.Apply(t + h, sine.Evaluate(t + h)).F - blend.Apply(t - h, sine.Evaluate(t - h)).F) /
        (2.0 * h);
    EXPECT_NEAR(blend.Apply(t, sine.Evaluate(t)).dF, numeric, 1e-4) << t;
  }
  const double end = 2.75;
  EXPECT_NEAR(blend.Apply(end - 1e-9, sine.Evaluate(end - 1e-9)).F, sine.Evaluate(end).F, 1e-6);
  EXPECT_NEAR(blend.Apply(end - 1e-9, sine.Evaluate(end - 1e-9)).dF, sine.Evaluate(end).dF, 1e-4);
  // A zero duration is no blend.
  EXPECT_EQ(ForceStartBlend{}.Apply(2.1, sine.Evaluate(2.1)).F, sine.Evaluate(2.1).F);
}

TEST(ProgramTest, DefaultProgramHasTwoDifferentForcePhases) {
  const Program p = DefaultProgram();
  ASSERT_EQ(CountForcePhases(p), 2);
  std::vector<ForceSineSegment> force;
  for (const Segment& s : p.segments) {
    if (const auto* f = std::get_if<ForceSineSegment>(&s)) force.push_back(*f);
  }
  EXPECT_NE(force[0].amplitude, force[1].amplitude);
  EXPECT_NE(force[0].frequency, force[1].frequency);
  EXPECT_NO_THROW(Validate(p, DefaultPlant()));
}

TEST(ProgramTest, ValidateNamesTheSegment) {
  Program p = DefaultProgram();
  std::get<MoveSegment>(p.segments[1]).target = 0.2;
  try {
    Validate(p, DefaultPlant());
    FAIL();
  } catch (const std::invalid_argument& e) {
    EXPECT_STREQ(e.what(),
                 "program.segments[1].target: must be inside the stroke, |y| <= 0.165 m (got 0.2)");
  }
  p.segments = {ForceSineSegment{}};
  EXPECT_THROW(Validate(p, DefaultPlant()), std::invalid_argument);
}

}  // namespace
}  // namespace bumpless
