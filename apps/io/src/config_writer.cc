#include <cmath>
#include <cstdint>
#include <limits>
#include <string>
#include <variant>

#include <fmt/format.h>

#include "bumpless/io/config.h"

namespace bumpless::io {
namespace {

// Shortest text that reads back as the same double.
std::string Number(double x) {
  return fmt::format("{}", x);
}

void Line(std::string& out, std::string_view key, double value, std::string_view unit) {
  out += fmt::format("{} = {}  # [{}]\n", key, Number(value), unit);
}

std::string_view PolicyName(SwitchPolicy p) {
  return ToString(p);
}

// `comment` as "# " lines and the note on the values; nothing for an empty comment.
void Comment(std::string& out, std::string_view comment) {
  if (!comment.empty()) {
    std::size_t begin = 0;
    while (begin <= comment.size()) {
      const std::size_t end = comment.find('\n', begin);
      const std::string_view line = comment.substr(
          begin, end == std::string_view::npos ? std::string_view::npos : end - begin);
      out += line.empty() ? "#\n" : fmt::format("# {}\n", line);
      if (end == std::string_view::npos) break;
      begin = end + 1;
    }
    out += "# Values in SI units, written to round-trip exactly.\n\n";
  }
}

// The table [<table>] of a plant: every ForEachField value, then the valve model.
void PlantTable(std::string& out, std::string_view table, const PlantParams& p) {
  out += fmt::format("[{}]\n", table);
  ForEachField(p, [&](std::string_view name, const double& value, std::string_view unit) {
    Line(out, name, value, unit);
  });
  out += fmt::format("valve = \"{}\"\n", ToString(p.valve));
}

}  // namespace

std::string FormatBenchToml(const PlantParams& plant, std::string_view comment) {
  std::string out;
  Comment(out, comment);
  PlantTable(out, "plant", plant);
  return out;
}

std::string FormatBenchToml(const PlantParams& plant, const PlantUncertainty& u,
                            std::string_view comment) {
  std::string out = FormatBenchToml(plant, comment);
  const std::size_t n = u.names.size();
  out += "\n[uncertainty]\n";
  out +=
      "# The free parameters' standard errors and correlation: covariance D R D, D = "
      "diag(std_error);\n";
  out += "# the means are the [plant] values.\n";
  std::string names, errors, units;
  for (std::size_t i = 0; i < n; ++i) {
    names += fmt::format("{}\"{}\"", i ? ", " : "", u.names[i]);
    errors += fmt::format("{}{}", i ? ", " : "", Number(u.std_error[i]));
    std::string unit;
    PlantParams probe;
    ForEachField(probe, [&](std::string_view field, const double&, std::string_view field_unit) {
      if (field == u.names[i]) unit = std::string(field_unit);
    });
    units += fmt::format("{}{}", i ? ", " : "", unit);
  }
  out += fmt::format("names = [{}]\n", names);
  out += fmt::format("std_error = [{}]  # [{}]\n", errors, units);
  out += "correlation = [  # [1]\n";
  for (Eigen::Index i = 0; i < u.correlation.rows(); ++i) {
    std::string row;
    for (Eigen::Index j = 0; j < u.correlation.cols(); ++j) {
      row += fmt::format("{}{}", j ? ", " : "", Number(u.correlation(i, j)));
    }
    out += fmt::format("  [{}],\n", row);
  }
  out += "]\n";
  return out;
}

std::string FormatScenarioToml(const Scenario& s, std::string_view comment) {
  std::string out = FormatBenchToml(s.plant, comment);
  if (s.model) {
    out += "\n";
    PlantTable(out, "model", *s.model);
  }
  const ControllerOptions& c = s.controller;
  out += "\n[controller]\n";
  Line(out, "Ts", c.Ts, "s");
  out += fmt::format("velocity_prediction = {}\n", c.velocity_prediction ? "true" : "false");
  Line(out, "c1", c.position.c1, "1/s");
  Line(out, "c2", c.position.c2, "1/s");
  Line(out, "c3", c.position.c3, "1/s");
  Line(out, "K_f", c.force.K_f, "1/s");
  Line(out, "position_valve_lead", c.position.valve_lead, "1");
  Line(out, "force_valve_lead", c.force.valve_lead, "1");
  out += fmt::format("sampled_force_law = {}\n", c.force.sampled_force_law ? "true" : "false");

  out += "\n[program]\n";
  Line(out, "y_start", s.program.y_start, "m");
  for (const Segment& seg : s.program.segments) {
    out += "\n[[program.segment]]\n";
    if (const auto* h = std::get_if<HoldSegment>(&seg)) {
      out += "type = \"hold\"\n";
      Line(out, "duration", h->duration, "s");
    } else if (const auto* m = std::get_if<MoveSegment>(&seg)) {
      out += "type = \"move\"\n";
      Line(out, "target", m->target, "m");
      Line(out, "duration", m->duration, "s");
    } else {
      const auto& f = std::get<ForceSineSegment>(seg);
      out += "type = \"force_sine\"\n";
      Line(out, "amplitude", f.amplitude, "N");
      Line(out, "frequency", f.frequency, "Hz");
      out += fmt::format("periods = {}\n", Number(f.periods));
      out += fmt::format("ramp_periods = {}\n", Number(f.ramp_periods));
    }
  }

  const SwitchingOptions& w = s.switching;
  out += "\n[switching]\n";
  out += fmt::format("policy = \"{}\"\n", PolicyName(w.policy));
  out += fmt::format("residual_model = \"{}\"\n", ToString(w.residual_model));
  Line(out, "F_tol", w.F_tol, "N");
  Line(out, "eps_F", w.eps_F, "N");
  Line(out, "fixed_width", w.fixed_width, "s");
  if (!w.supplied_widths.empty()) {
    std::string list;
    for (std::size_t i = 0; i < w.supplied_widths.size(); ++i) {
      list += (i ? ", " : "") + Number(w.supplied_widths[i]);
    }
    out += fmt::format("supplied_widths = [{}]  # [s]\n", list);
  }
  Line(out, "max_dead_zone", w.max_dead_zone, "s");
  out += fmt::format("entry = \"{}\"\n",
                     w.entry == ForceEntry::kScheduled ? "scheduled" : "force_threshold");
  Line(out, "entry_threshold", w.entry_threshold, "N");
  Line(out, "metrics_window", w.metrics_window, "s");
  out += fmt::format("reinitialise = {}\n", w.reinitialise ? "true" : "false");
  out += fmt::format("path_time_factor = {}\n", Number(w.path_time_factor));
  Line(out, "max_path_jerk", w.max_path_jerk, "m/s^3");
  Line(out, "rest_velocity", w.rest_velocity, "m/s");
  out += fmt::format("force_start_periods = {}\n", Number(w.force_start_periods));
  out += "\n[switching.hysteresis]\n";
  const bool position = w.hysteresis.signal == HysteresisSignal::kPosition;
  out += fmt::format("signal = \"{}\"\n", position ? "position" : "force");
  Line(out, "release", w.hysteresis.release, position ? "m" : "N");
  Line(out, "arm", w.hysteresis.arm, position ? "m" : "N");

  const SimulationOptions& o = s.simulation;
  out += "\n[simulation]\n";
  Line(out, "plant_step", o.plant_step, "s");
  out += fmt::format("decimation = {}\n", o.decimation);
  if (o.control_delay != 0) {
    out += fmt::format("control_delay = {}  # [control periods]\n", o.control_delay);
  }
  Line(out, "t_end", o.t_end, "s");
  if (o.x0) {
    out += fmt::format("x0 = [{}, {}, {}, {}]  # [m, m/s, Pa, Pa]\n", Number((*o.x0)[0]),
                       Number((*o.x0)[1]), Number((*o.x0)[2]), Number((*o.x0)[3]));
  }
  out += "\n[simulation.noise]\n";
  Line(out, "sigma_y", o.noise.sigma_y, "m");
  Line(out, "sigma_p", o.noise.sigma_p, "Pa");
  Line(out, "sigma_v", o.noise.sigma_v, "m/s");
  out += fmt::format("feed_back = {}\n", o.noise.feed_back ? "true" : "false");
  // A TOML integer holds seeds < 2^63; larger ones are written as a string of digits.
  if (o.noise.seed <= static_cast<std::uint64_t>(std::numeric_limits<std::int64_t>::max())) {
    out += fmt::format("seed = {}\n", o.noise.seed);
  } else {
    out += fmt::format("seed = \"{}\"\n", o.noise.seed);
  }
  return out;
}

}  // namespace bumpless::io
