#include "bumpless/app/run_summary.h"

#include <cmath>
#include <iterator>

#include <fmt/format.h>
#include <nlohmann/json.hpp>

namespace bumpless::app {
namespace {

template <typename... Args>
void Line(fmt::memory_buffer& out, fmt::format_string<Args...> format, Args&&... args) {
  fmt::format_to(std::back_inserter(out), format, std::forward<Args>(args)...);
  out.push_back('\n');
}

nlohmann::ordered_json Number(double x) {
  if (!std::isfinite(x)) return nullptr;
  return x;
}

}  // namespace

std::string FormatSummary(const SimulationResult& result, const RunInfo& info) {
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

std::string FormatResultJson(const SimulationResult& result, const RunInfo& info) {
  nlohmann::ordered_json doc;
  doc["status"] = ToString(result.status);
  doc["message"] = result.message;
  doc["t_event_s"] = Number(result.t_event);
  doc["seed"] = result.seed;
  doc["scenario"] = info.scenario;
  doc["csv"] = info.csv;
  doc["samples"] = result.samples;
  doc["t_end_s"] = result.samples > 0 ? Number(result.t_last) : nlohmann::ordered_json(nullptr);
  nlohmann::ordered_json switches = nlohmann::ordered_json::array();
  for (const SwitchEvent& e : result.switches) {
    nlohmann::ordered_json j;
    j["index"] = e.index;
    j["phase"] = e.phase;
    j["t_s"] = Number(e.t);
    j["from"] = ToString(e.from);
    j["to"] = ToString(e.to);
    j["reason"] = ToString(e.reason);
    j["dead_zone_s"] = Number(e.dead_zone);
    // A window the run did not see to its end has unknown peaks: null, never a partial value.
    const auto peak = [&e](double x) {
      return e.window_complete ? Number(x) : nlohmann::ordered_json(nullptr);
    };
    j["window_end_s"] = Number(e.window_end);
    j["window_complete"] = e.window_complete;
    j["peak_force_deviation_N"] = peak(e.peak_force_deviation);
    j["peak_velocity_m_s"] = peak(e.peak_velocity);
    j["acceleration_jump_m_s2"] = peak(e.acceleration_jump);
    j["peak_acceleration_m_s2"] = peak(e.peak_acceleration);
    j["peak_jerk_m_s3"] = peak(e.peak_jerk);
    j["position_error_m"] = Number(e.position_error);
    switches.push_back(std::move(j));
  }
  doc["switches"] = std::move(switches);
  nlohmann::ordered_json phases = nlohmann::ordered_json::array();
  for (const PhaseMetrics& p : result.phases) {
    nlohmann::ordered_json j;
    j["index"] = p.index;
    j["mode"] = ToString(p.mode);
    j["t_begin_s"] = Number(p.t_begin);
    j["t_end_s"] = Number(p.t_end);
    j["rms_error"] = Number(p.rms_error);
    j["max_error"] = Number(p.max_error);
    j["unit"] = p.mode == Mode::kPosition ? "m" : "N";  // of rms_error and max_error
    phases.push_back(std::move(j));
  }
  doc["phases"] = std::move(phases);
  nlohmann::ordered_json dead_zones = nlohmann::ordered_json::array();
  for (const DeadZoneDecision& d : result.dead_zones) {
    nlohmann::ordered_json j;
    j["phase"] = d.phase;
    j["t_zm_s"] = Number(d.t_zm);
    j["y0_m"] = Number(d.y0);
    j["v0_m_s"] = Number(d.v0);
    j["width_s"] = Number(d.width);
    j["feasible"] = d.feasible;
    j["detail"] = d.detail;
    dead_zones.push_back(std::move(j));
  }
  doc["dead_zones"] = std::move(dead_zones);
  return doc.dump(2, ' ', false, nlohmann::ordered_json::error_handler_t::replace) + "\n";
}

}  // namespace bumpless::app
