#include "bumpless/core/supervisor.h"

namespace bumpless {

AnalyticDeadZone ComputeAnalyticDeadZone(const PlantParams&, const ControllerOptions&,
                                         const SwitchingOptions&, double, double, double) {
  return {0.0, false, "analytic: residual analysis not built yet"};
}

}  // namespace bumpless
