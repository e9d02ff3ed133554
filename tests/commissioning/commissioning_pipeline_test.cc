// The commissioning pipeline end to end (issue 12), one run on the repository's default log
// (data/logs/rig.csv; ~8 s on 2 loaded cores, so this executable is labelled slow): every step
// done and the specification met, the identified load that of the log's ground truth
// (data/logs/rig.toml), and CheckSpecification on runs derived from it failing each limit the
// derived run misses. Links no apps code.
#include <cmath>
#include <string>
#include <vector>

#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include "bumpless/commissioning/commissioning.h"
#include "bumpless/core/program.h"
#include "bumpless/core/simulator.h"
#include "commissioning_test_util.h"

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
  EXPECT_FALSE(falsified.ok());

  // A switch back above F_tol fails the peak criterion.
  CommissionRun peak = good;
  for (SwitchEvent& e : peak.program->switches) {
    if (e.to == Mode::kPosition)
      e.peak_force_deviation = 2.0 * peak.program_scenario.switching.F_tol;
  }
  EXPECT_FALSE(Criterion(CheckSpecification(peak), "switch-back peak").pass);
  EXPECT_FALSE(peak.ok());

  // A program that did not run: its criteria are not evaluated, and the run is not ok.
  CommissionRun not_run = good;
  not_run.program.reset();
  not_run.steps[3].state = StepState::kNotRun;
  for (const char* what : {"switch-back peak", "position tracking", "force tracking"}) {
    const CriterionResult& c = Criterion(CheckSpecification(not_run), what);
    EXPECT_FALSE(c.evaluated) << what;
    EXPECT_FALSE(c.pass) << what;
    EXPECT_TRUE(std::isnan(c.value)) << what;
  }
  EXPECT_FALSE(not_run.ok());
  EXPECT_EQ(not_run.message(), "step \"simulate\" not run");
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
  EXPECT_TRUE(run.identification->IsTrusted()) << run.identification->message;
  EXPECT_NEAR(run.identified.plant.k, kTrueK, 0.02 * kTrueK);
  EXPECT_NEAR(run.identified.plant.b, kTrueB, 0.05 * kTrueB);
  EXPECT_NEAR(run.identified.plant.ra, 0.9 * DefaultPlant().ra, 0.02 * DefaultPlant().ra);
  EXPECT_FALSE(run.identified.model.has_value()) << "the controllers know the identified load";
  EXPECT_TRUE(run.shooting.static_equals_coulomb) << "F_C free, F_S not: tied";

  // Step 2: a minimal width for every dead zone of the program.
  ASSERT_TRUE(run.dead_zone_search.has_value());
  EXPECT_FALSE(run.tune.has_value());
  EXPECT_EQ(run.dead_zone_search->status, optim::TuneStatus::kConverged);

  // Step 3: T_res (sampled, paper), kappa, one simulation-check row per force phase; all hold.
  ASSERT_TRUE(run.verification.has_value());
  const int phases = CountForcePhases(run.options.bench.program);
  ASSERT_EQ(run.verification->rows.size(), static_cast<std::size_t>(3 + phases));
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
  ASSERT_EQ(spec.size(), 4u);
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

  ExpectEachMissedLimitFails(run);
}

}  // namespace
}  // namespace bumpless::commissioning
