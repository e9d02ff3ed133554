// Tuner (issue 5): the dead-zone-only search, joint tuning over a stiffness grid, determinism
// across thread counts, invalid options and infeasible problems, the C-callback error path.
#include "bumpless/optim/tuner.h"

#include <cmath>
#include <cstdio>
#include <map>
#include <optional>
#include <stdexcept>
#include <string>

#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include "bumpless/core/model_margin.h"
#include "bumpless/core/validation.h"
#include "robustness_test_util.h"

namespace bumpless::optim {
namespace {

using ::testing::HasSubstr;

// Two searches evaluated the same points in the same order with the same results, bit for bit.
void ExpectSameHistory(const TuneResult& a, const TuneResult& b) {
  ASSERT_EQ(a.history.size(), b.history.size());
  for (std::size_t i = 0; i < a.history.size(); ++i) {
    EXPECT_EQ(a.history[i].x, b.history[i].x) << i;
    EXPECT_EQ(a.history[i].objective, b.history[i].objective) << i;
    EXPECT_EQ(a.history[i].max_violation, b.history[i].max_violation) << i;
  }
}

// The plant step of the independent re-checks: the base scenario's own 10 us, five times finer
// than the tuner's 100 us. Peaks differ by ~1e-4 N between the two on the default scenario.
constexpr double kFineStep = 10e-6;  // [s]

// Simulates `base` (with `k` and the gains of `c`) with one supplied width per phase.
SimulationResult SimulateWith(Scenario s, const std::vector<double>& widths, double plant_step) {
  s.switching.policy = SwitchPolicy::kSupplied;
  s.switching.supplied_widths = widths;
  s.simulation.plant_step = plant_step;
  return Simulate(s);
}

double SwitchBackPeak(const SimulationResult& r, int phase) {
  const std::optional<double> peak = bumpless::SwitchBackPeak(r.switches, phase);
  if (!peak) ADD_FAILURE() << "no complete switch back for phase " << phase;
  return peak.value_or(INFINITY);
}

TEST(TunerTest, DeadZoneOnlyWidthsAreFeasibleAndNearMinimal) {
  const Scenario base = DefaultScenario();
  TuneOptions o = DefaultTuneOptions(base);
  o.threads = 2;
  const DeadZoneSearchResult r = FindMinimalDeadZones(o);
  ASSERT_EQ(r.status, TuneStatus::kConverged) << r.message;
  ASSERT_EQ(r.dead_zones.size(), 2u);
  const double F_tol = base.switching.F_tol;
  std::vector<double> widths;
  for (const DeadZoneReport& d : r.dead_zones) {
    ASSERT_TRUE(d.minimal_found) << "phase " << d.phase;
    EXPECT_LE(d.peak_at_minimal, F_tol);
    EXPECT_GT(d.peak_below_minimal, F_tol);  // one control period shorter fails
    EXPECT_GT(d.minimal_width, 0.0);
    widths.push_back(d.minimal_width);
  }
  // Every switch back is within F_tol, with the tuner's step and with the base's finer one.
  for (double h : {o.plant_step, kFineStep}) {
    const SimulationResult sim = SimulateWith(base, widths, h);
    ASSERT_TRUE(sim.ok()) << sim.message;
    for (int p = 0; p < 2; ++p)
      EXPECT_LE(SwitchBackPeak(sim, p), F_tol) << "h " << h << " phase " << p;
  }
  // Near-minimal relative to the search's scan (tuner.h, WidthSearchOptions), with fresh runs
  // at the tuner's step (the other phase at its minimal width): no grid width below w_min starts
  // a feasible run of length margin, i.e. every grid width w_j < w_min has a grid width above
  // F_tol in [w_j, w_j + margin(w_j)]. The switch-back peak is not monotone in the width, so a
  // shorter width may be feasible without being settled: phase 0's peak (SimulateWith over a
  // 10 ms grid) is 0.981 N at 0.41 s, 0.483 N at 0.44 s, 0.962 N at 0.49 s, above F_tol from 0.50
  // to 0.54 s (1.061 N at 0.52 s), 0.990 N at 0.55 s; w_min = 0.548 s, and 0.9 w_min = 0.493 s
  // peaks at 0.988 N, inside the feasible window [0.41, 0.49] s, under 0.09 s wide against a
  // margin of 0.2 s. (Before the sampled law's nonlinear hold prediction for every model the same
  // bump peaked at 1.092 N at 0.52 s, above F_tol from 0.50 to 0.55 s, and 0.9 w_min was not
  // feasible; the window below it was there too, 0.994 N at 0.49 s.)
  const double grid = o.width_search.grid_step;
  for (int p = 0; p < 2; ++p) {
    const double w_min = widths[static_cast<std::size_t>(p)];
    std::map<long, double> peaks;  // grid index -> switch-back peak [N]
    const auto peak_at = [&](long j) {
      auto it = peaks.find(j);
      if (it == peaks.end()) {
        std::vector<double> at = widths;
        at[static_cast<std::size_t>(p)] = static_cast<double>(j) * grid;
        it = peaks.emplace(j, SwitchBackPeak(SimulateWith(base, at, o.plant_step), p)).first;
      }
      return it->second;
    };
    int unsettled = 0;  // grid widths below w_min that are feasible but do not start a run
    for (long j = 0; static_cast<double>(j) * grid < w_min - 0.5 * base.controller.Ts; ++j) {
      const double w = static_cast<double>(j) * grid;
      const double margin = std::max(o.width_search.settle_abs, o.width_search.settle_rel * w);
      bool broken = false;
      for (long i = j; !broken && static_cast<double>(i) * grid <= w + margin + 1e-9; ++i) {
        broken = peak_at(i) > F_tol;
      }
      EXPECT_TRUE(broken) << "phase " << p << ": grid width " << w << " s starts a feasible run";
      if (peak_at(j) <= F_tol) ++unsettled;
    }
    std::printf("phase %d: w_min %.3f s, %d feasible unsettled grid widths below it\n", p, w_min,
                unsettled);
  }
  // Settled: widths spread over [w_min, w_min + margin] stay feasible (off the search's samples).
  for (int p = 0; p < 2; ++p) {
    const double w = widths[static_cast<std::size_t>(p)];
    const double margin = std::max(o.width_search.settle_abs, o.width_search.settle_rel * w);
    for (double f : {0.07, 0.33, 0.61, 0.95}) {
      std::vector<double> longer = widths;
      longer[static_cast<std::size_t>(p)] = w + f * margin;
      EXPECT_LE(SwitchBackPeak(SimulateWith(base, longer, o.plant_step), p), F_tol)
          << "phase " << p << " width " << w + f * margin;
    }
  }
}

// The analytic dead zone is a sufficient width: on the default bench it must be feasible for
// every phase, and the minimal width found by simulation must not exceed it.
TEST(TunerTest, DeadZoneOnlyWidthsAreNoLongerThanTheAnalyticWidth) {
  const Scenario base = DefaultScenario();
  TuneOptions o = DefaultTuneOptions(base);
  o.threads = 2;
  const DeadZoneSearchResult r = FindMinimalDeadZones(o);
  ASSERT_EQ(r.status, TuneStatus::kConverged) << r.message;
  ASSERT_EQ(r.dead_zones.size(), 2u);
  for (const DeadZoneReport& d : r.dead_zones) {
    ASSERT_TRUE(d.analytic_feasible) << "ComputeAnalyticDeadZone reports infeasible for phase "
                                     << d.phase << ": " << d.analytic_detail;
    ASSERT_TRUE(d.minimal_found) << "phase " << d.phase;
    // One control period of slack: the switch happens at a control instant.
    EXPECT_LE(d.minimal_width, d.analytic_width + base.controller.Ts) << "phase " << d.phase;
  }
}

TEST(TunerTest, JointTuningOverThreeStiffnessesImprovesWithEveryConstraintMet) {
  const Scenario base = DefaultScenario();
  TuneOptions o = DefaultTuneOptions(base);
  o.grid.stiffness = {1000.0, 3000.0, 10000.0};
  o.solver.max_evaluations = 25;
  o.threads = 2;
  const TuneResult r = Tune(o);
  ASSERT_TRUE(r.ok()) << r.BriefReport();
  EXPECT_TRUE(r.initial_feasible) << r.BriefReport();
  EXPECT_LT(r.objective_best, 0.9 * r.objective_initial) << r.BriefReport();
  EXPECT_EQ(r.history.front().objective, r.objective_initial);
  EXPECT_EQ(r.evaluations, static_cast<int>(r.history.size()));
  EXPECT_LE(r.evaluations, o.solver.max_evaluations);
  EXPECT_EQ(r.seed, o.solver.seed);
  EXPECT_THAT(r.algorithm, HasSubstr("COBYLA"));
  ASSERT_EQ(r.scenarios.size(), 3u);
  ASSERT_EQ(r.dead_zones.size(), 6u);
  const double F_tol = base.switching.F_tol;
  for (const ScenarioReport& s : r.scenarios) {
    EXPECT_EQ(s.simulation_status, SimulationStatus::kCompleted) << s.simulation_message;
    EXPECT_LE(s.max_violation, 0.0) << "scenario " << s.index;
    EXPECT_LE(s.max_peak, F_tol);
    for (double p : s.settle_peaks) EXPECT_LE(p, F_tol);
    EXPECT_LE(s.peak_u, (1.0 - o.constraints.u_margin) * base.plant.u_max);
    EXPECT_LE(s.spectral_radius, o.constraints.max_spectral_radius);
    EXPECT_GT(s.spectral_radius, 0.0);
  }
  // Independent check at the base's 10 us plant step, with the tuned gains and widths.
  std::vector<double> widths(2, 0.0);
  for (const DeadZoneReport& d : r.dead_zones)
    widths[static_cast<std::size_t>(d.phase)] = d.tuned_width;
  for (const DeadZoneReport& d : r.dead_zones) EXPECT_LE(d.minimal_width, d.tuned_width + 1e-12);
  for (std::size_t i = 0; i < 3; ++i) {
    Scenario s = base;
    s.plant.k = o.grid.stiffness[i];
    s.controller = r.gains_after;
    const SimulationResult sim = SimulateWith(s, widths, kFineStep);
    ASSERT_TRUE(sim.ok()) << sim.message;
    // 0.5 % for the step change (the tuner's own check at 100 us is exact).
    for (int p = 0; p < 2; ++p)
      EXPECT_LE(SwitchBackPeak(sim, p), 1.005 * F_tol) << "k " << s.plant.k;
  }
}

TEST(TunerTest, SameSeedSameBitsWhateverTheThreadCount) {
  TuneOptions o = DefaultTuneOptions(DefaultScenario());
  o.grid.stiffness = {1000.0, 3000.0};
  o.variables = {o.variables[0], o.variables[3]};  // c1 and K_f
  o.solver.max_evaluations = 8;
  o.solver.starts = 2;
  o.solver.seed = 7;
  o.threads = 1;
  const TuneResult a = Tune(o);
  o.threads = 2;
  const TuneResult b = Tune(o);
  ExpectSameHistory(a, b);
  EXPECT_EQ(a.x_best, b.x_best);
  EXPECT_EQ(a.objective_best, b.objective_best);
  EXPECT_EQ(a.status, b.status);
  EXPECT_EQ(a.simulations, b.simulations);
  ASSERT_EQ(a.dead_zones.size(), b.dead_zones.size());
  for (std::size_t i = 0; i < a.dead_zones.size(); ++i) {
    EXPECT_EQ(a.dead_zones[i].tuned_width, b.dead_zones[i].tuned_width);
    EXPECT_EQ(a.dead_zones[i].peak, b.dead_zones[i].peak);
  }
  EXPECT_EQ(a.seed, 7u);
}

// Width-only candidates re-simulate from the checkpoints at t_ZM (COBYLA's first steps change
// one width at a time): the numbers must be those of a fresh evaluation from t = 0.
TEST(TunerTest, CheckpointedEvaluationsEqualFreshOnes) {
  TuneOptions o = DefaultTuneOptions(DefaultScenario());
  o.search_widths = false;
  o.variables = {{TunedParameter::kDeadZoneWidth, 0, 0.3, 1.2, 0.8, false},
                 {TunedParameter::kDeadZoneWidth, 1, 0.3, 1.2, 0.8, false}};
  o.solver.max_evaluations = 6;
  const TuneResult r = Tune(o);
  ASSERT_EQ(r.history.size(), 6u) << r.message;
  for (const EvaluationRecord& h : r.history) {
    const TuneResult fresh = EvaluatePoint(o, h.x);
    EXPECT_EQ(fresh.objective_best, h.objective) << h.index;
    EXPECT_EQ(fresh.max_violation_best, h.max_violation) << h.index;
  }
}

TEST(TunerTest, InvalidOptionsThrowNamingTheField) {
  const auto message = [](const TuneOptions& o) {
    try {
      Tune(o);
    } catch (const std::invalid_argument& e) {
      return std::string(e.what());
    }
    return std::string("no exception");
  };
  const TuneOptions good = DefaultTuneOptions(DefaultScenario());
  TuneOptions o = good;
  o.variables[1].lower = 200.0;  // c2 in [200, 150]
  EXPECT_THAT(message(o),
              HasSubstr("tune.variables[1].lower: must be <= upper (got 200 > 150) for c2"));
  o = good;
  o.variables[3].lower = 0.0;
  o.variables[3].log_scale = false;
  EXPECT_THAT(message(o),
              HasSubstr("tune.variables[3].lower: a gain must be > 0 1/s (got 0) for K_f"));
  o = good;
  o.variables[0].lower = -5.0;
  EXPECT_THAT(message(o),
              HasSubstr("tune.variables[0].lower: a gain must be > 0 1/s (got -5) for c1"));
  o = good;
  o.grid.stiffness.clear();
  EXPECT_THAT(message(o), HasSubstr("tune.grid.stiffness: must not be empty"));
  o = good;
  o.grid.amplitude_scale.clear();
  EXPECT_THAT(message(o), HasSubstr("tune.grid.amplitude_scale: must not be empty"));
  o = good;
  o.variables.push_back({TunedParameter::kDeadZoneWidth, -1, 0.0, 1.0, std::nullopt, false});
  EXPECT_THAT(message(o), HasSubstr("tune.search_widths: excludes width"));
  o = good;
  o.solver.max_evaluations = 0;
  EXPECT_THAT(message(o), HasSubstr("tune.solver.max_evaluations: must be >= 1"));
  o = good;
  o.constraints.model_margin_safety = 0.5;
  EXPECT_THAT(message(o),
              HasSubstr("tune.constraints.model_margin_safety: must be a finite number >= 1"));
  EXPECT_THROW(FindMinimalDeadZones(o), std::invalid_argument);
}

// Dead zones of at most 0.1 s cannot bring the switch-back peak below F_tol: a status, not an
// exception, and the message says which constraint fails where.
TEST(TunerTest, AnInfeasibleProblemIsAStatusWithAMessage) {
  TuneOptions o = DefaultTuneOptions(DefaultScenario());
  o.search_widths = false;
  o.variables = {{TunedParameter::kDeadZoneWidth, -1, 0.0, 0.1, std::nullopt, false}};
  o.width_search.max_width = 0.1;
  o.solver.max_evaluations = 10;
  o.threads = 2;
  const TuneResult r = Tune(o);
  EXPECT_EQ(r.status, TuneStatus::kInfeasible) << r.message;
  EXPECT_FALSE(r.ok());
  EXPECT_THAT(r.message, HasSubstr("no evaluated point satisfies every constraint"));
  EXPECT_THAT(r.message, HasSubstr("switch-back peak > F_tol on scenario 0 (k = 1000 N/m"));
  EXPECT_GT(r.max_violation_best, 0.0);
  ASSERT_EQ(r.dead_zones.size(), 2u);
  EXPECT_FALSE(r.dead_zones[0].minimal_found);
  const DeadZoneSearchResult s = FindMinimalDeadZones(o);
  EXPECT_EQ(s.status, TuneStatus::kInfeasible);
  EXPECT_THAT(s.message, HasSubstr("scenario 0 phase 0"));
}

// A run that ends before its dead zone (b = 1e8 N s/m on 5.9 kg: the plant's explicit RK4
// leaves the physical domain within the first period) searched no width: the status says so
// with the simulation's message, not "no width up to max_width keeps the switch-back peak".
TEST(TunerTest, ARunThatEndsBeforeItsDeadZoneIsAFailedSearchNotAnInfeasibleWidth) {
  Scenario base = DefaultScenario();
  base.plant.b = 1e8;
  TuneOptions o = DefaultTuneOptions(base);
  o.threads = 2;
  const DeadZoneSearchResult r = FindMinimalDeadZones(o);
  EXPECT_EQ(r.status, TuneStatus::kEvaluationFailed) << r.message;
  EXPECT_THAT(r.message, HasSubstr("the run ended before a dead zone, so no width was searched "
                                   "there (scenario 0: left the physical domain at t = "));
  EXPECT_THAT(r.message, ::testing::Not(HasSubstr("no width up to max_width")));
  EXPECT_EQ(r.simulations, 0);
  ASSERT_EQ(r.dead_zones.size(), 2u);
  for (const DeadZoneReport& z : r.dead_zones) {
    EXPECT_FALSE(z.minimal_found);
    EXPECT_THAT(z.analytic_detail,
                HasSubstr("the run ended before this dead zone: left the physical domain"));
  }
}

TEST(TunerTest, AnExceptionInAnEvaluationStopsNloptAndIsReported) {
  TuneOptions o = DefaultTuneOptions(DefaultScenario());
  o.search_widths = false;
  o.variables = {{TunedParameter::kDeadZoneWidth, -1, 0.3, 1.5, 1.0, false}};
  o.solver.max_evaluations = 20;
  int calls = 0;
  o.progress = [&calls](const TuneProgress& p) {
    ++calls;
    if (p.evaluations == 3) throw std::runtime_error("disk full");
    return true;
  };
  const TuneResult r = Tune(o);
  EXPECT_EQ(r.status, TuneStatus::kEvaluationFailed);
  EXPECT_THAT(r.message, HasSubstr("disk full"));
  EXPECT_EQ(r.evaluations, 3);
  EXPECT_EQ(calls, 3);

  o.progress = [](const TuneProgress& p) { return p.evaluations < 4; };
  const TuneResult c = Tune(o);
  EXPECT_EQ(c.status, TuneStatus::kCancelled) << c.message;
  EXPECT_EQ(c.evaluations, 4);
}

TEST(TunerTest, SampledLoopStabilityFlagsAnExcessiveForceGain) {
  // The continuous-time force law, whose sampled loop leaves the unit circle at K_f Ts ~ 3 (the
  // sampled-data law, the default since issue 14, decays as exp(-K_f Ts) per period at any K_f).
  Scenario base = DefaultScenario();
  base.controller.force.sampled_force_law = false;
  TuneOptions o = DefaultTuneOptions(base);
  o.search_widths = false;
  o.variables = {{TunedParameter::kKf, -1, 100.0, 10000.0, std::nullopt, true}};
  const TuneResult fine = EvaluatePoint(o, {1000.0});
  ASSERT_EQ(fine.scenarios.size(), 1u);
  // Default gains: the slowest pole is the residual mechanical mode, |z| about 0.992 per 1 ms
  // (damping b / (2 M_eff) of a few 1/s), well inside the unit circle.
  EXPECT_GT(fine.scenarios[0].spectral_radius, 0.95);
  EXPECT_LT(fine.scenarios[0].spectral_radius, 0.999);
  const TuneResult wild = EvaluatePoint(o, {6000.0});  // K_f Ts = 6: beyond the sampling limit
  EXPECT_GT(wild.scenarios[0].spectral_radius, 1.0);
  EXPECT_EQ(wild.status, TuneStatus::kInfeasible);
  EXPECT_FALSE(wild.ok());
  EXPECT_THAT(wild.message, HasSubstr("sampled loop unstable"));
  // Robust stability: a plant valve gain 10 % above the controllers' model destabilises the
  // default gains (the velocity feed-forward over-compensates: negative damping).
  o.constraints.valve_gain_factors = {0.9, 1.0, 1.1};
  const TuneResult robust = EvaluatePoint(o, {1000.0});
  EXPECT_GT(robust.scenarios[0].spectral_radius, 1.0);
  EXPECT_FALSE(robust.ok());
}

// The model-margin constraint (tuner.h, `margin`; issue 14). The short program (one 2 Hz force
// phase of 50 N at 50 mm) with the plant's b = 160 N s/m against the model's 100: the margin
// about the model at the scenario's gains is [0.1, 1.498] (model_margin.h), short of 1.6.
Scenario MismatchedB(double b_plant) {
  Scenario s = testing::ShortScenario();
  s.model = s.plant;
  s.plant.b = b_plant;
  return s;
}

// The whole margin (the check `bumpless tune` makes after the search) at `c` on `s`.
ModelMargin WholeMargin(const Scenario& s, const ControllerOptions& c,
                        const std::string& parameter) {
  ModelMarginOptions o;
  o.cycles = ProgramForceCycles(s.program);
  o.parameter = parameter;
  return ForceLoopModelMargin(s.model.value_or(s.plant), c, o);
}

// With a safety factor 1.25 the margin must reach 2.0. Without the constraint the search's
// first feasible points (K_f 1122 to 1354 1/s, seed 1) have margins short of 2 (1.498 at the
// scenario's K_f = 1000 1/s, 1.799 at 1295 1/s: model_margin_cli_test.cc).
TEST(TunerModelMarginTest, TheTunedGainsMarginCoversThePlantModelRatio) {
  const Scenario s = MismatchedB(160.0);
  ASSERT_FALSE(MarginCovers(WholeMargin(s, s.controller, "b"), 1.6, 1.6));
  TuneOptions o = DefaultTuneOptions(s);
  o.constraints.model_margin_safety = 1.25;
  o.solver.max_evaluations = 10;
  o.threads = 2;
  const TuneResult r = Tune(o);
  ASSERT_TRUE(r.ok()) << r.BriefReport();
  EXPECT_FALSE(r.initial_feasible);
  // One target: b on the base scenario (the grid's one scenario has the same model: left out).
  ASSERT_EQ(r.margins.size(), 1u);
  const MarginConstraintReport& m = r.margins[0];
  EXPECT_EQ(m.parameter, "b");
  EXPECT_EQ(m.scenario, -1);
  EXPECT_DOUBLE_EQ(m.ratio, 1.6);
  EXPECT_DOUBLE_EQ(m.required, 2.0);
  EXPECT_EQ(r.model_margin_safety, 1.25);
  EXPECT_TRUE(m.covered);
  EXPECT_TRUE(m.covered_anywhere);
  EXPECT_GE(m.upper, 2.0);
  // Independently: the whole scan at the tuned gains covers the requirement, and the check after
  // the search (CheckModelMargin) finds the tuned scenario inside.
  EXPECT_TRUE(MarginCovers(WholeMargin(s, r.gains_after, "b"), 2.0, 2.0));
  Scenario tuned = s;
  tuned.controller = r.gains_after;
  EXPECT_TRUE(CheckModelMargin(tuned).inside) << CheckModelMargin(tuned).message;
  // Every point the search judged feasible has a covering margin (the whole scan at its gains,
  // x = c1, c2, c3, K_f).
  ASSERT_EQ(r.variable_names, (std::vector<std::string>{"c1", "c2", "c3", "K_f"}));
  int feasible = 0, uncovered = 0;
  for (const EvaluationRecord& h : r.history) {
    ControllerOptions c = s.controller;
    c.position.c1 = h.x[0];
    c.position.c2 = h.x[1];
    c.position.c3 = h.x[2];
    c.force.K_f = h.x[3];
    const bool covers = MarginCovers(WholeMargin(s, c, "b"), 2.0, 2.0);
    uncovered += !covers;
    if (!h.feasible) continue;
    ++feasible;
    EXPECT_TRUE(covers) << "point " << h.index << " feasible with an uncovered margin";
  }
  EXPECT_GT(feasible, 0);
  EXPECT_GT(uncovered, 0);  // the constraint was active somewhere (the start, at least)
}

// A requirement no gains in the box reach: a status naming the parameter, the ratio and the best
// bound reached, and that bound is the whole scan's at the point named.
TEST(TunerModelMarginTest, NoGainsCoveringTheRatioIsReportedWithTheBestBoundReached) {
  const Scenario s = MismatchedB(160.0);
  TuneOptions o = DefaultTuneOptions(s);
  o.constraints.model_margin_safety = 3.0;  // required 4.8
  o.variables[3].upper = 1500.0;            // K_f <= 1500 1/s: b margin about 2 (header above)
  o.solver.max_evaluations = 6;
  o.threads = 2;
  const TuneResult r = Tune(o);
  EXPECT_EQ(r.status, TuneStatus::kInfeasible) << r.message;
  EXPECT_FALSE(r.ok());
  ASSERT_EQ(r.margins.size(), 1u);
  const MarginConstraintReport& m = r.margins[0];
  EXPECT_DOUBLE_EQ(m.required, 4.8);
  EXPECT_FALSE(m.covered);
  EXPECT_FALSE(m.covered_anywhere);
  EXPECT_LT(m.best_bound, 4.8);
  EXPECT_GT(m.best_bound, 1.0);
  EXPECT_THAT(r.message, HasSubstr("none of the 6 gains evaluated in the search box has a margin "
                                   "covering b / b_model = 1.6 (required 4.8, safety factor 3) "
                                   "on the base scenario"));
  EXPECT_THAT(r.message, HasSubstr("the best upper bound reached is"));
  // The best bound is that of the whole scan at the point reported, and no evaluated point had
  // a larger one.
  ASSERT_EQ(m.best_x.size(), o.variables.size());
  const TuneResult at = EvaluatePoint(o, m.best_x);
  Scenario best = s;
  best.controller = at.gains_after;
  EXPECT_EQ(WholeMargin(s, at.gains_after, "b").upper, m.best_bound);
  for (const EvaluationRecord& h : r.history) {
    const TuneResult e = EvaluatePoint(o, h.x);
    if (h.index > 2) break;  // a few (each costs a width search)
    EXPECT_LE(e.margins.at(0).upper, m.best_bound) << h.index;
  }
}

// Each grid stiffness is the model's too (BuildScenarioGrid), with its own margin: a target per
// distinct model, each covered at the tuned gains.
TEST(TunerModelMarginTest, EveryGridStiffnessIsAMarginTarget) {
  const Scenario s = MismatchedB(160.0);
  TuneOptions o = DefaultTuneOptions(s);
  o.grid.stiffness = {1000.0, 3000.0};
  o.solver.max_evaluations = 10;
  o.threads = 2;
  const TuneResult r = Tune(o);
  ASSERT_TRUE(r.ok()) << r.BriefReport();
  // The base (k 1000), grid scenario 0 (the same model: left out), grid scenario 1 (k 3000).
  ASSERT_EQ(r.margins.size(), 2u);
  EXPECT_EQ(r.margins[0].scenario, -1);
  EXPECT_EQ(r.margins[1].scenario, 1);
  EXPECT_EQ(r.margins[1].stiffness, 3000.0);
  const std::vector<Scenario> grid = BuildScenarioGrid(s, o.grid);
  for (const MarginConstraintReport& m : r.margins) {
    EXPECT_TRUE(m.covered) << m.scenario << ": " << m.message;
    const Scenario& at = m.scenario < 0 ? s : grid[static_cast<std::size_t>(m.scenario)];
    EXPECT_TRUE(MarginCovers(WholeMargin(at, r.gains_after, "b"), 1.6, 1.6)) << m.scenario;
  }
  Scenario stiff = grid[1];
  stiff.controller = r.gains_after;
  EXPECT_TRUE(CheckModelMargin(stiff).inside) << CheckModelMargin(stiff).message;
}

// A matched model (every ratio 1) adds no constraint: the search is the one without it, the same
// bits whether the scenario's [model] is absent or a copy of the plant.
TEST(TunerModelMarginTest, AMatchedModelAddsNoConstraint) {
  Scenario s = testing::ShortScenario();
  TuneOptions o = DefaultTuneOptions(s);
  o.grid.stiffness = {1000.0, 3000.0};
  o.solver.max_evaluations = 4;
  o.threads = 2;
  const TuneResult a = Tune(o);
  s.model = s.plant;
  o.base = s;
  o.constraints.model_margin_safety = 2.0;  // nothing to apply it to
  const TuneResult b = Tune(o);
  EXPECT_TRUE(a.margins.empty());
  EXPECT_TRUE(b.margins.empty());
  ExpectSameHistory(a, b);
  EXPECT_EQ(a.x_best, b.x_best);
}

// `bumpless tune`'s check after the search (CheckTunedModelMargin): the tuned scenario and every
// grid scenario, each against its own margin, the first outside named. b / b_model = 1.4 with
// the grid's force amplitudes x1 and x1.3: the scenario is inside its b margin ([0.1, 1.498] at
// the scenario's gains) and the x1.3 scenario outside its own (the larger cycle saturates the
// valve sooner), so the tuning is not trustworthy and grid scenario 1 is reported.
TEST(TunedMarginCheckTest, AGridScenarioOutsideItsMarginIsReported) {
  const Scenario s = MismatchedB(140.0);
  ScenarioGrid grid;
  grid.stiffness = {s.plant.k};
  grid.amplitude_scale = {1.0, 1.3};
  const TunedMarginCheck c = CheckTunedModelMargin(s, grid);
  EXPECT_TRUE(c.tuned.inside) << c.tuned.message;
  EXPECT_EQ(c.tuned.message, CheckModelMargin(s).message);
  // Independently: the whole b margin of each grid scenario at the gains, against 1.4.
  const std::vector<Scenario> built = BuildScenarioGrid(s, grid);
  ASSERT_EQ(c.grid.size(), built.size());
  ASSERT_EQ(c.grid.size(), 2u);
  for (std::size_t i = 0; i < built.size(); ++i) {
    EXPECT_EQ(c.grid[i].index, static_cast<int>(i));
    EXPECT_EQ(c.grid[i].grid.amplitude_scale, grid.amplitude_scale[i]);
    EXPECT_EQ(c.grid[i].check.inside,
              MarginCovers(WholeMargin(built[i], s.controller, "b"), 1.4, 1.4))
        << c.grid[i].check.message;
  }
  EXPECT_TRUE(c.grid[0].check.inside) << c.grid[0].check.message;
  EXPECT_FALSE(c.grid[1].check.inside) << c.grid[1].check.message;
  EXPECT_FALSE(c.trustworthy);
  EXPECT_EQ(c.first_outside, 1);
  EXPECT_EQ(c.outside, "grid scenario 1 (k = 1000 N/m, frequency x1, amplitude x1.3)");
  EXPECT_EQ(c.grid[1].name, c.outside);
  EXPECT_THAT(c.message, HasSubstr(c.outside + ": OUTSIDE the force loop's model-error margin"));
  EXPECT_THAT(c.message, HasSubstr("b / b_model = 1.4 OUTSIDE the margin"));

  // The x1 grid alone: every scenario inside, trustworthy, nothing named.
  grid.amplitude_scale = {1.0};
  const TunedMarginCheck inside = CheckTunedModelMargin(s, grid);
  EXPECT_TRUE(inside.trustworthy) << inside.message;
  EXPECT_EQ(inside.first_outside, std::nullopt);
  EXPECT_TRUE(inside.outside.empty());
  ASSERT_EQ(inside.grid.size(), 1u);
  EXPECT_TRUE(inside.grid[0].check.inside);

  // The tuned scenario outside (b / b_model = 1.6 at the scenario's gains) comes first, in its
  // own check's words.
  const TunedMarginCheck outside = CheckTunedModelMargin(MismatchedB(160.0), grid);
  EXPECT_FALSE(outside.trustworthy);
  EXPECT_EQ(outside.first_outside, -1);
  EXPECT_EQ(outside.outside, "the tuned scenario");
  EXPECT_FALSE(outside.tuned.inside);
  EXPECT_EQ(outside.message, outside.tuned.message);

  // An invalid grid is refused by its field's name.
  grid.stiffness = {0.0};
  try {
    CheckTunedModelMargin(s, grid);
    ADD_FAILURE() << "expected a FieldError";
  } catch (const FieldError& e) {
    EXPECT_EQ(e.path(), "tune.grid.stiffness[0]");
  }
}

// The one rule from dead zones to supplied widths (tune --out-bench and commissioning's tuned
// row): per phase, the largest width over the grid's scenarios, the minimal or the tuned one.
TEST(SuppliedWidthsTest, EachPhaseTakesItsLargestWidthOverTheScenarios) {
  const auto zone = [](int scenario, int phase, double minimal, double tuned) {
    DeadZoneReport d;
    d.scenario = scenario;
    d.phase = phase;
    d.minimal_width = minimal;
    d.tuned_width = tuned;
    return d;
  };
  // Scenario-major, as the searches report them; scenario 1 needs the wider zone in phase 0,
  // scenario 0 in phase 1 (and the tuned widths order the other way).
  const std::vector<DeadZoneReport> zones = {zone(0, 0, 0.10, 0.40), zone(0, 1, 0.30, 0.20),
                                             zone(1, 0, 0.25, 0.15), zone(1, 1, 0.05, 0.35)};
  EXPECT_EQ(SuppliedWidths(zones, 2, ReportedWidth::kMinimal), (std::vector<double>{0.25, 0.30}));
  EXPECT_EQ(SuppliedWidths(zones, 2, ReportedWidth::kTuned), (std::vector<double>{0.40, 0.35}));
  // A phase without a measured dead zone has no width: no widths at all, not a 0 s zone.
  EXPECT_EQ(SuppliedWidths(zones, 3, ReportedWidth::kMinimal), std::nullopt);
  EXPECT_EQ(SuppliedWidths({}, 0, ReportedWidth::kTuned), std::vector<double>{});
  // A report of a phase the program does not have names the report.
  try {
    SuppliedWidths(zones, 1, ReportedWidth::kTuned);
    ADD_FAILURE() << "expected a FieldError";
  } catch (const FieldError& e) {
    EXPECT_EQ(e.path(), "zones[1].phase");
  }
}

}  // namespace
}  // namespace bumpless::optim
