#include "bumpless/core/simulator.h"

#include <algorithm>
#include <array>
#include <cmath>
#include <span>
#include <sstream>
#include <stdexcept>

#include "bumpless/core/integrator.h"
#include "bumpless/core/spool_step.h"
#include "bumpless/core/validation.h"

namespace bumpless {
namespace {

// Plant step and control period must be commensurate to this relative precision.
constexpr double kStepRatioTolerance = 1e-9;

enum Column : std::size_t {
  kColT,
  kColY,
  kColV,
  kColA,
  kColP1,
  kColP2,
  kColF,
  kColU,
  kColYd,
  kColVd,
  kColAd,
  kColFd,
  kColMode,
  kColumnCount
};

std::vector<std::string> Headers(ValveModel valve) {
  std::vector<std::string> h = {"t [s]",       "y [m]",   "v [m/s]", "a [m/s^2]", "p1 [Pa]",
                                "p2 [Pa]",     "F [N]",   "u [V]",   "y_d [m]",   "v_d [m/s]",
                                "a_d [m/s^2]", "F_d [N]", "mode [-]"};
  if (valve != ValveModel::kStatic) h.emplace_back("x_v [1]");
  return h;
}

[[noreturn]] void FailSimulation(std::string_view field, std::string_view what, double got) {
  throw FieldError("simulation." + std::string(field), std::string(what), FieldValueText(got));
}

/// How long a run lasts [s]: t_end, or the program's segments plus one max_dead_zone per force
/// phase (the longest the supervisor can take).
double RunHorizon(const Scenario& s) {
  if (s.simulation.t_end > 0.0) return s.simulation.t_end;
  return ProgramDuration(s.program) + CountForcePhases(s.program) * s.switching.max_dead_zone;
}

/// The number of control steps of a run, the last one included.
double ControlSteps(const Scenario& s) {
  return std::ceil(RunHorizon(s) / s.controller.Ts + 0.5);
}

/// The size limits of simulator.h: the run's control periods and its logged samples, naming
/// the key that makes the run too long.
void ValidateRunLength(const Scenario& s, SeriesStorage storage) {
  const double Ts = s.controller.Ts;
  const SimulationOptions& o = s.simulation;
  auto too_long = [Ts](double duration) { return !(duration / Ts <= kMaxControlSteps); };
  auto limit = [Ts](std::string_view what) {
    std::ostringstream out;
    out << what << " more than " << static_cast<long long>(kMaxControlSteps)
        << " control periods of controller.Ts = " << Ts << " s (at most " << kMaxControlSteps * Ts
        << " s)";
    return out.str();
  };
  if (o.t_end > 0.0) {
    if (too_long(o.t_end)) FailSimulation("t_end", limit("the run would last"), o.t_end);
  } else {
    double horizon = 0.0;
    for (std::size_t i = 0; i < s.program.segments.size(); ++i) {
      const Segment& segment = s.program.segments[i];
      const double d = SegmentDuration(segment);
      if (too_long(d)) {
        const bool force = std::holds_alternative<ForceSineSegment>(segment);
        std::ostringstream field;
        field << "segments[" << i << "]." << (force ? "periods" : "duration");
        FailField("program", field.str(),
                  limit(force ? "the segment (periods / frequency) lasts" : "the segment lasts"),
                  force ? std::get<ForceSineSegment>(segment).periods : d);
      }
      horizon += d;
    }
    const double dead_zones = CountForcePhases(s.program) * s.switching.max_dead_zone;
    if (too_long(dead_zones)) {
      FailField("switching", "max_dead_zone", limit("one per force phase, the dead zones last"),
                s.switching.max_dead_zone);
    }
    horizon += dead_zones;
    if (too_long(horizon)) {
      FailField("program", "segments", limit("with its dead zones, the program lasts"), horizon);
    }
  }
  const double samples = ControlSteps(s) / o.decimation + 2.0;
  if (storage == SeriesStorage::kHeld && samples > kMaxLoggedSamples) {
    std::ostringstream what;
    what << "the run would log " << static_cast<long long>(samples) << " samples, more than "
         << static_cast<long long>(kMaxLoggedSamples)
         << " (rows of up to 14 columns of 8 bytes); a run this long needs decimation >= "
         << static_cast<long long>(std::ceil(samples * o.decimation / kMaxLoggedSamples));
    FailSimulation("decimation", what.str(), o.decimation);
  }
}

}  // namespace

std::string_view ToString(SimulationStatus s) {
  switch (s) {
    case SimulationStatus::kCompleted:
      return "completed";
    case SimulationStatus::kLeftPhysicalDomain:
      return "left the physical domain";
    case SimulationStatus::kDiverged:
      return "diverged";
    case SimulationStatus::kCancelled:
      return "cancelled";
  }
  return "unknown";
}

Scenario DefaultScenario() {
  Scenario s;
  s.program = DefaultProgram();
  return s;
}

void Validate(const Scenario& s, SeriesStorage storage) {
  Validate(s.plant, "plant");
  if (s.model) Validate(*s.model, "model");
  Validate(s.controller, "controller");
  Validate(s.program, s.plant, "program");
  Validate(s.switching, "switching");
  const SimulationOptions& o = s.simulation;
  if (!(o.plant_step > 0.0) || !std::isfinite(o.plant_step)) {
    FailSimulation("plant_step", "must be a finite number > 0 s", o.plant_step);
  }
  const double ratio = s.controller.Ts / o.plant_step;
  if (ratio < 1.0 - kStepRatioTolerance ||
      std::abs(ratio - std::round(ratio)) > kStepRatioTolerance * ratio) {
    FailSimulation("plant_step",
                   "must divide the control period controller.Ts an integer number of times",
                   o.plant_step);
  }
  // RK4 on the spool (spool_step.h).
  if (s.plant.valve != ValveModel::kStatic &&
      !ResolvesSpool(s.plant.valve_bandwidth, o.plant_step)) {
    FailSimulation("plant_step",
                   "must resolve the spool dynamics, 2 pi plant.valve_bandwidth plant_step <= 0.5",
                   o.plant_step);
  }
  if (ratio > kMaxSubsteps) {
    std::ostringstream what;
    what << "must divide the control period controller.Ts = " << s.controller.Ts
         << " s into at most " << kMaxSubsteps << " RK4 steps";
    FailSimulation("plant_step", what.str(), o.plant_step);
  }
  if (o.decimation < 1) FailSimulation("decimation", "must be >= 1", o.decimation);
  if (o.control_delay != 0 && o.control_delay != 1) {
    FailSimulation("control_delay", "must be 0 or 1 (control periods)", o.control_delay);
  }
  if (!(o.t_end >= 0.0) || !std::isfinite(o.t_end))
    FailSimulation("t_end", "must be >= 0 s", o.t_end);
  ValidateRunLength(s, storage);
  if (!(o.noise.sigma_y >= 0.0) || !std::isfinite(o.noise.sigma_y)) {
    FailSimulation("noise.sigma_y", "must be >= 0 m", o.noise.sigma_y);
  }
  if (!(o.noise.sigma_p >= 0.0) || !std::isfinite(o.noise.sigma_p)) {
    FailSimulation("noise.sigma_p", "must be >= 0 Pa", o.noise.sigma_p);
  }
  if (!(o.noise.sigma_v >= 0.0) || !std::isfinite(o.noise.sigma_v)) {
    FailSimulation("noise.sigma_v", "must be >= 0 m/s", o.noise.sigma_v);
  }
  if (o.x0) {
    const DomainViolation why = CheckDomain(s.plant, *o.x0);
    if (why != DomainViolation::kNone) {
      throw FieldError("simulation.x0", DescribeViolation(s.plant, *o.x0, why));
    }
  }
}

Simulation::Simulation(const Scenario& scenario, SampleSink* sink)
    : scenario_(
          (Validate(scenario, sink ? SeriesStorage::kStreamed : SeriesStorage::kHeld), scenario)),
      sink_(sink),
      model_(scenario.model.value_or(scenario.plant)),
      position_(model_, scenario.controller),
      force_(model_, scenario.controller),
      supervisor_(scenario.program, model_, scenario.controller, scenario.switching),
      metrics_(model_, scenario.plant, scenario.controller.Ts, scenario.switching.metrics_window,
               2 * static_cast<std::size_t>(supervisor_.force_phase_count()) + 1),
      rng_(scenario.simulation.noise.seed) {
  const SimulationOptions& opt = scenario_.simulation;
  const double Ts = scenario_.controller.Ts;
  substeps_ = static_cast<int>(std::lround(Ts / opt.plant_step));
  h_ = Ts / substeps_;
  max_steps_ = static_cast<long>(ControlSteps(scenario_));  // <= kMaxControlSteps + 1 (Validate)
  result_.seed = opt.noise.seed;
  result_.series = TimeSeries(Headers(scenario_.plant.valve));
  if (sink_ != nullptr) {
    sink_->Headers(result_.series.headers());
  } else {
    result_.series.Reserve(static_cast<std::size_t>(max_steps_ / opt.decimation + 2));
  }
  result_.status = SimulationStatus::kCompleted;
  result_.message = "completed";
  x_ = opt.x0.value_or(EquilibriumState(scenario_.plant, scenario_.program.y_start));
}

double Simulation::time() const {
  return static_cast<double>(k_) * scenario_.controller.Ts;
}

const State& Simulation::state() const {
  return x_;
}

bool Simulation::Step() {
  if (finished_) return false;
  const PlantParams& plant = scenario_.plant;
  const SimulationOptions& opt = scenario_.simulation;
  const double t = time();

  State measured = x_;
  if (opt.noise.sigma_y > 0.0 || opt.noise.sigma_p > 0.0) {
    measured[kY] += opt.noise.sigma_y * unit_normal_(rng_);
    measured[kP1] += opt.noise.sigma_p * unit_normal_(rng_);
    measured[kP2] += opt.noise.sigma_p * unit_normal_(rng_);
  }
  // Drawn after the others, and only when on: the sequences without it are unchanged.
  if (opt.noise.sigma_v > 0.0) measured[kV] += opt.noise.sigma_v * unit_normal_(rng_);
  const State& fed_back = opt.noise.feed_back ? measured : x_;
  const SupervisorOutput out = supervisor_.Step(t, fed_back);
  const Command cmd = out.mode == Mode::kPosition ? position_.Compute(fed_back, out.position)
                                                  : force_.Compute(fed_back, out.force);
  // The command applied over this period: this sample's, or the previous one's.
  const double u = opt.control_delay == 1 ? computed_u_ : cmd.u;
  computed_u_ = cmd.u;
  const double a = PlantDerivative(plant, x_, u)[kV];

  const auto& zones = supervisor_.dead_zones();
  const int decided = static_cast<int>(zones.size());
  metrics_.Record(t, x_, a, out, zones.empty() ? 0.0 : zones.back().width,
                  std::max(0, out.mode == Mode::kForce ? decided : decided - 1));

  const bool last = out.finished ||
                    (opt.t_end > 0.0 && t >= opt.t_end - 1e-9 * scenario_.controller.Ts) ||
                    k_ >= max_steps_;
  if (k_ % opt.decimation == 0 || last) {
    const std::array<double, kColumnCount + 1> row = {t,
                                                      measured[kY],
                                                      x_[kV],
                                                      a,
                                                      measured[kP1],
                                                      measured[kP2],
                                                      plant.S * (measured[kP1] - measured[kP2]),
                                                      u,
                                                      out.position.y,
                                                      out.position.v,
                                                      out.position.a,
                                                      out.force.F,
                                                      static_cast<double>(out.mode),
                                                      valve_[0]};
    const std::span<const double> logged =
        std::span<const double>(row).first(result_.series.columns());
    if (sink_ != nullptr) {
      sink_->Append(logged);
    } else {
      result_.series.Append(logged);
    }
    if (result_.samples == 0) result_.t_first = t;
    result_.t_last = t;
    ++result_.samples;
  }
  if (last) {
    finished_ = true;
    return false;
  }

  bool inside = false;
  switch (plant.valve) {
    case ValveModel::kStatic:
      inside = IntegratePeriod<4>(t, u);
      break;
    case ValveModel::kFirstOrder:
      inside = IntegratePeriod<5>(t, u);
      break;
    case ValveModel::kSecondOrder:
      inside = IntegratePeriod<6>(t, u);
      break;
  }
  if (!inside) return false;
  ++k_;
  return true;
}

template <int N>
bool Simulation::IntegratePeriod(double t, double u) {
  const PlantParams& plant = scenario_.plant;
  const auto rhs = [&plant, u](const PlantStateT<double, N>& s) {
    return PlantDerivative(plant, s, u);
  };
  PlantStateT<double, N> x = JoinState<N>(x_, valve_);
  for (int i = 0; i < substeps_; ++i) {
    // The sub-step metrics (metrics.h) at x_i: its acceleration is the first RK4 stage's.
    const PlantStateT<double, N> k1 = rhs(x);
    if (i > 0) {
      // The current mode's reference at t_i (metrics.h): y_d [m] or F_d [N].
      const double t_i = t + i * h_;
      const double reference = supervisor_.mode() == Mode::kForce ? supervisor_.ForceAt(t_i).F
                                                                  : supervisor_.PositionAt(t_i).y;
      metrics_.RecordSubStep(t_i, State(x.template head<4>()), k1[kV], reference);
    }
    x = Rk4Step(rhs, x, k1, h_);
    const DomainViolation why = CheckDomain(plant, x);
    if (why != DomainViolation::kNone) {
      x_ = x.template head<4>();
      if constexpr (N > 4) valve_.head<N - 4>() = x.template tail<N - 4>();
      result_.t_event = t + (i + 1) * h_;
      result_.status = why == DomainViolation::kNotFinite ? SimulationStatus::kDiverged
                                                          : SimulationStatus::kLeftPhysicalDomain;
      std::ostringstream msg;
      msg << ToString(result_.status) << " at t = " << result_.t_event
          << " s: " << DescribeViolation(plant, x_, why);
      result_.message = msg.str();
      finished_ = true;
      return false;
    }
  }
  x_ = x.template head<4>();
  if constexpr (N > 4) valve_.head<N - 4>() = x.template tail<N - 4>();
  return true;
}

void Simulation::Run() {
  while (Step()) {
  }
}

void Simulation::Run(std::stop_token stop) {
  if (!stop.stop_possible()) return Run();
  for (long n = 0; !finished_; ++n) {
    if (n % kStopCheckPeriods == 0 && stop.stop_requested()) {
      finished_ = true;
      result_.status = SimulationStatus::kCancelled;
      result_.t_event = time();
      std::ostringstream msg;
      msg << "cancelled at t = " << result_.t_event << " s";
      result_.message = msg.str();
      return;
    }
    Step();
  }
}

bool Simulation::RunUntilDeadZone(int phase) {
  while (!finished_) {
    if (supervisor_.phase() == phase && supervisor_.DeadZonePending(time())) return true;
    if (supervisor_.phase() > phase) return false;
    Step();
  }
  return false;
}

void Simulation::RunUntil(double t) {
  while (!finished_ && time() < t - 1e-9 * scenario_.controller.Ts) Step();
}

void Simulation::SetDeadZoneWidth(int phase, double width) {
  supervisor_.OverrideDeadZoneWidth(phase, width);
}

void Simulation::SetResidualModel(ResidualModelKind kind) {
  scenario_.switching.residual_model = kind;
  supervisor_.SetResidualModel(kind);
}

SimulationResult Simulation::Finish() && {
  if (result_.samples > 0) metrics_.Close(result_.t_last, result_.ok());
  result_.move_peak_jerk = metrics_.move_peak_jerk();
  result_.switches = metrics_.TakeSwitches();
  result_.phases = metrics_.TakePhases();
  result_.dead_zones = supervisor_.dead_zones();
  return std::move(result_);
}

SimulationResult Simulate(const Scenario& scenario, std::stop_token stop) {
  Simulation simulation(scenario);
  simulation.Run(std::move(stop));
  return std::move(simulation).Finish();
}

SimulationResult Simulate(const Scenario& scenario, SampleSink& sink, std::stop_token stop) {
  Simulation simulation(scenario, &sink);
  simulation.Run(std::move(stop));
  return std::move(simulation).Finish();
}

}  // namespace bumpless
