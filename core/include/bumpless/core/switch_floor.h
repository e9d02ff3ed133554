// The hold-ripple floor of a position-to-force switch, and how far a switch's peak rises above
// it (issue 14, "both switching directions are measured and judged against F_tol"). Written
// once here; `compare` (PolicyRun, policy_comparison.h), verify's simulation check
// (optim/simulation_check.h), `tune` (optim/tuner.h: DeadZoneReport::entry_within) and
// commission's specification (commissioning.h, CheckSpecification) all judge S1 -> S2 by it.
//
// What F - F_expected does at S1 -> S2 (measured on data/logs/commissioning.csv and rig.csv,
// `bumpless commission`, run.csv): the position loop leaves e_F = F - F0 = 0.65 to 0.73 N
// before the switch; the force law takes it to 0.1 to 0.2 N within one control period
// (K_f Ts = 1) and the load starts from rest, |v| < 0.1 mm/s. So the switch itself is no bump:
// the peak of the window (0.2 s) is the force law's tracking of the program's sine, which
// accelerates the load from the first sample on:
//   - the continuous-time law (controllers.h) leaves e_F ~ -2.5 to -3 N per m/s^2 of load
//     acceleration (its half-sample prediction misses the hydraulic mode) and, with friction,
//     the stick events (a load that sticks within a hold loses the compression flow of its
//     velocity): 1.91 and 5.02 N on commissioning.csv (20 N of friction), 2.40 and 3.29 N on
//     rig.csv, and the same again later in each force phase (its max |F - F_d| 4.29 and 7.12 N);
//   - the sampled-data law (ForceGains::sampled_force_law) predicts the hold and centres the
//     ripple no held command removes: within a hold the piston's velocity changes by a Ts while
//     the valve's flow is held, so F bulges from its chord by Kh a Ts^2 / 8, and the smallest
//     max |E| a held command gives is half of it,
//       F_floor = Kh(y_sp) |a| Ts^2 / 16,   Kh = beta S^2 (1/V1 + 1/V2)          [N]
//     (0.99 N per m/s^2 at y_sp = 50 mm on the default bench; hydraulics.h
//     VelocityPressureGain). Any controller held over Ts leaves it while the program
//     accelerates the load; it is not the switch's.
// So a position-to-force switch is judged by what it adds to that floor:
//   excess = peak |F - F_expected| - F_floor <= F_tol,
//   |a| = max(0, |a|_max - |a - a_expected|_max)
// over the switch's window (metrics.h: sub-step maxima; F_expected the force reference,
// planned before the switch). |a| is the expected acceleration's lower bound (|a_expected| >=
// |a| - |a - a_expected| at every sub-step), so an acceleration the switch itself causes raises
// its peak, not its floor. A switch back (S2 -> S1) has no floor: its peak is judged against
// F_tol as it is. Measured (`bumpless commission --log data/logs/commissioning.csv`, and on
// rig.csv): peaks 1.10 / 1.26 N and 1.38 / 1.93 N, the largest 0.15 N (commissioning.csv) and
// 0.24 N (rig.csv) above its floor.
//
// Units: forces [N], Ts [s], y_sp [m].
#pragma once

#include <optional>

#include "bumpless/core/simulator.h"

namespace bumpless {

/// F_floor [N] of the position-to-force switch `e` (see the header): Kh(y_sp) max(0,
/// e.peak_acceleration - e.acceleration_jump) Ts^2 / 16 for the plant `plant` held at y_sp [m]
/// by a controller of period Ts [s]. 0 for a switch back (e.to == Mode::kPosition): that
/// direction has no floor.
double HoldRippleFloor(const PlantParams& plant, double Ts, double y_sp, const SwitchEvent& e);

/// The position-to-force switch of a run that rises most above its floor.
struct ToForceExcess {
  int count = 0;        // S1 -> S2 switches of the run (0: none, the fields below are 0)
  int index = -1;       // SwitchEvent::index of the switch with the largest excess
  double peak = 0.0;    // its peak |F - F_expected| [N]
  double floor = 0.0;   // its F_floor [N]
  double excess = 0.0;  // peak - floor [N], the largest over the run's S1 -> S2 switches
};

/// The y_sp [m] a switch of force phase `phase` holds in run `r` of `s`: the phase's dead-zone
/// decision (DeadZoneDecision::y_sp, which contact detection may have moved) when the run got
/// there, else the program's (ForcePhasePositions); 0 for a phase the program does not have.
double PhasePosition(const Scenario& s, const SimulationResult& r, int phase);

/// The largest excess over the S1 -> S2 switches of run `r` of scenario `s` (its plant, its
/// controller's Ts; PhasePosition), or nothing when the run did not complete or a window is
/// incomplete (unknown, never a value: WorstSwitch).
std::optional<ToForceExcess> WorstToForceExcess(const Scenario& s, const SimulationResult& r);

}  // namespace bumpless
