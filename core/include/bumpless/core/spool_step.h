// The spool's resolution rule of the simulation (issue 17, valve dynamics): classical RK4 on the
// second-order spool x'' = w_v^2 (u - x) - 2 zeta w_v x', w_v = 2 pi f_v, at the plant step h
// keeps its step error below 0.03 % while w_v h <= 0.5 (its stability edge is w_v h = 2.8).
// Written once: the simulator refuses a plant_step that breaks it (simulator.cc), and the
// verification boxes refuse a valve_bandwidth range the simulation could not run
// (apps/io/src/verification_boxes.cc).
#pragma once

#include <numbers>

namespace bumpless {

/// The largest w_v h [1] the simulation accepts.
inline constexpr double kMaxSpoolStepProduct = 0.5;

/// Whether RK4 at plant step h [s] resolves a spool of bandwidth f_v [Hz]: 2 pi f_v h <= 0.5.
/// False for NaN.
inline bool ResolvesSpool(double f_v, double h) {
  return 2.0 * std::numbers::pi * f_v * h <= kMaxSpoolStepProduct;
}

/// The fastest spool [Hz] that RK4 at plant step h [s] resolves: 0.5 / (2 pi h).
inline double FastestResolvedSpool(double h) {
  return kMaxSpoolStepProduct / (2.0 * std::numbers::pi * h);
}

}  // namespace bumpless
