// bumpless::commissioning as a library (issue 12), the fast part: a failing verifier stops the
// pipeline on the repository's default log (data/logs/rig.csv, read here with the
// identification log reader: the library itself reads no file), invalid settings throw naming
// the field, the verification boxes around a bench, and the two verifiers. No apps code is
// linked. The whole pipeline: commissioning_pipeline_test.cc.
//
// The log's ground truth (data/logs/rig.toml): the default bench with k = 2500 N/m,
// b = 140 N s/m, ra = 0.9 x the bench rating, no dry friction; the bench the pipeline starts
// from is the default one (k = 1000 N/m, b = 100 N s/m), so the identification has to find it.
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <limits>
#include <stdexcept>
#include <memory>
#include <optional>
#include <stop_token>
#include <string>
#include <variant>
#include <vector>

#include <fmt/format.h>

#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include "bumpless/commissioning/boxes.h"
#include "bumpless/commissioning/commissioning.h"
#include "bumpless/commissioning/verification.h"
#include "bumpless/core/model_margin.h"
#include "bumpless/core/program.h"
#include "bumpless/core/simulator.h"
#include "bumpless/core/switch_floor.h"
#include "bumpless/core/thread_pool.h"
#include "bumpless/identification/log.h"
#include "bumpless/optim/simulation_check.h"
#include "commissioning_test_util.h"

namespace bumpless::commissioning {
namespace {

using testing::Criterion;
using ::testing::EndsWith;
using ::testing::HasSubstr;
using testing::kTrueB;
using testing::kTrueK;
using ::testing::Not;
using testing::RigLog;
using ::testing::StartsWith;

TEST(CommissioningTest, AFailingVerifierStopsThePipelineAtItsStep) {
  CommissioningOptions options;
  options.bench = DefaultScenario();
  int calls = 0;
  const Verifier broken = [&calls](const VerificationInput& in) -> VerificationReport {
    ++calls;
    EXPECT_EQ(in.scenario.switching.policy, SwitchPolicy::kAnalytic);
    EXPECT_NE(in.identification, nullptr);
    throw std::runtime_error("solver exploded");
  };
  std::vector<ProgressEvent> events;
  const CommissionRun run = RunCommissioning(
      options, RigLog(), broken, [&events](const ProgressEvent& e) { events.push_back(e); });
  EXPECT_EQ(calls, 1);
  ASSERT_EQ(run.failed_step(), CommissionStep::kVerify);
  EXPECT_EQ(run.steps[2].message, "verify: solver exploded");
  EXPECT_EQ(run.steps[3].state, StepState::kNotRun);
  EXPECT_EQ(run.steps[4].state, StepState::kNotRun);
  EXPECT_FALSE(run.ok());
  EXPECT_EQ(run.message(), "step \"verify\" failed: verify: solver exploded");
  // A start and an end event per step run, the last one the failure.
  ASSERT_EQ(events.size(), 6u);
  EXPECT_FALSE(events[4].finished);
  EXPECT_TRUE(events[5].finished);
  EXPECT_EQ(events[5].step, CommissionStep::kVerify);
  EXPECT_EQ(events[5].state, StepState::kFailed);
}

// A bench's explicit force law is kept (issue 14): [controller] sampled_force_law = false with a
// static valve reaches the later steps as the bench set it (step 3's input here), and step 1
// says what it costs; before, step 1 turned the sampled-data law on over it.
TEST(CommissioningTest, ABenchsContinuousTimeForceLawIsKeptAndNoted) {
  CommissioningOptions options;
  options.bench = DefaultScenario();
  options.bench.controller.force.sampled_force_law = false;
  std::optional<bool> seen;
  const Verifier recording = [&seen](const VerificationInput& in) -> VerificationReport {
    seen = in.scenario.controller.force.sampled_force_law;
    throw std::runtime_error("stop here");
  };
  const CommissionRun run = RunCommissioning(options, RigLog(), recording);
  ASSERT_EQ(run.failed_step(), CommissionStep::kVerify) << run.message();
  ASSERT_TRUE(seen.has_value());
  EXPECT_FALSE(*seen);
  EXPECT_FALSE(run.identified.controller.force.sampled_force_law);
  EXPECT_THAT(run.force_law_reason, StartsWith("continuous-time force law, as the bench sets it "
                                               "(controller.force.sampled_force_law = false"));
  EXPECT_THAT(run.steps[0].message, HasSubstr(run.force_law_reason));
  // The default bench (the sampled-data law): nothing to note.
  options.bench.controller.force.sampled_force_law = true;
  seen.reset();
  const CommissionRun sampled = RunCommissioning(options, RigLog(), recording);
  ASSERT_TRUE(seen.has_value());
  EXPECT_TRUE(*seen);
  EXPECT_TRUE(sampled.force_law_reason.empty()) << sampled.force_law_reason;
}

TEST(CommissioningTest, AStopRequestFailsTheStepRunningAndRunsNoOther) {
  CommissioningOptions options;
  options.bench = DefaultScenario();
  // On the heap: GCC 12 under -fsanitize=address reads a local stop_source's constructor
  // (_M_state(*this)) as a use of it uninitialised (-Wmaybe-uninitialized).
  const auto source = std::make_unique<std::stop_source>();
  source->request_stop();
  options.stop = source->get_token();
  const CommissionRun run = RunCommissioning(options, RigLog());
  ASSERT_EQ(run.failed_step(), CommissionStep::kIdentify);
  EXPECT_EQ(run.steps[0].message, "identify: cancelled");
  for (int i = 1; i < kCommissionStepCount; ++i) EXPECT_EQ(run.steps[i].state, StepState::kNotRun);
  EXPECT_FALSE(run.ok());

  // The verifier stops between its problems: no row after the request, `cancelled` set.
  VerificationInput input;
  input.scenario = DefaultScenario();
  input.stiffness_factors = {1.0};
  input.stop = source->get_token();
  const VerificationReport ipopt = IpoptVerification(input);
  EXPECT_TRUE(ipopt.cancelled);
  EXPECT_TRUE(ipopt.rows.empty());
  const VerificationReport simulated = SimulationCheck(input);
  EXPECT_TRUE(simulated.cancelled);
  EXPECT_TRUE(simulated.rows.empty());
  input.stop = {};
  EXPECT_FALSE(SimulationCheck(input).cancelled);
}

TEST(CommissioningTest, AStopRequestEndsTheRobustnessStudyOfStepTwoCancelled) {
  // Ctrl-C while step 2 runs (issue 18): the robustness study that ends it sees the stop at
  // once, step 2 fails "cancelled" and no later step runs. A stop in the middle of the study's
  // samples: RobustnessTest.AStopRequestEndsTheStudyAndTheSearchCancelled.
  CommissioningOptions options;
  options.bench = DefaultScenario();
  options.settings.robust_target = 0.4;
  options.settings.robust_samples = 200;  // minutes of runs, were they not cancelled
  const auto source = std::make_unique<std::stop_source>();  // heap: see the test above
  options.stop = source->get_token();
  double tune_seconds = -1.0;
  const CommissionRun run =
      RunCommissioning(options, RigLog(), DefaultVerifier(), [&](const ProgressEvent& e) {
        if (e.step == CommissionStep::kTune && !e.finished) source->request_stop();
        if (e.step == CommissionStep::kTune && e.finished) tune_seconds = e.elapsed;
      });
  ASSERT_EQ(run.failed_step(), CommissionStep::kTune);
  EXPECT_THAT(run.steps[1].message, HasSubstr("cancelled"));
  for (int i = 2; i < kCommissionStepCount; ++i) EXPECT_EQ(run.steps[i].state, StepState::kNotRun);
  ASSERT_TRUE(run.robustness.has_value());
  EXPECT_TRUE(run.robustness->cancelled);
  EXPECT_TRUE(run.robustness->used_widths.empty());
  EXPECT_EQ(run.robustness->message, "cancelled: a stop was requested");
  EXPECT_GE(tune_seconds, 0.0);
  EXPECT_LT(tune_seconds, 60.0);  // the dead-zone search only, not 200 rigs' study
}

// A run whose program has no force phase and a move faster than the default bench's position
// loop follows within 0.5 mm (20 mm in 0.12 s, |a_d| up to 10.4 m/s^2): the specification is
// not met, and every criterion not met states its cause, each cause once in the message
// (CriterionResult::cause). Built by hand from one simulation (no identification), so fast.
TEST(CommissioningTest, ASpecificationNotMetStatesEachCauseOnce) {
  CommissionRun run;
  run.program_scenario = DefaultScenario();
  run.program_scenario.program =
      Program{0.0, {HoldSegment{0.05}, MoveSegment{0.020, 0.12}, HoldSegment{0.15}}};
  run.program = Simulate(run.program_scenario);
  ASSERT_TRUE(run.program->ok()) << run.program->message;
  for (int i = 0; i < kCommissionStepCount; ++i) {
    run.steps.push_back({static_cast<CommissionStep>(i), StepState::kDone, {}});
  }
  run.verification.emplace();
  run.verification->rows.push_back(VerificationRow{"a bound", "", Verdict::kHolds, 0.0, "", ""});

  const std::vector<CriterionResult> spec = CheckSpecification(run);
  for (const char* what : {"switch-back peak", "position-to-force peak", "force tracking"}) {
    const CriterionResult& c = Criterion(spec, what);
    EXPECT_FALSE(c.evaluated) << what;
    EXPECT_THAT(c.cause, HasSubstr("no force phase")) << what;
  }
  const CriterionResult& position = Criterion(spec, "position tracking");
  ASSERT_TRUE(position.evaluated);
  ASSERT_FALSE(position.pass) << position.value << " mm";
  // Where the error peaks, from the logged rows (every control sample here): the cause names
  // that instant, after the move's acceleration.
  const TimeSeries& series = run.program->series;
  const std::vector<double>& t = series.column("t");
  const std::vector<double>& y = series.column("y");
  const std::vector<double>& y_d = series.column("y_d");
  const std::vector<double>& v = series.column("v");
  const std::vector<double>& v_d = series.column("v_d");
  std::size_t worst = 0;
  double rate = 0.0;  // max |v - v_d| over the logged rows [m/s]
  for (std::size_t i = 0; i < t.size(); ++i) {
    if (std::abs(y[i] - y_d[i]) > std::abs(y[worst] - y_d[worst])) worst = i;
    rate = std::max(rate, std::abs(v[i] - v_d[i]));
  }
  // The criterion's value is the max over every plant sub-step (core/metrics.h): at least the
  // logged rows' worst sample (no noise, no decimation: they are the plant's y at the control
  // instants), and above it by no more than the error moves within a period (1.37622 against
  // 1.37604 mm here).
  const double sample = 1e3 * std::abs(y[worst] - y_d[worst]);  // [mm]
  EXPECT_GE(position.value, sample);
  EXPECT_LE(position.value - sample, 1e3 * 2.0 * run.program_scenario.controller.Ts * rate)
      << position.value << " mm against the samples' " << sample << " mm";
  EXPECT_GT(t[worst], 0.05);
  EXPECT_LT(t[worst], 0.05 + 0.12 + 0.1) << "within the move or its look-back after it";
  EXPECT_THAT(position.cause, HasSubstr(fmt::format("at t = {:.4g} s", t[worst])));
  // The cause says what it names: the logged rows' worst error, which the criterion's sub-step
  // maximum is at least (before: "(y_d = ..., logged rows)", as if it were the criterion's).
  EXPECT_THAT(
      position.cause,
      StartsWith(fmt::format(
          "the largest error of the logged rows (every control instant; the criterion's "
          "maximum, over every plant sub-step, is at least this) is {:.4g} mm at t = {:.4g} "
          "s (y_d = {:.4g} mm), after the reference accelerated",
          sample, t[worst], 1e3 * y_d[worst])));
  EXPECT_THAT(position.cause, HasSubstr("|a_d| = "));
  EXPECT_THAT(position.cause, HasSubstr("c1 = 50, c2 = 50, c3 = 300 1/s sampled at Ts = 1 ms"));
  EXPECT_THAT(position.cause, HasSubstr("position_max_error"));
  EXPECT_THAT(position.cause, Not(HasSubstr("noise"))) << "the default bench has none";
  const CriterionResult& bounds = Criterion(spec, "no bound falsified");
  EXPECT_TRUE(bounds.pass);
  EXPECT_TRUE(bounds.cause.empty()) << bounds.cause;

  EXPECT_FALSE(run.ok());
  const std::string message = run.message();
  EXPECT_THAT(message, StartsWith("specification not met: not evaluated: every switch-back peak"));
  EXPECT_THAT(message, HasSubstr("; also: position tracking"));
  EXPECT_THAT(message, HasSubstr(position.cause));
  // The no-force-phase cause once, then "the same cause" for the two other criteria.
  const std::string no_force = Criterion(spec, "switch-back peak").cause;
  EXPECT_EQ(message.find(no_force), message.rfind(no_force));
  std::size_t same = 0;
  for (std::size_t at = message.find("the same cause"); at != std::string::npos;
       at = message.find("the same cause", at + 1)) {
    ++same;
  }
  EXPECT_EQ(same, 2u);
}

TEST(CommissioningTest, InvalidSettingsThrowNamingTheField) {
  const identification::Log empty;
  CommissioningOptions options;
  options.bench = DefaultScenario();
  const auto message = [&](const CommissioningOptions& o) {
    try {
      RunCommissioning(o, empty);
    } catch (const std::invalid_argument& e) {
      return std::string(e.what());
    }
    return std::string("no error");
  };
  CommissioningOptions twice = options;
  twice.settings.free = {"k", "b", "k"};
  EXPECT_EQ(message(twice), "settings.free[2]: listed twice");
  CommissioningOptions unknown = options;
  unknown.settings.free = {"k", "mass"};
  EXPECT_THAT(message(unknown), StartsWith("settings.free[1]: unknown parameter (expected one of"));
  CommissioningOptions none = options;
  none.settings.free = {};
  EXPECT_EQ(message(none), "settings.free: no free parameter");
  CommissioningOptions factor = options;
  factor.settings.verify_stiffness_factors = {1.0, 0.0};
  EXPECT_EQ(message(factor), "settings.verify_stiffness_factors[1]: must be > 0 (got 0)");
  CommissioningOptions threads = options;
  threads.threads = 0;
  EXPECT_THAT(message(threads), StartsWith("threads: must be in [1, "));
  EXPECT_THAT(message(threads), EndsWith(" per core) (got 0)"));
  threads.threads = MaxThreads() + 1;
  EXPECT_THAT(message(threads), EndsWith("(got " + std::to_string(MaxThreads() + 1) + ")"));
  CommissioningOptions bench = options;
  bench.bench.plant.M = -1.0;
  EXPECT_THAT(message(bench), HasSubstr("plant.M"));
}

TEST(CommissioningTest, StepOneTiesStaticToCoulombFrictionOnlyWhenFCIsFreeAndFSIsNot) {
  CommissionSettings s;
  // The settings' default is identification's one list, and so is identify's (cli tests).
  EXPECT_EQ(s.free, identification::DefaultShootingFree());
  // Step 1's plan is identify.h's, so the tie is decided there and carried to the estimator.
  EXPECT_TRUE(PlanStepOne(DefaultScenario(), s).tied);
  EXPECT_TRUE(PlanStepOne(DefaultScenario(), s).shooting.static_equals_coulomb);
  s.free = {"k", "b", "F_C", "F_S", "ra"};
  EXPECT_FALSE(PlanStepOne(DefaultScenario(), s).shooting.static_equals_coulomb);
  s.free = {"k", "b", "ra"};
  EXPECT_FALSE(PlanStepOne(DefaultScenario(), s).shooting.static_equals_coulomb);
  EXPECT_EQ(PlanStepOne(DefaultScenario(), s).shooting.initial.k, DefaultPlant().k);
  EXPECT_EQ(PlanStepOne(DefaultScenario(), s).free, s.free);
}

// ---------------------------------------------------------------------------------------------
// The valve the commissioning assumed or identified (issue 17, deliver 4).

TEST(CommissionValveTest, SaysWhichValveConstantsAreAssumedFromTheBench) {
  PlantParams plant = DefaultPlant();
  const std::vector<std::string> load = {"k", "b", "F_C", "ra"};
  // The paper's static valve: no spool constant is used.
  CommissionValve v = ValveOf(plant, load, nullptr);
  EXPECT_EQ(v.model, ValveModel::kStatic);
  EXPECT_EQ(v.bandwidth.source, ValveConstantSource::kUnused);
  EXPECT_EQ(v.damping.source, ValveConstantSource::kUnused);
  EXPECT_FALSE(v.identified());
  EXPECT_EQ(v.Describe(), "static (no spool dynamics)");
  // A second-order spool on the bench, not free: both constants assumed from it.
  plant.valve = ValveModel::kSecondOrder;
  plant.valve_bandwidth = 120.0;
  plant.valve_damping = 0.7;
  v = ValveOf(plant, load, nullptr);
  EXPECT_EQ(v.model, ValveModel::kSecondOrder);
  EXPECT_EQ(v.bandwidth.source, ValveConstantSource::kBench);
  EXPECT_EQ(v.bandwidth.value, 120.0);
  EXPECT_EQ(v.damping.source, ValveConstantSource::kBench);
  EXPECT_TRUE(std::isnan(v.bandwidth.ci_lower));
  EXPECT_EQ(v.Describe(),
            "second_order: f_v = 120 Hz (assumed from the bench), zeta_v = 0.7 (assumed from the "
            "bench)");
  // Free, but no usable estimate (step 1 failed or did not run): never called identified.
  std::vector<std::string> free = load;
  free.push_back("valve_bandwidth");
  v = ValveOf(plant, free, nullptr);
  EXPECT_EQ(v.bandwidth.source, ValveConstantSource::kIdentificationFailed);
  EXPECT_EQ(v.bandwidth.value, 120.0);
  EXPECT_FALSE(v.identified());
  EXPECT_THAT(v.Describe(), HasSubstr("f_v = 120 Hz (not identified (step identify failed)"));
  // A first-order spool has no damping.
  plant.valve = ValveModel::kFirstOrder;
  v = ValveOf(plant, load, nullptr);
  EXPECT_EQ(v.damping.source, ValveConstantSource::kUnused);
  EXPECT_EQ(v.Describe(), "first_order: f_v = 120 Hz (assumed from the bench)");
}

TEST(CommissionValveTest, TheRunReportsTheBenchValveWhenStepOneFails) {
  // An empty log: identification fails; the run still says which valve the bench assumed.
  CommissioningOptions options;
  options.bench = DefaultScenario();
  options.bench.plant.valve = ValveModel::kSecondOrder;
  options.bench.plant.valve_bandwidth = 150.0;
  options.settings.free = {"k", "b", "F_C", "ra", "valve_bandwidth"};
  identification::Log log = RigLog();  // its first 50 samples: too few to identify
  for (std::vector<double>* c : {&log.t, &log.u, &log.y, &log.v, &log.p1, &log.p2, &log.F}) {
    if (!c->empty()) c->resize(50);
  }
  if (!log.line.empty()) log.line.resize(50);
  const CommissionRun run = RunCommissioning(options, log);
  EXPECT_EQ(run.failed_step(), CommissionStep::kIdentify);
  EXPECT_EQ(run.valve.model, ValveModel::kSecondOrder);
  EXPECT_EQ(run.valve.bandwidth.source, ValveConstantSource::kIdentificationFailed);
  EXPECT_EQ(run.valve.damping.source, ValveConstantSource::kBench);
  EXPECT_EQ(run.valve.bandwidth.value, 150.0);
}

// ---------------------------------------------------------------------------------------------
// Boxes and verifiers.

Scenario IdentifiedBench() {
  Scenario s = DefaultScenario();
  s.plant.k = kTrueK;
  s.plant.b = kTrueB;
  s.model = s.plant;
  return s;
}

TEST(BoxesAroundBenchTest, CoverTheStiffnessRangeAndTheResidualStateWithTheSoundBudget) {
  const Scenario s = IdentifiedBench();
  const BenchBoxes boxes = BoxesAroundBench(s, {0.8, 1.0, 1.25});
  // The default program holds its two force phases at 50 mm and 20 mm: a sampled box at each
  // (the chambers' volumes differ), one paper box for both (M, b are the plant's anywhere).
  ASSERT_EQ(ForcePhasePositions(s.program), (std::vector<double>{0.050, 0.020}));
  ASSERT_EQ(boxes.residual.size(), 3u);
  EXPECT_EQ(boxes.residual[0].model, ResidualModelKind::kSampled);
  EXPECT_EQ(boxes.residual[0].phases, std::vector<int>{0});
  EXPECT_EQ(boxes.residual[1].model, ResidualModelKind::kSampled);
  EXPECT_EQ(boxes.residual[1].phases, std::vector<int>{1});
  EXPECT_EQ(boxes.residual[1].y_sp, std::vector<double>{0.020});
  EXPECT_EQ(boxes.residual[2].model, ResidualModelKind::kPaper);
  EXPECT_EQ(boxes.residual[2].phases, (std::vector<int>{0, 1}));
  EXPECT_THAT(boxes.residual[1].box.name, HasSubstr("dead zone 2 (y_sp = 0.02 m)"));
  EXPECT_THAT(boxes.residual[2].box.name, HasSubstr("dead zones 1, 2 (y_sp = 0.05, 0.02 m)"));
  // The second phase's box is not the first's.
  EXPECT_NE(boxes.residual[0].box.M.lo, boxes.residual[1].box.M.lo);
  for (const BenchResidualBox& r : boxes.residual) {
    const optim::ResidualBox& box = r.box;
    const ResidualModelKind kind = r.model;
    ASSERT_FALSE(r.y_sp.empty());
    const double y_sp = r.y_sp.front();
    EXPECT_DOUBLE_EQ(box.k.lo, 0.8 * kTrueK);
    EXPECT_DOUBLE_EQ(box.k.hi, 1.25 * kTrueK);
    EXPECT_EQ(box.y0.lo, -kResidualPositionHalfWidth);
    EXPECT_EQ(box.v0.hi, kResidualVelocityHalfWidth);
    EXPECT_EQ(box.eps_F.lo, 0.0);
    EXPECT_EQ(box.eps_F.hi, s.switching.eps_F);
    // The tolerances reserve the force error eps_F (SwitchBackBudget), so they are below the
    // ones of a budget without it.
    const ResidualTolerances with = optim::TolerancesOverStiffness(
        *s.model, s.controller, kind, box.k, y_sp, s.switching.F_tol, s.switching.eps_F);
    const ResidualTolerances without = optim::TolerancesOverStiffness(
        *s.model, s.controller, kind, box.k, y_sp, s.switching.F_tol, 0.0);
    EXPECT_EQ(box.eps_y, with.eps_y);
    EXPECT_EQ(box.eps_v, with.eps_v);
    EXPECT_LT(box.eps_y, without.eps_y);
    const optim::LoadHull hull = optim::ResidualLoadHull(*s.model, s.controller, kind, box.k, y_sp);
    EXPECT_EQ(box.M.lo, hull.M.lo);
    EXPECT_EQ(box.b.hi, hull.b.hi);
  }
  EXPECT_EQ(boxes.peak_gains.e_F.hi, kPeakGainForceError);
  EXPECT_EQ(boxes.peak_gains.k.lo, boxes.residual[0].box.k.lo);
  // Factors above 1 only: the range still contains k_hat.
  EXPECT_DOUBLE_EQ(BoxesAroundBench(s, {1.5, 2.0}).peak_gains.k.lo, kTrueK);
  EXPECT_THROW(BoxesAroundBench(s, {1.0, -1.0}), std::invalid_argument);
}

TEST(BoxesAroundBenchTest, TwoForcePhasesAtOnePositionShareTheirBoxes) {
  Scenario s = IdentifiedBench();
  for (Segment& segment : s.program.segments) {  // the second phase at the first's 50 mm
    if (auto* m = std::get_if<MoveSegment>(&segment); m != nullptr && m->target == 0.020) {
      m->target = 0.050;
    }
  }
  ASSERT_EQ(ForcePhasePositions(s.program), (std::vector<double>{0.050, 0.050}));
  const BenchBoxes boxes = BoxesAroundBench(s, {0.8, 1.0, 1.25});
  ASSERT_EQ(boxes.residual.size(), 2u);
  for (const BenchResidualBox& r : boxes.residual) {
    EXPECT_EQ(r.phases, (std::vector<int>{0, 1}));
    EXPECT_EQ(r.y_sp, std::vector<double>{0.050});
  }
  // The first phase's boxes are those of the default program.
  const BenchBoxes two = BoxesAroundBench(IdentifiedBench(), {0.8, 1.0, 1.25});
  EXPECT_EQ(boxes.residual[0].box.M.lo, two.residual[0].box.M.lo);
  EXPECT_EQ(boxes.residual[0].box.eps_y, two.residual[0].box.eps_y);
}

TEST(SimulationCheckTest, HoldsTheAnalyticDeadZoneAndFalsifiesNoDeadZone) {
  VerificationInput in;
  in.scenario = IdentifiedBench();
  in.scenario.model.reset();
  in.stiffness_factors = {1.0, 1.5};
  const VerificationReport ok = SimulationCheck(in);
  EXPECT_EQ(ok.method, kSimulationCheckMethod);
  ASSERT_EQ(ok.rows.size(), 4u);  // per force phase: the switch back, then the switch to force
  for (const VerificationRow& r : ok.rows) {
    EXPECT_EQ(r.verdict, Verdict::kHolds) << r.bound;
    EXPECT_GT(r.margin, 0.0);
    EXPECT_EQ(r.starts, 2);
    EXPECT_EQ(r.converged, 2);
    EXPECT_EQ(r.margin_unit, "N");
  }
  // The same with one thread: results do not depend on the thread count.
  in.threads = 1;
  const VerificationReport one = SimulationCheck(in);
  for (std::size_t i = 0; i < ok.rows.size(); ++i) EXPECT_EQ(one.rows[i].margin, ok.rows[i].margin);
  // A deliberately wrong bound: no dead zone at all (the naive policy, the paper's Fig. 3
  // problem) must be falsified.
  in.scenario.switching.policy = SwitchPolicy::kNaive;
  const VerificationReport wrong = SimulationCheck(in);
  ASSERT_EQ(wrong.rows.size(), 4u);
  for (std::size_t i = 0; i < 2; ++i) {  // the switch-back rows
    const VerificationRow& r = wrong.rows[i];
    EXPECT_EQ(r.verdict, Verdict::kFalsified) << r.bound;
    EXPECT_LT(r.margin, 0.0);
    EXPECT_THAT(r.worst_case, HasSubstr("k = "));
  }
}

// Issue 14 ("both switching directions are measured and judged against F_tol, in compare,
// tune, verify and commission"): commission's own simulation check judges every switch to force
// too, by the rule of bumpless/core/switch_floor.h: its peak above its hold-ripple floor.
TEST(SimulationCheckTest, JudgesEverySwitchToForceAboveItsHoldRippleFloor) {
  VerificationInput in;
  in.scenario = IdentifiedBench();
  in.scenario.model.reset();
  in.stiffness_factors = {1.0, 1.5};
  const double F_tol = in.scenario.switching.F_tol;
  const int phases = CountForcePhases(in.scenario.program);
  // The direct runs of the cases: per phase, the largest peak - floor and the largest raw peak.
  std::vector<double> excess(static_cast<std::size_t>(phases), -INFINITY), raw = excess;
  for (double f : in.stiffness_factors) {
    Scenario s = in.scenario;
    s.plant.k *= f;
    const SimulationResult r = Simulate(s);
    ASSERT_TRUE(r.ok()) << r.message;
    for (const SwitchEvent& e : r.switches) {
      if (e.to != Mode::kForce) continue;
      ASSERT_TRUE(e.window_complete);
      const auto p = static_cast<std::size_t>(e.phase);
      excess[p] = std::max(excess[p], e.peak_force_deviation - e.hold_ripple_floor);
      raw[p] = std::max(raw[p], e.peak_force_deviation);
    }
  }
  const VerificationReport report = SimulationCheck(in);
  ASSERT_EQ(report.rows.size(), static_cast<std::size_t>(2 * phases));
  bool raw_over = false;
  for (int p = 0; p < phases; ++p) {
    const VerificationRow& row = report.rows[static_cast<std::size_t>(phases + p)];
    EXPECT_THAT(row.bound, HasSubstr("force phase " + std::to_string(p + 1) +
                                     ": switch-to-force peak - hold-ripple floor"));
    EXPECT_EQ(row.margin_unit, "N");
    EXPECT_EQ(row.starts, 2);
    EXPECT_EQ(row.converged, 2);
    EXPECT_EQ(row.margin, F_tol - excess[static_cast<std::size_t>(p)]) << row.bound;
    EXPECT_EQ(row.verdict, Verdict::kHolds) << row.bound;
    raw_over = raw_over || raw[static_cast<std::size_t>(p)] > F_tol;
  }
  // Not trivial: a raw peak above F_tol that the floor accounts for (the default program's 2 Hz
  // phase accelerates the load near its resonance).
  EXPECT_TRUE(raw_over);
  // And a switch to force that does add a bump is falsified: the continuous-time force law
  // without the bumpless start (e_F ~ -2.5 N per m/s^2 of load acceleration, switch_floor.h).
  in.scenario.controller.force.sampled_force_law = false;
  in.scenario.switching.force_start_periods = 0.0;
  const VerificationReport bumped = SimulationCheck(in);
  ASSERT_EQ(bumped.rows.size(), static_cast<std::size_t>(2 * phases));
  bool falsified = false;
  for (int p = 0; p < phases; ++p) {
    const VerificationRow& row = bumped.rows[static_cast<std::size_t>(phases + p)];
    falsified = falsified || row.verdict == Verdict::kFalsified;
    if (row.verdict == Verdict::kFalsified) {
      EXPECT_LT(row.margin, 0.0) << row.bound;
    }
  }
  EXPECT_TRUE(falsified);
}

// Issue 17, deliver 5: the simulation checks run the plant with its servo-valve.
Scenario ValvedBench(double f_v) {
  Scenario s = IdentifiedBench();
  s.model.reset();
  s.plant.valve = ValveModel::kSecondOrder;
  s.plant.valve_bandwidth = f_v;
  s.plant.valve_damping = 0.7;
  return s;
}

/// The switch-back peak of phase `phase` of a run [N] (NaN without one).
double SwitchBackPeak(const SimulationResult& r, int phase) {
  for (const SwitchEvent& e : r.switches) {
    if (e.to == Mode::kPosition && e.phase == phase) return e.peak_force_deviation;
  }
  return std::numeric_limits<double>::quiet_NaN();
}

TEST(SimulationCheckTest, AValvedBenchIsSimulatedWithItsSpool) {
  VerificationInput in;
  in.scenario = ValvedBench(150.0);
  in.scenario.switching.policy = SwitchPolicy::kAnalytic;
  in.scenario.switching.residual_model = ResidualModelKind::kSampled;
  in.stiffness_factors = {1.0};
  const VerificationReport valved = SimulationCheck(in);
  VerificationInput ideal = in;
  ideal.scenario.plant.valve = ValveModel::kStatic;
  const VerificationReport static_valve = SimulationCheck(ideal);
  // The direct run of the same valved bench.
  const SimulationResult direct = Simulate(in.scenario);
  ASSERT_TRUE(direct.ok()) << direct.message;
  const int phases = CountForcePhases(in.scenario.program);
  ASSERT_EQ(valved.rows.size(), static_cast<std::size_t>(2 * phases));  // back, then to force
  for (int p = 0; p < phases; ++p) {
    const VerificationRow& row = valved.rows[static_cast<std::size_t>(p)];
    const double peak = SwitchBackPeak(direct, p);
    ASSERT_TRUE(std::isfinite(peak));
    EXPECT_EQ(row.margin, in.scenario.switching.F_tol - peak) << row.bound;
    EXPECT_NE(row.margin, static_valve.rows[static_cast<std::size_t>(p)].margin) << row.bound;
    EXPECT_THAT(row.worst_case, HasSubstr("second_order valve f_v = 150 Hz"));
    EXPECT_THAT(static_valve.rows[static_cast<std::size_t>(p)].worst_case,
                ::testing::Not(HasSubstr("valve")));
    std::printf(
        "dead zone %d: switch-back peak %.4g N with the 150 Hz valve, %.4g N static\n", p + 1,
        in.scenario.switching.F_tol - row.margin,
        in.scenario.switching.F_tol - static_valve.rows[static_cast<std::size_t>(p)].margin);
  }
  // The force history differs from the static valve's run too (not only the switch peaks).
  const SimulationResult ideal_run = Simulate(ideal.scenario);
  ASSERT_TRUE(ideal_run.ok());
  EXPECT_NE(direct.series.column("F"), ideal_run.series.column("F"));
}

TEST(SimulationCheckTest, VerifysGridSimulatesTheScenariosValve) {
  // optim::CheckAgainstSimulation (`bumpless verify`'s simulation check) on the valved bench.
  optim::SimulationCheckOptions o;
  o.scenario = ValvedBench(150.0);
  o.k = {kTrueK};
  o.zeta = {0.7};
  o.models = {ResidualModelKind::kSampled};
  const std::vector<optim::SimulationCheckRow> valved = optim::CheckAgainstSimulation(o);
  optim::SimulationCheckOptions ideal = o;
  ideal.scenario.plant.valve = ValveModel::kStatic;
  const std::vector<optim::SimulationCheckRow> static_valve = optim::CheckAgainstSimulation(ideal);
  ASSERT_EQ(valved.size(), 1u);
  ASSERT_TRUE(valved[0].measured) << valved[0].message;
  ASSERT_TRUE(static_valve[0].measured) << static_valve[0].message;
  // The same run by hand: the row's scenario with the valve.
  Scenario s = o.scenario;
  s.plant.k = kTrueK;
  s.plant.b = 2.0 * 0.7 * std::sqrt(kTrueK * s.plant.M);
  s.switching.policy = SwitchPolicy::kAnalytic;
  s.switching.residual_model = ResidualModelKind::kSampled;
  for (Segment& seg : s.program.segments) {
    if (auto* f = std::get_if<ForceSineSegment>(&seg)) f->amplitude *= valved[0].amplitude_scale;
  }
  const SimulationResult direct = Simulate(s);
  ASSERT_TRUE(direct.ok()) << direct.message;
  EXPECT_EQ(valved[0].peak, WorstSwitch(direct.switches, Mode::kPosition)->force_deviation);
  // The switches to force by their excess over the hold-ripple floor (core/switch_floor.h), as
  // compare and commission judge them; the row is within when both directions are.
  const std::optional<ToForceExcess> excess = WorstToForceExcess(direct);
  ASSERT_TRUE(excess);
  EXPECT_EQ(valved[0].peak_to_force, WorstSwitch(direct.switches, Mode::kForce)->force_deviation);
  EXPECT_EQ(valved[0].floor_to_force, excess->floor);
  EXPECT_EQ(valved[0].excess_to_force, excess->excess);
  // One switch's peak, floor and excess (verify's row): the one with the largest excess.
  EXPECT_EQ(valved[0].excess_switch, excess->index);
  EXPECT_EQ(valved[0].excess_switch_peak, excess->peak);
  EXPECT_EQ(valved[0].excess_switch_peak - valved[0].floor_to_force, valved[0].excess_to_force);
  EXPECT_EQ(direct.switches.at(static_cast<std::size_t>(excess->index)).peak_force_deviation,
            valved[0].excess_switch_peak);
  EXPECT_LE(valved[0].excess_switch_peak, valved[0].peak_to_force);
  EXPECT_GT(valved[0].floor_to_force, 0.0);
  EXPECT_EQ(valved[0].within(),
            valved[0].peak <= valved[0].F_tol && excess->excess <= valved[0].F_tol);
  EXPECT_NE(valved[0].peak, static_valve[0].peak);
  EXPECT_NE(valved[0].widths, static_valve[0].widths);
  std::printf(
      "verify's simulation check at k = %.0f N/m: switch-back peak %.4g N with the "
      "150 Hz valve, %.4g N static; widths %.4g s vs %.4g s\n",
      kTrueK, valved[0].peak, static_valve[0].peak, valved[0].widths.front(),
      static_valve[0].widths.front());
}

// A simulation-check row is within when its switch-back peak and its switches' to force excess
// over their floor are: a to-force peak 1.5 F_tol above its floor is not, one 0.999 F_tol above
// it is, however large the peak itself.
TEST(SimulationCheckTest, ARowJudgesTheSwitchToForceByItsExcessOverItsFloor) {
  optim::SimulationCheckRow row;
  row.measured = true;
  row.F_tol = 1.0;
  row.peak = 0.5;
  row.floor_to_force = 2.5;
  row.peak_to_force = 2.5 + 0.999;
  row.excess_to_force = 0.999;
  EXPECT_TRUE(row.within());
  row.peak_to_force = 2.5 + 1.5;
  row.excess_to_force = 1.5;
  EXPECT_FALSE(row.within());
  row.excess_to_force = 0.5;
  row.peak = 1.001;  // the switch back has no floor
  EXPECT_FALSE(row.within());
  row.peak = 0.5;
  row.measured = false;
  EXPECT_FALSE(row.within());
}

// Step 3's force-loop margins at every verified stiffness (issue 14 leftovers): the verified
// load is the identified one with k = factor k_hat, and the margin moves with k. On the
// identified bench (k_hat = 2500 N/m, b = 140 N s/m) the b margin's upper end is 2.425 at k_hat
// and 1.575 at 0.1 k_hat (measured; 1.751 at 0.3, 2.5 at 1.25), so a damping identified to
// [0.6, 1.65] x its estimate is covered at k_hat and not at 0.1 k_hat: the criterion of the
// verified stiffnesses fails while the identified stiffness's passes.
TEST(CommissionMarginTest, EveryVerifiedStiffnessIsJudgedAndOneOutsideFails) {
  Scenario s = IdentifiedBench();
  s.model.reset();  // the commissioned scenario: the controllers know the identified load
  identification::IdentificationResult id;
  identification::ParameterEstimate k, b, fixed;
  k.name = "k";
  k.free = true;
  k.value = kTrueK;
  k.ci_lower = 0.99 * kTrueK;
  k.ci_upper = 1.01 * kTrueK;
  b.name = "b";
  b.free = true;
  b.value = kTrueB;
  b.ci_lower = 0.6 * kTrueB;
  b.ci_upper = 1.65 * kTrueB;
  fixed.name = "M";  // not free: no margin
  fixed.value = s.plant.M;
  id.parameters = {k, b, fixed};
  const std::vector<double> factors = {0.1, 1.0, 1.25};

  // The stiffness cases are the simulation check's: k = factor k_hat, nothing else changed.
  const std::vector<Scenario> cases = StiffnessCases(s, factors);
  ASSERT_EQ(cases.size(), 3u);
  for (std::size_t i = 0; i < cases.size(); ++i) {
    EXPECT_EQ(cases[i].plant.k, factors[i] * kTrueK);
    EXPECT_FALSE(cases[i].model.has_value());
    EXPECT_EQ(cases[i].plant.b, s.plant.b);
  }

  const std::vector<CommissionMargin> identified = CommissionModelMargins(s, id);
  ASSERT_EQ(identified.size(), 2u);  // k and b, in the identification's order
  const std::vector<StiffnessMargins> verified = StiffnessCaseMargins(s, id, factors);
  ASSERT_EQ(verified.size(), 3u);
  for (std::size_t i = 0; i < verified.size(); ++i) {
    EXPECT_EQ(verified[i].factor, factors[i]);
    EXPECT_EQ(verified[i].stiffness, factors[i] * kTrueK);
    ASSERT_EQ(verified[i].margins.size(), 2u);
    for (const CommissionMargin& m : verified[i].margins) {
      EXPECT_TRUE(m.margin.nominal_passes) << factors[i] << " " << m.margin.parameter;
    }
  }
  // At k_hat the one formula gives the identified stiffness's margins, bit for bit.
  for (std::size_t j = 0; j < 2; ++j) {
    EXPECT_EQ(verified[1].margins[j].margin.upper, identified[j].margin.upper);
    EXPECT_EQ(verified[1].margins[j].used, identified[j].used);
  }
  // b at 0.1 k_hat: the margin ends below the interval's upper end. Independently, the whole
  // margin about that plant.
  const CommissionMargin& soft = verified[0].margins[1];
  EXPECT_EQ(soft.margin.parameter, "b");
  ModelMarginOptions o;
  o.cycles = ProgramForceCycles(s.program);
  o.parameter = "b";
  const ModelMargin direct = ForceLoopModelMargin(cases[0].plant, s.controller, o);
  EXPECT_EQ(soft.margin.upper, direct.upper);
  EXPECT_LT(direct.upper, 1.65);
  EXPECT_FALSE(soft.covered);
  EXPECT_GT(soft.used, 1.0);
  for (const CommissionMargin& m : identified) EXPECT_TRUE(m.covered) << m.margin.message;
  for (std::size_t i = 1; i < verified.size(); ++i) {
    for (const CommissionMargin& m : verified[i].margins) {
      EXPECT_TRUE(m.covered) << factors[i] << ": " << m.margin.message;
    }
  }

  // The specification: the identified stiffness passes, the verified stiffnesses fail, and
  // the value is the largest share used over them.
  CommissionRun run;
  run.verification = VerificationReport{};
  run.model_margins = identified;
  run.verified_margins = verified;
  const std::vector<CriterionResult> spec = CheckSpecification(run);
  const CriterionResult& at_k_hat = testing::Criterion(spec, "covers the 95 % interval");
  EXPECT_TRUE(at_k_hat.evaluated);
  EXPECT_TRUE(at_k_hat.pass);
  const CriterionResult& at_every = testing::Criterion(spec, "at every verified stiffness");
  EXPECT_TRUE(at_every.evaluated);
  EXPECT_FALSE(at_every.pass);
  EXPECT_EQ(at_every.value, soft.used);
  EXPECT_EQ(at_every.limit, 1.0);
  // Without the soft case every verified stiffness covers: it passes.
  run.verified_margins = StiffnessCaseMargins(s, id, {1.0, 1.25});
  EXPECT_TRUE(testing::Criterion(CheckSpecification(run), "at every verified stiffness").pass);
  // Before step 3 ran: not evaluated.
  run.verification.reset();
  EXPECT_FALSE(
      testing::Criterion(CheckSpecification(run), "at every verified stiffness").evaluated);
}

TEST(IpoptVerificationTest, TheBoxesCoverAnIdentifiedValveBandwidth) {
  // BoxesAroundBench over a bandwidth range: the sampled box's (M, b) hull and tolerances are
  // those of the k x f_v grid, wider than at the bench's one bandwidth.
  const Scenario s = ValvedBench(150.0);
  const optim::Range f{135.0, 165.0};
  const BenchBoxes plain = BoxesAroundBench(s, {0.8, 1.0, 1.25});
  const BenchBoxes over = BoxesAroundBench(s, {0.8, 1.0, 1.25}, f);
  const double y_sp = ForcePhasePositions(s.program).front();
  const optim::Range k = over.residual[0].box.k;
  const optim::LoadHull hull =
      optim::ResidualLoadHull(s.plant, s.controller, ResidualModelKind::kSampled, k, y_sp, 5, f);
  EXPECT_EQ(over.residual[0].box.M.lo, hull.M.lo);
  EXPECT_EQ(over.residual[0].box.M.hi, hull.M.hi);
  EXPECT_LE(over.residual[0].box.M.lo, plain.residual[0].box.M.lo);
  EXPECT_GE(over.residual[0].box.M.hi, plain.residual[0].box.M.hi);
  EXPECT_THAT(over.residual[0].box.name, HasSubstr("identified load and valve"));
  EXPECT_THROW(BoxesAroundBench(IdentifiedBench(), {1.0}, f), std::invalid_argument);
  // The verifier on it: the corrected T_res bound holds on the valved box.
  optim::VerifierOptions options;
  options.starts = 2;
  const optim::ConvergenceVerification v = optim::VerifyConvergenceBound(
      over.residual[0].box, optim::CorrectedClosedFormBound(), options);
  EXPECT_EQ(v.verdict, Verdict::kHolds) << v.message;
  // No interval without a free, identified bandwidth.
  EXPECT_FALSE(IdentifiedValveBandwidth(nullptr).has_value());
}

TEST(IpoptVerificationTest, TheBoundsHoldOnTheBoxesAroundTheIdentifiedLoad) {
  VerificationInput in;
  in.scenario = IdentifiedBench();
  in.stiffness_factors = {0.8, 1.0, 1.25};
  const VerificationReport r = IpoptVerification(in);
  // T_res (sampled at each force phase's position, paper), the peak gains, then the
  // simulation-check rows: per dead zone its switch back, per force phase its switch to force.
  ASSERT_EQ(r.rows.size(), 8u);
  // The method says what is checked, both directions of the simulation check included.
  EXPECT_THAT(r.method, HasSubstr("the realised switch-back peak of every dead zone"));
  EXPECT_THAT(r.method, HasSubstr("every switch-to-force peak above its hold-ripple floor"));
  EXPECT_THAT(r.rows[6].bound, HasSubstr("switch-to-force peak - hold-ripple floor"));
  EXPECT_THAT(r.rows[0].bound, HasSubstr("T_res closed form"));
  EXPECT_THAT(r.rows[0].bound, HasSubstr("dead zone 1 (y_sp = 0.05 m)"));
  EXPECT_THAT(r.rows[0].residual_model, HasSubstr("sampled"));
  EXPECT_THAT(r.rows[1].bound, HasSubstr("dead zone 2 (y_sp = 0.02 m)"));
  EXPECT_THAT(r.rows[1].residual_model, HasSubstr("sampled"));
  EXPECT_THAT(r.rows[2].residual_model, HasSubstr("paper"));
  EXPECT_THAT(r.rows[3].bound, HasSubstr("kappa_y"));
  for (const VerificationRow& row : r.rows) {
    EXPECT_EQ(row.verdict, Verdict::kHolds) << row.bound << " (" << row.residual_model << ")";
    EXPECT_EQ(row.converged, row.starts) << row.bound;
    EXPECT_GT(row.starts, 0);
  }
}

}  // namespace
}  // namespace bumpless::commissioning
