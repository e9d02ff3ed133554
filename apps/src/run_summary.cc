#include "bumpless/app/run_summary.h"

#include <cmath>
#include <iterator>

#include <fmt/format.h>
#include <nlohmann/json.hpp>

#include "bumpless/app/result_json.h"

namespace bumpless::app {
namespace {

template <typename... Args>
void Line(fmt::memory_buffer& out, fmt::format_string<Args...> format, Args&&... args) {
  fmt::format_to(std::back_inserter(out), format, std::forward<Args>(args)...);
  out.push_back('\n');
}

}  // namespace

std::string FormatModelMargin(const ModelMarginCheck& check) {
  fmt::memory_buffer out;
  Line(out, "model      {}", check.message);
  if (!check.exact) {
    for (const ParameterMarginCheck& p : check.parameters) Line(out, "margin     {}", p.message);
  }
  return fmt::to_string(out);
}

std::string FormatSummary(const SimulationResult& result, const RunInfo& info,
                          const ModelMarginCheck* model_margin) {
  fmt::memory_buffer out;
  Line(out, "status     {}: {}", ToString(result.status), result.message);
  if (!result.ok()) Line(out, "t_event    {:.6g} s", result.t_event);
  Line(out, "scenario   {}", info.scenario);
  if (result.samples > 0) {
    Line(out, "simulated  {:.6g} s to {:.6g} s, {} samples of {} columns", result.t_first,
         result.t_last, result.samples, result.series.columns());
  } else {
    Line(out, "simulated  {} samples of {} columns", result.samples, result.series.columns());
  }
  Line(out, "seed       {}", result.seed);
  Line(out, "csv        {}", info.csv);
  if (!info.json.empty()) Line(out, "json       {}", info.json);
  if (model_margin != nullptr)
    fmt::format_to(std::back_inserter(out), "{}", FormatModelMargin(*model_margin));

  Line(out, "");
  Line(out, "switch events ({})", result.switches.size());
  if (!result.switches.empty()) {
    Line(out, "{:>3} {:>5} {:>9} {:>8} {:>8} {:>12} {:>12} {:>10} {:>12} {:>11}  {}", "#", "phase",
         "t [s]", "from", "to", "dead [s]", "|dF| [N]", "|v| [m/s]", "|da| [m/s2]", "y err [m]",
         "reason");
    for (const SwitchEvent& e : result.switches) {
      const auto peak = [&e](double x, int digits) {
        return e.window_complete ? fmt::format("{:.{}g}", x, digits) : std::string("n/a");
      };
      Line(out, "{:>3} {:>5} {:>9.4f} {:>8} {:>8} {:>12.6g} {:>12} {:>10} {:>12} {:>11.4g}  {}",
           e.index, e.phase, e.t, ToString(e.from), ToString(e.to), e.dead_zone,
           peak(e.peak_force_deviation, 6), peak(e.peak_velocity, 4), peak(e.acceleration_jump, 6),
           e.position_error, ToString(e.reason));
    }
  }
  Line(out, "");
  Line(out, "phases ({}): tracking error y - y_d [m] under position, F - F_d [N] under force",
       result.phases.size());
  if (!result.phases.empty()) {
    Line(out, "{:>3} {:>8} {:>11} {:>11} {:>12} {:>12}", "#", "mode", "begin [s]", "end [s]", "rms",
         "max");
    for (const PhaseMetrics& p : result.phases) {
      Line(out, "{:>3} {:>8} {:>11.4f} {:>11.4f} {:>12.4g} {:>12.4g}", p.index, ToString(p.mode),
           p.t_begin, p.t_end, p.rms_error, p.max_error);
    }
  }
  Line(out, "");
  Line(out, "dead zones ({})", result.dead_zones.size());
  if (!result.dead_zones.empty()) {
    Line(out, "{:>5} {:>10} {:>11} {:>11} {:>10} {:>8}  {}", "phase", "t_ZM [s]", "y0 [m]",
         "v0 [m/s]", "width [s]", "feasible", "detail");
    for (const DeadZoneDecision& d : result.dead_zones) {
      Line(out, "{:>5} {:>10.4f} {:>11.4g} {:>11.4g} {:>10.6g} {:>8}  {}", d.phase, d.t_zm, d.y0,
           d.v0, d.width, d.feasible ? "yes" : "no", d.detail);
    }
  }
  return fmt::to_string(out);
}

std::string FormatResultJson(const SimulationResult& result, const RunInfo& info,
                             const ModelMarginCheck* model_margin) {
  nlohmann::ordered_json doc;
  doc["status"] = ToString(result.status);
  doc["message"] = result.message;
  doc["t_event_s"] = JsonNumber(result.t_event);
  doc["seed"] = result.seed;
  doc["scenario"] = info.scenario;
  doc["csv"] = info.csv;
  doc["samples"] = result.samples;
  doc["t_end_s"] = result.samples > 0 ? JsonNumber(result.t_last) : nlohmann::ordered_json(nullptr);
  // One JSON form per result type (result_json.h), as every command and the report write it.
  doc["switches"] = nlohmann::ordered_json::array();
  for (const SwitchEvent& e : result.switches) doc["switches"].push_back(ToJson(e));
  doc["phases"] = nlohmann::ordered_json::array();
  for (const PhaseMetrics& p : result.phases) doc["phases"].push_back(ToJson(p));
  doc["dead_zones"] = nlohmann::ordered_json::array();
  for (const DeadZoneDecision& d : result.dead_zones) doc["dead_zones"].push_back(ToJson(d));
  if (model_margin != nullptr) doc["model_margin"] = ToJson(*model_margin);
  return doc.dump(2, ' ', false, nlohmann::ordered_json::error_handler_t::replace) + "\n";
}

}  // namespace bumpless::app
