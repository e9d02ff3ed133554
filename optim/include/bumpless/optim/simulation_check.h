// The analytic dead zone against the nonlinear closed loop: the realised switch-back peak of a
// few simulated benches next to the admissible F_tol (DESIGN.md sections 4-7).
//
// For every stiffness k in `k`, damping ratio zeta in `zeta` (plant b = 2 zeta sqrt(k M), M of
// the scenario's plant) and residual model in `models`, the scenario is simulated (Simulate,
// 4th-order plant, sampled controllers) with SwitchPolicy::kAnalytic and that residual model.
// The plant keeps the scenario's servo-valve: with spool dynamics in plant.valve (issue 17) the
// state carries the 1 or 2 spool states and the dead zone comes from the valve-aware sampled
// model. The controllers' model is the plant itself (the laws know the valve). Force amplitudes are scaled by k / k_scenario, so
// the motion stays the scenario's (the default program's 50 N at 1000 N/m is 5 cm). The peak is
// the largest SwitchEvent::peak_force_deviation [N] over the S2 -> S1 switches, judged against
// F_tol as it is; the S1 -> S2 switches are judged by their excess over the hold-ripple floor
// (bumpless/core/switch_floor.h: WorstToForceExcess), as compare and commission judge them. A
// row gives the switch to force with the largest excess (its index, peak, floor and excess,
// one switch's) and, apart, the largest switch-to-force peak of the run, which may belong to
// another switch.
//
// Units: k [N/m], b [N s/m], peaks and F_tol [N], widths [s].
#pragma once

#include <string>
#include <vector>

#include "bumpless/core/simulator.h"

namespace bumpless::optim {

struct SimulationCheckOptions {
  Scenario scenario;                      // bench, controllers, program, F_tol, eps_F
  std::vector<double> k = {1e3, 1e4};     // plant stiffnesses [N/m]
  std::vector<double> zeta = {0.5, 2.0};  // plant damping ratios [1]
  std::vector<ResidualModelKind> models = {ResidualModelKind::kSampled, ResidualModelKind::kPaper};
};

struct SimulationCheckRow {
  double k = 0.0;     // [N/m]
  double zeta = 0.0;  // [1]
  double b = 0.0;     // [N s/m]
  ResidualModelKind model = ResidualModelKind::kSampled;
  double amplitude_scale = 1.0;  // k / k_scenario [1]
  SimulationStatus status = SimulationStatus::kCompleted;
  std::string message;         // the simulation's
  std::vector<double> widths;  // dead-zone widths, one per force phase [s]
  bool all_feasible = true;    // every dead zone had a finite analytic width
  bool measured = false;       // the run completed and saw every switch's window
  double peak = 0.0;           // max switch-back (S2 -> S1) |F - F_expected| [N]
  double peak_to_force = 0.0;  // max S1 -> S2 |F - F_expected| over the run [N]
  // The S1 -> S2 switch with the largest excess peak - F_floor (WorstToForceExcess); the three
  // values below are that one switch's, so they belong together (peak - floor = excess).
  int excess_switch = -1;           // its SwitchEvent::index (-1: none)
  double excess_switch_peak = 0.0;  // its peak |F - F_expected| [N]
  double floor_to_force = 0.0;      // its F_floor [N]
  double excess_to_force = 0.0;     // its peak - F_floor, the largest over S1 -> S2 [N]
  double F_tol = 0.0;               // admissible switch-back peak and S1 -> S2 excess [N]
  bool within() const {
    return status == SimulationStatus::kCompleted && measured && peak <= F_tol &&
           excess_to_force <= F_tol;
  }
};

/// Runs the grid serially, in the order k, zeta, model. Deterministic.
/// @throws std::invalid_argument on an invalid scenario or an empty / non-positive grid.
std::vector<SimulationCheckRow> CheckAgainstSimulation(const SimulationCheckOptions& options);

}  // namespace bumpless::optim
