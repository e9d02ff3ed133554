#include "bumpless/core/switch_floor.h"

#include <algorithm>
#include <cmath>
#include <cstddef>
#include <numbers>
#include <vector>

#include "bumpless/core/hydraulics.h"
#include "bumpless/core/program.h"

namespace bumpless {

double HoldRippleFloor(const PlantParams& plant, double Ts, double y_sp, const SwitchEvent& e) {
  if (e.to != Mode::kForce) return 0.0;
  const double Kh = VelocityPressureGain(plant, y_sp) * plant.S;              // [N/m]
  const double a = std::max(0.0, e.peak_acceleration - e.acceleration_jump);  // [m/s^2]
  // x = w_h Ts / 4, w_h = sqrt(Kh / M): a hold shorter than half the hydraulic period has the
  // floor M |a| tan^2(x); a longer one has none that a held command is known to reach.
  const double x = 0.25 * std::sqrt(Kh / plant.M) * Ts;  // [rad]
  if (!(x < 0.5 * std::numbers::pi)) return 0.0;
  const double t = std::tan(x);
  return plant.M * a * t * t;
}

double PhasePosition(const Scenario& s, const SimulationResult& r, int phase) {
  for (const DeadZoneDecision& d : r.dead_zones) {
    if (d.phase == phase) return d.y_sp;
  }
  const std::vector<double> y_sp = ForcePhasePositions(s.program);
  if (phase < 0 || static_cast<std::size_t>(phase) >= y_sp.size()) return 0.0;
  return y_sp[static_cast<std::size_t>(phase)];
}

std::optional<ToForceExcess> WorstToForceExcess(const Scenario& s, const SimulationResult& r) {
  if (!r.ok()) return std::nullopt;
  ToForceExcess worst;
  for (const SwitchEvent& e : r.switches) {
    if (e.to != Mode::kForce) continue;
    if (!e.window_complete) return std::nullopt;
    const double floor = HoldRippleFloor(s.plant, s.controller.Ts, PhasePosition(s, r, e.phase), e);
    const double excess = e.peak_force_deviation - floor;
    if (worst.count == 0 || excess > worst.excess) {
      worst.index = e.index;
      worst.peak = e.peak_force_deviation;
      worst.floor = floor;
      worst.excess = excess;
    }
    ++worst.count;
  }
  return worst;
}

}  // namespace bumpless
