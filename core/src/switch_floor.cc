#include "bumpless/core/switch_floor.h"

#include <cmath>
#include <numbers>

#include "bumpless/core/hydraulics.h"

namespace bumpless {

HoldRippleGains HoldRippleGainsAt(const PlantParams& plant, double Ts, double y) {
  const double Kh = VelocityPressureGain(plant, y) * plant.S;  // [N/m]
  // x = w_h Ts / 4, w_h = sqrt(Kh / M): a hold shorter than half the hydraulic period has the
  // floor M |a| tan^2(x); a longer one has none that a held command is known to reach.
  const double x = 0.25 * std::sqrt(Kh / plant.M) * Ts;  // [rad]
  if (!(x < 0.5 * std::numbers::pi)) return {};
  const double t = std::tan(x);
  return {plant.M * t * t, plant.M * x * x};
}

double HoldRippleGain(const PlantParams& plant, double Ts, double y) {
  return HoldRippleGainsAt(plant, Ts, y).tangent;
}

std::optional<ToForceExcess> WorstToForceExcess(const SimulationResult& r) {
  if (!r.ok()) return std::nullopt;
  ToForceExcess worst;
  for (const SwitchEvent& e : r.switches) {
    if (e.to != Mode::kForce) continue;
    if (!e.window_complete) return std::nullopt;
    const double floor = e.hold_ripple_floor;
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
