// The time-to-rest bound of friction.h against the closed loop on seeded random cases (issue 14;
// slow: 1350 dead zones of up to 12 simulated seconds at a 50 us plant step).
//
// Each case draws M, b (under- and over-damped), k, F_C <= F_S, y_sp and the residual state at
// t_ZM (y0, v0, e_F0), with the friction known to the controllers (their model is the plant),
// and simulates the sampled force loop holding F0 (the nonlinear 4-state plant, the force law
// at 1 kHz). The tolerance set is {|y - y_sp| <= X_b + eps_y, |v| <= eps_v}, eps_y = 0.5 mm and
// eps_v = 5 v_t (above the Tustin model's creep inside the band, friction.h). The bound
// (TimeToRestBand, from the slow-projected state of dead_zone.h, eps_F = 0.05 N for what the
// linear model does not carry) must be >= the simulated time to enter it for good: 0
// violations; its ratio to the simulated time is recorded. A quarter of the cases give the
// controllers a model without the friction: where the analysis says the loop reverses it
// (limit cycle or relaxation), the simulated motion must persist (its velocity over the last
// second at least half the predicted cycle velocity V*), and where it says it rests, the run
// must enter the set. Both force laws: the continuous-time one and the sampled-data one
// (controllers.h, ForceGains::sampled_force_law; friction.h, point 5), the same seeded cases.
#include <algorithm>
#include <cmath>
#include <random>
#include <sstream>

#include <gtest/gtest.h>

#include "bumpless/core/dead_zone.h"
#include "bumpless/core/friction.h"
#include "friction_test_util.h"

namespace bumpless {
namespace {

constexpr int kCases = 1350;  // >= 1000 with the friction known
constexpr std::uint64_t kSeed = 20240614;
constexpr double kPlantStep = 50e-6;  // [s]
constexpr double kEpsY = 0.5e-3;      // [m]
constexpr double kEpsF = 0.05;        // [N]
constexpr double kMaxHorizon = 12.0;  // [s]

// The last time the run is outside the set (0 if never; +inf if still outside at the end).
double EntryTime(const testing::DeadZoneRun& run, double X, double eps_v) {
  double last = -1.0;
  for (std::size_t i = 0; i < run.t.size(); ++i) {
    if (std::abs(run.y[i]) > X || std::abs(run.v[i]) > eps_v) last = run.t[i];
  }
  if (last < 0.0) return 0.0;
  if (last >= run.t.back() - 0.5) return std::numeric_limits<double>::infinity();
  return last;
}

// The cases under the force law of `controller` (the continuous-time law, or the sampled-data
// law: friction.h, point 5).
void CheckTheBound(const ControllerOptions& controller) {
  const bool sampled = controller.force.sampled_force_law;
  std::mt19937_64 rng(kSeed);
  std::uniform_real_distribution<double> unit(0.0, 1.0);
  const auto log_uniform = [&](double lo, double hi) { return lo * std::pow(hi / lo, unit(rng)); };
  int violations = 0, known = 0, unknown = 0, recognised = 0, no_rest = 0, skipped = 0;
  double ratio_min = 1e300, ratio_max = 0.0, ratio_sum = 0.0;
  double cycle_ratio_min = 1e300, cycle_ratio_max = 0.0;
  int ratio_count = 0;
  std::ostringstream worst;
  for (int i = 0; i < kCases; ++i) {
    PlantParams plant = DefaultPlant();
    plant.M = log_uniform(3.0, 30.0);
    plant.k = log_uniform(500.0, 1e5);
    const double zeta = log_uniform(0.15, 3.0);
    plant.b = zeta * 2.0 * std::sqrt(plant.k * plant.M);
    plant.F_C = 50.0 * unit(rng);
    plant.F_S = plant.F_C * (1.0 + 0.5 * unit(rng));
    const double y_sp = 0.06 * (2.0 * unit(rng) - 1.0);
    const double scale = std::min(0.02, 400.0 / plant.k);  // a motion the load can make [m]
    const double y0 = scale * (2.0 * unit(rng) - 1.0);
    const double v0 = scale * std::sqrt(plant.k / plant.M) * (2.0 * unit(rng) - 1.0);
    const double e_F0 = 2.0 * (2.0 * unit(rng) - 1.0);
    const bool friction_known = unit(rng) < 0.75;
    PlantParams model = plant;
    if (!friction_known) model.F_C = model.F_S = 0.0;
    const FrictionAnalysis a = AnalyseResidualFriction(plant, model, controller, y_sp, kEpsF);
    SwitchingOptions sw;
    sw.eps_F = kEpsF;
    const AnalyticDeadZoneModel m = PrepareAnalyticDeadZone(model, controller, sw, y_sp);
    if (!m.unusable.empty()) {
      ++skipped;  // no residual model (not a friction case)
      continue;
    }
    const ResidualState x0 = ComputeAnalyticDeadZone(m, y0, v0, e_F0).x_eff;
    const double eps_v = 5.0 * plant.v_t;
    const double bound = TimeToRestBand(a, x0, kEpsY, eps_v, kEpsF);
    const double horizon = std::isfinite(bound) ? std::min(kMaxHorizon, 1.5 * bound + 2.0) : 6.0;
    const testing::DeadZoneRun run =
        testing::RunDeadZone(plant, model, controller, y_sp, y0, v0, e_F0, horizon, kPlantStep);
    if (!run.ok) {
      ++skipped;  // left the stroke or the pressure range: not a residual motion
      continue;
    }
    const double X = (std::isfinite(a.band) ? a.band : 0.0) + kEpsY;
    const double entry = EntryTime(run, X, eps_v);
    if (friction_known) {
      ++known;
      if (!ComesToRest(a.rest)) {
        ADD_FAILURE() << a.message;
        return;
      }
      if (!(bound >= entry)) {
        ++violations;
        worst << "case " << i << ": bound " << bound << " s < simulated " << entry << " s ("
              << a.message << ", M = " << plant.M << ", k = " << plant.k << ", zeta = " << zeta
              << ", F_C = " << plant.F_C << ", F_S = " << plant.F_S << ", y0 = " << y0
              << ", v0 = " << v0 << ")\n";
      } else if (entry > 0.0 && std::isfinite(bound)) {
        const double ratio = bound / entry;
        ratio_min = std::min(ratio_min, ratio);
        ratio_max = std::max(ratio_max, ratio);
        ratio_sum += ratio;
        ++ratio_count;
      }
    } else {
      ++unknown;
      // Rest predicted: the run enters the set. No rest predicted: the motion persists, its
      // velocity over the window at least half the predicted V* (a small cycle may live inside
      // the tolerance set). The window is the last second under the continuous law. Under the
      // sampled law the reaction is larger (c = 1.6 to 2.6) and its relaxation oscillations
      // creep for seconds between the fast swings (case 383: +-0.16 m, a period of about 7 s,
      // 11 to 20 mm/s of creep over the whole 6 s run, V* = 0.29 m/s): the window is then the
      // run after its first second, or else the run must still be outside the set at its end.
      const double window_start = sampled ? 1.0 : run.t.back() - 1.0;  // [s]
      double v_last = 0.0;
      for (std::size_t j = 0; j < run.t.size(); ++j) {
        if (run.t[j] >= window_start) v_last = std::max(v_last, std::abs(run.v[j]));
      }
      const bool rests = std::isfinite(entry);
      bool ok = false;
      if (ComesToRest(a.rest)) {
        ok = rests;
      } else {
        ++no_rest;
        ok = a.cycle_velocity > 0.0 && (v_last >= 0.5 * a.cycle_velocity || (sampled && !rests));
        cycle_ratio_min = std::min(cycle_ratio_min, v_last / a.cycle_velocity);
        cycle_ratio_max = std::max(cycle_ratio_max, v_last / a.cycle_velocity);
      }
      if (ok) {
        ++recognised;
      } else {
        worst << "case " << i << " (friction unknown): analysis '" << ToString(a.rest)
              << "', simulation " << (rests ? "rests" : "does not rest") << ", window |v| "
              << v_last << " m/s (" << a.message << ")\n";
      }
    }
  }
  ::testing::Test::RecordProperty("cases", kCases);
  ::testing::Test::RecordProperty("known", known);
  ::testing::Test::RecordProperty("violations", violations);
  ::testing::Test::RecordProperty("ratio_min", std::to_string(ratio_min));
  ::testing::Test::RecordProperty("ratio_mean",
                                  std::to_string(ratio_count ? ratio_sum / ratio_count : 0.0));
  ::testing::Test::RecordProperty("ratio_max", std::to_string(ratio_max));
  ::testing::Test::RecordProperty("unknown", unknown);
  ::testing::Test::RecordProperty("no_rest_predicted", no_rest);
  ::testing::Test::RecordProperty("recognised", recognised);
  ::testing::Test::RecordProperty("skipped", skipped);
  ::testing::Test::RecordProperty("cycle_ratio_min", std::to_string(cycle_ratio_min));
  ::testing::Test::RecordProperty("cycle_ratio_max", std::to_string(cycle_ratio_max));
  std::cout << "friction bound: " << known << " known-friction cases, " << violations
            << " violations, bound / simulated in [" << ratio_min << ", " << ratio_max << "], mean "
            << (ratio_count ? ratio_sum / ratio_count : 0.0) << "; " << unknown
            << " unknown-friction cases, " << no_rest << " predicted not to rest, " << recognised
            << " recognised (measured / predicted cycle velocity in [" << cycle_ratio_min << ", "
            << cycle_ratio_max << "]); " << skipped << " skipped (domain)\n";
  EXPECT_EQ(violations, 0) << worst.str();
  EXPECT_EQ(recognised, unknown) << worst.str();
  EXPECT_GE(known, 1000);
  EXPECT_GT(no_rest, 0);
}

TEST(FrictionBoundTest, TheTimeToEnterTheToleranceSetIsNeverExceeded) {
  // The continuous-time force law with the half-sample velocity prediction: ControllerOptions{}
  // has the sampled-data law on (controllers.h), so it is turned off here; without that this
  // test ran the second one's cases again.
  ControllerOptions controller;
  controller.force.sampled_force_law = false;
  ASSERT_TRUE(controller.velocity_prediction);
  CheckTheBound(controller);
}

TEST(FrictionBoundTest, TheTimeToEnterTheToleranceSetIsNeverExceededUnderTheSampledLaw) {
  const ControllerOptions controller;  // the default: the sampled-data law
  ASSERT_TRUE(controller.force.sampled_force_law);
  CheckTheBound(controller);
}

}  // namespace
}  // namespace bumpless
