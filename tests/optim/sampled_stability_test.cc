// The tuner's sampled-loop stability check (optim/src/sampled_stability.h, white box): its
// poles against physics (DESIGN.md section 3's apparent added mass) and against the simulator.
#include "sampled_stability.h"

#include <cmath>
#include <complex>

#include <gtest/gtest.h>

namespace bumpless::optim {
namespace {

constexpr double kPlantStep = 100e-6;  // the tuner's default [s]

// M_eff = k / |s|^2, b_eff = -2 Re(s) M_eff of the slowest pole pair, s = ln(z) / Ts.
struct EffectiveLoad {
  double M;
  double b;
};
EffectiveLoad SlowPair(const Scenario& s, const SampledLoopPoles& p) {
  std::complex<double> z = p.poles[0];
  for (const auto& q : p.poles) {
    if (std::abs(q) > std::abs(z)) z = q;
  }
  const std::complex<double> sp = std::log(z) / s.controller.Ts;
  const double M = s.plant.k / std::norm(sp);
  return {M, -2.0 * sp.real() * M};
}

TEST(SampledStabilityTest, ForceLoopShowsTheApparentAddedMassWithoutPrediction) {
  Scenario s = DefaultScenario();
  s.simulation.plant_step = kPlantStep;
  // Paper configuration (1 kHz, no prediction, K_f = 300 1/s): m_a ~ Kh Ts / (2 K_f) ~ 25 kg.
  s.controller = PaperControllerOptions();
  const EffectiveLoad paper = SlowPair(s, ForceLoopPoles(s, 0.05));
  EXPECT_NEAR(paper.M - s.plant.M, 25.0, 3.0);
  // With the half-sample velocity prediction the sampled loop comes close to the continuous one.
  s.controller = ControllerOptions{};
  const EffectiveLoad predicted = SlowPair(s, ForceLoopPoles(s, 0.05));
  EXPECT_NEAR(predicted.M, s.plant.M, 0.1 * s.plant.M);
  EXPECT_NEAR(predicted.b, s.plant.b, 0.05 * s.plant.b);
  EXPECT_LT(ForceLoopPoles(s, 0.05).spectral_radius, 1.0);
}

TEST(SampledStabilityTest, PositionLoopRadiusMatchesTheSimulatedDecay) {
  Scenario s = DefaultScenario();
  s.simulation.plant_step = kPlantStep;
  const double y_sp = 0.05;
  const double rho = PositionLoopPoles(s, y_sp).spectral_radius;
  ASSERT_LT(rho, 1.0);
  // Hold y_sp from a 1 um offset: after n periods the error envelope is ~ rho^n.
  s.program.y_start = y_sp;
  s.program.segments = {HoldSegment{0.3}};
  State x0 = EquilibriumState(s.plant, y_sp);
  x0[kY] += 1e-6;
  s.simulation.x0 = x0;
  const SimulationResult r = Simulate(s);
  ASSERT_TRUE(r.ok()) << r.message;
  const auto& y = r.series.column("y");
  const auto envelope = [&](std::size_t from) {
    double m = 0.0;
    for (std::size_t i = from; i < from + 50; ++i) m = std::max(m, std::abs(y[i] - y_sp));
    return m;
  };
  const double n = 200.0;
  const double measured = std::log(envelope(200) / envelope(0)) / n;  // ln(rho) per period
  EXPECT_NEAR(measured, std::log(rho), 0.15 * std::abs(std::log(rho)));
}

TEST(SampledStabilityTest, AnExcessiveForceGainLeavesTheUnitCircle) {
  Scenario s = DefaultScenario();
  s.simulation.plant_step = kPlantStep;
  s.controller.force.K_f = 2500.0;
  EXPECT_LT(ForceLoopPoles(s, 0.05).spectral_radius, 1.0);
  s.controller.force.K_f = 3500.0;
  EXPECT_GT(ForceLoopPoles(s, 0.05).spectral_radius, 1.0);
}

TEST(SampledStabilityTest, ForcePhasePositionsFollowTheMoves) {
  const std::vector<double> y = ForcePhasePositions(DefaultProgram());
  ASSERT_EQ(y.size(), 2u);
  EXPECT_EQ(y[0], 0.050);
  EXPECT_EQ(y[1], 0.020);
}

}  // namespace
}  // namespace bumpless::optim
