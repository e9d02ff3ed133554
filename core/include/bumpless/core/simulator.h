// The closed-loop simulator: plant + sampled controllers + switching supervisor.
//
// Each control period Ts: sample the state, let the supervisor choose the mode and reference,
// evaluate the active law once, hold u (zero-order hold) while n = Ts / h classical RK4 steps
// of size h integrate the plant. Deterministic; never prints; no heap allocation in the loop
// once the result is reserved.
#pragma once

#include <cstdint>
#include <optional>
#include <string>
#include <vector>

#include "bumpless/core/controllers.h"
#include "bumpless/core/params.h"
#include "bumpless/core/plant.h"
#include "bumpless/core/program.h"
#include "bumpless/core/supervisor.h"
#include "bumpless/core/time_series.h"

namespace bumpless {

/// Seeded Gaussian sensor noise added to the logged (and, optionally, fed-back) measurements.
struct SensorNoise {
  double sigma_y = 0.0;    // position noise, standard deviation [m]
  double sigma_p = 0.0;    // chamber pressure noise, standard deviation [Pa]
  bool feed_back = true;   // the controllers see the noisy measurement too
  std::uint64_t seed = 1;  // echoed in the result
};

struct SimulationOptions {
  double plant_step = 1e-5;        // RK4 step h [s]; Ts / h must be an integer
  int decimation = 1;              // log every n-th control sample
  double t_end = 0.0;              // stop time [s]; 0 runs the program to its end
  std::optional<State> x0;         // initial state; default: at rest at program.y_start
  SensorNoise noise;
};

/// A complete run description: the plant simulated, the controllers' model of it, the laws,
/// the program and the switching. `model` defaults to the plant itself.
struct Scenario {
  PlantParams plant;
  std::optional<PlantParams> model;
  ControllerOptions controller;
  Program program;
  SwitchingOptions switching;
  SimulationOptions simulation;
};

/// The default bench and program (DESIGN.md sections 1 and 6), analytic switching.
Scenario DefaultScenario();

/// Throws std::invalid_argument naming the field of the first invalid input.
void Validate(const Scenario& s);

enum class SimulationStatus {
  kCompleted,
  kLeftPhysicalDomain,  // end of stroke or a pressure outside ]pT, pP[; time in t_event
  kDiverged,            // non-finite state
};
std::string_view ToString(SimulationStatus s);

/// One S1 <-> S2 transition and what it did to the rig.
struct SwitchEvent {
  int index = 0;              // 0-based
  int phase = 0;              // force phase (0-based) the switch belongs to
  double t = 0.0;             // switching instant [s]
  Mode from = Mode::kPosition;
  Mode to = Mode::kForce;
  SwitchReason reason = SwitchReason::kForceSegmentStart;
  double dead_zone = 0.0;     // width of the dead zone before a switch back [s]
  double peak_force_deviation = 0.0;  // max |F - F_expected| over the window [N]
  double peak_velocity = 0.0;         // max |v| over the window [m/s]
  double acceleration_jump = 0.0;     // max |a - a_expected| over the window [m/s^2]
  double position_error = 0.0;        // y - y_d at the switch [m]
};

/// Tracking quality of one program phase (a maximal interval of one mode).
struct PhaseMetrics {
  int index = 0;
  Mode mode = Mode::kPosition;
  double t_begin = 0.0;     // [s]
  double t_end = 0.0;       // [s]
  double rms_error = 0.0;   // RMS of y - y_d [m] (position) or F - F_d [N] (force)
  double max_error = 0.0;   // max |.| of the same [m] or [N]
};

struct SimulationResult {
  SimulationStatus status = SimulationStatus::kCompleted;
  std::string message = "Simulate was not called.";
  double t_event = 0.0;     // time of the domain event or divergence [s]
  TimeSeries series;        // t, y, v, a, p1, p2, F, u, y_d, v_d, a_d, F_d, mode
  std::vector<SwitchEvent> switches;
  std::vector<PhaseMetrics> phases;
  std::vector<DeadZoneDecision> dead_zones;  // one per force phase, in order
  std::uint64_t seed = 0;   // the noise seed used
  bool ok() const { return status == SimulationStatus::kCompleted; }
};

/// Runs the scenario. Throws std::invalid_argument on invalid input (Validate); every outcome
/// of a valid input is a status in the result.
SimulationResult Simulate(const Scenario& scenario);

}  // namespace bumpless
