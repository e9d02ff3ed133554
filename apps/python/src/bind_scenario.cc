// Python bindings of the run description: PlantParams, ControllerOptions (PositionGains,
// ForceGains), Program (HoldSegment, MoveSegment, ForceSineSegment), SwitchingOptions
// (HysteresisOptions), SimulationOptions (SensorNoise), Scenario; default_scenario,
// load_scenario, scenario_from_toml and Scenario.to_toml (bumpless_io's reader and writer).
//
// Every structure is built with keyword arguments (Scenario(plant=PlantParams(M=7.0))) and its
// fields are attributes whose docstrings give their units. Nested structures are returned by
// reference (scenario.plant.M = 7.0 changes the scenario); lists (program.segments,
// switching.supplied_widths) and the optional model are returned as copies: assign a new value.
#include <pybind11/eigen.h>
#include <pybind11/pybind11.h>
#include <pybind11/stl.h>
#include <pybind11/stl/filesystem.h>

#include <filesystem>
#include <string>
#include <string_view>

#include "bindings.h"
#include "bumpless/core/controllers.h"
#include "bumpless/core/params.h"
#include "bumpless/core/program.h"
#include "bumpless/core/simulator.h"
#include "bumpless/core/supervisor.h"
#include "bumpless/io/config.h"

namespace bumpless::python {
namespace {

// Adds __init__(**kwargs) (fields not given keep the C++ defaults) and __repr__ listing `names`.
template <typename T, typename... Extra>
void AddKeywordInit(py::class_<T, Extra...>& cls, const char* type_name,
                    std::initializer_list<const char*> names) {
  cls.def(py::init([type_name](const py::kwargs& kwargs) {
            T value{};
            {
              py::object self = py::cast(&value, py::return_value_policy::reference);
              SetKeywords(self, kwargs, type_name);
            }
            return value;
          }),
          "Built with keyword arguments, one per field; fields not given keep their defaults.");
  std::vector<const char*> kept(names);
  cls.def("__repr__", [type_name, kept](py::handle self) {
    std::string out = std::string(type_name) + "(";
    for (std::size_t i = 0; i < kept.size(); ++i) {
      if (i) out += ", ";
      out += kept[i];
      out += "=";
      out += py::repr(self.attr(kept[i])).cast<std::string>();
    }
    return out + ")";
  });
}

// What each plant field means (its unit comes from ForEachField, params.h).
std::string_view PlantFieldMeaning(std::string_view name) {
  if (name == "M") return "moving mass (piston, rod, load interface)";
  if (name == "b") return "viscous friction coefficient";
  if (name == "k") return "load stiffness (y measured from mid-stroke)";
  if (name == "g") return "gravity component along the rod axis, extension upwards";
  if (name == "F_offset") return "constant load force opposing extension (preload)";
  if (name == "F_C") return "Coulomb friction level";
  if (name == "F_S") return "static (breakaway) friction level";
  if (name == "v_s") return "Stribeck velocity";
  if (name == "v_t") return "tanh smoothing velocity";
  if (name == "S") return "piston annulus area (same on both sides)";
  if (name == "stroke") return "total stroke l, |y| <= l/2";
  if (name == "V0") return "chamber + line volume at mid-stroke";
  if (name == "beta") return "effective bulk modulus";
  if (name == "pP") return "supply pressure";
  if (name == "pT") return "tank pressure";
  if (name == "ra") return "lumped valve flow gain r * alpha";
  if (name == "u_max") return "valve input limit, u in [-u_max, u_max]";
  if (name == "p_reg") return "signed-square-root regularisation half-width";
  if (name == "valve_bandwidth")
    return "spool corner (first order) or natural (second order) frequency";
  if (name == "valve_damping") return "second-order spool damping ratio";
  return "";
}

void BindPlant(py::module_& m) {
  py::enum_<ValveModel>(m, "ValveModel", "Servo-valve spool dynamics (DESIGN.md section 11).")
      .value("static", ValveModel::kStatic, "x_v = u / u_max (the default)")
      .value("first_order", ValveModel::kFirstOrder, "dx_v/dt = w_v (u / u_max - x_v)")
      .value("second_order", ValveModel::kSecondOrder,
             "d2x_v/dt2 = w_v^2 (u / u_max - x_v) - 2 zeta_v w_v dx_v/dt");

  py::class_<PlantParams> plant(m, "PlantParams",
                                "Plant parameters of a double-rod cylinder driven by a servo-valve "
                                "against a flexible load (SI; defaults: the paper's bench).");
  std::vector<const char*> names;
  PlantParams probe;
  ForEachField(probe, [&](const char* name, double&, const char* unit) {
    names.push_back(name);
    const std::string doc = std::string(PlantFieldMeaning(name)) + " [" + unit + "]";
    plant.def_property(
        name,
        [name](const PlantParams& p) {
          double out = 0.0;
          ForEachField(p, [&](const char* n, const double& f, const char*) {
            if (std::string_view(n) == name) out = f;
          });
          return out;
        },
        [name](PlantParams& p, double value) {
          ForEachField(p, [&](const char* n, double& f, const char*) {
            if (std::string_view(n) == name) f = value;
          });
        },
        doc.c_str());
  });
  plant.def_readwrite("valve", &PlantParams::valve, "spool dynamics (ValveModel)");
  plant.def(py::init([names](const py::kwargs& kwargs) {
              PlantParams value;
              {
                py::object self = py::cast(&value, py::return_value_policy::reference);
                SetKeywords(self, kwargs, "PlantParams");
              }
              return value;
            }),
            "Built with keyword arguments, one per field (SI); fields not given keep the default "
            "bench's values.");
  plant.def("__repr__", [names](py::handle self) {
    std::string out = "PlantParams(";
    for (std::size_t i = 0; i < names.size(); ++i) {
      out += names[i];
      out += "=";
      out += py::repr(self.attr(names[i])).cast<std::string>();
      out += ", ";
    }
    return out + "valve=" + std::string(ToString(self.cast<const PlantParams&>().valve)) + ")";
  });
  plant.def(
      "validate", [](const PlantParams& p) { Validate(p); },
      "Raises FieldError naming the first invalid field ('plant.M: ...').");
  plant.def("__copy__", [](const PlantParams& p) { return p; });
  plant.def("__deepcopy__", [](const PlantParams& p, py::dict) { return p; });
  m.def("default_plant", &DefaultPlant, "The default bench (DESIGN.md section 1).");
}

void BindController(py::module_& m) {
  py::class_<PositionGains> position(
      m, "PositionGains", "Backstepping gains, poles -c1, -c2, -c3 of the error system.");
  position.def_readwrite("c1", &PositionGains::c1, "first pole [1/s]")
      .def_readwrite("c2", &PositionGains::c2, "second pole [1/s]")
      .def_readwrite("c3", &PositionGains::c3, "third pole [1/s]")
      .def_readwrite("valve_lead", &PositionGains::valve_lead,
                     "fraction of the model's spool lag added to the prediction horizon; 0: "
                     "static-valve law [1]");
  AddKeywordInit(position, "PositionGains", {"c1", "c2", "c3", "valve_lead"});

  py::class_<ForceGains> force(m, "ForceGains", "Force-loop gain: e_F decays as exp(-K_f t).");
  force.def_readwrite("K_f", &ForceGains::K_f, "force-loop gain [1/s]")
      .def_readwrite("valve_lead", &ForceGains::valve_lead,
                     "fraction of the model's spool lag added to the force law's horizon [1]")
      .def_readwrite("sampled_force_law", &ForceGains::sampled_force_law,
                     "the exact-ZOH force law (controllers.h, static valve)");
  AddKeywordInit(force, "ForceGains", {"K_f", "valve_lead", "sampled_force_law"});

  py::class_<ControllerOptions> controller(m, "ControllerOptions",
                                           "Both laws and how they are sampled.");
  controller.def_readwrite("Ts", &ControllerOptions::Ts, "control period, zero-order hold [s]")
      .def_readwrite("velocity_prediction", &ControllerOptions::velocity_prediction,
                     "v_ff = v + a Ts/2 (True) or v (False)")
      .def_readwrite("position", &ControllerOptions::position, "position law gains (PositionGains)")
      .def_readwrite("force", &ControllerOptions::force, "force law gain (ForceGains)");
  AddKeywordInit(controller, "ControllerOptions",
                 {"Ts", "velocity_prediction", "position", "force"});
  m.def("paper_controller_options", &PaperControllerOptions,
        "The paper's configuration: 1 kHz, no velocity prediction, K_f = 300 1/s.");
}

void BindProgram(py::module_& m) {
  py::class_<HoldSegment> hold(m, "HoldSegment", "Hold the current position target.");
  hold.def_readwrite("duration", &HoldSegment::duration, "duration, > 0 [s]");
  AddKeywordInit(hold, "HoldSegment", {"duration"});

  py::class_<MoveSegment> move(m, "MoveSegment", "7th-order rest-to-rest move to a target.");
  move.def_readwrite("target", &MoveSegment::target, "target position, inside the stroke [m]")
      .def_readwrite("duration", &MoveSegment::duration, "duration, > 0 [s]");
  AddKeywordInit(move, "MoveSegment", {"target", "duration"});

  py::class_<ForceSineSegment> sine(
      m, "ForceSineSegment",
      "F0 + amplitude * envelope * sin(2 pi frequency (t - t_start)) for `periods` periods.");
  sine.def_readwrite("amplitude", &ForceSineSegment::amplitude, "amplitude [N]")
      .def_readwrite("frequency", &ForceSineSegment::frequency, "frequency, > 0 [Hz]")
      .def_readwrite("periods", &ForceSineSegment::periods, "number of periods, > 0 [1]")
      .def_readwrite("ramp_periods", &ForceSineSegment::ramp_periods,
                     "smooth envelope length at each end, 0 <= r <= periods/2 [1]");
  AddKeywordInit(sine, "ForceSineSegment", {"amplitude", "frequency", "periods", "ramp_periods"});

  py::class_<Program> program(m, "Program",
                              "A fatigue-test program: segments executed in order (position "
                              "segments under the position law, force segments under the force "
                              "law, a dead zone after each force segment).");
  program.def_readwrite("y_start", &Program::y_start, "initial position, at rest [m]")
      .def_readwrite("segments", &Program::segments,
                     "list of HoldSegment, MoveSegment, ForceSineSegment (a copy: assign a new "
                     "list to change it)")
      .def_property_readonly("duration", &ProgramDuration,
                             "nominal duration: the sum of the segments' durations [s]");
  AddKeywordInit(program, "Program", {"y_start", "segments"});
  m.def("default_program", &DefaultProgram,
        "DESIGN.md section 6 with a second force phase of another amplitude and frequency.");
}

void BindSwitching(py::module_& m) {
  py::enum_<SwitchPolicy>(m, "SwitchPolicy", "How the dead zone before a switch back is chosen.")
      .value("naive", SwitchPolicy::kNaive)
      .value("hysteresis", SwitchPolicy::kHysteresis)
      .value("fixed", SwitchPolicy::kFixed)
      .value("analytic", SwitchPolicy::kAnalytic)
      .value("supplied", SwitchPolicy::kSupplied)
      .value("reinitialised", SwitchPolicy::kReinitialised);
  py::enum_<ResidualModelKind>(m, "ResidualModel", "The residual model of the analytic policy.")
      .value("sampled", ResidualModelKind::kSampled, "M_eff, b_eff of the loop as sampled")
      .value("paper", ResidualModelKind::kPaper, "the paper's continuous model (M, b)");
  py::enum_<HysteresisSignal>(m, "HysteresisSignal", "The signal the hysteresis relay watches.")
      .value("position", HysteresisSignal::kPosition)
      .value("force", HysteresisSignal::kForce);
  py::enum_<ForceEntry>(m, "ForceEntry", "How S1 -> S2 is triggered.")
      .value("scheduled", ForceEntry::kScheduled, "at the start of the force segment")
      .value("force_threshold", ForceEntry::kForceThreshold,
             "contact detection: |F - F_start| > entry_threshold ends the approach");

  py::class_<HysteresisOptions> hysteresis(m, "HysteresisOptions",
                                           "The relay of the hysteresis policy.");
  hysteresis
      .def_readwrite("signal", &HysteresisOptions::signal, "watched signal (HysteresisSignal)")
      .def_readwrite("release", &HysteresisOptions::release,
                     "switch back below this |y - y_sp| [m] or |F - F0| [N]")
      .def_readwrite("arm", &HysteresisOptions::arm,
                     "the relay arms once the signal exceeded this [m] or [N]");
  AddKeywordInit(hysteresis, "HysteresisOptions", {"signal", "release", "arm"});

  py::class_<SwitchingOptions> sw(m, "SwitchingOptions", "The switching supervisor's policy.");
  sw.def_readwrite("policy", &SwitchingOptions::policy, "dead-zone policy (SwitchPolicy)")
      .def_readwrite("residual_model", &SwitchingOptions::residual_model,
                     "residual model of the analytic policy (ResidualModel)")
      .def_readwrite("F_tol", &SwitchingOptions::F_tol, "admissible switch-back force peak [N]")
      .def_readwrite("eps_F", &SwitchingOptions::eps_F,
                     "bound on |F - F0| during the dead zone [N]")
      .def_readwrite("fixed_width", &SwitchingOptions::fixed_width,
                     "dead-zone width of 'fixed' [s]")
      .def_readwrite("supplied_widths", &SwitchingOptions::supplied_widths,
                     "'supplied': one width per force phase [s] (a copy: assign a new list)")
      .def_readwrite("max_dead_zone", &SwitchingOptions::max_dead_zone, "cap on any dead zone [s]")
      .def_readwrite("hysteresis", &SwitchingOptions::hysteresis, "relay (HysteresisOptions)")
      .def_readwrite("entry", &SwitchingOptions::entry, "force entry (ForceEntry)")
      .def_readwrite("entry_threshold", &SwitchingOptions::entry_threshold,
                     "'force_threshold' entry level [N]")
      .def_readwrite("metrics_window", &SwitchingOptions::metrics_window,
                     "window after each switch for the peak metrics [s]")
      .def_readwrite("reinitialise", &SwitchingOptions::reinitialise,
                     "re-initialise the position loop at every switch back")
      .def_readwrite("path_time_factor", &SwitchingOptions::path_time_factor,
                     "the path's duration over the shortest within the jerk limit [1]")
      .def_readwrite("max_path_jerk", &SwitchingOptions::max_path_jerk,
                     "jerk limit of the path; 0: the program's moves' [m/s^3]")
      .def_readwrite("rest_velocity", &SwitchingOptions::rest_velocity,
                     "'reinitialised': the dead zone ends once |v| <= this [m/s]")
      .def_readwrite("force_start_periods", &SwitchingOptions::force_start_periods,
                     "bumpless start of a force phase: the program's sine faded in over this "
                     "many of its periods; 0: off [1]");
  AddKeywordInit(sw, "SwitchingOptions",
                 {"policy", "residual_model", "F_tol", "eps_F", "fixed_width", "supplied_widths",
                  "max_dead_zone", "entry", "metrics_window", "reinitialise"});
}

void BindSimulationOptions(py::module_& m) {
  py::class_<SensorNoise> noise(m, "SensorNoise",
                                "Seeded Gaussian sensor noise added to the logged (and, "
                                "optionally, fed-back) measurements.");
  noise.def_readwrite("sigma_y", &SensorNoise::sigma_y, "position noise standard deviation [m]")
      .def_readwrite("sigma_p", &SensorNoise::sigma_p, "pressure noise standard deviation [Pa]")
      .def_readwrite("sigma_v", &SensorNoise::sigma_v, "velocity noise standard deviation [m/s]")
      .def_readwrite("feed_back", &SensorNoise::feed_back,
                     "the controllers see the noisy measurement too")
      .def_readwrite("seed", &SensorNoise::seed, "noise seed, echoed in the result");
  AddKeywordInit(noise, "SensorNoise", {"sigma_y", "sigma_p", "sigma_v", "feed_back", "seed"});

  py::class_<SimulationOptions> sim(m, "SimulationOptions", "How the closed loop is integrated.");
  sim.def_readwrite("plant_step", &SimulationOptions::plant_step,
                    "RK4 step h; Ts / h must be an integer [s]")
      .def_readwrite("decimation", &SimulationOptions::decimation,
                     "log every n-th control sample [1]")
      .def_readwrite("t_end", &SimulationOptions::t_end,
                     "stop time; 0 runs the program to its end [s]")
      .def_readwrite("x0", &SimulationOptions::x0,
                     "initial state (y [m], v [m/s], p1 [Pa], p2 [Pa]) or None: at rest at "
                     "program.y_start")
      .def_readwrite("noise", &SimulationOptions::noise, "sensor noise (SensorNoise)")
      .def_readwrite("control_delay", &SimulationOptions::control_delay,
                     "control periods between computing a command and applying it: 0 (over "
                     "its own period) or 1 (over the next; u = 0 V over the first) [1]");
  AddKeywordInit(sim, "SimulationOptions",
                 {"plant_step", "decimation", "t_end", "x0", "noise", "control_delay"});
}

void BindScenarioClass(py::module_& m) {
  py::class_<Scenario> scenario(
      m, "Scenario",
      "A complete run description: the plant simulated, the controllers' model of it (None: the "
      "plant itself), the laws, the program, the switching and the simulation options.\n\n"
      "Two scenarios are equal when their TOML texts (to_toml) are: every value bit for bit.");
  scenario.def_readwrite("plant", &Scenario::plant, "the plant simulated (PlantParams)")
      .def_readwrite("model", &Scenario::model,
                     "the controllers' model (PlantParams) or None: the plant (a copy: assign a "
                     "new value)")
      .def_readwrite("controller", &Scenario::controller, "the laws (ControllerOptions)")
      .def_readwrite("program", &Scenario::program, "the test program (Program)")
      .def_readwrite("switching", &Scenario::switching, "the switching (SwitchingOptions)")
      .def_readwrite("simulation", &Scenario::simulation, "integration (SimulationOptions)");
  scenario.def(py::init([](const py::kwargs& kwargs) {
                 Scenario value = DefaultScenario();
                 {
                   py::object self = py::cast(&value, py::return_value_policy::reference);
                   SetKeywords(self, kwargs, "Scenario");
                 }
                 return value;
               }),
               "Built with keyword arguments (plant=, model=, controller=, program=, switching=, "
               "simulation=); parts not given are the default scenario's.");
  scenario.def(
      "to_toml",
      [](const Scenario& s, const std::string& comment) {
        return io::FormatScenarioToml(s, comment);
      },
      py::arg("comment") = "",
      "The scenario as a TOML file that load_scenario reads back to the same values, bit for "
      "bit (SI numbers, the unit in a comment).");
  scenario.def(
      "save",
      [](const Scenario& s, const std::filesystem::path& path, const std::string& comment) {
        const std::string text = io::FormatScenarioToml(s, comment);
        py::module_::import("pathlib").attr("Path")(path).attr("write_text")(text);
      },
      py::arg("path"), py::arg("comment") = "", "Writes to_toml(comment) to `path`.");
  scenario.def(
      "validate", [](const Scenario& s) { Validate(s); },
      "Raises FieldError naming the first invalid field, as simulate would.");
  scenario.def("__eq__", [](const Scenario& a, const Scenario& b) {
    return io::FormatScenarioToml(a) == io::FormatScenarioToml(b);
  });
  scenario.def("__copy__", [](const Scenario& s) { return s; });
  scenario.def("__deepcopy__", [](const Scenario& s, py::dict) { return s; });
  scenario.def("__repr__", [](const Scenario& s) {
    return "Scenario(" + std::to_string(s.program.segments.size()) + " segments, " +
           std::to_string(CountForcePhases(s.program)) + " force phases, " +
           std::string(ToString(s.switching.policy)) +
           " switching, plant M = " + std::to_string(s.plant.M) +
           " kg, k = " + std::to_string(s.plant.k) + " N/m)";
  });

  m.def("default_scenario", &DefaultScenario,
        "The default bench and program (DESIGN.md sections 1 and 6), analytic switching.");
  m.def(
      "load_scenario",
      [](const std::filesystem::path& path) {
        py::gil_scoped_release release;
        return io::LoadScenario(path);
      },
      py::arg("path"),
      "Reads a scenario file (TOML, includes resolved against its directory; quantities as SI "
      "numbers or '<number> <unit>' strings) and checks its ranges. Raises FieldError at the file, "
      "line and key that set an invalid field, with the CLI's text.");
  m.def(
      "scenario_from_toml",
      [](const std::string& text, const std::string& file_name) {
        return io::LoadScenarioFromString(text, file_name);
      },
      py::arg("text"), py::arg("file_name") = "<string>",
      "load_scenario from TOML text; `file_name` names it in messages and resolves includes.");
}

}  // namespace

void BindScenario(py::module_& m) {
  BindPlant(m);
  BindController(m);
  BindProgram(m);
  BindSwitching(m);
  BindSimulationOptions(m);
  BindScenarioClass(m);
}

}  // namespace bumpless::python
