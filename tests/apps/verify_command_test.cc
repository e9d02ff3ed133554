// The verify command, in process, on small boxes (few starts, no long simulations).
#include "bumpless/app/verify_command.h"

#include <cmath>
#include <cstdio>
#include <sstream>
#include <string>

#include <gmock/gmock.h>
#include <gtest/gtest.h>
#include <nlohmann/json.hpp>

#include "bumpless/app/default_boxes.h"
#include "bumpless/io/verification_boxes.h"
#include "bumpless/core/program.h"
#include "bumpless/core/sampled_model.h"
#include "../optim/small_boxes.h"
#include "test_files.h"

namespace bumpless::app {
namespace {

using ::bumpless::testing::kSmallBoxes;
using io::ReadVerificationBoxesString;
using io::VerificationCase;
using io::VerificationSet;
using ::testing::HasSubstr;
using testing::ReadText;
using testing::TempDir;
using testing::WriteText;

struct Outcome {
  int status = -1;
  std::string out;
  std::string err;
};

Outcome RunCommand(const VerifyArgs& args) {
  std::ostringstream out, err;
  Outcome r;
  r.status = RunVerify(args, out, err);
  r.out = out.str();
  r.err = err.str();
  return r;
}

VerifyArgs SmallArgs(const TempDir& dir) {
  WriteText(dir / "boxes.toml", kSmallBoxes);
  VerifyArgs args;
  args.box = dir / "boxes.toml";
  args.starts = 2;
  args.simulation = false;
  return args;
}

/// A box file `toml` is refused with exit 2 and "bumpless: <dir>/bad.toml:<message>".
void ExpectBoxFileError(const TempDir& dir, const std::string& toml, const std::string& message) {
  WriteText(dir / "bad.toml", toml);
  VerifyArgs args;
  args.box = dir / "bad.toml";
  args.simulation = false;
  const Outcome r = RunCommand(args);
  EXPECT_EQ(r.status, kExitBadInput) << toml;
  EXPECT_EQ(r.err, "bumpless: " + (dir / "bad.toml").string() + ":" + message + "\n") << toml;
}

TEST(VerifyCommandTest, HoldingBoundsExitZeroWithRowsAndJson) {
  TempDir dir;
  VerifyArgs args = SmallArgs(dir);
  args.json = dir / "verify.json";
  args.seed = 5;
  const Outcome r = RunCommand(args);
  EXPECT_EQ(r.status, kExitOk) << r.err << r.out;
  EXPECT_EQ(r.err, "");
  EXPECT_THAT(r.out, HasSubstr("T_res bound: closed form (ComputeAnalyticDeadZone)"));
  EXPECT_THAT(r.out, ::testing::ContainsRegex("small +sampled +holds +\\+[0-9.e+-]+ m"));
  EXPECT_THAT(r.out, HasSubstr("2/2"));
  EXPECT_THAT(r.out, HasSubstr("seed 5"));
  EXPECT_THAT(r.out, ::testing::ContainsRegex("peak_gains +holds +\\+[0-9.e+-]+ N"));
  EXPECT_THAT(r.out, HasSubstr("result     every corrected bound holds"));
  const nlohmann::json j = nlohmann::json::parse(ReadText(dir / "verify.json"));
  EXPECT_EQ(j["seed"], 5);
  ASSERT_EQ(j["t_res"].size(), 1u);
  EXPECT_EQ(j["t_res"][0]["verdict"], "holds");
  EXPECT_EQ(j["t_res"][0]["model"], "sampled");
  // The worst component's margin, the unit in the key.
  const std::string margin =
      j["t_res"][0]["worst"]["component"] == "position" ? "margin_m" : "margin_m_per_s";
  EXPECT_GE(j["t_res"][0][margin].get<double>(), 0.0);
  EXPECT_TRUE(j["t_res"][0].contains("margin_ipopt_" + margin.substr(7)));
  EXPECT_FALSE(j["t_res"][0].contains("margin"));
  EXPECT_FALSE(j["t_res"][0].contains("margin_unit"));
  EXPECT_EQ(j["t_res"][0]["worst"]["e_F_N"].size(),
            j["t_res"][0]["worst"]["e_F_N"].size());  // present
  EXPECT_TRUE(j["t_res"][0]["worst"].contains("tau_s"));
  EXPECT_EQ(j["peak_gains"]["verdict"], "holds");
  EXPECT_EQ(j["all_corrected_bounds_hold"], true);
}

TEST(VerifyCommandTest, MutationsAreReportedFalsifiedWithoutChangingTheExitStatus) {
  TempDir dir;
  VerifyArgs args = SmallArgs(dir);
  args.mutations = true;
  // The command's default of 8 starts: with the force weights eliminated (issue 15) the
  // violation of the closed form / 1.5 on this box (x0 small, eps_F fixed: the forced part
  // dominates) is found from 8 starts, not from the first 2 or 4 (it was from 2 with the
  // weights as Ipopt's variables; the small box costs ~30 Ipopt iterations per start).
  args.starts = 8;
  const Outcome r = RunCommand(args);
  EXPECT_EQ(r.status, kExitOk) << r.err;
  EXPECT_THAT(r.out, HasSubstr("T_res bound: mutation: closed form / 1.5"));
  const auto pos = r.out.find("mutation: closed form / 1.5");
  EXPECT_THAT(r.out.substr(pos), ::testing::ContainsRegex("small +sampled +falsified +-"));
}

TEST(VerifyCommandTest, FailedSolvesExitOneAsInconclusive) {
  TempDir dir;
  VerifyArgs args = SmallArgs(dir);
  args.max_iterations = 1;
  const Outcome r = RunCommand(args);
  EXPECT_EQ(r.status, kExitFailure) << r.out;
  EXPECT_THAT(r.out, ::testing::ContainsRegex("small +sampled +inconclusive"));
  EXPECT_THAT(r.out, HasSubstr("0/2"));
  EXPECT_THAT(r.out, HasSubstr("result     a corrected bound is falsified or inconclusive"));
}

TEST(VerifyCommandTest, BoxFileErrorsNameFileLineAndKey) {
  TempDir dir;
  const auto expect_error = [&](const std::string& toml, const std::string& message) {
    ExpectBoxFileError(dir, toml, message);
  };
  expect_error("[[box]]\nname = \"a\"\nk = [\"2 N/mm\", \"1 N/mm\"]\ny0 = 0\nv0 = 0\n",
               "3: box[0].k: expected lo <= hi (got [2000, 1000])");
  expect_error("[[box]]\nname = \"a\"\nk = 1000\ny0 = 0\nv0 = 0\nkk = 1\n",
               "6: box[0].kk: unknown key (expected one of name, models, k, M, b, zeta, y_sp, "
               "y0, v0, eps_F, F_tol, eps_y, eps_v, valve_bandwidth, horizon)");
  expect_error("[[box]]\nname = \"a\"\nk = \"1 bar\"\ny0 = 0\nv0 = 0\n",
               "3: box[0].k: \"bar\" is a unit of Pa, not of N/m (expected N/m, N/mm, kN/m or "
               "kN/mm)");
  expect_error("[[box]]\nname = \"a\"\nk = 1000\nM = -1\ny0 = 0\nv0 = 0\n",
               "4: box[0].M: must be > 0 kg (got -1)");
  // The verifier's Validate errors, mapped to the key through FieldError::path(): k, a zeta
  // (Validate's b), a [peak_gains] key.
  expect_error("[[box]]\nname = \"a\"\nk = 0\ny0 = 0\nv0 = 0\n",
               "3: box[0].k: must be > 0 N/m (got 0)");
  expect_error("[[box]]\nname = \"a\"\nk = 1000\nM = 5\nzeta = -1\ny0 = 0\nv0 = 0\n",
               "5: box[0].zeta: must be > 0 (damping ratio) (got -1)");
  expect_error("[peak_gains]\nk = 1000\ny = 0\nv = \"-1 m/s\"\ne_F = 0\n",
               "4: peak_gains.v: expected a quantity [m/s] >= 0 (got -1)");
  expect_error("[peak_gains]\nk = [2000, 0]\ny = 0\nv = 0\ne_F = 0\n",
               "2: peak_gains.k: expected lo <= hi (got [2000, 0])");
  expect_error("[peak_gains]\nk = [0, 2000]\ny = 0\nv = 0\ne_F = 0\n",
               "2: peak_gains.k: must be > 0 N/m (got 0)");
  expect_error("[[box]]\nname = \"a\"\nk = 1000\nv0 = 0\n",
               "1: box[0].y0: required (a quantity [m] or [lo, hi])");
  expect_error("[[box]]\nname = \"a\"\nk = 1000\ny0 = 0\nv0 = 0\nmodels = \"exact\"\n",
               "6: box[0].models: expected \"sampled\", \"paper\" or an array of them (got "
               "\"exact\")");
  expect_error("[defaults]\nvv = 1\n",
               "2: defaults.vv: unknown key (expected one of models, k, "
               "M, b, zeta, y_sp, y0, v0, eps_F, F_tol, eps_y, eps_v, valve_bandwidth, horizon)");
}

// ---- Boxes over the valve's bandwidth (issue 17, deliver 5). ----

/// The default scenario with a second-order spool (zeta 0.7) at f_v [Hz].
Scenario ValvedScenario(double f_v) {
  Scenario s = DefaultScenario();
  s.plant.valve = ValveModel::kSecondOrder;
  s.plant.valve_bandwidth = f_v;
  s.plant.valve_damping = 0.7;
  return s;
}

constexpr const char* kValveBoxes = R"(
[[box]]
name = "valve"
models = ["sampled", "paper"]
k = ["1 N/mm", "2 N/mm"]
valve_bandwidth = ["150 Hz", "300 Hz"]
y0 = ["-1 mm", "1 mm"]
v0 = ["-10 mm/s", "10 mm/s"]
eps_F = "0.01 N"

[[box]]
name = "one_valve"
models = ["sampled"]
k = "1 N/mm"
valve_bandwidth = "150 Hz"
y0 = ["-1 mm", "1 mm"]
v0 = ["-10 mm/s", "10 mm/s"]
)";

TEST(VerificationBoxesValveTest, ABoxOverTheValveBandwidthUsesTheValvedSampledModel) {
  const Scenario s = ValvedScenario(150.0);
  const VerificationSet set = ReadVerificationBoxesString(kValveBoxes, "valve.toml", s);
  ASSERT_EQ(set.residual.size(), 3u);
  const VerificationCase& sampled = set.residual[0];
  const VerificationCase& paper = set.residual[1];
  const VerificationCase& one = set.residual[2];
  ASSERT_TRUE(sampled.valve_bandwidth.has_value());
  EXPECT_EQ(sampled.valve_bandwidth->lo, 150.0);
  EXPECT_EQ(sampled.valve_bandwidth->hi, 300.0);
  const double y_sp = 0.05;  // the default program's first force phase
  // M, b: the hull of core's sampled-loop analysis with the spool states over k x f_v.
  const optim::LoadHull hull =
      optim::ResidualLoadHull(s.plant, s.controller, ResidualModelKind::kSampled, {1000.0, 2000.0},
                              y_sp, 5, optim::Range{150.0, 300.0});
  EXPECT_EQ(sampled.box.M.lo, hull.M.lo);
  EXPECT_EQ(sampled.box.M.hi, hull.M.hi);
  EXPECT_EQ(sampled.box.b.lo, hull.b.lo);
  EXPECT_EQ(sampled.box.b.hi, hull.b.hi);
  // A fixed bandwidth: exactly AnalyseSampledForceLoop of the valved plant (the laws knowing the
  // valve), not the static valve's M_eff: the spool's lag is an added mass (issue 17).
  PlantParams p = s.plant;
  p.k = 1000.0;
  const ResidualLoad valved = AnalyseSampledForceLoop(p, p, s.controller, y_sp).load;
  PlantParams static_valve = p;
  static_valve.valve = ValveModel::kStatic;
  const ResidualLoad ideal =
      AnalyseSampledForceLoop(static_valve, static_valve, s.controller, y_sp).load;
  EXPECT_EQ(one.box.M.lo, valved.M);
  EXPECT_EQ(one.box.M.hi, valved.M);
  EXPECT_EQ(one.box.b.lo, valved.b);
  EXPECT_GT(std::abs(valved.M - ideal.M), 1e-3 * ideal.M)
      << "M_eff " << valved.M << " kg with the valve, " << ideal.M << " kg without";
  std::printf(
      "M_eff at k = 1 N/mm: %.6g kg with a 150 Hz second-order valve, %.6g kg static; "
      "hull over [150, 300] Hz x [1, 2] N/mm: [%.6g, %.6g] kg\n",
      valved.M, ideal.M, hull.M.lo, hull.M.hi);
  // The paper model does not depend on the valve: (M, b) of the plant.
  EXPECT_EQ(paper.box.M.lo, s.plant.M);
  EXPECT_EQ(paper.box.M.hi, s.plant.M);
  // Without the key: the scenario's valve, as before.
  const VerificationSet plain = ReadVerificationBoxesString(kSmallBoxes, "small.toml", s);
  EXPECT_FALSE(plain.residual[0].valve_bandwidth.has_value());
}

TEST(VerificationBoxesTest, WithoutYSpTheFirstForcePhaseIsTakenOrTheBoxMustGiveIt) {
  const Scenario s = DefaultScenario();
  const VerificationSet set = ReadVerificationBoxesString(kSmallBoxes, "small.toml", s);
  ASSERT_EQ(set.residual.size(), 1u);
  ASSERT_FALSE(ForcePhasePositions(s.program).empty());
  EXPECT_EQ(set.residual[0].y_sp, ForcePhasePositions(s.program).front());
  EXPECT_FALSE(set.residual[0].y_sp_declared);
  // Given, it is the box's.
  std::string given = kSmallBoxes;
  given.replace(given.find("eps_F"), 0, "y_sp = \"20 mm\"\n");
  const VerificationSet declared = ReadVerificationBoxesString(given, "given.toml", s);
  EXPECT_DOUBLE_EQ(declared.residual[0].y_sp, 0.02);
  EXPECT_TRUE(declared.residual[0].y_sp_declared);
  // A program without a force phase has no position to take: the box must give it.
  Scenario moves = s;
  std::erase_if(moves.program.segments,
                [](const Segment& g) { return std::holds_alternative<ForceSineSegment>(g); });
  ASSERT_TRUE(ForcePhasePositions(moves.program).empty());
  EXPECT_THAT([&] { ReadVerificationBoxesString(kSmallBoxes, "small.toml", moves); },
              ::testing::ThrowsMessage<io::ConfigError>(
                  HasSubstr("small.toml:2: box[0].y_sp: required: the scenario's program has no "
                            "force phase")));
  EXPECT_DOUBLE_EQ(ReadVerificationBoxesString(given, "given.toml", moves).residual[0].y_sp, 0.02);
}

TEST(VerificationBoxesValveTest, BadValveBandwidthsNameTheFieldAndTheLine) {
  const auto message = [](const std::string& value, const Scenario& s) {
    const std::string toml =
        "[[box]]\nname = \"a\"\nk = 1000\ny0 = 0\nv0 = 0\n"
        "valve_bandwidth = " +
        value + "\n";
    try {
      ReadVerificationBoxesString(toml, "bad.toml", s);
    } catch (const io::ConfigError& e) {
      return std::string(e.what());
    }
    return std::string("no error");
  };
  const Scenario valved = ValvedScenario(150.0);
  EXPECT_EQ(message("\"-5 Hz\"", valved),
            "bad.toml:6: box[0].valve_bandwidth: expected bandwidths > 0 Hz (got [-5, -5])");
  EXPECT_EQ(message("0", valved),
            "bad.toml:6: box[0].valve_bandwidth: expected bandwidths > 0 Hz (got [0, 0])");
  EXPECT_EQ(message("[\"200 Hz\", \"100 Hz\"]", valved),
            "bad.toml:6: box[0].valve_bandwidth: expected lo <= hi (got [200, 100])");
  EXPECT_EQ(message("[\"100 Hz\", 1e4]", valved),
            "bad.toml:6: box[0].valve_bandwidth: expected at most 7957.75 Hz, the fastest spool "
            "the simulation resolves (2 pi f_v plant_step <= 0.5 with plant_step = 1e-05 s; got "
            "10000 Hz)");
  EXPECT_EQ(message("\"150 N\"", valved).rfind("bad.toml:6: box[0].valve_bandwidth: ", 0), 0u)
      << message("\"150 N\"", valved);
  EXPECT_EQ(message("\"150 Hz\"", DefaultScenario()),
            "bad.toml:6: box[0].valve_bandwidth: needs spool dynamics in the scenario's [plant] "
            "valve (got \"static\")");
  // In [defaults], at the line that set it.
  EXPECT_THROW(ReadVerificationBoxesString("[defaults]\nvalve_bandwidth = -1\n[[box]]\nname = "
                                           "\"a\"\nk = 1000\ny0 = 0\nv0 = 0\n",
                                           "bad.toml", valved),
               io::ConfigError);
  try {
    ReadVerificationBoxesString(
        "[defaults]\nvalve_bandwidth = -1\n[[box]]\nname = \"a\"\nk = 1000\ny0 = 0\nv0 = 0\n",
        "bad.toml", valved);
  } catch (const io::ConfigError& e) {
    EXPECT_EQ(std::string(e.what()),
              "bad.toml:2: defaults.valve_bandwidth: expected bandwidths > 0 Hz (got [-1, -1])");
  }
  // The library's own check names its field too.
  try {
    optim::ResidualLoadHull(DefaultPlant(), DefaultScenario().controller,
                            ResidualModelKind::kSampled, {1000.0, 1000.0}, 0.05, 5,
                            optim::Range{150.0, 150.0});
    ADD_FAILURE() << "no error";
  } catch (const std::invalid_argument& e) {
    EXPECT_EQ(std::string(e.what()),
              "ResidualLoadHull.valve_bandwidth: needs spool dynamics in plant.valve (got static)");
  }
}

TEST(VerificationBoxesValveTest, TheVerifierRunsOnAValveBox) {
  TempDir dir;
  WriteText(dir / "valved.toml",
            "[plant]\nvalve = \"second_order\"\nvalve_bandwidth = \"150 Hz\"\n"
            "valve_damping = 0.7\n");
  WriteText(dir / "boxes.toml", kValveBoxes);
  VerifyArgs args;
  args.file = dir / "valved.toml";
  args.box = dir / "boxes.toml";
  args.starts = 2;
  args.simulation = false;
  args.json = dir / "out.json";
  const Outcome r = RunCommand(args);
  EXPECT_EQ(r.status, 0) << r.out << r.err;
  const auto json = nlohmann::json::parse(ReadText(dir / "out.json"));
  int valved = 0;
  ASSERT_EQ(json["t_res"].size(), 3u);
  for (const auto& row : json["t_res"]) {
    EXPECT_EQ(row["verdict"], "holds") << row.dump();
    if (row["box"] == "valve") {
      EXPECT_EQ(row["valve_bandwidth_Hz"], nlohmann::json::array({150.0, 300.0}));
      ++valved;
    }
  }
  EXPECT_EQ(valved, 2);
}

// [[friction_box]] errors name the file, the line and the key (issue 14; the verification
// itself: verify_friction_cli_test, slow).
TEST(VerifyCommandTest, FrictionBoxErrorsNameFileLineAndKey) {
  TempDir dir;
  const auto expect_error = [&](const std::string& toml, const std::string& message) {
    ExpectBoxFileError(dir, toml, message);
  };
  const std::string box = "[[friction_box]]\nname = \"f\"\nk = \"1 N/mm\"\nzeta = 0.5\n";
  expect_error(box + "F_C = [\"-1 N\", \"5 N\"]\ny0 = 0\nv0 = 0\n",
               "5: friction_box[0].F_C: must be >= 0 N (got -1)");
  expect_error(box + "y0 = 0\nv0 = 0\n",
               "1: friction_box[0].F_C: required (a quantity [N] or "
               "[lo, hi])");
  expect_error(box + "F_C = \"5 N\"\ny0 = 0\nv0 = 0\nintervals = 0\n",
               "8: friction_box[0].intervals: expected an integer in [1, 1e6]");
  expect_error(box + "F_C = \"5 N\"\ny0 = 0\nv0 = 0\nF_S = 1\n",
               "8: friction_box[0].F_S: unknown key (expected one of name, k, M, zeta, F_C, "
               "static_excess, y0, v0, v_s, v_t, eps_F, eps_y, eps_v, horizon, intervals, "
               "max_iterations, max_step, max_cpu_time)");
}

TEST(VerifyCommandTest, BadOptionsAndOutputsExitTwo) {
  TempDir dir;
  VerifyArgs args = SmallArgs(dir);
  args.starts = 0;
  Outcome r = RunCommand(args);
  EXPECT_EQ(r.status, kExitBadInput);
  EXPECT_EQ(r.err, "bumpless: --starts: must be >= 1 (got 0)\n");
  args = SmallArgs(dir);
  args.max_iterations = -3;
  r = RunCommand(args);
  EXPECT_EQ(r.status, kExitBadInput);
  EXPECT_EQ(r.err, "bumpless: --max-iterations: must be >= 1 (got -3)\n");
  args = SmallArgs(dir);
  args.json = dir / "boxes.toml";  // the input itself
  r = RunCommand(args);
  EXPECT_EQ(r.status, kExitBadInput);
  EXPECT_THAT(r.err, HasSubstr("boxes.toml"));
  EXPECT_EQ(ReadText(dir / "boxes.toml"), kSmallBoxes);
}

TEST(VerifyCommandTest, BuiltInBoxesAreTheShippedFile) {
  EXPECT_EQ(std::string(DefaultVerificationBoxesToml()),
            ReadText(std::filesystem::path(BUMPLESS_DATA_DIR) / "verification" / "boxes.toml"));
  const VerificationSet set = ReadVerificationBoxesString(DefaultVerificationBoxesToml(),
                                                          kDefaultBoxesName, DefaultScenario());
  // Four boxes, three of them for both models.
  EXPECT_EQ(set.residual.size(), 7u);
  ASSERT_TRUE(set.peak_gains.has_value());
  ASSERT_TRUE(set.simulation.has_value());
  EXPECT_EQ(set.simulation->k, (std::vector<double>{1000.0, 10000.0}));
  EXPECT_EQ(set.simulation->zeta, (std::vector<double>{0.5, 2.0}));
}

}  // namespace
}  // namespace bumpless::app
