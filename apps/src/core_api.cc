// The only file of the apps that names core's simulator symbols (see core_api.h).
#include "bumpless/app/core_api.h"

#include "bumpless/core/simulator.h"
#include "bumpless/core/supervisor.h"

namespace bumpless::app {

CoreApi LinkedCoreApi() {
  CoreApi api;
  api.default_scenario = &DefaultScenario;
  api.validate = static_cast<void (*)(const Scenario&)>(&Validate);
  api.simulate = &Simulate;
  api.names.status = static_cast<std::string_view (*)(SimulationStatus)>(&ToString);
  api.names.mode = static_cast<std::string_view (*)(Mode)>(&ToString);
  return api;
}

}  // namespace bumpless::app
