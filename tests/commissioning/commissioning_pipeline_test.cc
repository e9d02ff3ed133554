// The commissioning pipeline end to end (issue 12), one run on the repository's default log
// (data/logs/rig.csv; ~8 s on 2 loaded cores, so this executable is labelled slow): every step
// done and the specification met, the identified load that of the log's ground truth
// (data/logs/rig.toml), and CheckSpecification on runs derived from it failing each limit the
// derived run misses. Links no apps code.
#include <algorithm>
#include <cmath>
#include <cstdio>
#include <string>
#include <variant>
#include <vector>

#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include "bumpless/commissioning/commissioning.h"
#include "bumpless/core/program.h"
#include "bumpless/core/simulator.h"
#include "bumpless/io/config.h"
#include "commissioning_test_util.h"
#include "synthetic_log.h"

namespace bumpless::commissioning {
namespace {

using testing::Criterion;
using ::testing::HasSubstr;
using testing::kTrueB;
using testing::kTrueK;
using testing::RigLog;

/// CheckSpecification on runs derived from a good one: each limit missed fails its criterion.
void ExpectEachMissedLimitFails(const CommissionRun& good) {
  ASSERT_TRUE(good.ok()) << good.message();

  // A position limit below what the program attained.
  CommissionRun tight = good;
  const double attained = Criterion(CheckSpecification(good), "position tracking").value;  // [mm]
  tight.options.settings.position_max_error = 0.5 * attained * 1e-3;
  const CriterionResult& position = Criterion(CheckSpecification(tight), "position tracking");
  EXPECT_TRUE(position.evaluated);
  EXPECT_FALSE(position.pass);
  EXPECT_FALSE(tight.ok());
  EXPECT_THAT(tight.message(), HasSubstr("specification not met: position tracking"));

  // A force-RMS limit below what the program attained.
  CommissionRun force = good;
  force.options.settings.force_rms_error =
      0.5 * Criterion(CheckSpecification(good), "force tracking").value;
  EXPECT_FALSE(Criterion(CheckSpecification(force), "force tracking").pass);
  EXPECT_FALSE(force.ok());

  // One falsified bound fails the verification criterion, whatever its margin.
  CommissionRun falsified = good;
  falsified.verification->rows.back().verdict = Verdict::kFalsified;
  const CriterionResult& bounds = Criterion(CheckSpecification(falsified), "no bound falsified");
  EXPECT_TRUE(bounds.evaluated);
  EXPECT_FALSE(bounds.pass);
  EXPECT_EQ(bounds.value, 1.0);
  EXPECT_EQ(bounds.unit, "bounds");
  EXPECT_EQ(Criterion(CheckSpecification(good), "no bound falsified").value, 0.0);
  EXPECT_FALSE(falsified.ok());

  // A switch back above F_tol fails the peak criterion.
  CommissionRun peak = good;
  for (SwitchEvent& e : peak.program->switches) {
    if (e.to == Mode::kPosition)
      e.peak_force_deviation = 2.0 * peak.program_scenario.switching.F_tol;
  }
  EXPECT_FALSE(Criterion(CheckSpecification(peak), "switch-back peak").pass);
  EXPECT_FALSE(peak.ok());

  // A position-to-force switch F_tol above its hold-ripple floor (plus a margin) fails the
  // position-to-force criterion; the good run's value is its largest peak - floor.
  double excess = -1e300;
  for (const SwitchEvent& e : good.program->switches) {
    if (e.to != Mode::kForce) continue;
    const double floor = e.hold_ripple_floor;
    EXPECT_GT(floor, 0.0) << "the sine accelerates the load: " << e.peak_acceleration;
    // Kh at the load's position, each hold's floor guarded by the motion's (switch_floor.h).
    // The sampled-data law sits on the floor here: measured (`bumpless commission`, rig.csv)
    // peak / floor 1.0013 and 1.0009 (0.995756 N against 0.994424 N, 1.97258 N against
    // 1.97074 N). Before the motion's guard the 2 Hz floor read 1.97279 N, above its peak
    // (0.99989), and this check allowed 1e-3 relative; with it no peak is below its floor.
    EXPECT_LE(floor, e.peak_force_deviation);
    excess = std::max(excess, e.peak_force_deviation - floor);
  }
  EXPECT_EQ(Criterion(CheckSpecification(good), "position-to-force peak").value, excess);
  CommissionRun to_force = good;
  for (SwitchEvent& e : to_force.program->switches) {
    if (e.to != Mode::kForce) continue;
    e.peak_force_deviation = e.hold_ripple_floor + 1.5 * to_force.program_scenario.switching.F_tol;
  }
  EXPECT_FALSE(Criterion(CheckSpecification(to_force), "position-to-force peak").pass);
  EXPECT_FALSE(to_force.ok());
  EXPECT_THAT(to_force.message(), HasSubstr("specification not met: every position-to-force"));

  // The force loop's model-error margin (issue 14): step 3 judged every free b and k against
  // its 95 % interval; an interval that reaches past the margin's upper end (where the force
  // loop saturates its valve or goes unstable along the program's cycle) fails, never PASS.
  const CriterionResult& margin = Criterion(CheckSpecification(good), "model-error margin");
  EXPECT_TRUE(margin.evaluated);
  EXPECT_TRUE(margin.pass);
  EXPECT_LT(margin.value, 1.0);
  ASSERT_FALSE(good.model_margins.empty());
  for (const CommissionMargin& m : good.model_margins) {
    EXPECT_TRUE(m.margin.nominal_passes) << m.margin.parameter;
    EXPECT_TRUE(m.covered) << m.margin.parameter << ": " << m.margin.message;
    EXPECT_GT(m.margin.upper, m.interval_upper) << m.margin.parameter;
  }
  CommissionRun unsafe = good;
  CommissionMargin& first = unsafe.model_margins.front();
  first =
      JudgeMargin(first.margin, first.estimate, first.interval_lower, 1.05 * first.margin.upper);
  EXPECT_FALSE(first.covered);
  EXPECT_GT(first.used, 1.0);
  EXPECT_FALSE(Criterion(CheckSpecification(unsafe), "model-error margin").pass);
  EXPECT_FALSE(unsafe.ok());
  EXPECT_THAT(unsafe.message(), HasSubstr("model-error margin"));
  // The same at every verified stiffness (k_hat x verify_stiffness_factors): one set of
  // margins per factor, each covering; at the factor 1 the identified stiffness's, bit for bit.
  const std::vector<double>& factors = good.options.settings.verify_stiffness_factors;
  const CriterionResult& verified =
      Criterion(CheckSpecification(good), "at every verified stiffness");
  EXPECT_TRUE(verified.evaluated);
  EXPECT_TRUE(verified.pass);
  EXPECT_LT(verified.value, 1.0);
  ASSERT_EQ(good.verified_margins.size(), factors.size());
  for (std::size_t i = 0; i < factors.size(); ++i) {
    const StiffnessMargins& at = good.verified_margins[i];
    EXPECT_EQ(at.factor, factors[i]);
    EXPECT_EQ(at.stiffness, factors[i] * good.identified.plant.k);
    ASSERT_EQ(at.margins.size(), good.model_margins.size());
    for (std::size_t j = 0; j < at.margins.size(); ++j) {
      EXPECT_TRUE(at.margins[j].covered) << at.factor << ": " << at.margins[j].margin.message;
      if (factors[i] == 1.0) {
        EXPECT_EQ(at.margins[j].margin.upper, good.model_margins[j].margin.upper);
        EXPECT_EQ(at.margins[j].used, good.model_margins[j].used);
      }
    }
  }
  // One verified stiffness whose margin does not cover its interval fails the verdict, though
  // the identified stiffness's still passes.
  CommissionRun soft = good;
  CommissionMargin& last = soft.verified_margins.back().margins.front();
  last = JudgeMargin(last.margin, last.estimate, last.interval_lower, 1.05 * last.margin.upper);
  EXPECT_TRUE(Criterion(CheckSpecification(soft), "model-error margin").pass);
  EXPECT_FALSE(Criterion(CheckSpecification(soft), "at every verified stiffness").pass);
  EXPECT_FALSE(soft.ok());
  EXPECT_THAT(soft.message(), HasSubstr("at every verified stiffness"));

  // A program that did not run: its criteria are not evaluated, and the run is not ok.
  CommissionRun not_run = good;
  not_run.program.reset();
  not_run.steps[3].state = StepState::kNotRun;
  for (const char* what :
       {"switch-back peak", "position-to-force peak", "position tracking", "force tracking"}) {
    const CriterionResult& c = Criterion(CheckSpecification(not_run), what);
    EXPECT_FALSE(c.evaluated) << what;
    EXPECT_FALSE(c.pass) << what;
    EXPECT_TRUE(std::isnan(c.value)) << what;
  }
  EXPECT_FALSE(not_run.ok());
  EXPECT_EQ(not_run.message(), "step \"simulate\" not run");
}

// data/logs/rig.toml as the bench, the log its own rig.csv (data/README.md, "bumpless commission
// data/logs/rig.toml"): its program is rig.csv's identification excitation, position moves and
// holds only. The verdict is FAIL for two causes, both stated: no force phase (the switching
// and force criteria are not evaluated) and a position tracking error over the default 0.5 mm.
// That error is the position loop's, not the identification's: the same program on the true
// plant (the controllers' model = the plant) gives it too, and without the sensor noise it is
// still over the limit; at half the control period (a change the cause names) it is within.
TEST(CommissioningPipelineTest, TheRigTomlProgramFailsForItsStatedCauses) {
  CommissioningOptions options;
  options.bench = io::LoadScenario(BUMPLESS_DATA_DIR "/logs/rig.toml");
  ASSERT_EQ(CountForcePhases(options.bench.program), 0);
  const CommissionRun run = RunCommissioning(options, RigLog());
  for (const StepOutcome& s : run.steps) {
    EXPECT_EQ(s.state, StepState::kDone) << ToString(s.step) << ": " << s.message;
  }
  EXPECT_FALSE(run.ok());
  const std::vector<CriterionResult> spec = CheckSpecification(run);
  for (const char* what : {"switch-back peak", "position-to-force peak", "force tracking"}) {
    const CriterionResult& c = Criterion(spec, what);
    EXPECT_FALSE(c.evaluated) << what;
    EXPECT_THAT(c.cause, HasSubstr("no force phase")) << what;
  }
  const double limit = options.settings.position_max_error;  // [m]
  const CriterionResult& position = Criterion(spec, "position tracking");
  ASSERT_TRUE(position.evaluated);
  EXPECT_FALSE(position.pass);
  EXPECT_GT(position.value * 1e-3, limit);
  EXPECT_THAT(position.cause, HasSubstr("position loop's own lag"));
  EXPECT_THAT(position.cause, HasSubstr("sampled at Ts = 1 ms"));
  EXPECT_THAT(position.cause,
              HasSubstr("sensor noise fed back: sigma_y = 1 um, sigma_p = 0.1 bar"));
  // The worst error lies in the program's move of largest distance / duration^2 (the peak
  // acceleration of a rest-to-rest move goes as that), or within the cause's look-back after it.
  double begin = 0.0, fastest = 0.0, fastest_begin = 0.0, fastest_end = 0.0, from = 0.0;
  for (const Segment& segment : options.bench.program.segments) {
    const double duration = SegmentDuration(segment);
    if (const auto* move = std::get_if<MoveSegment>(&segment)) {
      const double measure = std::abs(move->target - from) / (duration * duration);  // [1/s^2]
      if (measure > fastest) {
        fastest = measure;
        fastest_begin = begin;
        fastest_end = begin + duration;
      }
      from = move->target;
    }
    begin += duration;
  }
  const std::size_t at = position.cause.find("at t = ");
  ASSERT_NE(at, std::string::npos) << position.cause;
  const double t_worst = std::stod(position.cause.substr(at + 7));  // [s]
  EXPECT_GE(t_worst, fastest_begin) << position.cause;
  EXPECT_LE(t_worst, fastest_end + 0.1) << position.cause;
  EXPECT_THAT(run.message(), HasSubstr("no force phase"));
  EXPECT_THAT(run.message(), HasSubstr("position tracking"));
  std::printf("rig.toml: position tracking %.6g mm (limit %.6g mm); fastest move [%.4g, %.4g] s\n",
              position.value, 1e3 * limit, fastest_begin, fastest_end);

  // The same program on rig.toml's true plant, the controllers' model = the plant.
  Scenario truth = options.bench;
  truth.model.reset();
  const auto max_error = [](const Scenario& s) {  // [m], over the position phases only
    const SimulationResult r = Simulate(s);
    EXPECT_TRUE(r.ok()) << r.message;
    double worst = 0.0;
    for (const PhaseMetrics& p : r.phases) {
      if (p.mode == Mode::kPosition) worst = std::max(worst, p.max_error);  // a force phase's is N
    }
    return worst;
  };
  const double true_noisy = max_error(truth);
  truth.simulation.noise = SensorNoise{};
  const double true_quiet = max_error(truth);
  truth.controller.Ts = 0.5e-3;
  const double true_quiet_half_period = max_error(truth);
  std::printf("true plant: %.6g mm with the noise, %.6g mm without, %.6g mm at Ts = 0.5 ms\n",
              1e3 * true_noisy, 1e3 * true_quiet, 1e3 * true_quiet_half_period);
  // The identified plant adds nothing the criterion can see (measured: 1.71529 against 1.71501
  // mm, 0.02 %).
  EXPECT_NEAR(position.value * 1e-3, true_noisy, 0.01 * true_noisy);
  EXPECT_GT(true_quiet, limit) << "the lag alone is over the limit";
  EXPECT_LT(true_quiet_half_period, limit);
}

// One pipeline run (~8 s on 2 loaded cores; the executable is labelled slow): the default
// commissioning, then the specification check on runs derived from it.
TEST(CommissioningPipelineTest, TheDefaultLogIsCommissionedAndEachMissedLimitFails) {
  CommissioningOptions options;
  options.bench = DefaultScenario();
  const CommissionRun run = RunCommissioning(options, RigLog());
  ASSERT_EQ(run.steps.size(), static_cast<std::size_t>(kCommissionStepCount));
  for (const StepOutcome& s : run.steps) {
    EXPECT_EQ(s.state, StepState::kDone) << ToString(s.step) << ": " << s.message;
  }
  EXPECT_TRUE(run.ok()) << run.message();
  EXPECT_EQ(run.message(), "specification met");
  EXPECT_EQ(run.failed_step(), std::nullopt);

  // Step 1 found the load of the log, not the bench's start values.
  ASSERT_TRUE(run.identification.has_value());
  EXPECT_TRUE(run.identification->trusted()) << run.identification->message;
  EXPECT_NEAR(run.identified.plant.k, kTrueK, 0.02 * kTrueK);
  EXPECT_NEAR(run.identified.plant.b, kTrueB, 0.05 * kTrueB);
  EXPECT_NEAR(run.identified.plant.ra, 0.9 * DefaultPlant().ra, 0.02 * DefaultPlant().ra);
  EXPECT_FALSE(run.identified.model.has_value()) << "the controllers know the identified load";
  EXPECT_TRUE(run.plan.tied) << "F_C free, F_S not: tied";
  // The static valve: the sampled-data force law for every later step. It is the bench's default
  // (issue 14), so the pipeline has nothing to turn on and says nothing.
  EXPECT_TRUE(run.identified.controller.force.sampled_force_law);
  EXPECT_TRUE(run.force_law_reason.empty()) << run.force_law_reason;

  // Step 2: a minimal width for every dead zone of the program.
  ASSERT_TRUE(run.dead_zone_search.has_value());
  EXPECT_FALSE(run.tune.has_value());
  EXPECT_EQ(run.dead_zone_search->status, optim::TuneStatus::kConverged);

  // Step 3: T_res (sampled at every force phase's position, paper once: its box does not
  // depend on the position), kappa, two simulation-check rows per force phase (its switch back,
  // its switch to force above the hold-ripple floor); all hold.
  ASSERT_TRUE(run.verification.has_value());
  const int phases = CountForcePhases(run.options.bench.program);
  std::vector<double> positions = ForcePhasePositions(run.options.bench.program);
  std::sort(positions.begin(), positions.end());
  const auto distinct = std::unique(positions.begin(), positions.end()) - positions.begin();
  ASSERT_EQ(run.verification->rows.size(), static_cast<std::size_t>(distinct + 2 + 2 * phases));
  for (const VerificationRow& r : run.verification->rows) {
    EXPECT_EQ(r.verdict, Verdict::kHolds) << r.bound;
    EXPECT_GT(r.starts, 0) << r.bound;
  }

  // Step 4: analytic sampled switching on the identified plant; every switch back within F_tol
  // (maxima over the plant sub-steps).
  ASSERT_TRUE(run.program.has_value());
  EXPECT_TRUE(run.program->ok()) << run.program->message;
  EXPECT_EQ(run.program_scenario.switching.policy, SwitchPolicy::kAnalytic);
  EXPECT_EQ(run.program_scenario.plant.k, run.identified.plant.k);
  const std::vector<CriterionResult> spec = CheckSpecification(run);
  // The model-error margin (issue 14) the sixth, at every verified stiffness the seventh.
  ASSERT_EQ(spec.size(), 7u);
  for (const CriterionResult& c : spec) {
    EXPECT_TRUE(c.evaluated) << c.criterion;
    EXPECT_TRUE(c.pass) << c.criterion << ": " << c.value << " " << c.unit;
  }
  const CriterionResult& peak = Criterion(spec, "switch-back peak");
  EXPECT_GT(peak.value, 0.0);
  EXPECT_LE(peak.value, run.program_scenario.switching.F_tol);

  // Step 5: every policy, the minimal widths as "tuned".
  ASSERT_TRUE(run.policies.has_value());
  EXPECT_EQ(run.policies->size(), 7u);

  // The bench's static valve is reported as assumed (issue 17, deliver 4).
  EXPECT_EQ(run.valve.model, ValveModel::kStatic);
  EXPECT_FALSE(run.valve.identified());
  EXPECT_EQ(run.valve.Describe(), "static (no spool dynamics)");

  ExpectEachMissedLimitFails(run);
}

// Issue 17, deliver 4: a rig with a 150 Hz second-order spool (zeta 0.7), commissioned from a
// 10 s log (valve_identification_test.cc's run: the commissioning moves twice, 1 um / 0.1 bar
// noise; here without its 20 N of dry friction, which no dead zone alone can bring within
// F_tol, so that the steps after identification run) on a bench that declares a second-order
// valve of its class at 120 Hz with k, b, ra and valve_bandwidth free. The run reports the
// bandwidth as identified (within 10 %, the truth in its 95 % interval), the damping as assumed
// from the bench, and every later step uses the identified valve.
TEST(CommissioningPipelineTest, ASecondOrderValveIsIdentifiedReportedAndUsedByTheLaterSteps) {
  Scenario truth = identification::testing::CommissioningScenario(11);
  truth.plant.valve = ValveModel::kSecondOrder;
  truth.plant.valve_bandwidth = 150.0;
  truth.plant.valve_damping = 0.7;
  truth.plant.F_C = truth.plant.F_S = 0.0;
  const std::vector<Segment> once = truth.program.segments;
  truth.program.segments.insert(truth.program.segments.end(), once.begin(), once.end());
  truth.simulation.t_end = 10.0;
  const identification::Log log = identification::testing::SimulatedLog(truth);

  CommissioningOptions options;
  options.bench = DefaultScenario();
  options.bench.plant.valve = ValveModel::kSecondOrder;
  options.bench.plant.valve_bandwidth = 120.0;
  options.bench.plant.valve_damping = 0.7;
  // Friction fixed at the bench's (none, the truth): free at 0 N it would sit at its bound.
  options.settings.free = {"k", "b", "ra", "valve_bandwidth"};
  const CommissionRun run = RunCommissioning(options, log);
  ASSERT_EQ(run.steps[0].state, StepState::kDone) << run.steps[0].message;
  const CommissionValve& v = run.valve;
  std::printf("valve: %s\n", v.Describe().c_str());
  EXPECT_EQ(v.model, ValveModel::kSecondOrder);
  EXPECT_TRUE(v.identified());
  EXPECT_EQ(v.bandwidth.source, ValveConstantSource::kIdentified);
  EXPECT_NEAR(v.bandwidth.value, 150.0, 15.0);
  EXPECT_LE(v.bandwidth.ci_lower, 150.0);
  EXPECT_GE(v.bandwidth.ci_upper, 150.0);
  EXPECT_EQ(v.damping.source, ValveConstantSource::kBench);
  EXPECT_EQ(v.damping.value, 0.7);
  EXPECT_THAT(v.Describe(), HasSubstr("f_v = "));
  EXPECT_THAT(v.Describe(), HasSubstr(" Hz (identified from the log, 95 % CI ["));
  // The identified plant carries the estimate into tuning, verification, simulation, compare.
  EXPECT_EQ(run.identified.plant.valve, ValveModel::kSecondOrder);
  EXPECT_EQ(run.identified.plant.valve_bandwidth, v.bandwidth.value);
  EXPECT_EQ(run.identification->Parameter("valve_bandwidth").value, v.bandwidth.value);
  for (const StepOutcome& s : run.steps) {
    std::printf("%-9s %s: %s\n", ToString(s.step).data(), ToString(s.state).data(),
                s.message.c_str());
  }
  for (const StepOutcome& s : run.steps) {
    EXPECT_EQ(s.state, StepState::kDone) << ToString(s.step) << ": " << s.message;
  }
  ASSERT_TRUE(run.program.has_value());
  EXPECT_EQ(run.program_scenario.plant.valve, ValveModel::kSecondOrder);
  EXPECT_EQ(run.program_scenario.plant.valve_bandwidth, v.bandwidth.value);
  EXPECT_FALSE(run.program_scenario.model.has_value()) << "the laws know the identified valve";
  // The verification's boxes cover the bandwidth's interval; its simulation rows name the valve.
  ASSERT_TRUE(run.verification.has_value());
  bool named = false;
  for (const VerificationRow& r : run.verification->rows) {
    named = named || r.worst_case.find("second_order valve f_v = ") != std::string::npos;
  }
  EXPECT_TRUE(named);
  for (const CriterionResult& c : CheckSpecification(run)) {
    std::printf("%s: %.4g %s (limit %.4g): %s\n", c.criterion.c_str(), c.value, c.unit.c_str(),
                c.limit, c.pass ? "pass" : "FAIL");
  }
}

TEST(CommissioningPipelineTest, TheRobustWidthsAreTheOnesStepsThreeToFiveUse) {
  // --robust-target (issue 18): the study runs at the end of step 2 under the commissioned
  // policy; where it finds a robust width, verify, simulate and compare use it (policy
  // "supplied"), a phase without one keeps the commissioned policy's width on the identified
  // load, and each choice is stated.
  CommissioningOptions options;
  options.bench = DefaultScenario();
  options.seed = 4;
  options.settings.robust_target = 0.4;
  options.settings.robust_samples = 8;
  std::vector<SwitchingOptions> verified;
  const Verifier recording = [&](const VerificationInput& in) {
    verified.push_back(in.scenario.switching);
    return SimulationCheck(in);
  };
  const CommissionRun run = RunCommissioning(options, RigLog(), recording);
  ASSERT_EQ(run.failed_step(), std::nullopt) << run.message();
  ASSERT_TRUE(run.robustness.has_value());
  const CommissionRobustness& rb = *run.robustness;
  ASSERT_TRUE(rb.study.has_value()) << rb.message;
  EXPECT_FALSE(rb.cancelled);
  EXPECT_EQ(rb.policy, run.reinitialise_reason.empty() ? SwitchPolicy::kAnalytic
                                                       : SwitchPolicy::kReinitialised);
  const std::size_t phases =
      static_cast<std::size_t>(CountForcePhases(run.program_scenario.program));
  ASSERT_EQ(rb.widths.size(), phases);
  ASSERT_EQ(rb.nominal_widths.size(), phases);
  ASSERT_EQ(rb.choices.size(), phases);
  ASSERT_EQ(verified.size(), 1u);
  int found = 0;
  for (const optim::RobustWidth& w : rb.widths) found += w.found;
  if (found > 0) {
    ASSERT_EQ(rb.used_widths.size(), phases);
    for (std::size_t p = 0; p < phases; ++p) {
      const optim::RobustWidth& w = rb.widths[p];
      EXPECT_EQ(rb.used_widths[p], w.found ? w.width : rb.nominal_widths[p]) << p;
      EXPECT_THAT(rb.choices[p], HasSubstr(w.found ? "robust width" : "kept")) << p;
    }
    for (const SwitchingOptions& s : {verified[0], run.program_scenario.switching}) {
      EXPECT_EQ(s.policy, SwitchPolicy::kSupplied);
      EXPECT_EQ(s.supplied_widths, rb.used_widths);
    }
    ASSERT_TRUE(run.program.has_value());
    for (std::size_t p = 0; p < phases; ++p) {
      EXPECT_NEAR(run.program->dead_zones[p].width, rb.used_widths[p], 1e-9) << p;
    }
    ASSERT_TRUE(run.policies.has_value());
    const auto robust = std::find_if(run.policies->begin(), run.policies->end(),
                                     [](const PolicyRun& r) { return r.name == "robust"; });
    ASSERT_NE(robust, run.policies->end());
    EXPECT_THAT(run.steps[3].message, HasSubstr("from the robustness study"));
  } else {
    EXPECT_TRUE(rb.used_widths.empty());
    EXPECT_EQ(verified[0].policy, rb.policy);
    EXPECT_EQ(run.program_scenario.switching.policy, rb.policy);
    for (const std::string& c : rb.choices) EXPECT_THAT(c, HasSubstr("kept"));
  }
  EXPECT_THAT(run.steps[1].message, HasSubstr("robustness: 8 rigs (seed 4)"));
}

}  // namespace
}  // namespace bumpless::commissioning
