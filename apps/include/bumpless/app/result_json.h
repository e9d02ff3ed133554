// One JSON form per result type (issue 12, deliver 2): every command and the commissioning
// report write a SwitchEvent, SwitchPeaks, PhaseMetrics or DeadZoneDecision through these, in
// SI with the unit in each key (t_s, peak_velocity_m_s, y0_m; a phase's rms_error and max_error
// are in the unit its "unit" key names: m under position, N under force). The report's tables
// read their numbers from these objects and convert to mm at the report boundary.
//
//   SwitchEvent:      {"index", "phase", "t_s", "from", "to", "reason", "dead_zone_s",
//                      "window_end_s", "window_complete", "peak_force_deviation_N",
//                      "peak_velocity_m_s", "acceleration_jump_m_s2", "peak_acceleration_m_s2",
//                      "peak_jerk_m_s3", "position_error_m"}
//                     (the peaks null when the window is incomplete: unknown, never partial)
//   SwitchPeaks:      {"switches", "peak_force_deviation_N", "peak_velocity_m_s",
//                      "acceleration_jump_m_s2", "peak_acceleration_m_s2", "peak_jerk_m_s3"}
//   PhaseMetrics:     {"index", "mode", "t_begin_s", "t_end_s", "rms_error", "max_error", "unit"}
//   DeadZoneDecision: {"phase", "t_zm_s", "y0_m", "v0_m_s", "width_s", "feasible", "detail"}
//   ModelMarginCheck: {"inside", "exact", "force_cycles", "message", "parameters": {"b", "k",
//                      "M": {"unit", "plant", "model", "ratio", "exact", "margin_lower",
//                      "margin_upper", "lower_open", "upper_open", "lower_limit",
//                      "upper_limit", "inside", "message"}},
//                      "actual_passes", "actual_cycles": [{"limit", "rest_radius",
//                      "excursion_m", "band_radius", "worst_position_m", "peak_command_V",
//                      "force_error_N"}], "other_differences"}
//                     (compare, simulate and tune, before their runs; the margin null where
//                     the parameter is exact)
// Non-finite numbers are null (JsonNumber).
#pragma once

#include <optional>

#include <nlohmann/json.hpp>

#include "bumpless/core/metrics.h"
#include "bumpless/core/model_margin.h"
#include "bumpless/core/supervisor.h"

namespace bumpless::app {

/// `x`, or null when it is not finite.
nlohmann::ordered_json JsonNumber(double x);

nlohmann::ordered_json ToJson(const SwitchEvent& e);
/// null when there are no peaks (a run that did not complete).
nlohmann::ordered_json ToJson(const std::optional<SwitchPeaks>& p);
nlohmann::ordered_json ToJson(const PhaseMetrics& p);
nlohmann::ordered_json ToJson(const DeadZoneDecision& d);
nlohmann::ordered_json ToJson(const ModelMarginCheck& c);

}  // namespace bumpless::app
