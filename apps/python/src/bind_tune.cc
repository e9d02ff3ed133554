// Python bindings of the tuner: tune (optim's Tune on DefaultTuneOptions(scenario), the grid of
// stiffnesses, the budget and the seed given), and check_tuned_model_margin (tune's check after
// the search, optim::CheckTunedModelMargin). The search releases the GIL; its progress callback
// (called after every evaluation, from the calling thread) takes the GIL back to check for Ctrl-C
// and stops the search when one came: tune then raises KeyboardInterrupt.
#include <pybind11/pybind11.h>
#include <pybind11/stl.h>

#include <cstdint>
#include <optional>
#include <string>
#include <vector>

#include "bindings.h"
#include "bumpless/optim/tuner.h"

namespace bumpless::python {

void BindTune(py::module_& m) {
  py::enum_<optim::TuneStatus>(m, "TuneStatus", "Outcome of tune.")
      .value("converged", optim::TuneStatus::kConverged)
      .value("max_evaluations", optim::TuneStatus::kMaxEvaluations)
      .value("max_time", optim::TuneStatus::kMaxTime)
      .value("roundoff_limited", optim::TuneStatus::kRoundoffLimited)
      .value("infeasible", optim::TuneStatus::kInfeasible)
      .value("cancelled", optim::TuneStatus::kCancelled)
      .value("evaluation_failed", optim::TuneStatus::kEvaluationFailed)
      .value("solver_failed", optim::TuneStatus::kSolverFailed)
      .value("not_run", optim::TuneStatus::kNotRun);

  py::class_<optim::DeadZoneReport>(m, "DeadZoneReport", "A dead zone of one grid scenario.")
      .def_readonly("scenario", &optim::DeadZoneReport::scenario, "index in the grid")
      .def_readonly("phase", &optim::DeadZoneReport::phase, "force phase, 0-based")
      .def_readonly("switch_index", &optim::DeadZoneReport::switch_index,
                    "index of the switch back in SimulationResult.switches")
      .def_readonly("analytic_width", &optim::DeadZoneReport::analytic_width,
                    "the analytic width at the measured residual state [s]")
      .def_readonly("analytic_feasible", &optim::DeadZoneReport::analytic_feasible,
                    "the analytic width exists (else analytic_detail says why)")
      .def_readonly("analytic_detail", &optim::DeadZoneReport::analytic_detail,
                    "the analytic computation in words")
      .def_readonly("minimal_width", &optim::DeadZoneReport::minimal_width,
                    "the smallest width keeping the switch-back peak <= F_tol [s]")
      .def_readonly("minimal_found", &optim::DeadZoneReport::minimal_found,
                    "False: no width up to the search's maximum keeps the peak <= F_tol")
      .def_readonly("peak_at_minimal", &optim::DeadZoneReport::peak_at_minimal,
                    "switch-back peak at minimal_width [N]")
      .def_readonly("peak_below_minimal", &optim::DeadZoneReport::peak_below_minimal,
                    "switch-back peak one sample below minimal_width (> F_tol) [N]")
      .def_readonly("tuned_width", &optim::DeadZoneReport::tuned_width,
                    "width used at the result's point [s]")
      .def_readonly("peak", &optim::DeadZoneReport::peak,
                    "switch-back peak at the result's point [N]")
      .def_readonly("entry_peak", &optim::DeadZoneReport::entry_peak,
                    "S1 -> S2 (position-to-force) peak [N]")
      .def_readonly("entry_floor", &optim::DeadZoneReport::entry_floor,
                    (HoldRippleFloorDoc() + " of that switch [N]").c_str())
      .def_readonly("entry_within", &optim::DeadZoneReport::entry_within,
                    "entry_peak - entry_floor <= F_tol");

  py::class_<optim::DeadZoneSearchResult>(m, "DeadZoneSearchResult",
                                          "The minimal dead zones at fixed gains.")
      .def_readonly("status", &optim::DeadZoneSearchResult::status, "TuneStatus")
      .def_readonly("message", &optim::DeadZoneSearchResult::message, "the status in words")
      .def_readonly("dead_zones", &optim::DeadZoneSearchResult::dead_zones,
                    "list of DeadZoneReport, scenario-major, then phase")
      .def_readonly("simulations", &optim::DeadZoneSearchResult::simulations, "simulation runs")
      .def_readonly("wall_time", &optim::DeadZoneSearchResult::wall_time, "[s]");

  py::class_<optim::TuneResult>(m, "TuneResult",
                                "The outcome of tune: a status (never an exception), the best "
                                "point, the gains before and after, the dead zones.")
      .def_readonly("status", &optim::TuneResult::status, "TuneStatus")
      .def_readonly("message", &optim::TuneResult::message, "the status in words")
      .def_readonly("seed", &optim::TuneResult::seed, "the seed applied")
      .def_readonly("algorithm", &optim::TuneResult::algorithm, "NLopt's algorithm")
      .def_readonly("variable_names", &optim::TuneResult::variable_names, "e.g. c1, K_f")
      .def_readonly("variable_units", &optim::TuneResult::variable_units, "e.g. 1/s")
      .def_readonly("x_initial", &optim::TuneResult::x_initial, "start point [variable units]")
      .def_readonly("x_best", &optim::TuneResult::x_best, "best point [variable units]")
      .def_readonly("objective_initial", &optim::TuneResult::objective_initial, "[s]")
      .def_readonly("objective_best", &optim::TuneResult::objective_best, "[s]")
      .def_readonly("best_feasible", &optim::TuneResult::best_feasible,
                    "x_best satisfies every constraint")
      .def_readonly("gains_before", &optim::TuneResult::gains_before, "ControllerOptions")
      .def_readonly("gains_after", &optim::TuneResult::gains_after, "ControllerOptions")
      .def_readonly("dead_zones", &optim::TuneResult::dead_zones, "list of DeadZoneReport")
      .def_readonly("evaluations", &optim::TuneResult::evaluations, "distinct points evaluated")
      .def_readonly("simulations", &optim::TuneResult::simulations, "simulation runs")
      .def_readonly("wall_time", &optim::TuneResult::wall_time, "[s]")
      .def("brief_report", &optim::TuneResult::BriefReport, "a multi-line summary")
      .def("__repr__", &optim::TuneResult::BriefReport);

  m.def(
      "tune",
      [](const Scenario& scenario, std::optional<std::vector<double>> stiffness,
         int max_evaluations, std::uint64_t seed, int threads, bool search_widths,
         double max_time) {
        optim::TuneOptions options = optim::DefaultTuneOptions(scenario);
        if (stiffness) options.grid.stiffness = *stiffness;
        options.solver.max_evaluations = max_evaluations;
        options.solver.seed = seed;
        options.solver.max_time = max_time;
        options.threads = threads;
        options.search_widths = search_widths;
        bool interrupted = false;
        options.progress = [&interrupted](const optim::TuneProgress&) {
          py::gil_scoped_acquire acquire;
          if (PyErr_CheckSignals() != 0) interrupted = true;
          return !interrupted;
        };
        optim::TuneResult result;
        {
          py::gil_scoped_release release;
          result = optim::Tune(options);
        }
        if (interrupted) throw py::error_already_set();
        return result;
      },
      py::arg("scenario"), py::kw_only(), py::arg("stiffness") = py::none(),
      py::arg("max_evaluations") = 150, py::arg("seed") = 1, py::arg("threads") = 0,
      py::arg("search_widths") = true, py::arg("max_time") = 0.0,
      "tune(scenario, *, stiffness=None, max_evaluations=150, seed=1, threads=0, "
      "search_widths=True, max_time=0.0) -> TuneResult\n\n"
      "Tunes c1, c2, c3 [1/s] and K_f [1/s] (and the valve leads with spool dynamics in the "
      "model) for the least dead-zone time [s] plus tracking terms, every switch-back peak <= "
      "F_tol [N] on every stiffness of the grid (`stiffness` [N/m]; default: the scenario's), "
      "with the minimal dead zones searched at every candidate (search_widths). `seed` seeds "
      "NLopt and is echoed; `threads` simulation threads (0: all cores; the result is the same "
      "for any value); max_time [s] (0: none). Raises FieldError on invalid input; every outcome "
      "of the search is the result's status. Releases the GIL; Ctrl-C stops the search "
      "(KeyboardInterrupt).");

  py::class_<optim::GridPoint>(m, "GridPoint", "One scenario of a tuning grid.")
      .def_readonly("stiffness", &optim::GridPoint::stiffness, "load stiffness k [N/m]")
      .def_readonly("frequency_scale", &optim::GridPoint::frequency_scale,
                    "multiplies every force segment's frequency [1]")
      .def_readonly("amplitude_scale", &optim::GridPoint::amplitude_scale,
                    "multiplies every force segment's amplitude [1]");

  py::class_<optim::GridMarginCheck>(m, "GridMarginCheck",
                                     "The model's check against the force loop's margin on one "
                                     "grid scenario.")
      .def_readonly("index", &optim::GridMarginCheck::index, "in the grid's order (k-major)")
      .def_readonly("grid", &optim::GridMarginCheck::grid, "GridPoint")
      .def_readonly("name", &optim::GridMarginCheck::name,
                    "e.g. 'grid scenario 1 (k = 997.83 N/m, frequency x1, amplitude x1.3)'")
      .def_readonly("check", &optim::GridMarginCheck::check, "ModelMarginCheck")
      .def("__repr__", [](const optim::GridMarginCheck& c) { return c.name; });

  py::class_<optim::TunedMarginCheck>(m, "TunedMarginCheck",
                                      "Whether a tuning rests on predictions the model can "
                                      "vouch for: the tuned scenario and every grid scenario "
                                      "against their force-loop margins (what `bumpless tune` "
                                      "reports after its search).")
      .def_readonly("tuned", &optim::TunedMarginCheck::tuned,
                    "ModelMarginCheck of the tuned scenario itself")
      .def_readonly("grid", &optim::TunedMarginCheck::grid,
                    "list of GridMarginCheck, one per grid scenario, in the grid's order")
      .def_readonly("trustworthy", &optim::TunedMarginCheck::trustworthy,
                    "the tuned scenario and every grid scenario inside their margins")
      .def_readonly("first_outside", &optim::TunedMarginCheck::first_outside,
                    "None when trustworthy; -1 the tuned scenario; else the grid index")
      .def_readonly("outside", &optim::TunedMarginCheck::outside,
                    "the first scenario outside, named ('the tuned scenario' or a grid "
                    "check's name); '' when trustworthy")
      .def_readonly("message", &optim::TunedMarginCheck::message, "the verdict in words")
      .def("__repr__", [](const optim::TunedMarginCheck& c) { return c.message; });

  m.def(
      "check_tuned_model_margin",
      [](const Scenario& scenario, std::optional<std::vector<double>> stiffness,
         std::vector<double> frequency_scale, std::vector<double> amplitude_scale) {
        optim::ScenarioGrid grid;
        grid.stiffness = stiffness.value_or(std::vector<double>{scenario.plant.k});
        grid.frequency_scale = std::move(frequency_scale);
        grid.amplitude_scale = std::move(amplitude_scale);
        py::gil_scoped_release release;
        return optim::CheckTunedModelMargin(scenario, grid);
      },
      py::arg("scenario"), py::kw_only(), py::arg("stiffness") = py::none(),
      py::arg("frequency_scale") = std::vector<double>{1.0},
      py::arg("amplitude_scale") = std::vector<double>{1.0},
      "check_tuned_model_margin(scenario, *, stiffness=None, frequency_scale=[1.0], "
      "amplitude_scale=[1.0]) -> TunedMarginCheck\n\n"
      "The model's check against the force loop's margin (check_model_margin) on the scenario "
      "with the gains to judge (e.g. a scenario with tune's gains_after) and on every scenario "
      "of the grid: every combination of `stiffness` [N/m] (plant and model; default: the "
      "scenario's), `frequency_scale` and `amplitude_scale` [1] (multiplying every force "
      "segment's frequency and amplitude). The first scenario outside decides: not trustworthy, "
      "named in `outside` and `message`. What `bumpless tune` reports after its search. Raises "
      "FieldError on invalid input ('tune.grid.stiffness[0]: ...'). Releases the GIL.");

  m.def(
      "find_minimal_dead_zones",
      [](const Scenario& scenario, std::optional<std::vector<double>> stiffness, int threads) {
        optim::TuneOptions options = optim::DefaultTuneOptions(scenario);
        if (stiffness) options.grid.stiffness = *stiffness;
        options.threads = threads;
        py::gil_scoped_release release;
        return optim::FindMinimalDeadZones(options);
      },
      py::arg("scenario"), py::kw_only(), py::arg("stiffness") = py::none(), py::arg("threads") = 0,
      "find_minimal_dead_zones(scenario, *, stiffness=None, threads=0) -> DeadZoneSearchResult\n\n"
      "The minimal dead-zone width [s] of every switch at the scenario's gains, next to the "
      "analytic width (the CLI's `tune --dead-zone-only`), on every stiffness of the grid "
      "(`stiffness` [N/m]; default: the scenario's). `threads` simulation threads (0: all "
      "cores; the result is the same for any value). Raises FieldError on invalid input; every "
      "outcome is the result's status. Releases the GIL.");
}

}  // namespace bumpless::python
