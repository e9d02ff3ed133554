// 02_dead_zone: the analytic dead zone of the default bench's first force phase, the way the
// supervisor computes it on line at the zero crossing t_ZM of the last force cycle: prepared
// once (sampled-loop residual model, peak gains of the position loop, tolerances), then a
// closed-form bound per switch that is cheap enough for a real-time loop.
//
// Run: ./02_dead_zone
#include <cmath>
#include <cstdio>
#include <vector>

#include "bumpless/core/dead_zone.h"
#include "bumpless/core/program.h"
#include "bumpless/core/simulator.h"

int main() {
  const bumpless::Scenario scenario = bumpless::DefaultScenario();
  const std::vector<double> y_sp = bumpless::ForcePhasePositions(scenario.program);
  if (y_sp.empty()) return 1;

  // Once per force phase (about a tenth of a millisecond): the residual model of the
  // controllers' model of the plant, at the phase's static position.
  const bumpless::AnalyticDeadZoneModel model = bumpless::PrepareAnalyticDeadZone(
      scenario.plant, scenario.controller, scenario.switching, y_sp.front());
  std::printf("%s\n", bumpless::Describe(model).c_str());
  std::printf("tolerances: eps_y = %.3g m, eps_v = %.3g m/s, eps_F = %.3g N\n",
              model.tolerances.eps_y, model.tolerances.eps_v, model.tolerances.eps_F);

  // At t_ZM: the residual state the force loop leaves (y - y_sp [m], v [m/s], F - F0 [N]).
  // These are the first phase's values of the default program (data/verification/boxes.toml).
  const double y0 = -0.033, v0 = 0.25, e_F0 = 0.0;
  const bumpless::AnalyticDeadZone dz = bumpless::ComputeAnalyticDeadZone(model, y0, v0, e_F0);
  if (!dz.feasible) {
    std::printf("no dead zone keeps the switch back within F_tol: %s\n",
                dz.convergence.message.c_str());
    return 1;
  }
  std::printf("dead zone from y0 = %.3f m, v0 = %.3f m/s: %.4f s (fast modes settle in %.4f s)\n",
              y0, v0, dz.width, dz.fast_time);
  return std::isfinite(dz.width) && dz.width >= 0.0 ? 0 : 1;
}
