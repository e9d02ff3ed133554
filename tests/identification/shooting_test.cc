// Multiple shooting: accuracy and CIs on the acceptance bench, derivative checks of every
// residual block type, options validation. The CI coverage sweep is in coverage_test.cc.
#include <chrono>
#include <cmath>
#include <memory>
#include <numbers>
#include <stop_token>
#include <thread>
#include <vector>

#include <ceres/gradient_checker.h>
#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include "../validation_test_util.h"
#include "bumpless/core/validation.h"
#include "bumpless/identification/estimation.h"
#include "parameter_set.h"
#include "residuals.h"
#include "synthetic_log.h"

namespace bumpless::identification {
namespace {

ShootingOptions AcceptanceOptions() {
  ShootingOptions o;
  o.initial = DefaultPlant();  // k = 1000, b = 100, F_C = 0, default ra: all far from the truth
  o.static_equals_coulomb = true;
  o.free = {"k", "b", "F_C", "ra"};
  o.sigma_y = 1e-6;
  o.sigma_p = 1e4;
  return o;
}

TEST(ShootingTest, RecoversTheAcceptanceBenchWithCisContainingTheTruth) {
  // Issue 4's 20 s closed-loop log: the commissioning run of data/logs (Simulate, nominal-model
  // controllers, position moves at several rates, 1 um and 0.1 bar noise fed back) played
  // 2.5 times (8 s each), with another noise seed.
  Scenario scenario = testing::CommissioningScenario(7);
  const std::vector<Segment> once = scenario.program.segments;
  scenario.program.segments.insert(scenario.program.segments.end(), once.begin(), once.end());
  scenario.program.segments.insert(scenario.program.segments.end(), once.begin(), once.end());
  scenario.simulation.t_end = 20.0;
  const Log log = testing::SimulatedLog(scenario);
  ASSERT_NEAR(log.t.back() - log.t.front(), 20.0, 1e-9);
  const PlantParams& truth = scenario.plant;
  const IdentificationResult r = EstimateByShooting(log, AcceptanceOptions());
  ASSERT_EQ(r.status, IdentificationStatus::kConverged) << r.BriefReport();
  struct Expect {
    const char* name;
    double truth;
    double rel_tol;  // acceptance tolerances of issue 4
  };
  for (const Expect& e : {Expect{"k", truth.k, 0.02}, Expect{"b", truth.b, 0.10},
                          Expect{"F_C", truth.F_C, 0.15}, Expect{"ra", truth.ra, 0.03}}) {
    const ParameterEstimate& p = r.Parameter(e.name);
    EXPECT_NEAR(p.value, e.truth, e.rel_tol * e.truth) << e.name << "\n" << r.BriefReport();
    EXPECT_LE(p.ci_lower, e.truth) << e.name << "\n" << r.BriefReport();
    EXPECT_GE(p.ci_upper, e.truth) << e.name << "\n" << r.BriefReport();
    EXPECT_GT(p.std_error, 0.0);
  }
  // The noise is white and the model exact: the weighted residual variance is ~1 and the
  // output residuals are the noise (RMS ~ sigma).
  EXPECT_NEAR(r.residual_variance, 1.0, 0.05);
  EXPECT_NEAR(r.Channel("y").rms, 1e-6, 0.1e-6);
  EXPECT_NEAR(r.Channel("p1").rms, 1e4, 0.1e4);
  EXPECT_GT(r.iterations, 0);
  EXPECT_FALSE(r.termination.empty());
}

TEST(ShootingTest, SchurComplementCovarianceEqualsCeresCovariance) {
  // Two computations of the same matrix, the (theta, theta) block of (J^T J)^-1: the inverse of
  // the Schur complement of the states (default) and ceres::Covariance (SuiteSparseQR on J).
  // J^T J squares the condition number of J (~1e4 here after scaling), so the two agree to
  // ~1e-8 relative, not to rounding; 1e-6 fails on any wrong block or missing scaling.
  const Log log = testing::SimulatedLog(testing::CommissioningScenario(3, 3.0));
  ShootingOptions o = AcceptanceOptions();
  o.free = {"k", "b", "F_C", "ra", "M", "V0"};
  const IdentificationResult schur = EstimateByShooting(log, o);
  o.covariance = CovarianceAlgorithm::kCeres;
  const IdentificationResult ceres = EstimateByShooting(log, o);
  ASSERT_EQ(schur.status, IdentificationStatus::kConverged) << schur.BriefReport();
  ASSERT_EQ(ceres.status, IdentificationStatus::kConverged) << ceres.BriefReport();
  for (std::size_t i = 0; i < schur.parameters.size(); ++i) {
    const ParameterEstimate& a = schur.parameters[i];
    const ParameterEstimate& b = ceres.parameters[i];
    EXPECT_EQ(a.value, b.value) << a.name;  // the solve is the same
    EXPECT_NEAR(a.std_error, b.std_error, 1e-6 * b.std_error) << a.name;
  }
}

TEST(ShootingTest, IsDeterministic) {
  const Log log = testing::SimulatedLog(testing::CommissioningScenario(1, 3.0));
  ShootingOptions o = AcceptanceOptions();
  o.max_iterations = 5;
  const IdentificationResult a = EstimateByShooting(log, o);
  const IdentificationResult b = EstimateByShooting(log, o);
  for (std::size_t i = 0; i < a.parameters.size(); ++i) {
    EXPECT_EQ(a.parameters[i].value, b.parameters[i].value);
    // The covariance goes through sparse factorisations (and, with kCeres, a multi-threaded
    // BLAS) whose summation order may vary between runs: it is reproducible to rounding, not
    // bitwise (seen with ceres::Covariance: last-bit differences under load).
    EXPECT_NEAR(a.parameters[i].std_error, b.parameters[i].std_error,
                1e-9 * a.parameters[i].std_error);
  }
}

TEST(ShootingTest, TheResultDoesNotDependOnTheThreadCount) {
  // The segment-wise solver (segment_solver.h) evaluates the segments on num_threads threads
  // and sums them in segment order: the same bits on 1 and 3 threads, the covariance included.
  const Log log = testing::SimulatedLog(testing::CommissioningScenario(1, 3.0));
  ShootingOptions o = AcceptanceOptions();
  o.max_iterations = 5;
  o.uncertainty.windows = 0;
  const IdentificationResult one = EstimateByShooting(log, o);
  o.num_threads = 3;
  const IdentificationResult three = EstimateByShooting(log, o);
  ASSERT_TRUE(one.ok()) << one.BriefReport();
  EXPECT_EQ(one.iterations, three.iterations);
  EXPECT_EQ(one.final_cost, three.final_cost);
  for (std::size_t i = 0; i < one.parameters.size(); ++i) {
    EXPECT_EQ(one.parameters[i].value, three.parameters[i].value) << one.parameters[i].name;
    EXPECT_EQ(one.parameters[i].std_error, three.parameters[i].std_error) << one.parameters[i].name;
    EXPECT_EQ(one.parameters[i].robust_std_error, three.parameters[i].robust_std_error)
        << one.parameters[i].name;
  }
}

TEST(ShootingTest, AStopRequestEndsTheEstimationCancelled) {
  // The options' stop_token (Python's Ctrl-C, a cancelled commissioning) ends the solve at
  // the solver's next iteration (segment_solver.h checks it before each step) and skips the
  // covariance and the window check. The stop_source lives on the heap: GCC 12 under
  // -fsanitize=address misreads a local one's constructor (-Wmaybe-uninitialized).
  const Log log = testing::SimulatedLog(testing::CommissioningScenario(1, 3.0));
  ShootingOptions o = AcceptanceOptions();
  using Clock = std::chrono::steady_clock;
  const auto t0 = Clock::now();
  const IdentificationResult full = EstimateByShooting(log, o);
  const double full_time = std::chrono::duration<double>(Clock::now() - t0).count();
  ASSERT_EQ(full.status, IdentificationStatus::kConverged) << full.BriefReport();
  ASSERT_GT(full.iterations, 2);

  auto before = std::make_unique<std::stop_source>();
  before->request_stop();
  o.stop = before->get_token();
  const IdentificationResult r = EstimateByShooting(log, o);
  EXPECT_EQ(r.status, IdentificationStatus::kCancelled);
  EXPECT_FALSE(r.ok());
  EXPECT_TRUE(r.parameters.empty());
  EXPECT_NE(r.message.find("cancelled"), std::string::npos) << r.message;
  EXPECT_EQ(ToString(r.status), "cancelled");

  // Requested 1 ms into the call, from another thread: far sooner than the solve, its
  // covariance and its four windows can end, so the result must be the cancelled one, and it
  // comes sooner than the full estimate.
  auto during = std::make_unique<std::stop_source>();
  o.stop = during->get_token();
  const auto t1 = Clock::now();
  std::jthread stopper([&] {
    std::this_thread::sleep_for(std::chrono::milliseconds(1));
    during->request_stop();
  });
  const IdentificationResult mid = EstimateByShooting(log, o);
  const double mid_time = std::chrono::duration<double>(Clock::now() - t1).count();
  stopper.join();
  EXPECT_EQ(mid.status, IdentificationStatus::kCancelled);
  EXPECT_LT(mid_time, full_time) << "cancelled " << mid_time << " s, full " << full_time << " s";
}

TEST(ShootingTest, ReportsParametersWithoutEffectAsNotIdentifiable) {
  // F_S and v_s free with F_C = F_S = 0 in the truth and the start: F_S - F_C multiplies the
  // Stribeck term, and at F_S = F_C the derivative with respect to v_s vanishes.
  Scenario scenario = testing::CommissioningScenario(1, 3.0);
  scenario.plant = DefaultPlant();
  const Log log = testing::SimulatedLog(scenario);
  ShootingOptions o;
  o.initial = DefaultPlant();
  o.free = {"k", "v_s"};
  o.max_iterations = 5;
  const IdentificationResult r = EstimateByShooting(log, o);
  EXPECT_EQ(r.status, IdentificationStatus::kNotIdentifiable) << r.BriefReport();
  EXPECT_EQ(r.not_identifiable, std::vector<std::string>{"v_s"});
  EXPECT_TRUE(r.Parameter("k").identifiable);
}

// A log sampled far slower than the hydraulics (rig.csv's time column x 1e6: dt = 1000 s)
// ran for more than 300 s without an answer (4e6 RK4 steps per sample); now it is refused at
// once, naming the log and its interval.
TEST(ShootingTest, ALogSampledFarSlowerThanTheModelIsRefused) {
  Log log = testing::SimulatedLog(testing::CommissioningScenario(1, 1.0));
  for (double& t : log.t) t *= 1e6;
  log.dt *= 1e6;
  log.source = "slow.csv";
  const auto start = std::chrono::steady_clock::now();
  EXPECT_THAT([&] { EstimateByShooting(log, AcceptanceOptions()); },
              ::testing::ThrowsMessage<LogError>(::testing::StartsWith(
                  "slow.csv: sampling interval dt = 1000 s: 4e+06 RK4 steps of 0.00025 s per "
                  "sample, at most 400 (dt <= 0.1 s): the hydraulic model needs a log")));
  EXPECT_LT(std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count(), 5.0);
  log = testing::SimulatedLog(testing::CommissioningScenario(1, 1.0));
  EXPECT_NO_THROW(RequireShootingLog(log, AcceptanceOptions()));
}

TEST(ShootingTest, InvalidOptionsNameTheField) {
  ShootingOptions o;
  o.free = {"k", "S"};
  EXPECT_EQ(FieldErrorOf(o),
            "ShootingOptions.free[1] | 'S' cannot be estimated by this method (allowed: M, k, b, "
            "F_C, F_S, v_s, "
            "F_offset, ra, beta, V0, valve_bandwidth, valve_damping)");
  o.free = {"k"};
  o.bounds["k"] = {10.0, 1.0};
  EXPECT_EQ(FieldErrorOf(o),
            "ShootingOptions.bounds[k] | need finite lower < upper (got [10, 1]) N/m");
  o.bounds.clear();
  o.integration_step = 0.0;
  EXPECT_EQ(FieldErrorOf(o),
            "ShootingOptions.integration_step | must be a finite number > 0 s (got 0)");
  o.integration_step = 1e-4;
  o.initial.M = -1.0;
  EXPECT_THAT(FieldErrorOf(o), ::testing::StartsWith("ShootingOptions.initial.M | must be"));
}

// ---- Derivative checks of every residual block type (ceres::GradientChecker). ----

// Central differences with relative step 1e-4: truncation error ~ (1e-4)^2 relative; the
// residuals of a 20-sample RK4 segment carry rounding noise of ~1e-12 relative (pressures of
// 1e7 Pa differenced to forces), which a 1e-6 step would amplify to ~1e-6. Hence 1e-5.
constexpr double kGradientPrecision = 1e-5;

void ExpectGradientsMatch(const ceres::CostFunction& cost,
                          const std::vector<std::vector<double>>& blocks) {
  ceres::NumericDiffOptions nd;
  nd.relative_step_size = 1e-4;
  nd.ridders_relative_initial_step_size = 1e-4;
  const std::vector<const ceres::Manifold*>* no_manifolds = nullptr;
  ceres::GradientChecker checker(&cost, no_manifolds, nd);
  std::vector<const double*> ptrs;
  for (const auto& b : blocks) ptrs.push_back(b.data());
  ceres::GradientChecker::ProbeResults results;
  EXPECT_TRUE(checker.Probe(ptrs.data(), kGradientPrecision, &results))
      << results.error_log << "max relative error " << results.maximum_relative_error;
}

Log ShortLog(bool with_force_only) {
  Log log = testing::SimulatedLog(testing::CommissioningScenario(1, 1.5), with_force_only);
  if (with_force_only) {
    log.p1.clear();
    log.p2.clear();
  }
  return log;
}

std::vector<double> StateAt(const Log& log, std::size_t i, bool pressures, double S) {
  const double pm = 0.5 * (210e5 + 1e5);
  const double p1 = pressures ? log.p1[i] : pm + 0.5 * log.F[i] / S;
  const double p2 = pressures ? log.p2[i] : pm - 0.5 * log.F[i] / S;
  const double v = (log.y[i + 1] - log.y[i - 1]) / (log.t[i + 1] - log.t[i - 1]);
  return {log.y[i] / 1e-3, v / 1e-2, p1 / 1e6, p2 / 1e6};
}

const std::vector<std::string> kEveryShootingParameter = {"M",   "k",        "b",  "F_C",  "F_S",
                                                          "v_s", "F_offset", "ra", "beta", "V0"};

// Checks the Jacobian of one segment with `free` free (default: every shooting parameter, the
// largest Jet; fewer free parameters run on smaller Jets, expected_jet_size).
void CheckSegment(bool pressures, bool continuity, RobustLoss loss,
                  const std::vector<std::string>& free = kEveryShootingParameter,
                  int expected_jet_size = internal::kShootingJet,
                  ValveModel valve = ValveModel::kStatic) {
  const Log log = ShortLog(!pressures);
  PlantParams base = testing::AcceptanceBench();
  base.valve = valve;
  // A 100 Hz spool: the effect of its initial state on the segment's end, exp(-w_v 20 ms) ~ 4e-6,
  // stays far above the finite differences' rounding.
  base.valve_bandwidth = 100.0;
  const int nx = PlantStateSize(valve);
  const double w_v = 2.0 * std::numbers::pi * base.valve_bandwidth;
  // The free parameters at values away from the truth.
  const internal::ParameterSet set(base, free, ShootingParameters(), {}, false, "t");
  std::vector<double> theta = set.InitialScaled();
  for (std::size_t i = 0; i < theta.size(); ++i) theta[i] *= 1.0 + 0.02 * static_cast<double>(i);
  if (set.IndexOf("F_S") >= 0) {
    theta[static_cast<std::size_t>(set.IndexOf("F_S"))] *= 1.5;  // a Stribeck peak
  }
  if (set.IndexOf("F_offset") >= 0) {
    theta[static_cast<std::size_t>(set.IndexOf("F_offset"))] = 0.7;
  }
  internal::SegmentData d;
  d.set = &set;
  d.log = &log;
  d.first = 1000;
  d.count = 20;
  d.continuity = continuity;
  d.pressures = pressures;
  d.states = nx;
  d.state_scale = {1e-3, 1e-2, 1e6, 1e6, 0.1, 0.1 * w_v};
  d.continuity_weight = {100.0 / 1e-6, 100.0 / 1e-3, 100.0 / 1e4,
                         100.0 / 1e4,  100.0 / 1e-3, 100.0 / (1e-3 * w_v)};
  d.w_y = 1e6;
  d.w_p = 1e-4;
  d.w_F = 0.1;
  d.loss = loss;
  // Residuals here range over ~0.2 ... 60; a scale of 10 puts both Huber branches in use
  // without a residual so close to the kink that the finite-difference step straddles it.
  d.loss_scale = 10.0;
  const internal::SegmentCost cost(d);
  EXPECT_EQ(cost.jet_size(), expected_jet_size);
  // The spool states (scaled by 0.1, 0.1 w_v) near the command: x_v = 1.1 u / u_max, moving at
  // dx_v/dt = 0.01 w_v (a spool inconsistent with the flow puts the orifice at a pressure drop
  // where the finite differences' truncation exceeds the precision).
  const auto state_at = [&](std::size_t i) {
    std::vector<double> x = StateAt(log, i, pressures, base.S);
    for (double spool : {11.0 * log.u[i] / base.u_max, 0.1}) {
      if (static_cast<int>(x.size()) < nx) x.push_back(spool);
    }
    return x;
  };
  std::vector<std::vector<double>> blocks = {theta, state_at(d.first)};
  if (continuity) blocks.push_back(state_at(d.first + d.count));
  ExpectGradientsMatch(cost, blocks);
}

TEST(ShootingGradientTest, SegmentWithContinuityAndPressures) {
  CheckSegment(true, true, RobustLoss::kNone);
}
TEST(ShootingGradientTest, LastSegmentWithoutContinuity) {
  CheckSegment(true, false, RobustLoss::kNone);
}
TEST(ShootingGradientTest, SegmentWithForceOutput) {
  CheckSegment(false, true, RobustLoss::kNone);
}
TEST(ShootingGradientTest, SegmentWithHuberLoss) {
  CheckSegment(true, true, RobustLoss::kHuber);
}
TEST(ShootingGradientTest, SegmentWithCauchyLoss) {
  CheckSegment(true, true, RobustLoss::kCauchy);
}
TEST(ShootingGradientTest, SmallerJetsForFewerFreeParameters) {
  // Each Jet size of kShootingJetSizes: free + 4 state lanes <= 8, 10, 12.
  CheckSegment(true, true, RobustLoss::kNone, {"k", "b", "F_C", "ra"}, 8);
  CheckSegment(true, true, RobustLoss::kNone, {"k", "b", "F_C", "ra", "M"}, 10);
  CheckSegment(false, true, RobustLoss::kNone, {"k", "b", "F_C", "F_S", "v_s", "ra", "beta"}, 12);
  CheckSegment(true, false, RobustLoss::kNone, {"V0", "beta"}, 8);
}

TEST(ShootingGradientTest, SegmentWithSpoolStates) {
  // Issue 17: the 5- and 6-state plant, the spool states as segment states, the valve constants
  // free (on Jet<14>: free + N <= 14).
  CheckSegment(true, true, RobustLoss::kNone, {"k", "b", "ra", "valve_bandwidth"},
               internal::kShootingJet, ValveModel::kFirstOrder);
  CheckSegment(true, true, RobustLoss::kNone,
               {"k", "b", "F_C", "ra", "valve_bandwidth", "valve_damping"}, internal::kShootingJet,
               ValveModel::kSecondOrder);
  CheckSegment(false, false, RobustLoss::kNone, {"k", "valve_bandwidth", "valve_damping"},
               internal::kShootingJet, ValveModel::kSecondOrder);
}

TEST(EquationErrorGradientTest, ResidualOnEveryMechanicalParameter) {
  const PlantParams base = testing::AcceptanceBench();
  const internal::ParameterSet set(base, {"M", "b", "k", "F_offset", "F_C", "F_S", "v_s"},
                                   {"M", "b", "k", "F_offset", "F_C", "F_S", "v_s"}, {}, false,
                                   "t");
  std::vector<double> theta = set.InitialScaled();
  theta[static_cast<std::size_t>(set.IndexOf("F_S"))] *= 1.4;
  // Both signs, inside and at the edge of the Stribeck zone (beyond a few v_s the F_S and v_s
  // derivatives are ~1e-8 and only rounding noise is compared).
  for (double v : {-0.02, 0.004, 0.012}) {
    std::unique_ptr<ceres::CostFunction> cost(
        internal::MakeEquationErrorCost(&set, 0.01, v, 1.3, 40.0, 1.0));
    ExpectGradientsMatch(*cost, {theta});
  }
}

}  // namespace
}  // namespace bumpless::identification
