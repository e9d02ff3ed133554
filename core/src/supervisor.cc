#include "bumpless/core/supervisor.h"

#include "bumpless/core/dead_zone.h"
#include "bumpless/core/friction.h"
#include "bumpless/core/validation.h"

#include <algorithm>
#include <cmath>
#include <sstream>
#include <stdexcept>
#include <string>
#include <variant>

namespace bumpless {
namespace {

// Control instants are computed as k * Ts; segment boundaries are sums of durations. A boundary
// counts as reached within this fraction of a control period.
constexpr double kInstantTolerance = 1e-6;
// A re-initialised path must keep |y_d| within this share of the half stroke.
constexpr double kPathStrokeShare = 0.98;
// The envelope guard of WatchResidual (header) [1], and the delay after t_ZM before it watches
// (the force pole and the spool have decayed by then) [s].
constexpr double kEnvelopeGuard = 1.5;
constexpr double kWatchDelay = 0.05;

}  // namespace

std::string_view ToString(SwitchPolicy p) {
  switch (p) {
    case SwitchPolicy::kNaive:
      return "naive";
    case SwitchPolicy::kHysteresis:
      return "hysteresis";
    case SwitchPolicy::kFixed:
      return "fixed";
    case SwitchPolicy::kAnalytic:
      return "analytic";
    case SwitchPolicy::kSupplied:
      return "supplied";
    case SwitchPolicy::kReinitialised:
      return "reinitialised";
  }
  return "unknown";
}

std::string_view ToString(ResidualModelKind k) {
  return k == ResidualModelKind::kSampled ? "sampled" : "paper";
}

std::string_view ToString(Mode m) {
  return m == Mode::kPosition ? "position" : "force";
}

void Validate(const SwitchingOptions& o, std::string_view prefix) {
  if (!(o.F_tol > 0.0) || !std::isfinite(o.F_tol))
    FailField(prefix, "F_tol", "must be > 0 N", o.F_tol);
  if (!(o.eps_F >= 0.0) || !std::isfinite(o.eps_F)) {
    FailField(prefix, "eps_F", "must be >= 0 N", o.eps_F);
  }
  if (!(o.fixed_width >= 0.0) || !std::isfinite(o.fixed_width)) {
    FailField(prefix, "fixed_width", "must be >= 0 s", o.fixed_width);
  }
  for (std::size_t i = 0; i < o.supplied_widths.size(); ++i) {
    if (!(o.supplied_widths[i] >= 0.0) || !std::isfinite(o.supplied_widths[i])) {
      FailField(prefix, "supplied_widths[" + std::to_string(i) + "]", "must be >= 0 s",
                o.supplied_widths[i]);
    }
  }
  if (!(o.max_dead_zone > 0.0) || !std::isfinite(o.max_dead_zone)) {
    FailField(prefix, "max_dead_zone", "must be > 0 s", o.max_dead_zone);
  }
  if (!(o.hysteresis.release > 0.0) || !std::isfinite(o.hysteresis.release)) {
    FailField(prefix, "hysteresis.release", "must be > 0", o.hysteresis.release);
  }
  if (!(o.hysteresis.arm >= o.hysteresis.release) || !std::isfinite(o.hysteresis.arm)) {
    FailField(prefix, "hysteresis.arm", "must be >= hysteresis.release", o.hysteresis.arm);
  }
  if (!(o.entry_threshold > 0.0) || !std::isfinite(o.entry_threshold)) {
    FailField(prefix, "entry_threshold", "must be > 0 N", o.entry_threshold);
  }
  if (!(o.metrics_window > 0.0) || !std::isfinite(o.metrics_window)) {
    FailField(prefix, "metrics_window", "must be > 0 s", o.metrics_window);
  }
  if (!(o.path_time_factor >= 1.0) || !std::isfinite(o.path_time_factor)) {
    FailField(prefix, "path_time_factor", "must be a finite number >= 1", o.path_time_factor);
  }
  if (!(o.max_path_jerk >= 0.0) || !std::isfinite(o.max_path_jerk)) {
    FailField(prefix, "max_path_jerk", "must be a finite number >= 0 m/s^3 (0: the program's)",
              o.max_path_jerk);
  }
  RequirePositive(prefix, "rest_velocity", o.rest_velocity, "m/s");
  if (!(o.force_start_periods >= 0.0) || !std::isfinite(o.force_start_periods)) {
    FailField(prefix, "force_start_periods", "must be a finite number >= 0 (0: off)",
              o.force_start_periods);
  }
}

Supervisor::Supervisor(const Program& program, const PlantParams& model,
                       const ControllerOptions& controller, const SwitchingOptions& switching)
    : program_(program), model_(model), controller_(controller), switching_(switching) {
  Validate(model_, "model");
  Validate(program_, model_);
  Validate(controller_);
  Validate(switching_);
  force_phases_ = CountForcePhases(program_);
  if (switching_.policy == SwitchPolicy::kSupplied &&
      static_cast<int>(switching_.supplied_widths.size()) != force_phases_) {
    FailField("switching", "supplied_widths",
              "must give one width per force phase (" + std::to_string(force_phases_) + ")",
              static_cast<double>(switching_.supplied_widths.size()));
  }
  dead_zones_.reserve(static_cast<std::size_t>(force_phases_));
  overrides_.assign(static_cast<std::size_t>(force_phases_), -1.0);
  if (switching_.policy == SwitchPolicy::kAnalytic ||
      switching_.policy == SwitchPolicy::kReinitialised) {
    kappa_ = ComputePeakGains(model_, controller_.position);
  }
  if (switching_.policy == SwitchPolicy::kReinitialised) switching_.reinitialise = true;
  path_jerk_limit_ =
      switching_.max_path_jerk > 0.0 ? switching_.max_path_jerk : ProgramPeakJerk(program_);
  y_target_ = program_.y_start;
  StartSegment(0, 0.0);
}

double Supervisor::NominalDuration() const {
  return ProgramDuration(program_);
}

ForceReference Supervisor::ImpliedForce(const PositionReference& r) const {
  return {LoadForce(model_, r.y, r.v) + model_.M * r.a,
          LoadForceRate(model_, r.v, r.a) + model_.M * r.j};
}

void Supervisor::StartSegment(std::size_t index, double t) {
  const bool approach_starts =
      !std::holds_alternative<ForceSineSegment>(program_.segments[index]) &&
      (index == 0 || std::holds_alternative<ForceSineSegment>(program_.segments[index - 1]));
  if (approach_starts) {
    approach_pending_ = true;
    next_force_segment_ = index;
    while (next_force_segment_ < program_.segments.size() &&
           !std::holds_alternative<ForceSineSegment>(program_.segments[next_force_segment_])) {
      ++next_force_segment_;
    }
    if (next_force_segment_ == program_.segments.size()) next_force_segment_ = 0;  // none
  }
  segment_ = index;
  segment_start_ = t;
  const Segment& s = program_.segments[index];
  segment_end_ = t + SegmentDuration(s);
  if (const auto* m = std::get_if<MoveSegment>(&s)) {
    move_ = RestToRestMove{t, m->duration, y_target_, m->target};
  } else if (const auto* f = std::get_if<ForceSineSegment>(&s)) {
    ++phase_;
    mode_ = Mode::kForce;
    relay_armed_ = false;
    force_ = ForceSine{t,
                       LoadForce(model_, y_target_, 0.0),
                       f->amplitude,
                       f->frequency,
                       f->periods,
                       f->ramp_periods};
    if (switching_.policy == SwitchPolicy::kAnalytic ||
        switching_.policy == SwitchPolicy::kReinitialised) {
      // The residual model of this phase, prepared before its dead zone is needed.
      analytic_ = std::make_shared<const AnalyticDeadZoneModel>(
          PrepareAnalyticDeadZone(model_, controller_, switching_, y_target_, kappa_));
    }
  }
  stage_ = Stage::kSegment;
}

bool Supervisor::DeadZonePending(double t) const {
  return stage_ == Stage::kSegment &&
         std::holds_alternative<ForceSineSegment>(program_.segments[segment_]) &&
         t >= segment_end_ - kInstantTolerance * controller_.Ts;
}

void Supervisor::OverrideDeadZoneWidth(int phase, double width) {
  if (phase < 0 || phase >= force_phases_) {
    FailField("switching", "override.phase", "must name a force phase of the program", phase);
  }
  if (!(width >= 0.0) || !std::isfinite(width))
    FailField("switching", "override.width", "must be >= 0 s", width);
  if (phase < static_cast<int>(dead_zones_.size())) {
    FailField("switching", "override.phase", "that dead zone is already decided", phase);
  }
  overrides_[static_cast<std::size_t>(phase)] = width;
}

void Supervisor::SetResidualModel(ResidualModelKind kind) {
  switching_.residual_model = kind;
  const bool undecided = stage_ == Stage::kSegment &&
                         std::holds_alternative<ForceSineSegment>(program_.segments[segment_]);
  if (analytic_ && undecided) {
    analytic_ = std::make_shared<const AnalyticDeadZoneModel>(
        PrepareAnalyticDeadZone(model_, controller_, switching_, y_target_, kappa_));
  }
}

void Supervisor::EnterDeadZone(double t, const State& x) {
  DeadZoneDecision d;
  d.phase = phase_;
  d.t_zm = t;
  d.y_sp = y_target_;
  d.y0 = x[kY] - y_target_;
  d.v0 = x[kV];
  d.e_F0 = HydraulicForce(model_, x) - force_.F0;
  const double override_width = overrides_[static_cast<std::size_t>(phase_)];
  const SwitchPolicy policy = override_width >= 0.0 ? SwitchPolicy::kSupplied : switching_.policy;
  relay_active_ = policy == SwitchPolicy::kHysteresis;
  switch (policy) {
    case SwitchPolicy::kNaive:
      d.width = 0.0;
      d.detail = "naive: switch back at t_ZM";
      break;
    case SwitchPolicy::kFixed:
      d.width = switching_.fixed_width;
      d.detail = "fixed width";
      break;
    case SwitchPolicy::kSupplied:
      d.width = override_width >= 0.0
                    ? override_width
                    : switching_.supplied_widths[static_cast<std::size_t>(phase_)];
      d.detail = "supplied width";
      break;
    case SwitchPolicy::kHysteresis:
      d.width = switching_.max_dead_zone;  // until the relay releases
      d.detail = "hysteresis relay";
      break;
    case SwitchPolicy::kReinitialised: {
      const AnalyticDeadZone a =
          ComputeRestDeadZone(*analytic_, d.y0, d.v0, d.e_F0, switching_.rest_velocity);
      d.feasible = a.feasible;
      d.width = a.feasible ? a.width : switching_.max_dead_zone;
      d.detail =
          "re-initialised; dead zone until |v| <= " + std::to_string(switching_.rest_velocity) +
          " m/s: " + Describe(*analytic_);
      if (!a.feasible) d.detail += ": infeasible: " + a.convergence.message;
      break;
    }
    case SwitchPolicy::kAnalytic: {
      const AnalyticDeadZone a = ComputeAnalyticDeadZone(*analytic_, d.y0, d.v0, d.e_F0);
      d.feasible = a.feasible;
      d.width = a.feasible ? a.width : switching_.max_dead_zone;
      d.detail = Describe(*analytic_);
      if (!a.feasible) d.detail += ": infeasible: " + a.convergence.message;
      break;
    }
  }
  if (d.width > switching_.max_dead_zone) {
    d.width = switching_.max_dead_zone;
    d.feasible = false;
    d.detail += "; capped at max_dead_zone";
  }
  switch_back_at_ = t + d.width;
  dead_zones_.push_back(std::move(d));
  stage_ = Stage::kDeadZone;
}

SupervisorOutput Supervisor::Step(double t, const State& x) {
  SupervisorOutput out;
  const double eps = kInstantTolerance * controller_.Ts;
  const bool in_force_segment =
      stage_ == Stage::kSegment &&
      std::holds_alternative<ForceSineSegment>(program_.segments[segment_]);
  if (in_force_segment || stage_ == Stage::kDeadZone) {
    const double signal = switching_.hysteresis.signal == HysteresisSignal::kPosition
                              ? std::abs(x[kY] - y_target_)
                              : std::abs(HydraulicForce(model_, x) - force_.F0);
    if (signal > switching_.hysteresis.arm) relay_armed_ = true;
  }

  // Contact detection: the approach (the position segments before a force segment) ends
  // early once the force departs from its value at the approach's start.
  if (switching_.entry == ForceEntry::kForceThreshold && stage_ == Stage::kSegment &&
      mode_ == Mode::kPosition && next_force_segment_ > segment_) {
    const double F = HydraulicForce(model_, x);
    if (approach_pending_) {
      approach_force_ = F;
      approach_pending_ = false;
    } else if (std::abs(F - approach_force_) > switching_.entry_threshold) {
      // Hold where the reference is now and start the force segment at this instant.
      if (const auto* m = std::get_if<MoveSegment>(&program_.segments[segment_]); m != nullptr) {
        y_target_ = move_.Evaluate(t).y;
      }
      segment_ = next_force_segment_ - 1;
      segment_end_ = t;
      cut_short_ = true;
    }
  }

  // Advance through the boundaries reached at this instant.
  for (;;) {
    if (stage_ == Stage::kSegment && t >= segment_end_ - eps) {
      const Segment& s = program_.segments[segment_];
      if (std::holds_alternative<ForceSineSegment>(s)) {
        EnterDeadZone(t, x);
        continue;
      }
      if (const auto* m = std::get_if<MoveSegment>(&s); m != nullptr && !cut_short_) {
        y_target_ = m->target;
      }
      cut_short_ = false;
      if (segment_ + 1 >= program_.segments.size()) {
        stage_ = Stage::kDone;
        break;
      }
      StartSegment(segment_ + 1, t);
      if (mode_ == Mode::kForce) {
        out.switched = true;
        out.reason = SwitchReason::kForceSegmentStart;
        PlanForceStart(t, x);
      }
      continue;
    }
    if (stage_ == Stage::kDeadZone) {
      bool release = false;
      if (relay_active_) {
        const double signal = switching_.hysteresis.signal == HysteresisSignal::kPosition
                                  ? std::abs(x[kY] - y_target_)
                                  : std::abs(HydraulicForce(model_, x) - force_.F0);
        release =
            !relay_armed_ || signal < switching_.hysteresis.release || t >= switch_back_at_ - eps;
        if (release) {
          DeadZoneDecision& d = dead_zones_.back();
          d.width = t - d.t_zm;
          if (t >= switch_back_at_ - eps && relay_armed_ &&
              signal >= switching_.hysteresis.release) {
            d.feasible = false;
            d.detail += ": did not release before max_dead_zone";
          }
        }
        out.reason = SwitchReason::kHysteresisRelease;
      } else {
        release = t >= switch_back_at_ - eps;
        out.reason = SwitchReason::kDeadZoneElapsed;
      }
      if (!release) break;
      WatchResidual(t, x);
      if (!dead_zones_.back().residual_as_predicted) {
        DeadZoneDecision& d = dead_zones_.back();
        std::ostringstream why;
        why.precision(4);
        why << "; the residual motion left the model's envelope at t = " << d.residual_excursion_t
            << " s (y - y_sp = " << d.residual_excursion_y << " m, v = " << d.residual_excursion_v
            << " m/s): it does not come to rest as the model predicts (friction the model lacks, "
               "reversed by the sampled loop? identify it): no bumpless claim";
        d.detail += why.str();
        d.feasible = false;
      }
      mode_ = Mode::kPosition;
      out.switched = true;
      if (segment_ + 1 >= program_.segments.size()) {
        stage_ = Stage::kDone;
        break;
      }
      if (switching_.reinitialise) PlanSwitchBackPath(t, x);
      StartSegment(segment_ + 1, t);
      if (path_active_) {
        // The path, then a rest of metrics_window at y_sp (the switch's window, metrics.h):
        // a hold is extended to its end, a move starts there (see the header).
        const double rest_end = path_end_ + switching_.metrics_window;
        if (std::holds_alternative<MoveSegment>(program_.segments[segment_])) {
          StartSegment(segment_, rest_end);
        } else {
          segment_end_ = std::max(segment_end_, rest_end);
        }
      }
      continue;
    }
    break;
  }

  out.mode = mode_;
  out.finished = stage_ == Stage::kDone;
  if (mode_ == Mode::kForce) {
    out.position = HeldPosition();
    out.force = ForceAt(t);
    if (stage_ == Stage::kSegment && force_blend_.duration > 0.0) {
      // The switch's window covers the whole blend (metrics.h), as a re-planned path's does.
      const double blend_end = force_blend_.t0 + force_blend_.duration;
      if (t < blend_end - eps) out.settle_until = blend_end;
    }
  } else {
    if (path_active_ && t >= path_end_ - eps) path_active_ = false;
    if (path_active_) out.settle_until = path_end_;
    out.position = PositionAt(t);
    out.force = ImpliedForce(out.position);
  }
  implied_rate_ = mode_ == Mode::kPosition ? out.force.dF : 0.0;
  return out;
}

PositionReference Supervisor::PositionAt(double t) const {
  if (mode_ == Mode::kForce) return HeldPosition();
  // A path ends in the hold at y_sp (RestingPath::Evaluate), a move at its target: past their
  // end inside the period they give what the next control instant's Step will.
  if (path_active_) return path_.Evaluate(t);
  const bool moving =
      stage_ == Stage::kSegment && std::holds_alternative<MoveSegment>(program_.segments[segment_]);
  return moving ? move_.Evaluate(t) : HeldPosition();
}

ForceReference Supervisor::ForceAt(double t) const {
  if (mode_ == Mode::kPosition) return ImpliedForce(PositionAt(t));
  // The dead zone holds F0; past the segment's end inside the period the sine gives F0 too
  // (ForceSine::Evaluate), the dead zone's reference.
  if (stage_ != Stage::kSegment) return {force_.F0, 0.0};
  const ForceReference program = force_.Evaluate(t);
  return force_blend_.duration > 0.0 ? force_blend_.Apply(t, program) : program;
}

void Supervisor::PlanForceStart(double t, const State& x) {
  force_blend_ = ForceStartBlend{};
  if (!(switching_.force_start_periods > 0.0)) return;
  // The measured F, at the rate of the force the position reference implied (see the header).
  // Within the segment (the dead zone after it holds F0): at most half of it.
  const double T =
      std::min(switching_.force_start_periods, 0.5 * force_.periods) / force_.frequency;
  force_blend_ = ForceStartBlend{t, T, force_.F0, HydraulicForce(model_, x), implied_rate_};
}

void Supervisor::WatchResidual(double t, const State& x) {
  DeadZoneDecision& d = dead_zones_.back();
  if (!analytic_ || !d.residual_as_predicted || !analytic_->unusable.empty()) return;
  const AnalyticDeadZoneModel& m = *analytic_;
  if (watch_phase_ != d.phase) {
    watch_x0_ = ComputeAnalyticDeadZone(m, d.y0, d.v0, d.e_F0).x_eff;
    watch_phase_ = d.phase;
  }
  const ResidualState& x0 = watch_x0_;
  const double tau = t - d.t_zm;
  // The fast poles' part is not in the slow envelope: watch once it has decayed.
  if (tau < kWatchDelay) return;
  const double E_y =
      WorstCaseEnvelope(m.load, m.tolerances.eps_F, x0, ResidualComponent::kPosition, tau);
  const double E_v =
      WorstCaseEnvelope(m.load, m.tolerances.eps_F, x0, ResidualComponent::kVelocity, tau);
  const double y = x[kY] - d.y_sp, v = x[kV];
  // Inside the model's band the Tustin friction lets the load creep (friction.h, point 4).
  const double creep = CreepVelocityBound(model_, model_.k * std::abs(y) + m.tolerances.eps_F);
  if (std::abs(y) > kEnvelopeGuard * E_y + m.friction_band + m.tolerances.eps_y ||
      std::abs(v) > kEnvelopeGuard * (E_v + creep) + m.tolerances.eps_v) {
    d.residual_as_predicted = false;
    d.residual_excursion_t = t;
    d.residual_excursion_y = y;
    d.residual_excursion_v = v;
  }
}

void Supervisor::PlanSwitchBackPath(double t, const State& x) {
  DeadZoneDecision& d = dead_zones_.back();
  d.path_start_y = x[kY];
  d.path_start_v = x[kV];
  // The law's own model acceleration at the measured state: with it e3 = 0 (see the header).
  d.path_start_a = Acceleration(model_, x);
  d.path_jerk_limit = path_jerk_limit_;
  const PathPlan plan =
      PlanRestingPath(t, d.path_start_y, d.path_start_v, d.path_start_a, y_target_,
                      path_jerk_limit_, switching_.path_time_factor,
                      kPathStrokeShare * 0.5 * model_.stroke, switching_.max_dead_zone);
  d.path_min_duration = plan.min_duration;
  if (!plan.feasible) {
    d.feasible = false;
    d.detail += "; re-initialisation not run: " + plan.message;
    return;
  }
  path_ = plan.path;
  path_active_ = true;
  path_end_ = t + plan.path.duration;
  d.reinitialised = true;
  d.path_duration = plan.path.duration;
  d.path_jerk = plan.peak_jerk;
}

std::string_view ToString(SwitchReason r) {
  switch (r) {
    case SwitchReason::kForceSegmentStart:
      return "force segment start";
    case SwitchReason::kDeadZoneElapsed:
      return "dead zone elapsed";
    case SwitchReason::kHysteresisRelease:
      return "hysteresis release";
  }
  return "unknown";
}

}  // namespace bumpless
