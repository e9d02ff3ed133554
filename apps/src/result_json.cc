#include "bumpless/app/result_json.h"

#include <cmath>
#include <string>

namespace bumpless::app {

nlohmann::ordered_json JsonNumber(double x) {
  if (!std::isfinite(x)) return nullptr;
  return x;
}

nlohmann::ordered_json ToJson(const SwitchEvent& e) {
  nlohmann::ordered_json j;
  j["index"] = e.index;
  j["phase"] = e.phase;
  j["t_s"] = JsonNumber(e.t);
  j["from"] = std::string(ToString(e.from));
  j["to"] = std::string(ToString(e.to));
  j["reason"] = std::string(ToString(e.reason));
  j["dead_zone_s"] = JsonNumber(e.dead_zone);
  // A window the run did not see to its end has unknown peaks: null, never a partial value.
  const auto peak = [&e](double x) {
    return e.window_complete ? JsonNumber(x) : nlohmann::ordered_json(nullptr);
  };
  j["window_end_s"] = JsonNumber(e.window_end);
  j["window_complete"] = e.window_complete;
  j["peak_force_deviation_N"] = peak(e.peak_force_deviation);
  j["peak_velocity_m_s"] = peak(e.peak_velocity);
  j["acceleration_jump_m_s2"] = peak(e.acceleration_jump);
  j["peak_acceleration_m_s2"] = peak(e.peak_acceleration);
  j["peak_jerk_m_s3"] = peak(e.peak_jerk);
  // A switch to force's hold-ripple floor (core/switch_floor.h); 0 for a switch back.
  j["hold_ripple_floor_N"] = peak(e.hold_ripple_floor);
  j["position_error_m"] = JsonNumber(e.position_error);
  return j;
}

nlohmann::ordered_json ToJson(const std::optional<SwitchPeaks>& p) {
  if (!p) return nullptr;
  nlohmann::ordered_json j;
  j["switches"] = p->count;
  j["peak_force_deviation_N"] = JsonNumber(p->force_deviation);
  j["peak_velocity_m_s"] = JsonNumber(p->velocity);
  j["acceleration_jump_m_s2"] = JsonNumber(p->acceleration_jump);
  j["peak_acceleration_m_s2"] = JsonNumber(p->acceleration);
  j["peak_jerk_m_s3"] = JsonNumber(p->jerk);
  return j;
}

nlohmann::ordered_json ToJson(const PhaseMetrics& p) {
  nlohmann::ordered_json j;
  j["index"] = p.index;
  j["mode"] = std::string(ToString(p.mode));
  j["t_begin_s"] = JsonNumber(p.t_begin);
  j["t_end_s"] = JsonNumber(p.t_end);
  // y - y_d under position [m], F - F_d under force [N]: the unit in the key, by mode.
  const std::string unit = p.mode == Mode::kPosition ? "m" : "N";
  j["rms_error_" + unit] = JsonNumber(p.rms_error);
  j["max_error_" + unit] = JsonNumber(p.max_error);
  return j;
}

nlohmann::ordered_json ToJson(const DeadZoneDecision& d) {
  nlohmann::ordered_json j;
  j["phase"] = d.phase;
  j["t_zm_s"] = JsonNumber(d.t_zm);
  j["y0_m"] = JsonNumber(d.y0);
  j["v0_m_s"] = JsonNumber(d.v0);
  j["width_s"] = JsonNumber(d.width);
  j["feasible"] = d.feasible;
  j["detail"] = d.detail;
  return j;
}

nlohmann::ordered_json ToJson(const ModelMarginCheck& c) {
  nlohmann::ordered_json j;
  j["inside"] = c.inside;
  j["exact"] = c.exact;
  j["force_cycles"] = c.force_cycles;
  j["message"] = c.message;
  j["parameters"] = nlohmann::ordered_json::object();
  for (const ParameterMarginCheck& p : c.parameters) {
    nlohmann::ordered_json x;
    x["unit"] = p.parameter == "b" ? "N s/m" : p.parameter == "k" ? "N/m" : "kg";
    x["plant"] = JsonNumber(p.plant);
    x["model"] = JsonNumber(p.model);
    x["ratio"] = JsonNumber(p.ratio);
    x["exact"] = p.exact;
    // The margin: null where not computed (an exact parameter) or where the model fails
    // itself; a bound the scan reached passing is the scan's end (lower_open, upper_open).
    const bool has = p.margin && p.margin->nominal_passes;
    x["margin_lower"] = has ? JsonNumber(p.margin->lower) : nlohmann::ordered_json(nullptr);
    x["margin_upper"] = has ? JsonNumber(p.margin->upper) : nlohmann::ordered_json(nullptr);
    x["lower_open"] = has ? nlohmann::ordered_json(p.margin->lower_open) : nullptr;
    x["upper_open"] = has ? nlohmann::ordered_json(p.margin->upper_open) : nullptr;
    x["lower_limit"] =
        p.margin ? nlohmann::ordered_json(std::string(ToString(p.margin->lower_limit))) : nullptr;
    x["upper_limit"] =
        p.margin ? nlohmann::ordered_json(std::string(ToString(p.margin->upper_limit))) : nullptr;
    x["inside"] = p.inside;
    x["message"] = p.message;
    j["parameters"][p.parameter] = std::move(x);
  }
  j["actual_passes"] = c.actual_passes;
  j["actual_cycles"] = nlohmann::ordered_json::array();
  for (const CyclePrediction& p : c.actual) {
    j["actual_cycles"].push_back({{"limit", std::string(ToString(p.limit))},
                                  {"rest_radius", JsonNumber(p.rest_radius)},
                                  {"excursion_m", JsonNumber(p.excursion)},
                                  {"band_radius", JsonNumber(p.band_radius)},
                                  {"worst_position_m", JsonNumber(p.worst_position)},
                                  {"peak_command_V", JsonNumber(p.peak_command)},
                                  {"force_error_N", JsonNumber(p.force_error)}});
  }
  j["other_differences"] = c.other_differences;
  return j;
}

}  // namespace bumpless::app
