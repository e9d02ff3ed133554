// The pieces of the Python module bumpless (module.cc) shared by its translation units.
#pragma once

#include <string>

#include <pybind11/pybind11.h>

namespace bumpless::python {

namespace py = pybind11;

/// Parameter structures and scenarios: PlantParams, the controllers', program's, switching and
/// simulation options, Scenario; default_scenario, load_scenario, scenario_from_toml.
void BindScenario(py::module_& m);

/// simulate and its result (SimulationResult, TimeSeries, SwitchEvent, PhaseMetrics, ...).
void BindSimulate(py::module_& m);

/// compare, compute_dead_zone, convergence_time, analyse_phase_friction (bind_analysis.cc).
void BindAnalysis(py::module_& m);

/// Sets the attributes named in `kwargs` on `self` (a freshly built object of a bound class),
/// refusing a name the class has no attribute for (TypeError, as Python does for an unknown
/// keyword argument).
void SetKeywords(py::handle self, const py::kwargs& kwargs, const char* type_name);

}  // namespace bumpless::python
