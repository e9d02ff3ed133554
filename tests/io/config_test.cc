#include "bumpless/io/config.h"

#include <chrono>
#include <cmath>
#include <stdexcept>
#include <string>
#include <utility>
#include <variant>
#include <vector>

#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include "bumpless/core/controllers.h"
#include "bumpless/core/params.h"
#include "bumpless/core/plant.h"
#include "bumpless/core/program.h"
#include "bumpless/core/supervisor.h"
#include "test_files.h"

namespace bumpless::io {
namespace {

using app::testing::TempDir;
using app::testing::WriteText;
using ::testing::AllOf;
using ::testing::HasSubstr;
using ::testing::StartsWith;

/// The message of the ConfigError that `load` throws, or "(no error)".
template <typename F>
std::string ErrorOf(F&& load) {
  try {
    load();
  } catch (const ConfigError& e) {
    return e.what();
  }
  return "(no error)";
}

std::string LoadError(const std::string& toml, const std::string& name = "scenario.toml") {
  return ErrorOf([&] { LoadScenarioFromString(toml, name); });
}

/// (name, value) of every plant field, in ForEachField order.
std::vector<std::pair<std::string, double>> Fields(const PlantParams& p) {
  std::vector<std::pair<std::string, double>> out;
  ForEachField(p, [&](std::string_view name, const double& value, std::string_view) {
    out.emplace_back(name, value);
  });
  return out;
}

/// Every field equal; `ra` within `ra_tolerance` (relative).
void ExpectPlantEq(const PlantParams& actual, const PlantParams& expected) {
  const auto a = Fields(actual);
  const auto e = Fields(expected);
  ASSERT_EQ(a.size(), e.size());
  for (std::size_t i = 0; i < a.size(); ++i) EXPECT_EQ(a[i].second, e[i].second) << a[i].first;
}

void ExpectControllerEq(const ControllerOptions& a, const ControllerOptions& e) {
  EXPECT_EQ(a.Ts, e.Ts);
  EXPECT_EQ(a.velocity_prediction, e.velocity_prediction);
  EXPECT_EQ(a.position.valve_lead, e.position.valve_lead);
  EXPECT_EQ(a.force.valve_lead, e.force.valve_lead);
  EXPECT_EQ(a.position.c1, e.position.c1);
  EXPECT_EQ(a.position.c2, e.position.c2);
  EXPECT_EQ(a.position.c3, e.position.c3);
  EXPECT_EQ(a.force.K_f, e.force.K_f);
}

void ExpectSwitchingEq(const SwitchingOptions& a, const SwitchingOptions& e) {
  EXPECT_EQ(a.policy, e.policy);
  EXPECT_EQ(a.residual_model, e.residual_model);
  EXPECT_EQ(a.F_tol, e.F_tol);
  EXPECT_EQ(a.eps_F, e.eps_F);
  EXPECT_EQ(a.fixed_width, e.fixed_width);
  EXPECT_EQ(a.supplied_widths, e.supplied_widths);
  EXPECT_EQ(a.max_dead_zone, e.max_dead_zone);
  EXPECT_EQ(a.hysteresis.signal, e.hysteresis.signal);
  EXPECT_EQ(a.hysteresis.release, e.hysteresis.release);
  EXPECT_EQ(a.hysteresis.arm, e.hysteresis.arm);
  EXPECT_EQ(a.entry, e.entry);
  EXPECT_EQ(a.entry_threshold, e.entry_threshold);
  EXPECT_EQ(a.metrics_window, e.metrics_window);
}

void ExpectSimulationEq(const SimulationOptions& a, const SimulationOptions& e) {
  EXPECT_EQ(a.plant_step, e.plant_step);
  EXPECT_EQ(a.decimation, e.decimation);
  EXPECT_EQ(a.control_delay, e.control_delay);
  EXPECT_EQ(a.t_end, e.t_end);
  EXPECT_EQ(a.x0.has_value(), e.x0.has_value());
  EXPECT_EQ(a.noise.sigma_y, e.noise.sigma_y);
  EXPECT_EQ(a.noise.sigma_p, e.noise.sigma_p);
  EXPECT_EQ(a.noise.feed_back, e.noise.feed_back);
  EXPECT_EQ(a.noise.seed, e.noise.seed);
}

/// A readable form of a segment, for comparing programs.
std::string Describe(const Segment& segment) {
  if (const auto* h = std::get_if<HoldSegment>(&segment)) {
    return "hold " + std::to_string(h->duration);
  }
  if (const auto* m = std::get_if<MoveSegment>(&segment)) {
    return "move " + std::to_string(m->target) + " " + std::to_string(m->duration);
  }
  const auto& f = std::get<ForceSineSegment>(segment);
  return "force_sine " + std::to_string(f.amplitude) + " " + std::to_string(f.frequency) + " " +
         std::to_string(f.periods) + " " + std::to_string(f.ramp_periods);
}

bool SameSegment(const Segment& a, const Segment& b) {
  if (a.index() != b.index()) return false;
  if (const auto* h = std::get_if<HoldSegment>(&a)) {
    return h->duration == std::get<HoldSegment>(b).duration;
  }
  if (const auto* m = std::get_if<MoveSegment>(&a)) {
    const auto& n = std::get<MoveSegment>(b);
    return m->target == n.target && m->duration == n.duration;
  }
  const auto& f = std::get<ForceSineSegment>(a);
  const auto& g = std::get<ForceSineSegment>(b);
  return f.amplitude == g.amplitude && f.frequency == g.frequency && f.periods == g.periods &&
         f.ramp_periods == g.ramp_periods;
}

void ExpectProgramEq(const Program& a, const Program& e) {
  EXPECT_EQ(a.y_start, e.y_start);
  ASSERT_EQ(a.segments.size(), e.segments.size());
  for (std::size_t i = 0; i < a.segments.size(); ++i) {
    EXPECT_TRUE(SameSegment(a.segments[i], e.segments[i]))
        << "segment " << i << ": " << Describe(a.segments[i]) << " vs " << Describe(e.segments[i]);
  }
}

int CountForcePhasesHere(const Program& p) {
  int n = 0;
  for (const Segment& s : p.segments) n += std::holds_alternative<ForceSineSegment>(s) ? 1 : 0;
  return n;
}

/// End of the first force segment: t_ZM(1) of DESIGN.md section 6 [s].
double FirstForcePhaseEnd(const Program& p) {
  double t = 0.0;
  for (const Segment& s : p.segments) {
    if (const auto* h = std::get_if<HoldSegment>(&s)) t += h->duration;
    if (const auto* m = std::get_if<MoveSegment>(&s)) t += m->duration;
    if (const auto* f = std::get_if<ForceSineSegment>(&s)) return t + f->periods / f->frequency;
  }
  return t;
}

// ---------------------------------------------------------------------------------------------
// Rejected inputs, with the exact message "file:line: key: what was expected".

TEST(ConfigErrorTest, UnknownKeyNamesFileLineKeyAndTheAcceptedKeys) {
  const std::string message = LoadError("[plant]\nM = 5.9\nMass = 3\n", "bench.toml");
  EXPECT_THAT(message, StartsWith("bench.toml:3: plant.Mass: unknown key (expected one of M, b, "
                                  "k, g, F_offset, F_C, F_S, v_s, v_t, S, stroke, V0, beta, pP, "
                                  "pT, ra, u_max, p_reg, valve_bandwidth, valve_damping, valve, "
                                  "piston_diameter, rod_diameter, rated_flow, rated_drop)"));
}

TEST(ConfigErrorTest, UnknownKeyIsReportedInFileOrder) {
  EXPECT_EQ(LoadError("[controller]\nzz = 1\nKf = 300\n"),
            "scenario.toml:2: controller.zz: unknown key (expected one of preset, Ts, "
            "velocity_prediction, c1, c2, c3, K_f, valve_lead, sampled_force_law, "
            "position_valve_lead, force_valve_lead)");
}

TEST(ConfigErrorTest, UnknownTable) {
  EXPECT_EQ(LoadError("# comment\n[plants]\nM = 1\n"),
            "scenario.toml:2: plants: unknown table (expected one of include, plant, model, "
            "controller, program, switching, simulation, commission, uncertainty)");
  EXPECT_EQ(LoadError("[plant.pump]\nra = 1\n"),
            "scenario.toml:1: plant.pump: unknown table (expected one of M, b, k, g, F_offset, "
            "F_C, F_S, v_s, v_t, S, stroke, V0, beta, pP, pT, ra, u_max, p_reg, "
            "valve_bandwidth, valve_damping, valve, piston_diameter, rod_diameter, rated_flow, "
            "rated_drop)");
  EXPECT_EQ(LoadError("[plant.valve]\nra = 1\n"),
            "scenario.toml:1: plant.valve: expected \"static\", \"first_order\" or "
            "\"second_order\" (got a table)");
  EXPECT_THAT(LoadError("[simulation.noise]\nsigma = 1\n"),
              StartsWith("scenario.toml:2: simulation.noise.sigma: unknown key (expected one of "
                         "sigma_y, sigma_p, sigma_v, feed_back, seed)"));
}

TEST(ConfigErrorTest, NegativeMassFailsCoreValidationAtTheKeysLine) {
  EXPECT_EQ(LoadError("[plant]\nk = 1000\nM = -1\n", "bench.toml"),
            "bench.toml:3: plant.M: must be > 0 kg (got -1)");
  EXPECT_EQ(LoadError("[plant]\nM = 5.9\n\n[model]\nM = \"-2 kg\"\n"),
            "scenario.toml:5: model.M: must be > 0 kg (got -2)");
}

TEST(ConfigErrorTest, CoreValidationOfADerivedOrDefaultedValue) {
  // V0 too small for the stroke: reported at V0.
  EXPECT_EQ(LoadError("[plant]\nV0 = 1e-5\n"),
            "scenario.toml:2: plant.V0: must be > S * stroke / 2 so both chambers keep a volume "
            "at the ends (got 1e-05)");
  // pP defaulted, pT set above it: pP is named, at its table's line.
  EXPECT_EQ(LoadError("\n[plant]\npT = \"300 bar\"\n"),
            "scenario.toml:2: plant.pP: must be > pT (got 2.1e+07)");
  // Controller gains are named as in the file, not as in ControllerOptions.
  EXPECT_EQ(LoadError("[controller]\nc1 = 0\n"),
            "scenario.toml:2: controller.c1: must be a finite number > 0 1/s (got 0)");
}

TEST(ConfigErrorTest, NonNumericValue) {
  EXPECT_EQ(LoadError("[plant]\nM = \"heavy\"\n"),
            "scenario.toml:2: plant.M: expected a number [kg] or a string \"<number> <unit>\" "
            "with a unit of kg or g (got \"heavy\")");
  EXPECT_EQ(LoadError("[plant]\nM = true\n"),
            "scenario.toml:2: plant.M: expected a number [kg] or a string \"<number> <unit>\" "
            "with a unit of kg or g (got a boolean)");
  EXPECT_EQ(LoadError("[plant]\nM = [1, 2]\n"),
            "scenario.toml:2: plant.M: expected a number [kg] or a string \"<number> <unit>\" "
            "with a unit of kg or g (got an array)");
  EXPECT_EQ(LoadError("[simulation]\ncontrol_delay = 2\n"),
            "scenario.toml:2: simulation.control_delay: must be 0 or 1 (control periods) (got "
            "2)");
  EXPECT_EQ(LoadError("[simulation]\ndecimation = 2.5\n"),
            "scenario.toml:2: simulation.decimation: expected an integer (got 2.5)");
  EXPECT_EQ(LoadError("[controller]\nvelocity_prediction = \"yes\"\n"),
            "scenario.toml:2: controller.velocity_prediction: expected true or false (got a "
            "string)");
  EXPECT_EQ(LoadError("[plant]\nM = inf\n"),
            "scenario.toml:2: plant.M: expected a finite number [kg] (got inf)");
  EXPECT_EQ(LoadError("plant = 3\n"), "scenario.toml:1: plant: expected a table (got an integer)");
}

TEST(ConfigErrorTest, MissingFile) {
  TempDir dir;
  const std::filesystem::path missing = dir / "missing.toml";
  EXPECT_EQ(ErrorOf([&] { LoadScenario(missing); }),
            missing.string() + ": cannot open: No such file or directory");
  EXPECT_EQ(ErrorOf([&] { LoadScenario(dir.path()); }),
            dir.path().string() + ": cannot read: Is a directory");
}

TEST(ConfigErrorTest, BadUnit) {
  EXPECT_EQ(LoadError("[plant]\npP = \"210 bars\"\n"),
            "scenario.toml:2: plant.pP: unknown unit \"bars\" (expected Pa, kPa, bar, MPa or "
            "GPa)");
  EXPECT_EQ(LoadError("[plant]\npP = \"210 mm\"\n"),
            "scenario.toml:2: plant.pP: \"mm\" is a unit of m, not of Pa (expected Pa, kPa, bar, "
            "MPa or GPa)");
  EXPECT_EQ(LoadError("[plant]\npP = \"210\"\n"),
            "scenario.toml:2: plant.pP: \"210\" has no unit: write a plain number for Pa, or add "
            "a unit (Pa, kPa, bar, MPa or GPa)");
  EXPECT_EQ(LoadError("[plant]\nstroke = \"330 MM\"\n"),
            "scenario.toml:2: plant.stroke: unknown unit \"MM\" (expected m, cm, mm or um)");
}

TEST(ConfigErrorTest, WrongSegmentType) {
  const std::string toml =
      "[[program.segment]]\ntype = \"hold\"\nduration = 1\n\n"
      "[[program.segment]]\ntype = \"ramp\"\nduration = 1\n";
  EXPECT_EQ(LoadError(toml),
            "scenario.toml:6: program.segment[1].type: expected \"hold\", \"move\" or "
            "\"force_sine\" (got \"ramp\")");
  EXPECT_EQ(LoadError("[[program.segment]]\nduration = 1\n"),
            "scenario.toml:1: program.segment[0].type: missing (expected \"hold\", \"move\" or "
            "\"force_sine\")");
  EXPECT_EQ(LoadError("[[program.segment]]\ntype = \"move\"\ntarget = \"50 mm\"\n"),
            "scenario.toml:1: program.segment[0].duration: missing (needs a move: target [m] "
            "and duration [s])");
  EXPECT_EQ(LoadError("[[program.segment]]\ntype = \"hold\"\nduration = 1\ntarget = 0.05\n"),
            "scenario.toml:4: program.segment[0].target: unknown key (expected one of type, "
            "duration)");
  EXPECT_EQ(LoadError("[program]\nsegment = 3\n"),
            "scenario.toml:2: program.segment: expected [[program.segment]] tables (got an "
            "integer)");
}

TEST(ConfigErrorTest, SyntaxError) {
  EXPECT_THAT(LoadError("[plant]\nM = 5.9\nk = = 3\n", "bench.toml"),
              StartsWith("bench.toml:3: syntax error: "));
  EXPECT_THAT(LoadError("[plant\nM = 1\n"), StartsWith("scenario.toml:1: syntax error: "));
}

TEST(ConfigErrorTest, DerivedKeysConflictOrLackTheirPartner) {
  EXPECT_EQ(LoadError("[plant]\nS = 1e-3\npiston_diameter = \"50 mm\"\nrod_diameter = \"30 mm\"\n"),
            "scenario.toml:2: plant.S: give either S or piston_diameter and rod_diameter, not "
            "both");
  EXPECT_EQ(LoadError("[plant]\npiston_diameter = \"50 mm\"\n"),
            "scenario.toml:2: plant.piston_diameter: needs rod_diameter too");
  EXPECT_EQ(LoadError("[plant]\npiston_diameter = \"50 mm\"\nrod_diameter = \"60 mm\"\n"),
            "scenario.toml:3: plant.rod_diameter: must be >= 0 m and < piston_diameter (got "
            "0.06)");
  EXPECT_EQ(LoadError("[plant]\nrated_flow = \"38 L/min\"\nra = 3e-8\nrated_drop = \"70 bar\"\n"),
            "scenario.toml:3: plant.ra: give either ra or rated_flow and rated_drop, not both");
  EXPECT_EQ(LoadError("[plant]\nrated_drop = \"70 bar\"\n"),
            "scenario.toml:2: plant.rated_drop: needs rated_flow too");
}

TEST(ConfigErrorTest, ChoicesAndDependentUnits) {
  EXPECT_EQ(LoadError("[switching]\npolicy = \"smart\"\n"),
            "scenario.toml:2: switching.policy: expected \"naive\", \"hysteresis\", \"fixed\", "
            "\"analytic\", \"supplied\" or \"reinitialised\" (got \"smart\")");
  EXPECT_EQ(LoadError("[controller]\npreset = \"fast\"\n"),
            "scenario.toml:2: controller.preset: expected \"default\" or \"paper\" (got "
            "\"fast\")");
  // release is a force once the signal is the force.
  EXPECT_EQ(LoadError("[switching.hysteresis]\nsignal = \"force\"\nrelease = \"1 mm\"\n"),
            "scenario.toml:3: switching.hysteresis.release: \"mm\" is a unit of m, not of N "
            "(expected N, daN or kN)");
  EXPECT_EQ(LoadError("[switching]\nsupplied_widths = [0.5, \"300 mV\"]\n"),
            "scenario.toml:2: switching.supplied_widths[1]: \"mV\" is a unit of V, not of s "
            "(expected s, ms, us or min)");
  EXPECT_EQ(
      LoadError("[simulation.noise]\nseed = -3\n"),
      "scenario.toml:2: simulation.noise.seed: must be an integer in [0, 18446744073709551615] "
      "(got -3)");
  EXPECT_EQ(LoadError("[simulation]\nx0 = [0, 0, 1e7]\n"),
            "scenario.toml:2: simulation.x0: expected [y, v, p1, p2] ([m], [m/s], [Pa], [Pa])");
}

// ---------------------------------------------------------------------------------------------
// Mapping core's field paths back to the file.

TEST(CheckScenarioTest, MapsCoreFieldPathsToTheKeyThatSetThem) {
  const ScenarioFile file = ReadScenarioString(
      "[program]\ny_start = 0\n\n"
      "[[program.segment]]\ntype = \"hold\"\nduration = 1\n\n"
      "[[program.segment]]\ntype = \"move\"\ntarget = \"50 mm\"\nduration = -1\n\n"
      "[switching]\npolicy = \"fixed\"\n",
      "p.toml");
  // The validator's FieldError names the field by its path; CheckScenario reads path() and
  // detail(), never the message text.
  auto fail_with = [&](std::string path, std::string expected, std::string got = {}) {
    return ErrorOf([&] {
      CheckScenario(file, [&](const Scenario&) { throw FieldError(path, expected, got); });
    });
  };
  EXPECT_EQ(fail_with("program.segments[1].duration", "must be > 0 s", "-1"),
            "p.toml:11: program.segment[1].duration: must be > 0 s (got -1)");
  EXPECT_EQ(fail_with("program.segments[0]", "a force segment must follow a position segment"),
            "p.toml:4: program.segment[0]: a force segment must follow a position segment");
  // Defaulted: the table that would hold it.
  EXPECT_EQ(fail_with("switching.F_tol", "must be > 0 N", "0"),
            "p.toml:13: switching.F_tol: must be > 0 N (got 0)");
  // Defaulted and no table in the file: no line.
  EXPECT_EQ(fail_with("simulation.plant_step", "must divide Ts"),
            "p.toml: simulation.plant_step: must divide Ts");
  // A message that looks like a field path is not parsed: only a FieldError names a field.
  EXPECT_EQ(ErrorOf([&] {
              CheckScenario(file, [](const Scenario&) {
                throw std::invalid_argument("switching.F_tol: must be > 0 N (got 0)");
              });
            }),
            "p.toml: switching.F_tol: must be > 0 N (got 0)");
  EXPECT_EQ(ErrorOf([&] {
              CheckScenario(file, [](const Scenario&) { throw std::invalid_argument("no field"); });
            }),
            "p.toml: no field");
  // The structured error keeps its parts at the new place.
  try {
    CheckScenario(file, [](const Scenario&) { throw FieldError("switching.F_tol", "> 0", "0"); });
    ADD_FAILURE() << "no throw";
  } catch (const FieldError& e) {
    EXPECT_EQ(e.where().file, "p.toml");
    EXPECT_EQ(e.where().line, 13);
    EXPECT_EQ(e.path(), "switching.F_tol");
    EXPECT_EQ(e.expected(), "> 0");
    EXPECT_EQ(e.got(), "0");
  }
}

TEST(CheckScenarioTest, FileKeys) {
  EXPECT_EQ(FileKeyOf("controller.position.c3"), "controller.c3");
  EXPECT_EQ(FileKeyOf("controller.force.K_f"), "controller.K_f");
  EXPECT_EQ(FileKeyOf("controller.force.valve_lead"), "controller.force_valve_lead");
  EXPECT_EQ(FileKeyOf("controller.position.valve_lead"), "controller.position_valve_lead");
  EXPECT_EQ(FileKeyOf("program.segments[4].target"), "program.segment[4].target");
  EXPECT_EQ(FileKeyOf("plant.M"), "plant.M");
}

// ---------------------------------------------------------------------------------------------
// Values and units.

TEST(ConfigValuesTest, UnitConversionsAreExact) {
  const Scenario s = LoadScenarioFromString(
      "[plant]\n"
      "pP = \"210 bar\"\n"
      "pT = \"1 bar\"\n"
      "stroke = \"330 mm\"\n"
      "beta = \"1 GPa\"\n"
      "k = \"5 N/mm\"\n"
      "M = \"5900 g\"\n"
      "rated_flow = \"38 L/min\"\n"
      "rated_drop = \"70 bar\"\n"
      "u_max = \"10 V\"\n"
      "piston_diameter = \"50 mm\"\n"
      "rod_diameter = \"30 mm\"\n"
      "[controller]\n"
      "Ts = \"1 ms\"\n"
      "[simulation]\n"
      "plant_step = \"10 us\"\n",
      "units.toml");
  EXPECT_EQ(s.plant.pP, 210e5);
  EXPECT_EQ(s.plant.pT, 1e5);
  EXPECT_EQ(s.plant.stroke, 0.33);
  EXPECT_EQ(s.plant.beta, 1.0e9);
  EXPECT_EQ(s.plant.k, 5000.0);
  EXPECT_EQ(s.plant.M, 5.9);
  EXPECT_EQ(s.controller.Ts, 1e-3);
  EXPECT_EQ(s.simulation.plant_step, 1e-5);
  // DESIGN.md section 1: 38 L/min at 70 bar total drop (35 bar per edge), u_max = 10 V.
  const double q = 38.0 / 60000.0;  // [m^3/s]
  EXPECT_EQ(s.plant.ra, q / (10.0 * std::sqrt(35e5)));
  EXPECT_NEAR(s.plant.ra, 3.385e-8, 0.0005e-8);  // DESIGN.md's 4-digit value
  EXPECT_EQ(s.plant.ra, kDefaultValveGain);
  EXPECT_EQ(s.plant.S, kDefaultPistonArea);
}

TEST(ConfigValuesTest, AbsentKeysKeepTheCoreDefaults) {
  const Scenario s = LoadScenarioFromString("", "empty.toml");
  ExpectPlantEq(s.plant, DefaultPlant());
  EXPECT_FALSE(s.model.has_value());
  ExpectControllerEq(s.controller, ControllerOptions{});
  ExpectSwitchingEq(s.switching, SwitchingOptions{});
  ExpectSimulationEq(s.simulation, SimulationOptions{});
  ExpectProgramEq(s.program, DefaultProgram());
}

TEST(ConfigValuesTest, ControllerPresetThenKeys) {
  Scenario s = LoadScenarioFromString("[controller]\npreset = \"paper\"\n", "c.toml");
  ExpectControllerEq(s.controller, PaperControllerOptions());
  s = LoadScenarioFromString("[controller]\nK_f = 500\npreset = \"paper\"\n", "c.toml");
  EXPECT_EQ(s.controller.force.K_f, 500.0);  // keys win over the preset, wherever written
  EXPECT_FALSE(s.controller.velocity_prediction);
}

// A preset is a configuration (issue 14): the paper's is the continuous-time force law and the
// program's sine from the switch to force on; the default's the sampled-data law and the
// bumpless force start. [switching] keys win over it.
TEST(ConfigValuesTest, ThePaperPresetIsThePapersSwitchToForceToo) {
  Scenario s = LoadScenarioFromString("[controller]\npreset = \"paper\"\n", "c.toml");
  EXPECT_FALSE(s.controller.force.sampled_force_law);
  EXPECT_EQ(s.switching.force_start_periods, kPaperForceStartPeriods);
  EXPECT_EQ(kPaperForceStartPeriods, 0.0);
  s = LoadScenarioFromString(
      "[controller]\npreset = \"paper\"\n[switching]\nforce_start_periods = 0.5\n", "c.toml");
  EXPECT_EQ(s.switching.force_start_periods, 0.5);
  s = LoadScenarioFromString("[controller]\npreset = \"default\"\n", "c.toml");
  EXPECT_TRUE(s.controller.force.sampled_force_law);
  EXPECT_EQ(s.switching.force_start_periods, kDefaultForceStartPeriods);
  EXPECT_GT(kDefaultForceStartPeriods, 0.0);
  const Scenario none = LoadScenarioFromString("", "c.toml");
  EXPECT_TRUE(none.controller.force.sampled_force_law);
  EXPECT_EQ(none.switching.force_start_periods, kDefaultForceStartPeriods);
}

TEST(ConfigValuesTest, ModelStartsFromTheFinalPlant) {
  const Scenario s = LoadScenarioFromString(
      "[model]\nk = \"4.5 N/mm\"\n\n[plant]\nk = \"5 N/mm\"\nM = 7\n", "m.toml");
  EXPECT_EQ(s.plant.k, 5000.0);
  ASSERT_TRUE(s.model.has_value());
  EXPECT_EQ(s.model->k, 4500.0);
  EXPECT_EQ(s.model->M, 7.0);
}

TEST(ConfigValuesTest, ValveModelAndConstantsAreRead) {
  const Scenario s = LoadScenarioFromString(
      "[plant]\nvalve = \"second_order\"\nvalve_bandwidth = \"150 Hz\"\nvalve_damping = 0.6\n"
      "[model]\nvalve = \"static\"\n",
      "v.toml");
  EXPECT_EQ(s.plant.valve, ValveModel::kSecondOrder);
  EXPECT_EQ(s.plant.valve_bandwidth, 150.0);
  EXPECT_EQ(s.plant.valve_damping, 0.6);
  ASSERT_TRUE(s.model.has_value());
  EXPECT_EQ(s.model->valve, ValveModel::kStatic);  // the controllers' model overrides it
  EXPECT_EQ(s.model->valve_bandwidth, 150.0);      // and inherits the rest
  EXPECT_EQ(LoadScenarioFromString("", "e.toml").plant.valve, ValveModel::kStatic);
  const ControllerOptions both =
      LoadScenarioFromString("[controller]\nvalve_lead = 0\n", "c.toml").controller;
  EXPECT_EQ(both.position.valve_lead, 0.0);
  EXPECT_EQ(both.force.valve_lead, 0.0);
  const ControllerOptions apart =
      LoadScenarioFromString("[controller]\nforce_valve_lead = 0.25\n", "c.toml").controller;
  EXPECT_EQ(apart.position.valve_lead, 1.0);
  EXPECT_EQ(apart.force.valve_lead, 0.25);
  EXPECT_EQ(LoadError("[controller]\nforce_valve_lead = 3\n"),
            "scenario.toml:2: controller.force_valve_lead: must lie in [0, 2] (a fraction of the "
            "spool lag tau_v) (got 3)");
  EXPECT_EQ(LoadError("[plant]\nvalve = \"third_order\"\n"),
            "scenario.toml:2: plant.valve: expected \"static\", \"first_order\" or "
            "\"second_order\" (got \"third_order\")");
  EXPECT_EQ(LoadError("[plant]\nvalve_bandwidth = -5\n"),
            "scenario.toml:2: plant.valve_bandwidth: must be > 0 Hz (got -5)");
}

TEST(ConfigValuesTest, EverySectionReadsIntoTheScenario) {
  const Scenario s = LoadScenarioFromString(
      "[program]\ny_start = \"10 mm\"\n"
      "[[program.segment]]\ntype = \"move\"\ntarget = \"50 mm\"\nduration = \"1500 ms\"\n"
      "[[program.segment]]\ntype = \"force_sine\"\namplitude = \"0.05 kN\"\n"
      "frequency = \"2 Hz\"\nperiods = 3\nramp_periods = 0.5\n"
      "[switching]\npolicy = \"supplied\"\nresidual_model = \"paper\"\nF_tol = 2\n"
      "eps_F = 0.02\nfixed_width = \"250 ms\"\nsupplied_widths = [0.5, \"300 ms\"]\n"
      "max_dead_zone = 5\nentry = \"force_threshold\"\nentry_threshold = \"3 N\"\n"
      "metrics_window = 0.1\n"
      "[switching.hysteresis]\nsignal = \"force\"\nrelease = \"0.5 N\"\narm = 2\n"
      "[simulation]\nplant_step = 2e-5\ndecimation = 10\nt_end = 3\n"
      "x0 = [\"10 mm\", 0, \"100 bar\", \"111 bar\"]\n"
      "[simulation.noise]\nsigma_y = \"0.01 mm\"\nsigma_p = \"0.1 bar\"\nfeed_back = false\n"
      "seed = 42\n",
      "all.toml");
  EXPECT_EQ(s.program.y_start, 0.01);
  Program expected;
  expected.y_start = 0.01;
  expected.segments = {MoveSegment{0.05, 1.5}, ForceSineSegment{50.0, 2.0, 3.0, 0.5}};
  ExpectProgramEq(s.program, expected);
  EXPECT_EQ(s.switching.policy, SwitchPolicy::kSupplied);
  EXPECT_EQ(s.switching.residual_model, ResidualModelKind::kPaper);
  EXPECT_EQ(s.switching.F_tol, 2.0);
  EXPECT_EQ(s.switching.eps_F, 0.02);
  EXPECT_EQ(s.switching.fixed_width, 0.25);
  EXPECT_EQ(s.switching.supplied_widths, (std::vector<double>{0.5, 0.3}));
  EXPECT_EQ(s.switching.max_dead_zone, 5.0);
  EXPECT_EQ(s.switching.entry, ForceEntry::kForceThreshold);
  EXPECT_EQ(s.switching.entry_threshold, 3.0);
  EXPECT_EQ(s.switching.metrics_window, 0.1);
  EXPECT_EQ(s.switching.hysteresis.signal, HysteresisSignal::kForce);
  EXPECT_EQ(s.switching.hysteresis.release, 0.5);
  EXPECT_EQ(s.switching.hysteresis.arm, 2.0);
  EXPECT_EQ(s.simulation.plant_step, 2e-5);
  EXPECT_EQ(s.simulation.decimation, 10);
  EXPECT_EQ(s.simulation.t_end, 3.0);
  ASSERT_TRUE(s.simulation.x0.has_value());
  EXPECT_EQ((*s.simulation.x0)[kY], 0.01);
  EXPECT_EQ((*s.simulation.x0)[kP1], 100e5);
  EXPECT_EQ((*s.simulation.x0)[kP2], 111e5);
  EXPECT_EQ(s.simulation.noise.sigma_y, 1e-5);
  EXPECT_EQ(s.simulation.noise.sigma_p, 1e4);
  EXPECT_FALSE(s.simulation.noise.feed_back);
  EXPECT_EQ(s.simulation.noise.seed, 42u);
}

// ---------------------------------------------------------------------------------------------
// Includes.

TEST(ConfigIncludeTest, IncludedFirstThenOverriddenKeyByKey) {
  TempDir dir;
  WriteText(dir / "bench/rig.toml",
            "[plant]\nM = 6\nk = 1000\n[[program.segment]]\ntype = \"hold\"\nduration = 1\n");
  WriteText(dir / "programs/stiff.toml",
            "include = \"../bench/rig.toml\"\n[plant]\nk = \"5 N/mm\"\n"
            "[[program.segment]]\ntype = \"hold\"\nduration = 2\n"
            "[[program.segment]]\ntype = \"hold\"\nduration = 3\n");
  const ScenarioFile file = ReadScenarioFile(dir / "programs/stiff.toml");
  EXPECT_EQ(file.scenario.plant.M, 6.0);
  EXPECT_EQ(file.scenario.plant.k, 5000.0);
  ASSERT_EQ(file.scenario.program.segments.size(), 2u);  // replaced, not appended
  EXPECT_EQ(std::get<HoldSegment>(file.scenario.program.segments[0]).duration, 2.0);
  ASSERT_EQ(file.inputs.size(), 2u);
  EXPECT_EQ(file.inputs[0], dir / "programs/stiff.toml");
  EXPECT_EQ(file.inputs[1], (dir / "bench/rig.toml").lexically_normal());
}

TEST(ConfigIncludeTest, ErrorsNameTheIncludedFile) {
  TempDir dir;
  WriteText(dir / "bench.toml", "[plant]\n\nM = -1\n");
  WriteText(dir / "run.toml", "include = \"bench.toml\"\n");
  EXPECT_EQ(ErrorOf([&] { LoadScenario(dir / "run.toml"); }),
            (dir / "bench.toml").string() + ":3: plant.M: must be > 0 kg (got -1)");
  WriteText(dir / "missing.toml", "# nothing\ninclude = [\"bench.toml\", \"nope.toml\"]\n");
  EXPECT_EQ(ErrorOf([&] { LoadScenario(dir / "missing.toml"); }),
            (dir / "missing.toml").string() + ":2: include[1]: " + (dir / "nope.toml").string() +
                ": cannot open: No such file or directory");
}

TEST(ConfigIncludeTest, CyclesAreRejected) {
  TempDir dir;
  WriteText(dir / "a.toml", "include = \"b.toml\"\n");
  WriteText(dir / "b.toml", "\ninclude = \"a.toml\"\n");
  EXPECT_EQ(ErrorOf([&] { LoadScenario(dir / "a.toml"); }),
            (dir / "b.toml").string() +
                ":2: include: \"a.toml\" is already being read (an include cycle)");
}

// Issue 11: a file included several times is read and applied once, at its first inclusion.
TEST(ConfigIncludeTest, AFanOutOfDepthFifteenReadsEachFileOnce) {
  TempDir dir;
  for (int i = 0; i < 15; ++i) {
    std::string next = "f";
    next.append(std::to_string(i + 1)).append(".toml");
    std::string text = "include = [\"";
    text.append(next).append("\", \"").append(next).append("\", \"./").append(next).append("\"]\n");
    std::string name = "f";
    name.append(std::to_string(i)).append(".toml");
    WriteText(dir / name, text);
  }
  WriteText(dir / "f15.toml", "[plant]\nM = 7.5\n");
  const auto start = std::chrono::steady_clock::now();
  const ScenarioFile file = ReadScenarioFile(dir / "f0.toml");
  const double seconds =
      std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
  EXPECT_LT(seconds, 2.0);  // 3^15 = 14 million parses without the de-duplication
  EXPECT_EQ(file.inputs.size(), 16u);
  EXPECT_EQ(file.scenario.plant.M, 7.5);
}

TEST(ConfigIncludeTest, ADiamondAppliesTheSharedBaseFirst) {
  TempDir dir;
  WriteText(dir / "base.toml", "[plant]\nM = 1\nk = 1000\n");
  WriteText(dir / "heavy.toml", "include = \"base.toml\"\n[plant]\nM = 9\n");
  WriteText(dir / "stiff.toml", "include = \"base.toml\"\n[plant]\nk = 5000\n");
  WriteText(dir / "run.toml", "include = [\"heavy.toml\", \"stiff.toml\"]\n");
  const ScenarioFile file = ReadScenarioFile(dir / "run.toml");
  EXPECT_EQ(file.scenario.plant.M, 9.0);  // not reset by base.toml read again for stiff.toml
  EXPECT_EQ(file.scenario.plant.k, 5000.0);
  EXPECT_EQ(file.inputs.size(), 4u);
}

TEST(ConfigIncludeTest, EndlessOrHugeFilesAreRefusedAtOneMebibyte) {
  TempDir dir;
  EXPECT_EQ(ErrorOf([&] { ReadScenarioFile("/dev/zero"); }),
            "/dev/zero: line 1 is longer than 64 KiB (not a text file?)");
  WriteText(dir / "zero.toml", "include = \"/dev/zero\"\n");
  EXPECT_EQ(ErrorOf([&] { ReadScenarioFile(dir / "zero.toml"); }),
            (dir / "zero.toml").string() +
                ":1: include: /dev/zero: line 1 is longer than 64 KiB (not a text file?)");
  std::string big;
  for (int i = 0; i < 1024; ++i) big.append("# ").append(1022, 'x').append("\n");
  WriteText(dir / "big.toml", big);
  EXPECT_EQ(ErrorOf([&] { ReadScenarioFile(dir / "big.toml"); }),
            (dir / "big.toml").string() + ": larger than the limit of 1 MiB");
  EXPECT_EQ(ErrorOf([&] { ReadScenarioFile(dir.path()); }),
            dir.path().string() + ": cannot read: Is a directory");
}

TEST(ConfigErrorTest, SeedsCoverZeroToTwoToTheSixtyFourMinusOne) {
  EXPECT_EQ(
      LoadScenarioFromString("[simulation.noise]\nseed = \"18446744073709551615\"\n", "s.toml")
          .simulation.noise.seed,
      18446744073709551615ULL);
  EXPECT_EQ(LoadError("[simulation.noise]\nseed = \"18446744073709551616\"\n"),
            "scenario.toml:2: simulation.noise.seed: must be an integer in "
            "[0, 18446744073709551615] (got 18446744073709551616)");
  EXPECT_EQ(LoadError("[simulation.noise]\nseed = 1.5\n"),
            "scenario.toml:2: simulation.noise.seed: must be an integer in "
            "[0, 18446744073709551615] (got a floating-point number)");
  Scenario s = DefaultScenario();
  s.simulation.noise.seed = 18446744073709551615ULL;
  EXPECT_EQ(LoadScenarioFromString(FormatScenarioToml(s), "w.toml").simulation.noise.seed,
            18446744073709551615ULL);
}

// ---------------------------------------------------------------------------------------------
// The data files are core's defaults.

TEST(DataFilesTest, DefaultBenchIsTheCoreDefaultPlant) {
  const Scenario s = LoadScenario(BUMPLESS_DATA_DIR "/bench/default.toml");
  ExpectPlantEq(s.plant, DefaultPlant());
  EXPECT_FALSE(s.model.has_value());
}

TEST(DataFilesTest, DefaultProgramIsTheCoreDefaultScenario) {
  const ScenarioFile file = ReadScenarioFile(BUMPLESS_DATA_DIR "/programs/default.toml");
  ASSERT_NO_THROW(CheckScenario(file, [](const Scenario& x) { Validate(x); }));
  const Scenario& s = file.scenario;
  ExpectPlantEq(s.plant, DefaultPlant());
  EXPECT_FALSE(s.model.has_value());
  ExpectControllerEq(s.controller, ControllerOptions{});
  ExpectSwitchingEq(s.switching, SwitchingOptions{});
  ExpectSimulationEq(s.simulation, SimulationOptions{});
  ExpectProgramEq(s.program, DefaultProgram());
  EXPECT_EQ(CountForcePhasesHere(s.program), 2);
  EXPECT_NEAR(FirstForcePhaseEnd(s.program), 8.1, 1e-12);  // t_ZM(1), DESIGN.md section 6
  EXPECT_EQ(file.inputs.size(), 2u);
}

}  // namespace
}  // namespace bumpless::io

namespace bumpless::io {
namespace {

TEST(ConfigWriterTest, ABenchFileIsTheScenarioFilesPlantTableAndReadsBackWithItsValve) {
  PlantParams p = DefaultPlant();
  p.k = 2512.345678901234;
  p.ra = kDefaultValveGain * 0.9;
  p.valve = ValveModel::kSecondOrder;
  p.valve_bandwidth = 187.5;
  const std::string bench = FormatBenchToml(p, "identified by a test\nsecond line");
  EXPECT_THAT(bench, StartsWith("# identified by a test\n# second line\n"));
  Scenario s = DefaultScenario();
  s.plant = p;
  // One [plant] writer: the scenario file begins with the bench file.
  EXPECT_THAT(FormatScenarioToml(s, "identified by a test\nsecond line"), StartsWith(bench));
  const Scenario back = LoadScenarioFromString(bench, "bench.toml");
  ExpectPlantEq(back.plant, p);
  EXPECT_EQ(back.plant.valve, ValveModel::kSecondOrder);
  EXPECT_FALSE(back.model.has_value());
}

// Issue 18: an identified bench keeps the covariance of its free parameters.
TEST(ConfigWriterTest, ABenchsUncertaintyReadsBackBitForBit) {
  PlantParams p = DefaultPlant();
  p.k = 2512.345678901234;
  PlantUncertainty u;
  u.names = {"k", "b", "M"};
  u.std_error = {12.345678901234, 0.1 / 3.0, 0.0};
  u.correlation.resize(3, 3);
  u.correlation << 1.0, -0.7 / 3.0, 0.0, -0.7 / 3.0, 1.0, 0.0, 0.0, 0.0, 1.0;
  const std::string bench = FormatBenchToml(p, u, "identified by a test");
  EXPECT_THAT(bench, StartsWith(FormatBenchToml(p, "identified by a test")));
  const ScenarioFile back = ReadScenarioString(bench, "bench.toml");
  ExpectPlantEq(back.scenario.plant, p);
  ASSERT_TRUE(back.uncertainty.has_value());
  EXPECT_EQ(back.uncertainty->names, u.names);
  EXPECT_EQ(back.uncertainty->std_error, u.std_error);
  EXPECT_EQ(back.uncertainty->correlation, u.correlation);
  EXPECT_GT(back.sources.at("uncertainty.correlation").line, 0);
  const Eigen::MatrixXd c = CovarianceOf(*back.uncertainty);
  EXPECT_DOUBLE_EQ(c(0, 1), u.std_error[0] * u.std_error[1] * u.correlation(0, 1));
  EXPECT_EQ(c(2, 2), 0.0);
}

TEST(ConfigTest, ABadUncertaintyTableNamesTheField) {
  const std::string head = "[uncertainty]\nnames = [\"k\", \"b\"]\nstd_error = [10, 1]\n";
  const auto error = [&](const std::string& correlation) {
    return LoadError(head + "correlation = " + correlation + "\n", "bench.toml");
  };
  EXPECT_EQ(error("[[1, 0.5], [0.5, 1]]"), "(no error)");
  EXPECT_THAT(error("[[1, 0.5], [0.4, 1]]"),
              AllOf(HasSubstr("bench.toml:4: uncertainty.correlation: must be symmetric"),
                    HasSubstr("[0][1] = 0.5 but [1][0] = 0.4")));
  EXPECT_THAT(error("[[1, 0.5], [0.5, 1], [0, 0]]"),
              HasSubstr("bench.toml:4: uncertainty.correlation: must be 2 x 2"));
  EXPECT_THAT(error("[[1, 0.5], [0.5]]"),
              HasSubstr("bench.toml:4: uncertainty.correlation: row 1 must have 2 values"));
  EXPECT_THAT(error("[[1, 0.5], [0.5, 2]]"),
              HasSubstr("uncertainty.correlation: [1][1] (the diagonal) must be 1"));
  EXPECT_THAT(error("[[1, 1.5], [1.5, 1]]"),
              HasSubstr("uncertainty.correlation: [0][1] must be in [-1, 1]"));
  EXPECT_THAT(error("[[1, \"x\"], [0.5, 1]]"), HasSubstr("uncertainty.correlation[0][1]"));
  // Every entry within [-1, 1], symmetric, unit diagonal, yet no correlation matrix.
  EXPECT_THAT(LoadError("[uncertainty]\nnames = [\"k\", \"b\", \"M\"]\n"
                        "std_error = [10, 1, 0.1]\ncorrelation = [[1, 0.9, -0.9], "
                        "[0.9, 1, 0.9], [-0.9, 0.9, 1]]\n",
                        "bench.toml"),
              HasSubstr("bench.toml:4: uncertainty.correlation: must be positive semi-definite"));
  EXPECT_THAT(LoadError("[uncertainty]\nnames = [\"k\", \"kk\"]\nstd_error = [10, 1]\n"
                        "correlation = [[1, 0], [0, 1]]\n",
                        "bench.toml"),
              HasSubstr("bench.toml:2: uncertainty.names[1]: must be a plant parameter"));
  EXPECT_THAT(LoadError("[uncertainty]\nnames = [\"k\", \"b\"]\nstd_error = [10]\n"
                        "correlation = [[1, 0], [0, 1]]\n",
                        "bench.toml"),
              HasSubstr("bench.toml:3: uncertainty.std_error: must have one value per name"));
  EXPECT_THAT(LoadError("[uncertainty]\nnames = [\"k\", \"b\"]\nstd_error = [10, -1]\n"
                        "correlation = [[1, 0], [0, 1]]\n",
                        "bench.toml"),
              HasSubstr("bench.toml:3: uncertainty.std_error[1]: must be a finite number >= 0"));
  EXPECT_THAT(
      LoadError("[uncertainty]\nnames = [\"k\"]\nstd_error = [\"10 N/mm\"]\n", "bench.toml"),
      HasSubstr("uncertainty.correlation: required in [uncertainty]"));
  // A quantity with its unit: the field's.
  const ScenarioFile units = ReadScenarioString(
      "[uncertainty]\nnames = [\"k\"]\nstd_error = [\"10 N/mm\"]\ncorrelation = [[1]]\n",
      "bench.toml");
  ASSERT_TRUE(units.uncertainty.has_value());
  EXPECT_DOUBLE_EQ(units.uncertainty->std_error[0], 1e4);
}

TEST(ConfigWriterTest, AWrittenScenarioReadsBackBitForBit) {
  Scenario s = DefaultScenario();
  s.plant.k = 2512.345678901234;
  s.plant.ra = kDefaultValveGain * 0.9;
  s.plant.F_C = 20.0;
  s.plant.F_S = 20.0;
  s.model = s.plant;
  s.model->k = 2400.0;
  s.controller = PaperControllerOptions();
  s.controller.position.c1 = 31.0 / 3.0;
  s.switching.policy = SwitchPolicy::kSupplied;
  s.switching.supplied_widths = {0.1 / 3.0, 0.6};
  s.switching.hysteresis = {HysteresisSignal::kForce, 2.0, 7.5};
  s.switching.entry = ForceEntry::kForceThreshold;
  s.simulation.noise = {1e-6, 1e4, false, 12345678901234ULL};
  s.simulation.control_delay = 1;
  s.simulation.x0 = EquilibriumState(s.plant, 0.01);
  std::get<ForceSineSegment>(s.program.segments[3]).ramp_periods = 0.25;

  const std::string text = FormatScenarioToml(s, "written by a test\nsecond line");
  EXPECT_THAT(text, StartsWith("# written by a test\n# second line\n"));
  const Scenario back = LoadScenarioFromString(text, "written.toml");
  ExpectPlantEq(back.plant, s.plant);
  ASSERT_TRUE(back.model.has_value());
  ExpectPlantEq(*back.model, *s.model);
  ExpectControllerEq(back.controller, s.controller);
  ExpectProgramEq(back.program, s.program);
  ExpectSwitchingEq(back.switching, s.switching);
  ExpectSimulationEq(back.simulation, s.simulation);
}

}  // namespace
}  // namespace bumpless::io
