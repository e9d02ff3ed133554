// Identification of the servo-valve's spool constants by multiple shooting with the spool states
// (issue 17; estimation.h): from a 10 s closed-loop log of a bench with a 150 Hz second-order
// valve (zeta 0.7), the bandwidth within 10 % and its truth inside the 95 % interval; the option
// is off unless the model has spool dynamics, and bad options name the field.
#include <cmath>
#include <cstdio>
#include <string>

#include <gtest/gtest.h>

#include "../validation_test_util.h"
#include "bumpless/core/validation.h"
#include "bumpless/identification/estimation.h"
#include "synthetic_log.h"

namespace bumpless::identification {
namespace {

// The commissioning run of data/logs (position moves of 0.1 ... 0.6 s, back and forth at about
// 1.5 and 4 Hz, 1 um and 0.1 bar noise fed back) on a bench whose valve has a 150 Hz
// second-order spool; the controllers' model is the nominal, static-valve bench (they do not
// know the spool: the rig as found before commissioning). 10 s.
Scenario ValvedCommissioningRun() {
  Scenario s = testing::CommissioningScenario(11);
  s.plant.valve = ValveModel::kSecondOrder;
  s.plant.valve_bandwidth = 150.0;
  s.plant.valve_damping = 0.7;
  const std::vector<Segment> once = s.program.segments;
  s.program.segments.insert(s.program.segments.end(), once.begin(), once.end());
  s.simulation.t_end = 10.0;
  return s;
}

// A datasheet's class as the start: 120 Hz, zeta 0.7 (fixed), and the load and valve gain far
// from the truth as in the shooting acceptance test.
ShootingOptions ValveOptions() {
  ShootingOptions o;
  o.initial = DefaultPlant();
  o.initial.valve = ValveModel::kSecondOrder;
  o.initial.valve_bandwidth = 120.0;
  o.initial.valve_damping = 0.7;
  o.static_equals_coulomb = true;
  o.free = {"k", "b", "F_C", "ra", "valve_bandwidth"};
  return o;
}

TEST(ValveIdentificationTest, BandwidthOfA150HzSecondOrderValveWithin10PercentFromA10sLog) {
  const Scenario scenario = ValvedCommissioningRun();
  const Log log = testing::SimulatedLog(scenario);
  ASSERT_NEAR(log.t.back() - log.t.front(), 10.0, 1e-2);
  const IdentificationResult r = EstimateByShooting(log, ValveOptions());
  ASSERT_EQ(r.status, IdentificationStatus::kConverged) << r.BriefReport();
  const ParameterEstimate& f = r.Parameter("valve_bandwidth");
  std::printf("%s\n", r.BriefReport().c_str());
  EXPECT_EQ(f.unit, "Hz");
  EXPECT_FALSE(f.at_bound);
  EXPECT_NEAR(f.value, 150.0, 15.0) << r.BriefReport();
  EXPECT_LE(f.ci_lower, 150.0) << r.BriefReport();
  EXPECT_GE(f.ci_upper, 150.0) << r.BriefReport();
  EXPECT_GT(f.std_error, 0.0);
  // The rest of the model is found too, and the residuals are the noise.
  EXPECT_NEAR(r.Parameter("k").value, scenario.plant.k, 0.02 * scenario.plant.k);
  EXPECT_NEAR(r.Parameter("ra").value, scenario.plant.ra, 0.03 * scenario.plant.ra);
  EXPECT_NEAR(r.residual_variance, 1.0, 0.1);
}

TEST(ValveIdentificationTest, AStaticValveModelCannotMissTheSpoolSilently) {
  // The same log fitted with a static valve (the default): the spool's lag is left in the
  // pressure residuals, far above the noise (residual variance >> 1), and the load parameters
  // are driven to absorb it.
  // The first 3 s of the run.
  Scenario s = ValvedCommissioningRun();
  s.simulation.t_end = 3.0;
  const Log log = testing::SimulatedLog(s);
  ShootingOptions o = ValveOptions();
  o.initial.valve = ValveModel::kStatic;
  o.free = {"k", "b", "F_C", "ra"};
  o.max_iterations = 15;
  const IdentificationResult r = EstimateByShooting(log, o);
  std::printf("static-valve fit: %s, residual variance %.3g\n", ToString(r.status).data(),
              r.residual_variance);
  // Never a clean fit: an estimate driven to a bound (not usable), or residuals far above the
  // noise.
  EXPECT_TRUE(!r.ok() || r.residual_variance > 2.0) << r.BriefReport();
  EXPECT_GT(r.residual_variance, 2.0) << r.BriefReport();
  o.initial.valve = ValveModel::kSecondOrder;  // the spool in the model: back to the noise
  o.free.push_back("valve_bandwidth");
  const IdentificationResult valved = EstimateByShooting(log, o);
  ASSERT_EQ(valved.status, IdentificationStatus::kConverged) << valved.BriefReport();
  EXPECT_NEAR(valved.residual_variance, 1.0, 0.1) << valved.BriefReport();
}

TEST(ValveIdentificationTest, ValveOptionsAreCheckedNamingTheField) {
  ShootingOptions o;
  o.free = {"k", "valve_bandwidth"};
  EXPECT_EQ(
      FieldErrorOf(o),
      "ShootingOptions.free | valve_bandwidth needs spool dynamics in the model (initial.valve = "
      "first_order or second_order; got static)");
  o.initial.valve = ValveModel::kFirstOrder;
  o.free = {"k", "valve_damping"};
  EXPECT_EQ(FieldErrorOf(o),
            "ShootingOptions.free | valve_damping needs a second-order valve (initial.valve = "
            "second_order)");
  o.initial.valve = ValveModel::kSecondOrder;
  o.initial.valve_bandwidth = 150.0;
  o.free = {"k", "valve_bandwidth"};
  EXPECT_EQ(FieldErrorOf(o), "valid");
  o.free = {"M", "k", "b", "F_C", "F_S", "v_s", "ra", "beta", "valve_bandwidth"};  // 9 + 6 > 14
  EXPECT_EQ(FieldErrorOf(o),
            "ShootingOptions.free | at most 8 parameters with a second_order valve (got 9)");
}

}  // namespace
}  // namespace bumpless::identification
