// 01_simulate: run the default bench through the default fatigue program and print what a
// test-bench engineer looks at first: every switch, the dead zone before each switch back, and
// the peaks over the window after it (taken over every plant sub-step, as the rig sees them).
//
// Build against an installed bumpless (apps/examples/CMakeLists.txt), run: ./01_simulate
#include <cstdio>
#include <string>

#include "bumpless/core/simulator.h"
#include "bumpless/version.h"

int main() {
  // The default bench (DESIGN.md section 1), program (section 6) and analytic switching.
  bumpless::Scenario scenario = bumpless::DefaultScenario();

  // Simulate validates its input (std::invalid_argument naming the field) and reports every
  // outcome of a valid input as a status.
  const bumpless::SimulationResult result = bumpless::Simulate(scenario);
  std::printf("bumpless %s: %s (%zu samples)\n", BUMPLESS_VERSION_STRING, result.message.c_str(),
              result.series.rows());
  if (!result.ok()) return 1;

  for (const bumpless::SwitchEvent& s : result.switches) {
    std::printf(
        "t = %7.3f s  %-8s -> %-8s  dead zone %6.3f s  peak |F - F_exp| %8.3f N  "
        "peak |v| %7.4f m/s\n",
        s.t, std::string(bumpless::ToString(s.from)).c_str(),
        std::string(bumpless::ToString(s.to)).c_str(), s.dead_zone, s.peak_force_deviation,
        s.peak_velocity);
  }
  return result.switches.empty() ? 1 : 0;
}
