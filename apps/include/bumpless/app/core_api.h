// The core functions the `simulate` command calls, as a table of function pointers, so that the
// command can be built and tested while core's simulator is still being written (issue 2).
//
// LinkedCoreApi() is defined by exactly one of src/core_api.cc (core defines the functions:
// all pointers set) and src/core_api_pending.cc (all null); apps/CMakeLists.txt picks it.
#pragma once

#include <string_view>

#include "bumpless/app/run_summary.h"
#include "bumpless/core/simulator.h"

namespace bumpless::app {

struct CoreApi {
  Scenario (*default_scenario)() = nullptr;          // DefaultScenario
  void (*validate)(const Scenario&) = nullptr;        // Validate(const Scenario&)
  SimulationResult (*simulate)(const Scenario&) = nullptr;  // Simulate
  EnumNames names;                                    // ToString(SimulationStatus), (Mode)
};

/// The core functions this executable was linked with.
CoreApi LinkedCoreApi();

}  // namespace bumpless::app
