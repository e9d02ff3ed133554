// The robustness tests' study: a short program (one force phase, 3.3 s with its dead zone) on a
// box of loads around the default bench, with a deliberately short fixed dead zone.
#pragma once

#include <cstddef>

#include "bumpless/optim/robustness.h"

namespace bumpless::optim::testing {

/// Width of the deliberately short dead zone [s].
inline constexpr double kShortWidth = 0.7;

inline Scenario ShortScenario() {
  Scenario s = DefaultScenario();
  s.program.y_start = 0.0;
  s.program.segments = {HoldSegment{0.2}, MoveSegment{0.05, 1.0}, HoldSegment{0.1},
                        ForceSineSegment{50.0, 2.0, 2.0, 0.0}, HoldSegment{0.3}};
  s.switching.policy = SwitchPolicy::kFixed;
  s.switching.fixed_width = kShortWidth;
  s.simulation.plant_step = 5e-5;  // 20 RK4 steps per control period
  s.simulation.decimation = 10;
  return s;
}

/// ShortScenario under the continuous-time force law with the plain sine from the switch on
/// (the defaults before issue 14's b4491e5), the configuration on which the statistics tests
/// (robustness_coverage_test, robust_dead_zone_test) were calibrated: their bump threshold k*
/// inside [993, 1012] N/m and a robust width within 2 s are that law's. Under the default
/// sampled-data law the switch-back peak at k = 1012 N/m is 0.948 N (below F_tol, so no k*
/// there). (3 of ShortStudy(100)'s samples, b near 198 N s/m against the model's 100, left the
/// physical domain under the sampled law's linear hold prediction, fbc48c3; none do under its
/// nonlinear prediction, 09beeb4: StudyRobustness(ShortStudy(100)).failed_runs 0.)
inline Scenario ShortScenarioContinuousLaw() {
  Scenario s = ShortScenario();
  s.controller.force.sampled_force_law = false;
  s.switching.force_start_periods = 0.0;
  return s;
}

/// k, b, M uniform on a box around the default bench; noise free.
inline RobustnessOptions ShortStudy(std::size_t samples) {
  RobustnessOptions o;
  o.scenario = ShortScenario();
  o.box = {{"k", 995.0, 1005.0}, {"b", 50.0, 200.0}, {"M", 5.88, 5.92}};
  o.samples = samples;
  o.seed = 42;
  return o;
}

}  // namespace bumpless::optim::testing
