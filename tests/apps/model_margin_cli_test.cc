// compare, simulate and tune judge the scenario's model against the force loop's margin before
// their runs (bumpless/core/model_margin.h, CheckModelMargin), on the real executable: issue 14's
// repro (tests/apps/data/robustness_short.toml with [plant] b = 197.66 N s/m against [model]
// b = 100 N s/m, k and M within 0.3 %) is flagged outside the b margin, no policy claims F_tol,
// the exit status is 1 (a verdict that fails, as commission's); an exact model is inside, exit 0.
// tune makes the check again with the tuned gains, and that one decides.
#include <filesystem>
#include <string>

#include <gmock/gmock.h>
#include <gtest/gtest.h>
#include <nlohmann/json.hpp>

#include "run_bumpless.h"
#include "test_files.h"

namespace bumpless::app {
namespace {

using testing::Bumpless;
using ::testing::HasSubstr;
using testing::Outcome;
using testing::Quote;
using testing::ReadText;
using testing::TempDir;
using testing::WriteText;

const std::string kProgram = BUMPLESS_SOURCE_DIR "/tests/apps/data/robustness_short.toml";

// The short program with [plant] b = b_plant against the repro's [model].
std::string WithModel(const TempDir& dir, double b_plant) {
  const std::filesystem::path path = dir / "scenario.toml";
  WriteText(path, ReadText(kProgram) + "\n[plant]\nk = 997.83\nb = " + std::to_string(b_plant) +
                      "\nM = 5.9127\n\n[model]\nk = 1000\nb = 100\nM = 5.9\n");
  return Quote(path.string());
}

TEST(ModelMarginCliTest, SimulateFlagsTheReproOutsideTheBMargin) {
  TempDir dir;
  const Outcome r =
      Bumpless(dir, "simulate " + WithModel(dir, 197.66) + " --out run.csv --json run.json");
  EXPECT_EQ(r.status, 1) << r.err;
  EXPECT_THAT(r.out, HasSubstr("margin     b / b_model = 1.977 OUTSIDE the margin [0.1, 1.498]"));
  EXPECT_THAT(r.out, HasSubstr("margin     k / k_model = 0.9978 inside"));
  EXPECT_THAT(r.err, HasSubstr("bumpless: simulate: OUTSIDE the force loop's model-error margin"));
  EXPECT_THAT(r.err, HasSubstr("b / b_model = 1.977"));
  const nlohmann::json j = nlohmann::json::parse(ReadText(dir / "run.json"));
  const nlohmann::json& m = j.at("model_margin");
  EXPECT_EQ(m.at("inside"), false);
  EXPECT_EQ(m.at("exact"), false);
  const nlohmann::json& b = m.at("parameters").at("b");
  EXPECT_DOUBLE_EQ(b.at("ratio").get<double>(), 1.9766);
  EXPECT_EQ(b.at("inside"), false);
  EXPECT_EQ(b.at("upper_limit"), "valve saturates");
  EXPECT_LT(b.at("margin_upper").get<double>(), 1.9766);
  EXPECT_EQ(m.at("parameters").at("k").at("inside"), true);
  EXPECT_EQ(m.at("parameters").at("M").at("inside"), true);
}

TEST(ModelMarginCliTest, CompareClaimsNoPolicyOutsideTheMargin) {
  TempDir dir;
  // The repro: every run leaves the physical domain, and the margin says why beforehand.
  const Outcome r = Bumpless(dir, "compare " + WithModel(dir, 197.66) + " --json c.json");
  EXPECT_EQ(r.status, 1) << r.err;
  EXPECT_THAT(r.out, HasSubstr("margin     b / b_model = 1.977 OUTSIDE"));
  EXPECT_THAT(r.err, HasSubstr("bumpless: compare: OUTSIDE the force loop's model-error margin"));
  nlohmann::json j = nlohmann::json::parse(ReadText(dir / "c.json"));
  EXPECT_EQ(j.at("model_margin").at("parameters").at("b").at("inside"), false);
  for (const nlohmann::json& p : j.at("policies")) {
    EXPECT_EQ(p.at("model_within_margin"), false) << p.at("policy");
    EXPECT_EQ(p.at("within_F_tol"), false) << p.at("policy");
  }
  // b_plant / b_model = 1.6, above the margin's 1.498: the runs complete, yet none claims F_tol.
  const Outcome s = Bumpless(dir, "compare " + WithModel(dir, 160.0) + " --json c.json");
  EXPECT_EQ(s.status, 1) << s.err;
  j = nlohmann::json::parse(ReadText(dir / "c.json"));
  EXPECT_EQ(j.at("model_margin").at("inside"), false);
  for (const nlohmann::json& p : j.at("policies")) {
    EXPECT_EQ(p.at("status"), "completed") << p.at("policy");
    EXPECT_EQ(p.at("within_F_tol"), false) << p.at("policy");
  }
  EXPECT_THAT(s.out, HasSubstr("no bumpless claim: the model is outside the force loop's "
                               "model-error margin"));
  EXPECT_THAT(s.out, ::testing::Not(HasSubstr("within F_tol")));
}

TEST(ModelMarginCliTest, AnExactModelIsInside) {
  TempDir dir;
  const Outcome r = Bumpless(dir, "compare " + Quote(kProgram) + " --json c.json");
  EXPECT_EQ(r.status, 0) << r.err;
  EXPECT_THAT(r.out, HasSubstr("model      model exact ([model] = [plant] in b, k, M)"));
  EXPECT_THAT(r.out, ::testing::Not(HasSubstr("margin     ")));
  const nlohmann::json j = nlohmann::json::parse(ReadText(dir / "c.json"));
  EXPECT_EQ(j.at("model_margin").at("exact"), true);
  EXPECT_EQ(j.at("model_margin").at("inside"), true);
  EXPECT_TRUE(j.at("model_margin").at("parameters").at("b").at("margin_upper").is_null());
  const Outcome s = Bumpless(dir, "simulate " + Quote(kProgram) + " --out run.csv");
  EXPECT_EQ(s.status, 0) << s.err;
  EXPECT_THAT(s.out, HasSubstr("model      model exact"));
  // Inside the margin without being exact (b_plant / b_model = 1.2): exit 0, every ratio shown.
  const Outcome t = Bumpless(dir, "simulate " + WithModel(dir, 120.0) + " --out run.csv");
  EXPECT_EQ(t.status, 0) << t.err;
  EXPECT_THAT(t.out, HasSubstr("model      inside the force loop's model-error margin"));
  EXPECT_THAT(t.out, HasSubstr("margin     b / b_model = 1.2 inside the margin"));
}

TEST(ModelMarginCliTest, TuneReportsTheTuningNotTrustworthyOutsideTheMargin) {
  TempDir dir;
  const Outcome r = Bumpless(dir, "tune " + WithModel(dir, 160.0) +
                                      " --dead-zone-only --json t.json --out-bench bench.toml");
  EXPECT_EQ(r.status, 1) << r.err;
  EXPECT_THAT(r.out, HasSubstr("tuning     NOT TRUSTWORTHY"));
  EXPECT_THAT(r.err, HasSubstr("bumpless: tune: the tuning is not trustworthy (the model at "
                               "the tuned gains): OUTSIDE"));
  EXPECT_THAT(r.err, HasSubstr("--out-bench not written"));
  EXPECT_FALSE(std::filesystem::exists(dir / "bench.toml"));
  const nlohmann::json j = nlohmann::json::parse(ReadText(dir / "t.json"));
  EXPECT_EQ(j.at("trustworthy"), false);
  const nlohmann::json& m = j.at("model_margin");
  EXPECT_EQ(m.at("tuned").at("parameters").at("b").at("inside"), false);
  // --dead-zone-only keeps the gains: the check made again after the search is the one before.
  EXPECT_EQ(m.at("tuned"), m.at("before"));
}

// The joint search changes K_f, on which the margin depends: tune judges the model again with
// the tuned gains, and that check decides. Measured (seed 1, 10 evaluations): b_plant / b_model
// = 1.6 is outside the margin [0.1, 1.498] at the scenario's K_f = 1000 1/s and inside [0.1,
// 2.048] at the tuned K_f = 1474 1/s. Since the margin is a constraint of the search, b / b_model
// = 2.6 is not reached in 10 evaluations (no gains evaluated cover it: reported) and is in 14.
// (The repro's 1.977 was not reached either, until the sampled law's nonlinear hold prediction
// for every model: its 10-evaluation search now ends covered, exit 0, trustworthy.)
TEST(ModelMarginCliTest, TuneJudgesTheMarginWithTheTunedGains) {
  TempDir dir;
  const Outcome r = Bumpless(dir, "tune " + WithModel(dir, 160.0) +
                                      " --evaluations 10 --json t.json --out-bench bench.toml");
  EXPECT_EQ(r.status, 0) << r.err;
  EXPECT_THAT(r.out, HasSubstr("checked    the model's margin with the scenario's gains, before "
                               "the search\nmodel      OUTSIDE"));
  EXPECT_THAT(r.out, HasSubstr("checked    the model's margin with the tuned gains, after the "
                               "search\nmodel      inside"));
  EXPECT_THAT(r.out, ::testing::Not(HasSubstr("NOT TRUSTWORTHY")));
  const nlohmann::json j = nlohmann::json::parse(ReadText(dir / "t.json"));
  EXPECT_NE(j.at("gains").at("K_f_1_s"), j.at("gains_before").at("K_f_1_s"));
  const nlohmann::json& before = j.at("model_margin").at("before");
  const nlohmann::json& tuned = j.at("model_margin").at("tuned");
  EXPECT_EQ(before.at("inside"), false);
  EXPECT_EQ(before.at("parameters").at("b").at("inside"), false);
  EXPECT_LT(before.at("parameters").at("b").at("margin_upper").get<double>(), 1.6);
  EXPECT_EQ(tuned.at("inside"), true);
  EXPECT_GT(tuned.at("parameters").at("b").at("margin_upper").get<double>(), 1.6);
  EXPECT_EQ(j.at("trustworthy"), true);
  // The bench written with the tuned gains, judged by simulate: the same check as tune's tuned one.
  ASSERT_TRUE(std::filesystem::exists(dir / "bench.toml"));
  const Outcome s = Bumpless(dir, "simulate bench.toml --out run.csv --json run.json");
  EXPECT_EQ(s.status, 0) << s.err;
  EXPECT_EQ(nlohmann::json::parse(ReadText(dir / "run.json")).at("model_margin"), tuned);

  // The margin is a constraint of the search (optim/tuner.h, `margin`): echoed with its safety
  // factor, covered at the tuned gains.
  const nlohmann::json& mc = j.at("margin_constraint");
  EXPECT_EQ(mc.at("safety"), 1.0);
  EXPECT_EQ(mc.at("in_search"), true);
  ASSERT_FALSE(mc.at("targets").empty());
  EXPECT_EQ(mc.at("targets").at(0).at("scenario"), "base");
  EXPECT_EQ(mc.at("targets").at(0).at("parameter"), "b");
  for (const nlohmann::json& t : mc.at("targets")) EXPECT_EQ(t.at("covered"), true) << t;

  // b / b_model = 2.6: 10 evaluations find no gains whose margin covers it (best 2.592 at K_f
  // 1756 1/s, measured): tune says so, naming the parameter, the ratio and the best bound, exit
  // 1, no bench.
  const Outcome t = Bumpless(dir, "tune " + WithModel(dir, 260.0) +
                                      " --evaluations 10 --json t.json --out-bench bench2.toml");
  EXPECT_EQ(t.status, 1) << t.err;
  EXPECT_THAT(t.out, HasSubstr("tuning     NOT TRUSTWORTHY: the model is outside the margin at "
                               "the tuned gains"));
  EXPECT_THAT(t.err, HasSubstr("bumpless: tune: no gains the search evaluated in its box have a "
                               "force-loop margin that covers b / b_model = 2.6 on the base "
                               "scenario (k_model 1000 N/m; the margin must reach 2.6, safety "
                               "1; the best upper bound reached "));
  EXPECT_THAT(t.err, HasSubstr("--out-bench not written"));
  EXPECT_FALSE(std::filesystem::exists(dir / "bench2.toml"));
  const nlohmann::json k = nlohmann::json::parse(ReadText(dir / "t.json"));
  EXPECT_EQ(k.at("trustworthy"), false);
  EXPECT_EQ(k.at("status"), "infeasible");
  EXPECT_EQ(k.at("model_margin").at("tuned").at("parameters").at("b").at("inside"), false);
  const nlohmann::json& b = k.at("margin_constraint").at("targets").at(0);
  EXPECT_EQ(b.at("covered_anywhere"), false);
  EXPECT_LT(b.at("best_bound").get<double>(), 2.6);

  // 14 evaluations find gains whose margin covers it (K_f 2187 1/s, upper bound 3.483,
  // measured): the bench is written, and simulate on it confirms the margin and completes.
  const Outcome u = Bumpless(dir, "tune " + WithModel(dir, 260.0) +
                                      " --evaluations 14 --json t.json --out-bench bench3.toml");
  EXPECT_EQ(u.status, 0) << u.err;
  const nlohmann::json l = nlohmann::json::parse(ReadText(dir / "t.json"));
  EXPECT_EQ(l.at("trustworthy"), true);
  const nlohmann::json& lt = l.at("model_margin").at("tuned");
  EXPECT_GE(lt.at("parameters").at("b").at("margin_upper").get<double>(), 2.6);
  ASSERT_TRUE(std::filesystem::exists(dir / "bench3.toml"));
  const Outcome v = Bumpless(dir, "simulate bench3.toml --out run.csv --json run.json");
  EXPECT_EQ(v.status, 0) << v.err;
  const nlohmann::json run = nlohmann::json::parse(ReadText(dir / "run.json"));
  EXPECT_EQ(run.at("model_margin"), lt);
  EXPECT_EQ(run.at("model_margin").at("inside"), true);
  EXPECT_EQ(run.at("status"), "completed");
}

// Every grid scenario is checked with the tuned gains, not only the scenario itself: with the
// grid's force amplitudes x1 and x1.3 and b / b_model = 1.4, the scenario's check is inside
// ([0.1, 1.498]) and the x1.3 scenario's outside ([0.1, 1.123], the valve saturates sooner):
// not trustworthy, no bench, exit 1 (measured; before, only the scenario was checked and the
// bench was written).
TEST(ModelMarginCliTest, TuneChecksEveryGridScenarioWithTheTunedGains) {
  TempDir dir;
  WriteText(dir / "grid.toml", "[grid]\nstiffness = [997.83]\namplitude_scale = [1.0, 1.3]\n");
  const Outcome r = Bumpless(dir, "tune " + WithModel(dir, 140.0) +
                                      " --dead-zone-only --grid grid.toml --json t.json "
                                      "--out-bench bench.toml");
  EXPECT_EQ(r.status, 1) << r.err;
  EXPECT_THAT(r.out, HasSubstr("checked    grid scenario 1 (k = 997.83 N/m, frequency x1, "
                               "amplitude x1.3) with the tuned gains\nmodel      OUTSIDE"));
  EXPECT_THAT(r.out, HasSubstr("tuning     NOT TRUSTWORTHY: the model is outside the margin at "
                               "the tuned gains on grid scenario 1 (k = 997.83 N/m, frequency "
                               "x1, amplitude x1.3)"));
  EXPECT_THAT(r.err, HasSubstr("--out-bench not written"));
  EXPECT_FALSE(std::filesystem::exists(dir / "bench.toml"));
  const nlohmann::json j = nlohmann::json::parse(ReadText(dir / "t.json"));
  EXPECT_EQ(j.at("trustworthy"), false);
  EXPECT_EQ(j.at("model_margin").at("tuned").at("inside"), true);
  const nlohmann::json& grid = j.at("model_margin").at("grid");
  ASSERT_EQ(grid.size(), 2u);
  EXPECT_EQ(grid.at(0).at("check").at("inside"), true);
  EXPECT_EQ(grid.at(1).at("amplitude_scale"), 1.3);
  EXPECT_EQ(grid.at(1).at("check").at("inside"), false);
  EXPECT_LT(grid.at(1).at("check").at("parameters").at("b").at("margin_upper").get<double>(), 1.4);
  EXPECT_EQ(j.at("margin_constraint").at("in_search"), false);  // --dead-zone-only: no search
  // A safety factor below 1 is refused by its flag's name.
  const Outcome s = Bumpless(dir, "tune " + WithModel(dir, 140.0) + " --margin-safety 0.5");
  EXPECT_EQ(s.status, 2) << s.err;
  EXPECT_THAT(s.err, HasSubstr("--margin-safety: must be a finite number >= 1 (got 0.5)"));
}

}  // namespace
}  // namespace bumpless::app
