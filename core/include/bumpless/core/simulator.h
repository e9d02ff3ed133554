// The closed-loop simulator: plant + sampled controllers + switching supervisor.
//
// Each control period Ts: sample the state, let the supervisor choose the mode and reference,
// evaluate the active law once, hold u (zero-order hold) while n = Ts / h classical RK4 steps
// of size h integrate the plant (with simulation.control_delay = 1, the u held is the one
// computed at the previous sample). Deterministic; never prints; no heap allocation in the loop
// once the result is reserved.
//
// With spool dynamics (plant.valve, plant.h) the plant state carries the valve states; the
// period is integrated by the instantiation of PlantDerivative of that state size, chosen once
// per period, so the static valve runs exactly the 4-state code. The sensors (and the
// supervisor, the laws and the log's y, v, p1, p2 columns) see the hydraulic-mechanical state;
// the log gains an "x_v [1]" column when the valve has dynamics.
#pragma once

#include <cstdint>
#include <optional>
#include <random>
#include <stop_token>
#include <span>
#include <string>
#include <vector>

#include "bumpless/core/controllers.h"
#include "bumpless/core/metrics.h"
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
  double sigma_v = 0.0;    // velocity noise, standard deviation [m/s] (a rig differentiates y)
};

struct SimulationOptions {
  double plant_step = 1e-5;  // RK4 step h [s]; Ts / h must be an integer
  int decimation = 1;        // log every n-th control sample
  double t_end = 0.0;        // stop time [s]; 0 runs the program to its end
  std::optional<State> x0;   // initial state; default: at rest at program.y_start
                             // (the spool, if it has dynamics, starts at rest at 0)
  SensorNoise noise;
  /// Control periods between computing a command and applying it: 0 (applied over its own
  /// period) or 1 (the command computed at sample k is applied over period k + 1, u = 0 V over
  /// the first period: a rig whose output waits for the next sample). The log's u and a are
  /// the applied command's [-].
  int control_delay = 0;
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

/// Size limits of a run, checked by Validate so that a run's counters and its time series fit
/// (an absurd duration or step is bad input, not an allocation failure or an overflow):
/// the run lasts at most kMaxControlSteps control periods controller.Ts (t_end, or the
/// program's segments plus one max_dead_zone per force phase: 2^31 - 1, 24.8 days at 1 kHz),
/// a control period holds at most kMaxSubsteps RK4 steps, and the time series holds at most
/// kMaxLoggedSamples rows (13 or 14 columns of 8 bytes: up to 1.9 GB; raise decimation for
/// longer runs).
inline constexpr double kMaxControlSteps = 2147483647.0;
inline constexpr double kMaxSubsteps = 1e6;
inline constexpr double kMaxLoggedSamples = 16777216.0;

/// Where a run's logged rows go: held in the result's series, or streamed to a SampleSink.
enum class SeriesStorage {
  kHeld,      // SimulationResult::series holds every row (kMaxLoggedSamples applies)
  kStreamed,  // each row goes to a SampleSink as it is logged; memory does not grow with the run
};

/// Throws std::invalid_argument naming the field of the first invalid input, including the
/// size limits above: "simulation.t_end", "program.segments[i].duration" or "...periods",
/// "switching.max_dead_zone", "simulation.plant_step", "simulation.decimation" (the
/// logged-rows limit only for SeriesStorage::kHeld), "simulation.control_delay".
void Validate(const Scenario& s, SeriesStorage storage = SeriesStorage::kHeld);

/// Receives the logged rows of a run instead of SimulationResult::series (a fatigue program of
/// hours would need gigabytes as a series). Headers is called once, by the Simulation's
/// constructor, with the series' column headers ("t [s]", "y [m]", ...); Append then once per
/// logged row, in the order of the headers. Either may throw (a full disk): the exception
/// leaves the Simulation's constructor or Step, and the run is abandoned.
class SampleSink {
 public:
  virtual ~SampleSink() = default;
  virtual void Headers(std::span<const std::string> headers) = 0;
  virtual void Append(std::span<const double> row) = 0;
};

enum class SimulationStatus {
  kCompleted,
  kLeftPhysicalDomain,  // end of stroke or a pressure outside ]pT, pP[; time in t_event
  kDiverged,            // non-finite state
  kCancelled,           // a stop was requested (std::stop_token) before the end; time in t_event
};
std::string_view ToString(SimulationStatus s);

struct SimulationResult {
  SimulationStatus status = SimulationStatus::kCompleted;
  std::string message = "Simulate was not called.";
  double t_event = 0.0;     // time of the domain event or divergence [s]
  TimeSeries series;        // t, y, v, a, p1, p2, F, u, y_d, v_d, a_d, F_d, mode[, x_v]; its
                            // headers only (no rows) when the rows went to a SampleSink
  std::size_t samples = 0;  // rows logged (in series, or given to the SampleSink)
  double t_first = 0.0;     // time of the first logged row [s] (when samples > 0)
  double t_last = 0.0;      // time of the last logged row [s] (when samples > 0)
  std::vector<SwitchEvent> switches;
  std::vector<PhaseMetrics> phases;
  std::vector<DeadZoneDecision> dead_zones;  // one per force phase, in order
  double move_peak_jerk = 0.0;  // largest |jerk| of the load during the program's moves, over
                                // the plant sub-steps (metrics.h) [m/s^3]
  std::uint64_t seed = 0;       // the noise seed used
  bool ok() const { return status == SimulationStatus::kCompleted; }
};

/// Runs the scenario. Throws std::invalid_argument on invalid input (Validate); every outcome
/// of a valid input is a status in the result. A stop requested through `stop` (from another
/// thread: a Ctrl-C in the Python module, a cancelled job) ends the run within
/// kStopCheckPeriods control periods with status kCancelled.
SimulationResult Simulate(const Scenario& scenario, std::stop_token stop = {});
/// Runs the scenario with its logged rows streamed to `sink` (SeriesStorage::kStreamed): the
/// result's series holds the headers only; every other field is as Simulate's.
SimulationResult Simulate(const Scenario& scenario, SampleSink& sink, std::stop_token stop = {});

/// Control periods between two looks at a stop request in Simulate and Simulation::Run
/// (an atomic load each): 256 periods are 0.26 ms of a 1 kHz loop's run time.
inline constexpr long kStopCheckPeriods = 256;

/// The closed loop as an object that advances one control period at a time. A copy is a
/// checkpoint: the tuner re-simulates from the start of a dead zone instead of from t = 0.
///
///   Simulation sim(scenario);
///   sim.RunUntilDeadZone(0);            // stop just before phase 0's dead zone is decided
///   Simulation trial = sim;             // checkpoint
///   trial.SetDeadZoneWidth(0, 0.42);    // [s]
///   trial.Run();
///   SimulationResult r = std::move(trial).Finish();
class Simulation {
 public:
  /// Throws std::invalid_argument on invalid input (Validate). With a `sink`, the logged rows
  /// go to it (SeriesStorage::kStreamed) and the series is not reserved; the sink must outlive
  /// the Simulation, and a copy (a checkpoint) streams to the same sink.
  explicit Simulation(const Scenario& scenario, SampleSink* sink = nullptr);

  /// One control period. Returns false once the run has ended (program finished, t_end
  /// reached, or a domain event).
  bool Step();
  /// Steps until the end.
  void Run();
  /// Steps until the end or until a stop is requested (checked every kStopCheckPeriods control
  /// periods): then the run ends with status kCancelled at time().
  void Run(std::stop_token stop);
  /// Steps until the control instant at which the dead zone of force phase `phase` will be
  /// decided, without deciding it. Returns false if the run ended before.
  bool RunUntilDeadZone(int phase);
  /// Steps while time() < t [s].
  void RunUntil(double t);
  /// Overrides the width of a dead zone not decided yet (policy becomes kSupplied for it) [s].
  void SetDeadZoneWidth(int phase, double width);
  /// The residual model (switching.residual_model) of the dead zones not decided yet.
  void SetResidualModel(ResidualModelKind kind);

  double time() const;                                      // next control instant [s]
  const State& state() const;                               // true plant state at time()
  const ValveState& valve_state() const { return valve_; }  // spool (x_v [1], dx_v/dt [1/s])
  bool finished() const { return finished_; }
  const SimulationResult& result() const { return result_; }
  /// The switches recorded so far (their metrics still accumulating while a window is open).
  const std::vector<SwitchEvent>& switches() const { return metrics_.switches(); }
  /// The result, with metrics closed. The object is left empty.
  SimulationResult Finish() &&;

 private:
  /// Integrates one control period with the command u held, on the N-state plant; false on a
  /// domain event (recorded in the result).
  template <int N>
  bool IntegratePeriod(double t, double u);

  Scenario scenario_;
  SampleSink* sink_ = nullptr;
  PlantParams model_;
  PositionController position_;
  ForceController force_;
  Supervisor supervisor_;
  MetricsRecorder metrics_;
  SimulationResult result_;
  State x_;
  ValveState valve_ = ValveState::Zero();
  long k_ = 0;
  long max_steps_ = 0;
  int substeps_ = 1;
  double h_ = 0.0;
  double computed_u_ = 0.0;  // the command computed at the previous sample [V]
  bool finished_ = false;
  std::mt19937_64 rng_;
  std::normal_distribution<double> unit_normal_{0.0, 1.0};
};

}  // namespace bumpless
