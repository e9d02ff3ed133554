// Python bindings of the analyses on a scenario: compare (every switching policy on the same
// scenario, core's ComparePolicies), compute_dead_zone (the analytic dead zone the supervisor
// computes at t_ZM, dead_zone.h), and the residual analysis (the closed-form convergence time of
// the residual load, residual.h; the friction analysis of every force phase, friction.h), and
// check_model_margin (the model against the force loop's margin, model_margin.h). The calls
// that run simulations release the GIL.
#include <pybind11/pybind11.h>
#include <pybind11/stl.h>

#include <optional>
#include <string>
#include <vector>

#include "bindings.h"
#include "bumpless/core/dead_zone.h"
#include "bumpless/core/friction.h"
#include "bumpless/core/model_margin.h"
#include "bumpless/core/policy_comparison.h"
#include "bumpless/core/validation.h"
#include "bumpless/core/residual.h"
#include "bumpless/core/simulator.h"

namespace bumpless::python {
namespace {

void BindCompare(py::module_& m) {
  py::class_<SwitchPeaks>(m, "SwitchPeaks", "The worst of one direction's switches.")
      .def_readonly("count", &SwitchPeaks::count, "switches of this direction")
      .def_readonly("force_deviation", &SwitchPeaks::force_deviation, "max |F - F_expected| [N]")
      .def_readonly("velocity", &SwitchPeaks::velocity, "max |v| [m/s]")
      .def_readonly("acceleration_jump", &SwitchPeaks::acceleration_jump,
                    "max |a - a_expected| [m/s^2]")
      .def_readonly("acceleration", &SwitchPeaks::acceleration, "max |a| [m/s^2]")
      .def_readonly("jerk", &SwitchPeaks::jerk, "max |da/dt| [m/s^3]");

  py::class_<PolicyRun>(m, "PolicyRun",
                        "One policy's run of compare. A run that did not complete has no peaks "
                        "(None), never a number.")
      .def_readonly("name", &PolicyRun::name,
                    "'naive', 'hysteresis', 'fixed', 'analytic-paper', 'analytic', "
                    "'reinitialised' or 'tuned'")
      .def_readonly("switching", &PolicyRun::switching, "the switching options as run")
      .def_readonly("status", &PolicyRun::status, "how the run ended (SimulationStatus)")
      .def_readonly("message", &PolicyRun::message, "the status in words")
      .def_readonly("switch_back", &PolicyRun::switch_back, "S2 -> S1 peaks (SwitchPeaks) or None")
      .def_readonly("switch_to_force", &PolicyRun::switch_to_force,
                    "S1 -> S2 peaks (SwitchPeaks) or None")
      .def_readonly(
          "switch_to_force_floor", &PolicyRun::switch_to_force_floor,
          (HoldRippleFloorDoc() +
           " of the S1 -> S2 switch that rises most above it [N]; None when not completed")
              .c_str())
      .def_readonly("switch_to_force_excess", &PolicyRun::switch_to_force_excess,
                    "the largest S1 -> S2 peak - floor [N], judged against F_tol; None when not "
                    "completed")
      .def_readonly("switch_to_force_excess_index", &PolicyRun::switch_to_force_excess_index,
                    "SwitchEvent.index of that switch (the largest excess); None when not "
                    "completed or without a switch to force")
      .def_readonly("switch_to_force_excess_peak", &PolicyRun::switch_to_force_excess_peak,
                    "that switch's own peak [N] (peak - floor = excess); None as above")
      .def_readonly("dead_zone", &PolicyRun::dead_zone, "total dead-zone time decided [s]")
      .def_readonly("cycle_time", &PolicyRun::cycle_time, "duration of the program as run [s]")
      .def_readonly("all_feasible", &PolicyRun::all_feasible,
                    "every dead zone had a finite width (None: not completed)")
      .def_readonly("residual_rests", &PolicyRun::residual_rests,
                    "the residual motion of every force phase comes to rest")
      .def_readonly("model_within_margin", &PolicyRun::model_within_margin,
                    "the controllers' model lies inside the force loop's model-error margin "
                    "(check_model_margin)")
      .def_readonly("move_peak_jerk", &PolicyRun::move_peak_jerk,
                    "the load's largest |jerk| during the moves [m/s^3]")
      .def_readonly("switches", &PolicyRun::switches, "list of SwitchEvent")
      .def_property_readonly("peak_force_deviation", &PolicyRun::peak_force_deviation,
                             "the worst force peak over both directions [N]; None when not "
                             "completed")
      .def("within_tolerance", &PolicyRun::WithinTolerance, py::arg("F_tol"),
           "Both directions measured and judged against F_tol [N] (every switch back's peak, "
           "every switch to force's excess over its floor), the residual motion rests, and the "
           "model lies inside the force loop's margin.")
      .def("__repr__", [](const PolicyRun& r) {
        std::string peak = "n/a";
        if (const auto p = r.peak_force_deviation()) peak = py::repr(py::float_(*p));
        return "PolicyRun(" + r.name + ": " + std::string(ToString(r.status)) +
               ", peak_force_deviation=" + peak +
               " N, dead_zone=" + py::repr(py::float_(r.dead_zone)).cast<std::string>() +
               " s, cycle_time=" + py::repr(py::float_(r.cycle_time)).cast<std::string>() + " s)";
      });

  m.def(
      "compare",
      [](const Scenario& scenario, std::optional<std::vector<double>> tuned_widths, int threads) {
        PolicyComparisonOptions options;
        options.tuned_widths = std::move(tuned_widths);
        options.threads = threads;
        return RunInterruptibly([&](std::stop_token stop) {
          options.stop = std::move(stop);
          return ComparePolicies(scenario, options);
        });
      },
      py::arg("scenario"), py::kw_only(), py::arg("tuned_widths") = py::none(),
      py::arg("threads") = 1,
      "compare(scenario, *, tuned_widths=None, threads=1) -> list[PolicyRun]\n\n"
      "The scenario under every switching policy (naive, hysteresis, fixed, analytic-paper, "
      "analytic, reinitialised; 'tuned' with tuned_widths, one width per force phase [s]), in "
      "that order, with the same metrics: switch-back and switch-to-force peaks |F - F_expected| "
      "[N], |v| [m/s], |a| [m/s^2], jerk [m/s^3], dead-zone total and cycle time [s]. `threads` "
      "policies run at once (0: all cores); the runs are the same for any value. Releases the "
      "GIL; Ctrl-C stops the runs (KeyboardInterrupt). Raises FieldError on invalid input.");
}

void BindModelMargin(py::module_& m) {
  py::enum_<CycleLimit>(m, "CycleLimit", "Why a predicted force cycle fails.")
      .value("none", CycleLimit::kNone)
      .value("unstable_at_rest", CycleLimit::kUnstableAtRest)
      .value("leaves_stroke", CycleLimit::kLeavesStroke)
      .value("unstable_in_band", CycleLimit::kUnstableInBand)
      .value("valve_saturates", CycleLimit::kValveSaturates);
  py::class_<CyclePrediction>(m, "CyclePrediction",
                              "The linear sampled prediction of one force cycle.")
      .def_readonly("limit", &CyclePrediction::limit, "CycleLimit (none: it passes)")
      .def_readonly("rest_radius", &CyclePrediction::rest_radius,
                    "spectral radius of the loop at rest at y_sp [1]")
      .def_readonly("excursion", &CyclePrediction::excursion, "|y - y_sp| amplitude [m]")
      .def_readonly("band_radius", &CyclePrediction::band_radius,
                    "max spectral radius at rest over the band [1]")
      .def_readonly("worst_position", &CyclePrediction::worst_position,
                    "where band_radius is reached [m]")
      .def_readonly("peak_command", &CyclePrediction::peak_command, "peak |u| [V]")
      .def_readonly("force_error", &CyclePrediction::force_error, "force-error amplitude [N]")
      .def_property_readonly("passes", &CyclePrediction::passes, "limit is none");
  py::class_<ModelMargin>(m, "ModelMargin",
                          "The range of plant/model ratios of one parameter over which every "
                          "force cycle passes.")
      .def_readonly("parameter", &ModelMargin::parameter, "'b', 'k' or 'M'")
      .def_readonly("nominal_passes", &ModelMargin::nominal_passes, "the model itself passes")
      .def_readonly("lower", &ModelMargin::lower, "smallest ratio that passes [1]")
      .def_readonly("upper", &ModelMargin::upper, "largest ratio that passes [1]")
      .def_readonly("lower_open", &ModelMargin::lower_open, "the scan's end passes below")
      .def_readonly("upper_open", &ModelMargin::upper_open, "the scan's end passes above")
      .def_readonly("lower_limit", &ModelMargin::lower_limit, "what ends it below (CycleLimit)")
      .def_readonly("upper_limit", &ModelMargin::upper_limit, "what ends it above (CycleLimit)")
      .def_readonly("evaluations", &ModelMargin::evaluations, "predictions made [1]")
      .def_readonly("message", &ModelMargin::message, "the interval in words");
  py::class_<ParameterMarginCheck>(m, "ParameterMarginCheck",
                                   "One load parameter's plant/model ratio against its margin.")
      .def_readonly("parameter", &ParameterMarginCheck::parameter, "'b', 'k' or 'M'")
      .def_readonly("plant", &ParameterMarginCheck::plant, "the plant's value [SI]")
      .def_readonly("model", &ParameterMarginCheck::model, "the model's value [SI]")
      .def_readonly("ratio", &ParameterMarginCheck::ratio, "plant / model [1]")
      .def_readonly("exact", &ParameterMarginCheck::exact, "plant == model (no margin computed)")
      .def_readonly("margin", &ParameterMarginCheck::margin, "ModelMargin, or None when exact")
      .def_readonly("inside", &ParameterMarginCheck::inside, "the ratio lies inside the margin")
      .def_readonly("message", &ParameterMarginCheck::message, "the verdict in words");
  py::class_<ModelMarginCheck>(m, "ModelMarginCheck",
                               "A scenario's model against the force loop's margin.")
      .def_readonly("force_cycles", &ModelMarginCheck::force_cycles,
                    "the program has a force phase")
      .def_readonly("exact", &ModelMarginCheck::exact, "plant == model in b, k and M")
      .def_readonly("parameters", &ModelMarginCheck::parameters,
                    "list of ParameterMarginCheck (b, k, M)")
      .def_readonly("actual", &ModelMarginCheck::actual,
                    "list of CyclePrediction with the actual plant against the model")
      .def_readonly("actual_passes", &ModelMarginCheck::actual_passes,
                    "every cycle of `actual` passes")
      .def_readonly("other_differences", &ModelMarginCheck::other_differences,
                    "other plant fields that differ from the model's (not scanned)")
      .def_readonly("inside", &ModelMarginCheck::inside,
                    "every ratio inside its margin and the actual cycles pass")
      .def_readonly("message", &ModelMarginCheck::message, "the verdict in words")
      .def("__repr__", [](const ModelMarginCheck& c) { return c.message; });
  m.def("check_model_margin", &CheckModelMargin, py::arg("scenario"),
        "check_model_margin(scenario) -> ModelMarginCheck\n\n"
        "The plant/model ratios of b, k and M against the force loop's model-error margin "
        "along the program's force cycles (what compare, simulate and tune check before their "
        "runs). Raises FieldError on invalid input.");
}

void BindDeadZone(py::module_& m) {
  py::enum_<RootCase>(m, "RootCase", "Roots of M s^2 + b s + k.")
      .value("complex", RootCase::kComplex)
      .value("double", RootCase::kDouble)
      .value("real", RootCase::kReal);
  py::class_<ConvergenceTime>(m, "ConvergenceTime",
                              "When the residual motion stays within (eps_y, eps_v) for good, "
                              "relative to t_ZM; +inf when infeasible.")
      .def_property_readonly("ok", &ConvergenceTime::ok, "the times are finite")
      .def_readonly("T", &ConvergenceTime::T, "max(T_y, T_v) [s]")
      .def_readonly("T_y", &ConvergenceTime::T_y, "position component [s]")
      .def_readonly("T_v", &ConvergenceTime::T_v, "velocity component [s]")
      .def_readonly("root_case", &ConvergenceTime::root_case, "RootCase")
      .def_readonly("delta_y", &ConvergenceTime::delta_y, "eps_y - eps_F G_y(inf) [m]")
      .def_readonly("delta_v", &ConvergenceTime::delta_v, "eps_v - eps_F G_v(inf) [m/s]")
      .def_readonly("message", &ConvergenceTime::message, "empty when feasible; why otherwise");
  py::class_<AnalyticDeadZone>(m, "AnalyticDeadZone", "The analytic dead-zone width.")
      .def_readonly("width", &AnalyticDeadZone::width,
                    "max(T_res, T_f) after t_ZM; +inf when infeasible [s]")
      .def_readonly("feasible", &AnalyticDeadZone::feasible, "a finite width exists")
      .def_property_readonly(
          "y0_eff", [](const AnalyticDeadZone& d) { return d.x_eff.y0; },
          "the residual state's position the bound was computed from [m]")
      .def_property_readonly(
          "v0_eff", [](const AnalyticDeadZone& d) { return d.x_eff.v0; },
          "the residual state's velocity the bound was computed from [m/s]")
      .def_readonly("fast_time", &AnalyticDeadZone::fast_time,
                    "T_f: when the other poles' part of the transient is small [s]")
      .def_readonly("convergence", &AnalyticDeadZone::convergence,
                    "the closed form's details (ConvergenceTime)")
      .def("__repr__", [](const AnalyticDeadZone& d) {
        return "AnalyticDeadZone(width=" + py::repr(py::float_(d.width)).cast<std::string>() +
               " s, feasible=" + (d.feasible ? std::string("True") : std::string("False")) + ")";
      });

  m.def(
      "compute_dead_zone",
      [](const Scenario& s, double y_sp, double y0, double v0, double e_F0) {
        const PlantParams model = s.model.value_or(s.plant);
        const AnalyticDeadZoneModel prepared =
            PrepareAnalyticDeadZone(model, s.controller, s.switching, y_sp);
        AnalyticDeadZone out = ComputeAnalyticDeadZone(prepared, y0, v0, e_F0);
        return py::make_tuple(out, Describe(prepared));
      },
      py::arg("scenario"), py::arg("y_sp"), py::arg("y0"), py::arg("v0"), py::arg("e_F0") = 0.0,
      "compute_dead_zone(scenario, y_sp, y0, v0, e_F0=0.0) -> (AnalyticDeadZone, str)\n\n"
      "The analytic dead zone the supervisor computes at the end t_ZM of a force phase held at "
      "y_sp [m], from the residual state y0 = y(t_ZM) - y_sp [m], v0 = v(t_ZM) [m/s] and "
      "e_F0 = F(t_ZM) - F0 [N], with the scenario's model (or plant), controllers and switching "
      "(residual model, F_tol [N], eps_F [N]); the string describes the residual model used. "
      "Raises FieldError on invalid input.");

  py::class_<ResidualLoad>(m, "ResidualLoad", "The second-order residual load.")
      .def(py::init<>())
      .def(py::init([](double M, double b, double k) {
             return ResidualLoad{M, b, k};
           }),
           py::arg("M"), py::arg("b"), py::arg("k"))
      .def_readwrite("M", &ResidualLoad::M, "(effective) mass [kg]")
      .def_readwrite("b", &ResidualLoad::b, "(effective) viscous coefficient [N s/m]")
      .def_readwrite("k", &ResidualLoad::k, "stiffness [N/m]")
      .def("__repr__", [](const ResidualLoad& l) {
        return "ResidualLoad(M=" + py::repr(py::float_(l.M)).cast<std::string>() +
               ", b=" + py::repr(py::float_(l.b)).cast<std::string>() +
               ", k=" + py::repr(py::float_(l.k)).cast<std::string>() + ")";
      });
  m.def(
      "convergence_time",
      [](const ResidualLoad& load, double eps_y, double eps_v, double eps_F, double y0, double v0) {
        return ClosedFormConvergenceTime(load, ResidualTolerances{eps_y, eps_v, eps_F},
                                         ResidualState{y0, v0});
      },
      py::arg("load"), py::arg("eps_y"), py::arg("eps_v"), py::arg("eps_F"), py::arg("y0"),
      py::arg("v0"),
      "convergence_time(load, eps_y, eps_v, eps_F, y0, v0) -> ConvergenceTime\n\n"
      "The closed-form bound on when the residual motion of `load` (ResidualLoad: M [kg], "
      "b [N s/m], k [N/m]) from y0 [m], v0 [m/s] stays within |y| <= eps_y [m], |v| <= eps_v "
      "[m/s] under a force error |e_F| <= eps_F [N]. Raises FieldError on invalid input.");

  py::enum_<ResidualRest>(m, "ResidualRest", "How the residual motion ends.")
      .value("no_friction", ResidualRest::kNoFriction)
      .value("stops", ResidualRest::kStops)
      .value("creeps", ResidualRest::kCreeps)
      .value("limit_cycle", ResidualRest::kLimitCycle)
      .value("relaxation", ResidualRest::kRelaxation);
  py::class_<FrictionAnalysis>(m, "FrictionAnalysis",
                               "How dry friction ends the residual motion of a force phase.")
      .def_readonly("c", &FrictionAnalysis::c, "the loop's friction reaction [1]")
      .def_readonly("horizon", &FrictionAnalysis::horizon, "the force law's horizon [s]")
      .def_readonly("felt_coulomb", &FrictionAnalysis::felt_coulomb, "phi_C [N]")
      .def_readonly("felt_static", &FrictionAnalysis::felt_static, "phi_S [N]")
      .def_readonly("load", &FrictionAnalysis::load, "sampled residual load (ResidualLoad)")
      .def_readonly("band", &FrictionAnalysis::band, "X_b = (phi_S + eps_F) / k [m]")
      .def_readonly("damping_margin", &FrictionAnalysis::damping_margin, "[N s/m]")
      .def_readonly("rest", &FrictionAnalysis::rest, "ResidualRest")
      .def_readonly("cycle_velocity", &FrictionAnalysis::cycle_velocity, "V* [m/s]")
      .def_readonly("cycle_position", &FrictionAnalysis::cycle_position, "X* [m]")
      .def_readonly("cycle_force", &FrictionAnalysis::cycle_force, "swing of e_F [N]")
      .def_readonly("message", &FrictionAnalysis::message, "the verdict in words");
  m.def(
      "analyse_phase_friction",
      [](const Scenario& s) {
        py::list out;
        for (const PhaseFriction& p : AnalysePhaseFriction(s)) {
          out.append(py::make_tuple(p.phase, p.y_sp, p.analysis));
        }
        return out;
      },
      py::arg("scenario"),
      "analyse_phase_friction(scenario) -> list[(phase, y_sp [m], FrictionAnalysis)]\n\n"
      "The friction analysis of the residual motion at every force phase (the plant against the "
      "controllers' model, eps_F of the switching). Raises FieldError on invalid input.");
}

}  // namespace

void BindAnalysis(py::module_& m) {
  BindCompare(m);
  BindModelMargin(m);
  BindDeadZone(m);
}

}  // namespace bumpless::python
