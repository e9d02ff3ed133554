// Python bindings of simulate and its result. The time series comes to numpy without a copy:
// each column is a read-only float64 array viewing the result's own storage (its base is the
// series object, which keeps the result alive). simulate releases the GIL while it integrates
// and, between chunks of control periods, takes it back to check for Ctrl-C
// (PyErr_CheckSignals): the run is the library's Simulation stepped to its end, which is what
// Simulate(scenario) does, so the result is the same bit for bit.
#include <pybind11/numpy.h>
#include <pybind11/pybind11.h>
#include <pybind11/stl.h>

#include <cstdint>
#include <optional>
#include <string>
#include <utility>

#include "bindings.h"
#include "bumpless/core/metrics.h"
#include "bumpless/core/simulator.h"
#include "bumpless/core/supervisor.h"
#include "bumpless/core/time_series.h"

namespace bumpless::python {
namespace {

// Control periods between two checks for Ctrl-C: 1 s of the default 1 kHz loop, about 10 ms of
// computation on the default bench.
constexpr int kStepsPerSignalCheck = 1000;

// A column as a read-only numpy array over the series' storage; `owner` keeps it alive.
py::array ColumnView(const std::vector<double>& column, py::handle owner) {
  py::array_t<double> out({static_cast<py::ssize_t>(column.size())},
                          {static_cast<py::ssize_t>(sizeof(double))}, column.data(), owner);
  out.attr("setflags")(py::arg("write") = false);
  return out;
}

const std::vector<double>& ColumnOf(const TimeSeries& series, const std::string& name) {
  const int index = series.IndexOf(name);
  if (index < 0) throw py::key_error(name);
  return series.column(static_cast<std::size_t>(index));
}

py::list ColumnNames(const TimeSeries& series) {
  py::list names;
  for (const std::string& header : series.headers()) names.append(TimeSeries::NameOf(header));
  return names;
}

void BindSeries(py::module_& m) {
  py::class_<TimeSeries> series(
      m, "TimeSeries",
      "Named, unit-carrying columns, read like a dict of numpy arrays: series['F'] is the force "
      "column [N] as a read-only float64 array viewing the result's storage (no copy). "
      "Iterating gives the column names; .columns the names, .units name -> unit, .headers the "
      "CSV headers ('F [N]').");
  series
      .def(
          "__getitem__",
          [](py::object self, const std::string& name) {
            return ColumnView(ColumnOf(self.cast<const TimeSeries&>(), name), self);
          },
          py::arg("name"), "The column `name` (e.g. 'F') as a read-only numpy array, no copy.")
      .def("__contains__",
           [](const TimeSeries& s, const std::string& name) { return s.IndexOf(name) >= 0; })
      .def("__len__", &TimeSeries::columns, "number of columns")
      .def("__iter__", [](const TimeSeries& s) { return ColumnNames(s).attr("__iter__")(); })
      .def(
          "keys", [](const TimeSeries& s) { return ColumnNames(s); }, "the column names")
      .def_property_readonly("columns", &ColumnNames, "the column names, in order: t, y, v, ...")
      .def_property_readonly(
          "units",
          [](const TimeSeries& s) {
            py::dict units;
            for (const std::string& header : s.headers()) {
              units[py::str(std::string(TimeSeries::NameOf(header)))] =
                  std::string(TimeSeries::UnitOf(header));
            }
            return units;
          },
          "column name -> unit ('F' -> 'N')")
      .def_property_readonly("headers", &TimeSeries::headers,
                             "the headers as the CSV writes them: 'name [unit]'")
      .def_property_readonly("rows", &TimeSeries::rows, "number of samples")
      .def(
          "to_dict",
          [](py::object self) {
            py::dict out;
            const TimeSeries& s = self.cast<const TimeSeries&>();
            for (std::size_t i = 0; i < s.columns(); ++i) {
              out[py::str(std::string(TimeSeries::NameOf(s.headers()[i])))] =
                  ColumnView(s.column(i), self);
            }
            return out;
          },
          "name -> column (read-only views, no copy), e.g. for pandas.DataFrame(series.to_dict())")
      .def(
          "to_array",
          [](const TimeSeries& s) {
            py::array_t<double> out(
                {static_cast<py::ssize_t>(s.rows()), static_cast<py::ssize_t>(s.columns())});
            auto view = out.mutable_unchecked<2>();
            for (std::size_t j = 0; j < s.columns(); ++j) {
              const std::vector<double>& c = s.column(j);
              for (std::size_t i = 0; i < c.size(); ++i) {
                view(static_cast<py::ssize_t>(i), static_cast<py::ssize_t>(j)) = c[i];
              }
            }
            return out;
          },
          "A (rows, columns) array in the order of .columns: a copy (the series is stored "
          "column by column).")
      .def("__repr__", [](const TimeSeries& s) {
        std::string out = "TimeSeries(" + std::to_string(s.rows()) + " rows: ";
        for (std::size_t i = 0; i < s.headers().size(); ++i) {
          out += (i ? ", " : "") + s.headers()[i];
        }
        return out + ")";
      });
}

void BindEvents(py::module_& m) {
  py::enum_<Mode>(m, "Mode", "The active law.")
      .value("position", Mode::kPosition, "S1")
      .value("force", Mode::kForce, "S2");
  py::enum_<SwitchReason>(m, "SwitchReason", "Why the mode changed.")
      .value("force_segment_start", SwitchReason::kForceSegmentStart)
      .value("dead_zone_elapsed", SwitchReason::kDeadZoneElapsed)
      .value("hysteresis_release", SwitchReason::kHysteresisRelease);
  py::enum_<SimulationStatus>(m, "SimulationStatus", "How a run ended.")
      .value("completed", SimulationStatus::kCompleted)
      .value("left_physical_domain", SimulationStatus::kLeftPhysicalDomain,
             "end of stroke or a pressure outside ]pT, pP[")
      .value("diverged", SimulationStatus::kDiverged, "non-finite state")
      .value("cancelled", SimulationStatus::kCancelled, "a stop request (Ctrl-C) ended it");

  py::class_<SwitchEvent>(m, "SwitchEvent",
                          "One S1 <-> S2 transition and what it did to the rig (maxima over "
                          "every plant sub-step of the window after it).")
      .def_readonly("index", &SwitchEvent::index, "0-based")
      .def_readonly("phase", &SwitchEvent::phase, "force phase (0-based) the switch belongs to")
      .def_readonly("t", &SwitchEvent::t, "switching instant [s]")
      .def_readonly("from_mode", &SwitchEvent::from, "mode before (Mode)")
      .def_readonly("to_mode", &SwitchEvent::to, "mode after (Mode)")
      .def_readonly("reason", &SwitchEvent::reason, "why (SwitchReason)")
      .def_readonly("dead_zone", &SwitchEvent::dead_zone,
                    "width of the dead zone before a switch back [s]")
      .def_readonly("peak_force_deviation", &SwitchEvent::peak_force_deviation,
                    "max |F - F_expected| over the window [N]")
      .def_readonly("peak_velocity", &SwitchEvent::peak_velocity, "max |v| over the window [m/s]")
      .def_readonly("acceleration_jump", &SwitchEvent::acceleration_jump,
                    "max |a - a_expected| over the window [m/s^2]")
      .def_readonly("peak_acceleration", &SwitchEvent::peak_acceleration,
                    "max |a| over the window [m/s^2]")
      .def_readonly("peak_jerk", &SwitchEvent::peak_jerk,
                    "max |da/dt| over the window (sub-step differences) [m/s^3]")
      .def_readonly("position_error", &SwitchEvent::position_error, "y - y_d at the switch [m]")
      .def_readonly("hold_ripple_floor", &SwitchEvent::hold_ripple_floor,
                    ("S1 -> S2: " + HoldRippleFloorDoc() + " [N]; 0 for a switch back").c_str())
      .def_readonly("window_end", &SwitchEvent::window_end, "end of the window the peaks cover [s]")
      .def_readonly("window_complete", &SwitchEvent::window_complete,
                    "the run saw the whole window (else the peaks are partial)")
      .def("__repr__", [](const SwitchEvent& s) {
        return "SwitchEvent(t=" + py::repr(py::float_(s.t)).cast<std::string>() + " s, " +
               std::string(ToString(s.from)) + " -> " + std::string(ToString(s.to)) +
               ", dead_zone=" + py::repr(py::float_(s.dead_zone)).cast<std::string>() +
               " s, peak_force_deviation=" +
               py::repr(py::float_(s.peak_force_deviation)).cast<std::string>() + " N)";
      });

  py::class_<PhaseMetrics>(m, "PhaseMetrics", "Tracking over a maximal interval of one mode.")
      .def_readonly("index", &PhaseMetrics::index, "0-based")
      .def_readonly("mode", &PhaseMetrics::mode, "the mode (Mode)")
      .def_readonly("t_begin", &PhaseMetrics::t_begin, "start [s]")
      .def_readonly("t_end", &PhaseMetrics::t_end, "end [s]")
      .def_readonly("rms_error", &PhaseMetrics::rms_error,
                    "RMS of y - y_d [m] (position) or F - F_d [N] (force), at the control "
                    "instants")
      .def_readonly("max_error", &PhaseMetrics::max_error,
                    "max |.| of the same [m] or [N], over every plant sub-step (y_d or F_d at "
                    "the sub-step's time)")
      .def("__repr__", [](const PhaseMetrics& p) {
        const char* unit = p.mode == Mode::kPosition ? " m" : " N";
        return "PhaseMetrics(" + std::string(ToString(p.mode)) +
               ", t=" + py::repr(py::float_(p.t_begin)).cast<std::string>() + ".." +
               py::repr(py::float_(p.t_end)).cast<std::string>() +
               " s, rms_error=" + py::repr(py::float_(p.rms_error)).cast<std::string>() + unit +
               ")";
      });

  py::class_<DeadZoneDecision>(m, "DeadZoneDecision", "A dead zone as decided at t_ZM.")
      .def_readonly("phase", &DeadZoneDecision::phase, "force phase, 0-based")
      .def_readonly("t_zm", &DeadZoneDecision::t_zm, "end of the force segment [s]")
      .def_readonly("y_sp", &DeadZoneDecision::y_sp, "static position held by the phase [m]")
      .def_readonly("y0", &DeadZoneDecision::y0, "y(t_ZM) - y_sp [m]")
      .def_readonly("v0", &DeadZoneDecision::v0, "v(t_ZM) [m/s]")
      .def_readonly("e_F0", &DeadZoneDecision::e_F0, "F(t_ZM) - F0 [N]")
      .def_readonly("width", &DeadZoneDecision::width, "chosen width [s]")
      .def_readonly("feasible", &DeadZoneDecision::feasible,
                    "False when the policy gave no finite width (max_dead_zone used)")
      .def_readonly("detail", &DeadZoneDecision::detail, "how the width was obtained")
      .def_readonly("reinitialised", &DeadZoneDecision::reinitialised,
                    "the re-initialising path was planned and run")
      .def_readonly("path_duration", &DeadZoneDecision::path_duration, "path duration T [s]")
      .def_readonly("path_min_duration", &DeadZoneDecision::path_min_duration,
                    "T_min within the jerk limit [s]")
      .def_readonly("path_jerk", &DeadZoneDecision::path_jerk, "planned peak jerk [m/s^3]")
      .def_readonly("path_jerk_limit", &DeadZoneDecision::path_jerk_limit, "jerk limit [m/s^3]")
      .def_readonly("residual_as_predicted", &DeadZoneDecision::residual_as_predicted,
                    "the measured state stayed within the envelopes")
      .def("__repr__", [](const DeadZoneDecision& d) {
        return "DeadZoneDecision(phase=" + std::to_string(d.phase) +
               ", width=" + py::repr(py::float_(d.width)).cast<std::string>() + " s, " + d.detail +
               ")";
      });
}

std::string ResultRepr(const SimulationResult& r) {
  std::string out = "SimulationResult(" + std::string(ToString(r.status)) + ": " + r.message +
                    "; " + std::to_string(r.series.rows()) + " samples of " +
                    std::to_string(r.series.columns()) + " columns; seed " +
                    std::to_string(r.seed) + ")";
  for (const SwitchEvent& s : r.switches) {
    out += "\n  " + py::repr(py::cast(s)).cast<std::string>();
  }
  return out;
}

// The library's Simulate(scenario), stepped with the GIL released and Ctrl-C checked between
// chunks.
SimulationResult SimulateInterruptibly(const Scenario& scenario) {
  std::optional<Simulation> simulation;
  {
    py::gil_scoped_release release;
    simulation.emplace(scenario);
  }
  for (;;) {
    bool running = true;
    {
      py::gil_scoped_release release;
      for (int i = 0; i < kStepsPerSignalCheck; ++i) {
        if (!simulation->Step()) {
          running = false;
          break;
        }
      }
    }
    if (!running) break;
    if (PyErr_CheckSignals() != 0) throw py::error_already_set();
  }
  py::gil_scoped_release release;
  return std::move(*simulation).Finish();
}

}  // namespace

void BindSimulate(py::module_& m) {
  BindSeries(m);
  BindEvents(m);

  py::class_<SimulationResult>(m, "SimulationResult",
                               "The outcome of simulate: a status (never an exception), the time "
                               "series, the switch events, the phase metrics, the dead zones.")
      .def_readonly("status", &SimulationResult::status, "how the run ended (SimulationStatus)")
      .def_readonly("message", &SimulationResult::message, "the status in words")
      .def_readonly("t_event", &SimulationResult::t_event,
                    "time of the domain event or divergence [s]")
      .def_property_readonly(
          "series", [](SimulationResult& r) -> TimeSeries& { return r.series; },
          py::return_value_policy::reference_internal,
          "t [s], y [m], v [m/s], a [m/s^2], p1 [Pa], p2 [Pa], F [N], u [V], y_d [m], v_d [m/s], "
          "a_d [m/s^2], F_d [N], mode [1] (and x_v [1] with spool dynamics), as TimeSeries: "
          "series['F'] is a numpy array, no copy")
      .def_readonly("switches", &SimulationResult::switches, "list of SwitchEvent, in order")
      .def_readonly("phases", &SimulationResult::phases, "list of PhaseMetrics, in order")
      .def_readonly("dead_zones", &SimulationResult::dead_zones,
                    "list of DeadZoneDecision, one per force phase")
      .def_readonly("move_peak_jerk", &SimulationResult::move_peak_jerk,
                    "largest |jerk| of the load during the program's moves [m/s^3]")
      .def_readonly("seed", &SimulationResult::seed, "the noise seed used")
      .def_property_readonly("ok", &SimulationResult::ok, "status == completed")
      .def("__repr__", &ResultRepr);

  m.def(
      "simulate",
      [](Scenario scenario, std::optional<std::uint64_t> seed) {
        if (seed) scenario.simulation.noise.seed = *seed;
        return SimulateInterruptibly(scenario);
      },
      py::arg("scenario"), py::kw_only(), py::arg("seed") = py::none(),
      "simulate(scenario, *, seed=None) -> SimulationResult\n\n"
      "Runs the closed loop (plant, sampled laws, switching supervisor) through the scenario's "
      "program; `seed` (an int >= 0) overrides scenario.simulation.noise.seed.\n\n"
      "The result's series holds t [s], y [m], v [m/s], a [m/s^2], p1 [Pa], p2 [Pa], F [N], "
      "u [V], y_d [m], v_d [m/s], a_d [m/s^2], F_d [N], mode [1] (x_v [1] with spool dynamics) as "
      "numpy arrays viewing the result (no copy); its switches give each switch's dead zone [s], "
      "peak |F - F_expected| [N], peak |v| [m/s], peak |a| [m/s^2], peak jerk [m/s^3]; its phases "
      "the RMS and max tracking error [m] or [N].\n\n"
      "Raises FieldError (a ValueError) naming the first invalid field; every outcome of a valid "
      "input is result.status. Releases the GIL while it runs (threads simulate in parallel) and "
      "stops with KeyboardInterrupt on Ctrl-C.");
}

}  // namespace bumpless::python
