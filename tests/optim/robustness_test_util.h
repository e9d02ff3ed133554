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
