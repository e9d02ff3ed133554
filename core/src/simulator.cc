#include "bumpless/core/simulator.h"

#include <algorithm>
#include <array>
#include <cmath>
#include <random>
#include <sstream>
#include <stdexcept>

#include "bumpless/core/integrator.h"

namespace bumpless {
namespace {

// Plant step and control period must be commensurate to this relative precision.
constexpr double kStepRatioTolerance = 1e-9;

enum Column : std::size_t {
  kColT, kColY, kColV, kColA, kColP1, kColP2, kColF, kColU, kColYd, kColVd, kColAd, kColFd,
  kColMode, kColumnCount
};

std::vector<std::string> Headers() {
  return {"t [s]",      "y [m]",    "v [m/s]",      "a [m/s^2]", "p1 [Pa]",
          "p2 [Pa]",    "F [N]",    "u [V]",        "y_d [m]",   "v_d [m/s]",
          "a_d [m/s^2]", "F_d [N]", "mode [-]"};
}

// Per-switch window peaks and per-phase tracking statistics, fed once per control instant.
class MetricsRecorder {
 public:
  MetricsRecorder(const PlantParams& model, double window, std::size_t max_switches)
      : model_(model), window_(window) {
    switches_.reserve(max_switches);
    phases_.reserve(max_switches + 1);
  }

  void Record(double t, const State& x, double a, const SupervisorOutput& out, double dead_zone,
              int phase) {
    if (out.switched || phases_.empty()) {
      ClosePhase(t);
      phases_.push_back(PhaseMetrics{static_cast<int>(phases_.size()), out.mode, t, t, 0.0, 0.0});
      sum_sq_ = 0.0;
      samples_ = 0;
    }
    if (out.switched) {
      SwitchEvent e;
      e.index = static_cast<int>(switches_.size());
      e.phase = phase;
      e.t = t;
      e.from = out.mode == Mode::kForce ? Mode::kPosition : Mode::kForce;
      e.to = out.mode;
      e.reason = out.reason;
      e.dead_zone = out.mode == Mode::kPosition ? dead_zone : 0.0;
      e.position_error = x[kY] - out.position.y;
      switches_.push_back(e);
    }
    const double F = HydraulicForce(model_, x);
    const double error = out.mode == Mode::kPosition ? x[kY] - out.position.y : F - out.force.F;
    sum_sq_ += error * error;
    ++samples_;
    PhaseMetrics& p = phases_.back();
    p.t_end = t;
    p.max_error = std::max(p.max_error, std::abs(error));
    p.rms_error = std::sqrt(sum_sq_ / static_cast<double>(samples_));

    if (!switches_.empty() && t <= switches_.back().t + window_) {
      SwitchEvent& e = switches_.back();
      const double a_expected = out.mode == Mode::kPosition
                                    ? out.position.a
                                    : (out.force.F - LoadForce(model_, x[kY], x[kV])) / model_.M;
      e.peak_force_deviation = std::max(e.peak_force_deviation, std::abs(F - out.force.F));
      e.peak_velocity = std::max(e.peak_velocity, std::abs(x[kV]));
      e.acceleration_jump = std::max(e.acceleration_jump, std::abs(a - a_expected));
    }
  }

  void ClosePhase(double t) {
    if (!phases_.empty()) phases_.back().t_end = t;
  }

  std::vector<SwitchEvent> TakeSwitches() { return std::move(switches_); }
  std::vector<PhaseMetrics> TakePhases() { return std::move(phases_); }

 private:
  PlantParams model_;
  double window_;
  std::vector<SwitchEvent> switches_;
  std::vector<PhaseMetrics> phases_;
  double sum_sq_ = 0.0;
  long samples_ = 0;
};

}  // namespace

std::string_view ToString(SimulationStatus s) {
  switch (s) {
    case SimulationStatus::kCompleted: return "completed";
    case SimulationStatus::kLeftPhysicalDomain: return "left the physical domain";
    case SimulationStatus::kDiverged: return "diverged";
  }
  return "unknown";
}

std::string_view ToString(SwitchReason r) {
  switch (r) {
    case SwitchReason::kForceSegmentStart: return "force segment start";
    case SwitchReason::kDeadZoneElapsed: return "dead zone elapsed";
    case SwitchReason::kHysteresisRelease: return "hysteresis release";
  }
  return "unknown";
}

Scenario DefaultScenario() {
  Scenario s;
  s.program = DefaultProgram();
  return s;
}

void Validate(const Scenario& s) {
  Validate(s.plant, "plant");
  if (s.model) Validate(*s.model, "model");
  Validate(s.controller, "controller");
  Validate(s.program, s.plant, "program");
  Validate(s.switching, "switching");
  const SimulationOptions& o = s.simulation;
  auto fail = [](std::string_view field, std::string_view what, double got) {
    std::ostringstream msg;
    msg << "simulation." << field << ": " << what << " (got " << got << ")";
    throw std::invalid_argument(msg.str());
  };
  if (!(o.plant_step > 0.0) || !std::isfinite(o.plant_step)) {
    fail("plant_step", "must be > 0 s", o.plant_step);
  }
  const double ratio = s.controller.Ts / o.plant_step;
  if (ratio < 1.0 - kStepRatioTolerance ||
      std::abs(ratio - std::round(ratio)) > kStepRatioTolerance * ratio) {
    fail("plant_step", "must divide the control period controller.Ts an integer number of times",
         o.plant_step);
  }
  if (o.decimation < 1) fail("decimation", "must be >= 1", o.decimation);
  if (!(o.t_end >= 0.0) || !std::isfinite(o.t_end)) fail("t_end", "must be >= 0 s", o.t_end);
  if (!(o.noise.sigma_y >= 0.0)) fail("noise.sigma_y", "must be >= 0 m", o.noise.sigma_y);
  if (!(o.noise.sigma_p >= 0.0)) fail("noise.sigma_p", "must be >= 0 Pa", o.noise.sigma_p);
  if (o.x0) {
    if (CheckDomain(s.plant, *o.x0) != DomainViolation::kNone) {
      throw std::invalid_argument("simulation.x0: " +
                                  DescribeViolation(s.plant, *o.x0, CheckDomain(s.plant, *o.x0)));
    }
  }
}

SimulationResult Simulate(const Scenario& scenario) {
  Validate(scenario);
  const PlantParams& plant = scenario.plant;
  const PlantParams model = scenario.model.value_or(plant);
  const ControllerOptions& ctrl = scenario.controller;
  const SimulationOptions& opt = scenario.simulation;

  const PositionController position(model, ctrl);
  const ForceController force(model, ctrl);
  Supervisor supervisor(scenario.program, model, ctrl, scenario.switching);

  const double Ts = ctrl.Ts;
  const int substeps = static_cast<int>(std::lround(Ts / opt.plant_step));
  const double h = Ts / substeps;
  const double horizon =
      opt.t_end > 0.0 ? opt.t_end
                      : supervisor.NominalDuration() +
                            supervisor.force_phase_count() * scenario.switching.max_dead_zone;
  const auto max_steps = static_cast<long>(std::ceil(horizon / Ts + 0.5));

  SimulationResult result;
  result.seed = opt.noise.seed;
  result.series = TimeSeries(Headers());
  result.series.Reserve(static_cast<std::size_t>(max_steps / opt.decimation + 2));
  MetricsRecorder metrics(model, scenario.switching.metrics_window,
                          2 * static_cast<std::size_t>(supervisor.force_phase_count()) + 1);

  std::mt19937_64 rng(opt.noise.seed);
  std::normal_distribution<double> unit_normal(0.0, 1.0);
  const bool noisy = opt.noise.sigma_y > 0.0 || opt.noise.sigma_p > 0.0;

  State x = opt.x0.value_or(EquilibriumState(plant, scenario.program.y_start));
  auto rhs_for = [&plant](double u) {
    return [&plant, u](const State& s) { return PlantDerivative(plant, s, u); };
  };

  result.status = SimulationStatus::kCompleted;
  result.message = "completed";
  std::array<double, kColumnCount> row{};
  for (long k = 0;; ++k) {
    const double t = static_cast<double>(k) * Ts;
    State measured = x;
    if (noisy) {
      measured[kY] += opt.noise.sigma_y * unit_normal(rng);
      measured[kP1] += opt.noise.sigma_p * unit_normal(rng);
      measured[kP2] += opt.noise.sigma_p * unit_normal(rng);
    }
    const State& fed_back = opt.noise.feed_back ? measured : x;
    const SupervisorOutput out = supervisor.Step(t, fed_back);
    const Command cmd = out.mode == Mode::kPosition ? position.Compute(fed_back, out.position)
                                                    : force.Compute(fed_back, out.force);
    const double a = PlantDerivative(plant, x, cmd.u)[kV];

    const double dead_zone =
        supervisor.dead_zones().empty() ? 0.0 : supervisor.dead_zones().back().width;
    metrics.Record(t, x, a, out, dead_zone,
                   std::max(0, static_cast<int>(supervisor.dead_zones().size()) -
                                   (out.mode == Mode::kForce ? 0 : 1)));

    const bool last = out.finished || (opt.t_end > 0.0 && t >= opt.t_end - 1e-9 * Ts) ||
                      k >= max_steps;
    if (k % opt.decimation == 0 || last) {
      row = {t,          measured[kY],  x[kV],       a,          measured[kP1],
             measured[kP2], plant.S * (measured[kP1] - measured[kP2]), cmd.u, out.position.y,
             out.position.v, out.position.a, out.force.F, static_cast<double>(out.mode)};
      result.series.Append(row);
    }
    if (last) break;

    const auto rhs = rhs_for(cmd.u);
    for (int i = 0; i < substeps; ++i) {
      x = Rk4Step(rhs, x, h);
      const DomainViolation why = CheckDomain(plant, x);
      if (why != DomainViolation::kNone) {
        result.t_event = t + (i + 1) * h;
        result.status = why == DomainViolation::kNotFinite ? SimulationStatus::kDiverged
                                                           : SimulationStatus::kLeftPhysicalDomain;
        std::ostringstream msg;
        msg << ToString(result.status) << " at t = " << result.t_event
            << " s: " << DescribeViolation(plant, x, why);
        result.message = msg.str();
        break;
      }
    }
    if (result.status != SimulationStatus::kCompleted) break;
  }
  metrics.ClosePhase(result.series.column(kColT).back());
  result.switches = metrics.TakeSwitches();
  result.phases = metrics.TakePhases();
  result.dead_zones.reserve(supervisor.dead_zones().size());
  for (const DeadZoneDecision& d : supervisor.dead_zones()) result.dead_zones.push_back(d);
  return result;
}

}  // namespace bumpless
