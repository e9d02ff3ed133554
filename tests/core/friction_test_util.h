// Helpers of the friction tests: the closed loop in a dead zone, measured.
#pragma once

#include <algorithm>
#include <cmath>
#include <string>
#include <vector>

#include <gtest/gtest.h>

#include "bumpless/core/controllers.h"
#include "bumpless/core/integrator.h"
#include "bumpless/core/plant.h"
#include "bumpless/core/simulator.h"

namespace bumpless::testing {

/// Amplitudes of the residual motion over the last second of a dead zone.
struct Cycle {
  double position = 0.0;  // max |y - y_sp| [m]
  double velocity = 0.0;  // max |v| [m/s]
  double force = 0.0;     // half the peak-to-peak of F - F0 [N]
};

/// The scenario's first force phase followed by a fixed dead zone of `width` [s]; the residual
/// motion measured over its last second (y_sp = the phase's position, 50 mm by default).
inline Cycle MeasureDeadZoneCycle(Scenario s, double width) {
  s.switching.policy = SwitchPolicy::kFixed;
  s.switching.fixed_width = width;
  s.program.segments.resize(5);  // hold, move, hold, force, hold
  const SimulationResult r = Simulate(s);
  Cycle c;
  if (!r.ok() || r.dead_zones.empty()) return c;
  const DeadZoneDecision& d = r.dead_zones.front();
  const auto& t = r.series.column("t");
  const auto& y = r.series.column("y");
  const auto& v = r.series.column("v");
  const auto& F = r.series.column("F");
  const auto& F_d = r.series.column("F_d");
  double lo = 1e300, hi = -1e300;
  for (std::size_t i = 0; i < t.size(); ++i) {
    if (t[i] < d.t_zm + width - 1.0 || t[i] > d.t_zm + width - 1e-9) continue;
    c.position = std::max(c.position, std::abs(y[i] - d.y_sp));
    c.velocity = std::max(c.velocity, std::abs(v[i]));
    lo = std::min(lo, F[i] - F_d[i]);
    hi = std::max(hi, F[i] - F_d[i]);
  }
  c.force = hi > lo ? 0.5 * (hi - lo) : 0.0;
  return c;
}

/// The force loop holding F0 = L_model(y_sp, 0) from the state (y_sp + y0, v0, F0 + e_F0), the
/// plant integrated by RK4 at h [s] under the held command; (y - y_sp, v) at every control
/// instant up to t_end [s]. Stops early (returns what it has) if the state leaves the domain.
struct DeadZoneRun {
  std::vector<double> t, y, v, e_F;  // [s], [m], [m/s], F - F0 [N]
  bool ok = true;
};

inline DeadZoneRun RunDeadZone(const PlantParams& plant, const PlantParams& model,
                               const ControllerOptions& controller, double y_sp, double y0,
                               double v0, double e_F0, double t_end, double h) {
  DeadZoneRun run;
  const ForceController law(model, controller);
  const ForceReference r{LoadForce(model, y_sp, 0.0), 0.0};
  State x = EquilibriumState(plant, y_sp + y0);
  x[kV] = v0;
  const double mean = 0.5 * (x[kP1] + x[kP2]);
  const double dP = (r.F + e_F0) / plant.S;
  x[kP1] = mean + 0.5 * dP;
  x[kP2] = mean - 0.5 * dP;
  const int n = static_cast<int>(std::lround(controller.Ts / h));
  for (long k = 0; static_cast<double>(k) * controller.Ts <= t_end; ++k) {
    run.t.push_back(static_cast<double>(k) * controller.Ts);
    run.y.push_back(x[kY] - y_sp);
    run.v.push_back(x[kV]);
    run.e_F.push_back(HydraulicForce(plant, x) - r.F);
    const double u = law.Compute(x, r).u;
    const auto rhs = [&plant, u](const State& s) { return PlantDerivative(plant, s, u); };
    for (int i = 0; i < n; ++i) x = Rk4Step(rhs, x, controller.Ts / n);
    if (CheckDomain(plant, x) != DomainViolation::kNone) {
      run.ok = false;
      return run;
    }
  }
  return run;
}

/// The supervisor recognises unknown friction before the switch under `controller`: the
/// measured motion leaves the model's envelope and no dead zone is feasible (no bumpless
/// claim), with the analytic and the re-initialised policy; with the friction in the model the
/// same run is as predicted.
inline void ExpectTheSupervisorSaysSoWhenTheMotionDoesNotRest(const ControllerOptions& controller) {
  Scenario s = DefaultScenario();
  s.controller = controller;
  s.plant.F_C = s.plant.F_S = 5.0;
  s.model = s.plant;
  s.model->F_C = s.model->F_S = 0.0;
  for (SwitchPolicy policy : {SwitchPolicy::kAnalytic, SwitchPolicy::kReinitialised}) {
    s.switching.policy = policy;
    const SimulationResult r = Simulate(s);
    ASSERT_TRUE(r.ok()) << r.message;
    for (const DeadZoneDecision& d : r.dead_zones) {
      EXPECT_FALSE(d.residual_as_predicted) << ToString(policy);
      EXPECT_FALSE(d.feasible) << ToString(policy);
      EXPECT_NE(d.detail.find("does not come to rest"), std::string::npos) << d.detail;
    }
  }
  s.model = s.plant;
  s.switching.policy = SwitchPolicy::kReinitialised;
  const SimulationResult r = Simulate(s);
  ASSERT_TRUE(r.ok()) << r.message;
  for (const DeadZoneDecision& d : r.dead_zones) EXPECT_TRUE(d.residual_as_predicted) << d.detail;
}

}  // namespace bumpless::testing
