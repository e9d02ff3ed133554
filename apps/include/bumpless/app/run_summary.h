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
//     "dead_zones": [DeadZoneDecision, ...],
//     "model_margin": ModelMarginCheck   (where given)
//   }
// each element in the one JSON form of its type (result_json.h) that the other commands and the
// commissioning report use.
// Non-finite numbers are written as null.
#pragma once

#include <string>
#include <string_view>

#include "bumpless/core/model_margin.h"
#include "bumpless/core/simulator.h"

namespace bumpless::app {

/// Where the run came from and went.
struct RunInfo {
  std::string scenario;  // the scenario file, or a description of the built-in one
  std::string csv;       // the CSV written
  std::string json;      // the JSON written; empty if none
};

/// The lines compare, simulate and tune print before their tables: "model      <verdict>",
/// then, where the model is not exact, "margin     <parameter's line>" per b, k, M.
std::string FormatModelMargin(const ModelMarginCheck& check);

/// A few lines: status, simulated time span, outputs, then tables of the switch events, the
/// phase metrics and the dead zones.
/// `model_margin`, where not null: the scenario's model judged against the force loop's margin
/// before the run (CheckModelMargin), after the outputs (FormatModelMargin).
std::string FormatSummary(const SimulationResult& result, const RunInfo& info,
                          const ModelMarginCheck* model_margin = nullptr);

/// The JSON document above, indented by 2, ending with a newline.
/// With "model_margin" where `model_margin` is not null.
std::string FormatResultJson(const SimulationResult& result, const RunInfo& info,
                             const ModelMarginCheck* model_margin = nullptr);

}  // namespace bumpless::app
