// The optional one-sample control delay (issue 18, SimulationOptions::control_delay): the
// command the law computes at sample k is applied over period k + 1 (and u = 0 V over the
// first period).
#include <cmath>
#include <cstddef>
#include <stdexcept>
#include <string>
#include <vector>

#include <gtest/gtest.h>

#include "bumpless/core/controllers.h"
#include "bumpless/core/params.h"
#include "bumpless/core/plant.h"
#include "bumpless/core/simulator.h"
#include "bumpless/core/validation.h"

namespace bumpless {
namespace {

// A hold at y = 0 from 1 mm away, at rest: the position law acts from the first sample, and
// its reference is exactly (0, 0, 0, 0) throughout (a hold).
Scenario HoldFromAnOffset(int control_delay) {
  Scenario s = DefaultScenario();
  s.program = Program{0.0, {HoldSegment{0.05}}};
  s.simulation.x0 = EquilibriumState(s.plant, 1e-3);
  s.simulation.control_delay = control_delay;
  return s;
}

// The law's command at logged row k (y, v, p1, p2 of the row: no noise, so the state itself).
double LawAt(const Scenario& s, const TimeSeries& series, std::size_t k) {
  const PositionController law(s.plant, s.controller);
  const State x(series.column("y")[k], series.column("v")[k], series.column("p1")[k],
                series.column("p2")[k]);
  return law.Compute(x, PositionReference{}).u;
}

TEST(ControlDelayTest, TheCommandOfSampleKIsAppliedAtKPlusOne) {
  for (int delay : {0, 1}) {
    const Scenario s = HoldFromAnOffset(delay);
    const SimulationResult r = Simulate(s);
    ASSERT_TRUE(r.ok()) << r.message;
    const std::vector<double>& u = r.series.column("u");  // the command applied [V]
    ASSERT_GT(u.size(), 40u);
    if (delay == 1) {
      EXPECT_EQ(u[0], 0.0) << "nothing computed before the first sample";
    }
    for (std::size_t k = delay; k < u.size(); ++k) {
      ASSERT_EQ(u[k], LawAt(s, r.series, k - delay)) << "delay " << delay << ", sample " << k;
    }
  }
}

TEST(ControlDelayTest, TheDelayChangesTheRunFromItsFirstPeriod) {
  const SimulationResult now = Simulate(HoldFromAnOffset(0));
  const SimulationResult late = Simulate(HoldFromAnOffset(1));
  const std::vector<double>& u0 = now.series.column("u");
  const std::vector<double>& u1 = late.series.column("u");
  EXPECT_NE(u0[0], 0.0);    // the law acts at once on the 1 mm offset
  EXPECT_EQ(u1[1], u0[0]);  // the same command (same state at sample 0), one period later
  // Over the first period the delayed plant sees u = 0 and stays at rest at its equilibrium
  // (to rounding), while the undelayed one moves at once.
  EXPECT_NEAR(late.series.column("y")[1], 1e-3, 1e-12);
  EXPECT_NEAR(late.series.column("v")[1], 0.0, 1e-9);
  EXPECT_GT(std::abs(now.series.column("v")[1]), 1e-6);
}

TEST(ControlDelayTest, OnlyZeroOrOneSampleIsAccepted) {
  for (int bad : {-1, 2}) {
    try {
      Simulate(HoldFromAnOffset(bad));
      ADD_FAILURE() << bad;
    } catch (const FieldError& e) {
      EXPECT_EQ(e.path(), "simulation.control_delay");
    }
  }
}

}  // namespace
}  // namespace bumpless
