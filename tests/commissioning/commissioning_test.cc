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
#include <filesystem>
#include <limits>
#include <stdexcept>
#include <string>
#include <vector>

#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include "bumpless/commissioning/boxes.h"
#include "bumpless/commissioning/commissioning.h"
#include "bumpless/commissioning/verification.h"
#include "bumpless/core/program.h"
#include "bumpless/core/simulator.h"
#include "bumpless/core/thread_pool.h"
#include "bumpless/identification/log.h"
#include "commissioning_test_util.h"

namespace bumpless::commissioning {
namespace {

using ::testing::EndsWith;
using ::testing::HasSubstr;
using testing::kTrueB;
using testing::kTrueK;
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
  EXPECT_EQ(message(twice), "settings.free: \"k\" is listed twice");
  CommissioningOptions unknown = options;
  unknown.settings.free = {"k", "mass"};
  EXPECT_THAT(message(unknown), HasSubstr("settings.free: "));
  EXPECT_THAT(message(unknown), HasSubstr("mass"));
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
  EXPECT_TRUE(ShootingOptionsFor(DefaultScenario(), s).static_equals_coulomb);
  s.free = {"k", "b", "F_C", "F_S", "ra"};
  EXPECT_FALSE(ShootingOptionsFor(DefaultScenario(), s).static_equals_coulomb);
  s.free = {"k", "b", "ra"};
  EXPECT_FALSE(ShootingOptionsFor(DefaultScenario(), s).static_equals_coulomb);
  EXPECT_EQ(ShootingOptionsFor(DefaultScenario(), s).initial.k, DefaultPlant().k);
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
  ASSERT_EQ(boxes.residual.size(), 2u);
  EXPECT_EQ(boxes.residual[0].first, ResidualModelKind::kSampled);
  EXPECT_EQ(boxes.residual[1].first, ResidualModelKind::kPaper);
  const double y_sp = ForcePhasePositions(s.program).front();
  for (const auto& [kind, box] : boxes.residual) {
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
  EXPECT_EQ(boxes.peak_gains.k.lo, boxes.residual[0].second.k.lo);
  // Factors above 1 only: the range still contains k_hat.
  EXPECT_DOUBLE_EQ(BoxesAroundBench(s, {1.5, 2.0}).peak_gains.k.lo, kTrueK);
  EXPECT_THROW(BoxesAroundBench(s, {1.0, -1.0}), std::invalid_argument);
}

TEST(SimulationCheckTest, HoldsTheAnalyticDeadZoneAndFalsifiesNoDeadZone) {
  VerificationInput in;
  in.scenario = IdentifiedBench();
  in.scenario.model.reset();
  in.stiffness_factors = {1.0, 1.5};
  const VerificationReport ok = SimulationCheck(in);
  EXPECT_EQ(ok.method, kSimulationCheckMethod);
  ASSERT_EQ(ok.rows.size(), 2u);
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
  for (const VerificationRow& r : wrong.rows) {
    EXPECT_EQ(r.verdict, Verdict::kFalsified) << r.bound;
    EXPECT_LT(r.margin, 0.0);
    EXPECT_THAT(r.worst_case, HasSubstr("k = "));
  }
}

TEST(IpoptVerificationTest, TheBoundsHoldOnTheBoxesAroundTheIdentifiedLoad) {
  VerificationInput in;
  in.scenario = IdentifiedBench();
  in.stiffness_factors = {0.8, 1.0, 1.25};
  const VerificationReport r = IpoptVerification(in);
  // T_res (sampled, paper), the peak gains, then one simulation-check row per dead zone.
  ASSERT_EQ(r.rows.size(), 5u);
  EXPECT_THAT(r.rows[0].bound, HasSubstr("T_res closed form"));
  EXPECT_THAT(r.rows[0].residual_model, HasSubstr("sampled"));
  EXPECT_THAT(r.rows[1].residual_model, HasSubstr("paper"));
  EXPECT_THAT(r.rows[2].bound, HasSubstr("kappa_y"));
  for (const VerificationRow& row : r.rows) {
    EXPECT_EQ(row.verdict, Verdict::kHolds) << row.bound << " (" << row.residual_model << ")";
    EXPECT_EQ(row.converged, row.starts) << row.bound;
    EXPECT_GT(row.starts, 0);
  }
}

}  // namespace
}  // namespace bumpless::commissioning
