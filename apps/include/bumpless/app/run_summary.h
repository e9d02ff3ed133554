// What `bumpless simulate` tells the user about a run: a short text summary for the terminal
// and a JSON document for programs. Pure formatting: the same result gives the same bytes.
//
// JSON document (units as in simulator.h: s, m, m/s, m/s^2, N):
//   {
//     "status": "completed", "message": "...", "t_event": 0.0, "seed": 1,
//     "scenario": "data/programs/default.toml", "csv": "bumpless-run.csv",
//     "samples": 14601, "t_end": 14.6,
//     "switches":   [{"index", "phase", "t", "from", "to", "reason", "dead_zone",
//                     "peak_force_deviation", "peak_velocity", "acceleration_jump",
//                     "position_error"}, ...],
//     "phases":     [{"index", "mode", "t_begin", "t_end", "rms_error", "max_error"}, ...],
//     "dead_zones": [{"phase", "t_zm", "y0", "v0", "width", "feasible", "detail"}, ...]
//   }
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
