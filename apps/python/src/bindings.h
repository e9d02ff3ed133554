// The pieces of the Python module bumpless (module.cc) shared by its translation units.
#pragma once

#include <chrono>
#include <future>
#include <map>
#include <stop_token>
#include <string>
#include <type_traits>

#include <pybind11/pybind11.h>

#include "bumpless/core/switch_floor.h"
#include "bumpless/identification/log.h"
#include "bumpless/io/log_mapping.h"

namespace bumpless::python {

namespace py = pybind11;

/// Parameter structures and scenarios: PlantParams, the controllers', program's, switching and
/// simulation options, Scenario; default_scenario, load_scenario, scenario_from_toml.
/// "hold-ripple floor " kHoldRippleFloorFormula " (" kHoldRippleFloorSymbols ")", for the
/// docstrings that name a switch to force's floor (bumpless/core/switch_floor.h: written once).
inline std::string HoldRippleFloorDoc() {
  return std::string("hold-ripple floor ")
      .append(kHoldRippleFloorFormula)
      .append(" (")
      .append(kHoldRippleFloorSymbols)
      .append(")");
}

void BindScenario(py::module_& m);

/// simulate and its result (SimulationResult, TimeSeries, SwitchEvent, PhaseMetrics, ...).
void BindSimulate(py::module_& m);

/// compare, compute_dead_zone, convergence_time, analyse_phase_friction (bind_analysis.cc).
void BindAnalysis(py::module_& m);

/// identify, its result and LogError (bind_identify.cc).
void BindIdentify(py::module_& m);

/// tune (bind_tune.cc).
void BindTune(py::module_& m);

/// verify, commission (bind_commission.cc).
void BindCommission(py::module_& m);

/// A log from a path (bumpless_io's readers through `mapping`, as `bumpless identify` reads it:
/// a text log, a raw export with its column mapping, a MAT file) or from a dict of 1-D arrays
/// named after the channels, each in units[name] (default SI), mapping.dt > 0 putting them on a
/// uniform grid [s]. @throws FieldError (a setting, named by its keyword), LogError.
identification::Log LogFromPython(py::object source,
                                  const std::map<std::string, std::string>& units,
                                  const io::LogMapping& mapping);

/// The log keywords of identify() and commission() (skip, no_header, delimiter, map, mat_var,
/// mat_matrix, dt; map and mat_var a string or a list of them) as a mapping.
io::LogMapping LogMappingFromPython(int skip, bool no_header, const std::string& delimiter,
                                    const py::object& map, const py::object& mat_var,
                                    const std::string& mat_matrix, double dt);

/// Runs work(stop_token) with the GIL released on a worker thread while the calling thread
/// looks for Ctrl-C every 50 ms (PyErr_CheckSignals, with the GIL). On a signal it requests the
/// stop, waits for the work to return (the library ends within its stop granularity) and raises
/// what the signal handler set (KeyboardInterrupt). Otherwise it returns the work's result or
/// rethrows its exception. `work` must not touch Python objects.
template <typename Work>
auto RunInterruptibly(Work&& work) -> std::invoke_result_t<Work&, std::stop_token> {
  std::stop_source source;
  bool interrupted = false;
  auto future = [&] {
    py::gil_scoped_release release;
    auto f =
        std::async(std::launch::async, [&work, token = source.get_token()] { return work(token); });
    while (f.wait_for(std::chrono::milliseconds(50)) != std::future_status::ready) {
      py::gil_scoped_acquire acquire;
      if (PyErr_CheckSignals() != 0) {
        interrupted = true;
        source.request_stop();
        break;
      }
    }
    f.wait();
    return f;
  }();
  if (interrupted) throw py::error_already_set();
  return future.get();
}

/// Sets the attributes named in `kwargs` on `self` (a freshly built object of a bound class),
/// refusing a name the class has no attribute for (TypeError, as Python does for an unknown
/// keyword argument).
void SetKeywords(py::handle self, const py::kwargs& kwargs, const char* type_name);

}  // namespace bumpless::python
