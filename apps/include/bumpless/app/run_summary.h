// What `bumpless simulate` tells the user about a run: a short text summary for the terminal
// and a JSON document for programs. Pure formatting: the same result gives the same bytes.
//
// JSON document (SI, the unit in each key):
//   {
//     "status": "completed", "message": "...", "t_event_s": 0.0, "seed": 1,
//     "scenario": "data/programs/default.toml", "csv": "bumpless-run.csv",
//     "samples": 14601, "t_end_s": 14.6,
//     "switches":   [SwitchEvent, ...],
//     "phases":     [PhaseMetrics, ...],
//     "dead_zones": [DeadZoneDecision, ...]
//   }
// each element in the one JSON form of its type (result_json.h) that the other commands and the
// commissioning report use.
// Non-finite numbers are written as null.
#pragma once

#include <string>
#include <string_view>

#include "bumpless/core/simulator.h"

namespace bumpless::app {

/// Where the run came from and went.
struct RunInfo {
  std::string scenario;  // the scenario file, or a description of the built-in one
  std::string csv;       // the CSV written
  std::string json;      // the JSON written; empty if none
};

/// A few lines: status, simulated time span, outputs, then tables of the switch events, the
/// phase metrics and the dead zones.
std::string FormatSummary(const SimulationResult& result, const RunInfo& info);

/// The JSON document above, indented by 2, ending with a newline.
std::string FormatResultJson(const SimulationResult& result, const RunInfo& info);

}  // namespace bumpless::app
