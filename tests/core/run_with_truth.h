// Test helper: a run stepped by hand, with the plant's true state at each control instant (the
// metric tests re-integrate each period from it with the logged, held command).
#pragma once

#include <utility>
#include <vector>

#include "bumpless/core/simulator.h"

namespace bumpless::testing {

/// A run's result and the plant's true state at each control instant.
struct RunWithTruth {
  SimulationResult result;
  std::vector<State> truth;
};

/// Runs `s` one control period at a time, recording the true state before each.
inline RunWithTruth SimulateRecordingTruth(const Scenario& s) {
  Simulation sim(s);
  std::vector<State> truth;
  do {
    truth.push_back(sim.state());
  } while (sim.Step());
  return {std::move(sim).Finish(), std::move(truth)};
}

}  // namespace bumpless::testing
