// Multiple-shooting estimate of the full 4-state model (estimation.h).
#include <algorithm>
#include <chrono>
#include <cmath>
#include <limits>
#include <memory>
#include <numbers>
#include <stdexcept>
#include <utility>

#include <fmt/format.h>

#include "bumpless/core/validation.h"

#include "bumpless/identification/estimation.h"
#include "checks.h"
#include "parameter_set.h"
#include "residuals.h"
#include "segment_solver.h"
#include "uncertainty.h"

namespace bumpless::identification {

const std::vector<std::string_view>& ShootingParameters() {
  static const std::vector<std::string_view> names = {"M",
                                                      "k",
                                                      "b",
                                                      "F_C",
                                                      "F_S",
                                                      "v_s",
                                                      "F_offset",
                                                      "ra",
                                                      "beta",
                                                      "V0",
                                                      "valve_bandwidth",
                                                      "valve_damping"};
  return names;
}

namespace {

// Scales of the segment states (y, v, p1, p2) [m, m/s, Pa, Pa]; the spool's (x_v, dx_v/dt) are
// (0.1, 0.1 w_v) [1, 1/s] and their continuity std (1e-3, 1e-3 w_v).
constexpr std::array<double, 4> kStateScale = {1e-3, 1e-2, 1e6, 1e6};
constexpr double kSpoolScale = 0.1;   // [1]
constexpr double kSpoolSigma = 1e-3;  // [1]
// The spool's largest RK4 step (the simulator's rule, data/README.md): 2 pi f_v h <= 0.5.
constexpr double kSpoolStepLimit = 0.5;
// RK4 steps per logged sample at most (RequireShootingLog): 400 x the default 0.25 ms step is
// a 0.1 s sample interval, 25 times slower than the slowest log of the project (FASTER, 7.75 ms).
constexpr double kMaxStepsPerSample = 400.0;

bool Positive(double x) {
  return x > 0.0 && std::isfinite(x);
}

// The RK4 step: integration_step, or finer with spool dynamics so that the fastest spool the
// fit may try (the upper bound of valve_bandwidth when free) is resolved [s].
double IntegrationStep(const ShootingOptions& o, const internal::ParameterSet& set) {
  if (o.initial.valve == ValveModel::kStatic) return o.integration_step;
  double f_max = o.initial.valve_bandwidth;
  if (const int j = set.IndexOf("valve_bandwidth"); j >= 0) {
    f_max = set.free()[static_cast<std::size_t>(j)].bounds.upper;
  }
  return std::min(o.integration_step, kSpoolStepLimit / (2.0 * std::numbers::pi * f_max));
}

// The spool states at the segment starts `starts` (sorted, the first 0), driven by the logged u
// (held over each period) from rest at the first sample of each record (`record_start` per
// segment), with the constants of `p` (zero with a static valve). The spool rows of
// PlantDerivative depend on u and the spool alone, so the hydraulic part is reset to the
// measured one at each sample (the model is written once, plant.h).
template <int N>
std::vector<ValveState> SpoolAlongTheLogN(const Log& log, const PlantParams& p, double step,
                                          const std::vector<std::size_t>& starts,
                                          const std::vector<char>& record_start) {
  std::vector<ValveState> out(starts.size(), ValveState::Zero());
  if constexpr (N > 4) {
    PlantStateT<double, N> x = PlantStateT<double, N>::Zero();
    const State rest = EquilibriumState(p, 0.0);
    std::size_t k = 1;
    for (std::size_t i = 0; i + 1 < log.size() && k < starts.size(); ++i) {
      x.template head<4>() = rest;
      const double dt = log.t[i + 1] - log.t[i];
      const int m = std::max(1, static_cast<int>(std::ceil(dt / step - 1e-9)));
      const auto f = [&](const PlantStateT<double, N>& s) {
        PlantStateT<double, N> d = PlantDerivative(p, s, log.u[i]);
        d.template head<4>().setZero();  // the spool alone
        return d;
      };
      for (int s = 0; s < m; ++s) x = Rk4Step(f, x, dt / m);
      if (starts[k] == i + 1) {
        if (record_start[k]) x = PlantStateT<double, N>::Zero();  // a new record starts at rest
        out[k].head<N - 4>() = x.template tail<N - 4>();
        ++k;
      }
    }
  }
  return out;
}

std::vector<ValveState> SpoolAlongTheLog(const Log& log, const PlantParams& p, double step,
                                         const std::vector<std::size_t>& starts,
                                         const std::vector<char>& record_start) {
  switch (PlantStateSize(p.valve)) {
    case 5:
      return SpoolAlongTheLogN<5>(log, p, step, starts, record_start);
    case 6:
      return SpoolAlongTheLogN<6>(log, p, step, starts, record_start);
    default:
      return SpoolAlongTheLogN<4>(log, p, step, starts, record_start);
  }
}

// The shooting segments of the records of a log (ShootingOptions::joints): each record cut into
// L-sample segments, no segment across a joint, a continuity only within a record. In a record
// followed by another, a last segment shorter than L / 2 joins the one before (a segment of a few
// samples cannot resolve its own initial state); the log's last record keeps the rule of a log
// without joints (its last segment the remainder). A record of fewer than 2 samples is left out.
struct SegmentPlan {
  std::vector<std::size_t> first, count;
  std::vector<char> continuity, record_start;
  std::vector<int> record;  // the record of each segment (the robust interval's kernel)
  std::vector<LogRecord> records;
};

SegmentPlan PlanSegments(const Log& log, const std::vector<std::size_t>& joints, std::size_t L) {
  SegmentPlan plan;
  plan.records = Records(log, joints);
  for (std::size_t r = 0; r < plan.records.size(); ++r) {
    LogRecord& rec = plan.records[r];
    const std::size_t len = rec.last - rec.first;
    if (len < 2) {
      rec.used = false;
      continue;
    }
    std::size_t segments = (len + L - 1) / L;
    const std::size_t tail = len - (segments - 1) * L;
    const bool last_record = r + 1 == plan.records.size();
    if (!last_record && segments > 1 && 2 * tail < L) --segments;
    for (std::size_t k = 0; k < segments; ++k) {
      const std::size_t first = rec.first + k * L;
      plan.first.push_back(first);
      plan.count.push_back(k + 1 < segments ? L : rec.last - first);
      plan.continuity.push_back(k + 1 < segments ? 1 : 0);
      plan.record_start.push_back(k == 0 ? 1 : 0);
      plan.record.push_back(static_cast<int>(r));
    }
  }
  return plan;
}

}  // namespace

void Validate(const ShootingOptions& o, std::string_view prefix) {
  const auto field = [&](std::string_view name) { return fmt::format("{}.{}", prefix, name); };
  const auto positive = [&](std::string_view name, double x, std::string_view expected) {
    if (!Positive(x)) throw FieldError(field(name), std::string(expected), fmt::format("{}", x));
  };
  if (o.free.empty()) throw FieldError(field("free"), "no free parameter");
  if (o.free.size() > static_cast<std::size_t>(internal::kMaxShootingFree)) {
    throw FieldError(field("free"),
                     fmt::format("at most {} parameters", internal::kMaxShootingFree),
                     std::to_string(o.free.size()));
  }
  if (o.segment_samples < 2) {
    throw FieldError(field("segment_samples"), "must be >= 2",
                     fmt::format("{}", o.segment_samples));
  }
  positive("integration_step", o.integration_step, "must be a finite number > 0 s");
  positive("sigma_y", o.sigma_y, "must be > 0 m");
  positive("sigma_p", o.sigma_p, "must be > 0 Pa");
  positive("sigma_F", o.sigma_F, "must be > 0 N");
  positive("continuity_weight", o.continuity_weight, "must be > 0");
  positive("loss_scale", o.loss_scale, "must be > 0");
  if (o.max_iterations < 1) {
    throw FieldError(field("max_iterations"), "must be >= 1", std::to_string(o.max_iterations));
  }
  positive("function_tolerance", o.function_tolerance, "must be > 0");
  positive("max_solver_time", o.max_solver_time, "must be > 0 s");
  if (o.num_threads < 1) {
    throw FieldError(field("num_threads"), "must be >= 1", std::to_string(o.num_threads));
  }
  if (o.min_samples_per_parameter < 1) {
    throw FieldError(field("min_samples_per_parameter"), "must be >= 1");
  }
  Validate(o.uncertainty, field("uncertainty"));
  Validate(o.discontinuities, field("discontinuities"));
  ValidateJoints(o.joints, field("joints"));
  Validate(o.initial, field("initial"));
  internal::ParameterSet(o.initial, o.free, ShootingParameters(), o.bounds, o.static_equals_coulomb,
                         prefix);
  // Spool dynamics: off unless initial.valve says which (the valve constants are then states'
  // parameters like any other, free or fixed).
  for (const std::string& name : o.free) {
    if ((name == "valve_bandwidth" || name == "valve_damping") &&
        o.initial.valve == ValveModel::kStatic) {
      throw FieldError(field("free"),
                       fmt::format("{} needs spool dynamics in the model (initial.valve = "
                                   "first_order or second_order; got static)",
                                   name));
    }
    if (name == "valve_damping" && o.initial.valve != ValveModel::kSecondOrder) {
      throw FieldError(field("free"),
                       "valve_damping needs a second-order valve (initial.valve = second_order)");
    }
  }
  const int states = PlantStateSize(o.initial.valve);
  if (states > 4) {
    if (static_cast<int>(o.free.size()) + states > internal::kShootingJet) {
      throw FieldError(field("free"),
                       fmt::format("at most {} parameters with a {} valve",
                                   internal::kShootingJet - states, ToString(o.initial.valve)),
                       std::to_string(o.free.size()));
    }
  }
}

void RequireShootingLog(const Log& log, const ShootingOptions& options) {
  if (!log.has_pressures() && !log.has_force()) {
    throw LogError(log.source + ": missing required column 'F' (or both 'p1' and 'p2')");
  }
  RequireChannel(log, Channel::kU,
                 "the shooting method: it integrates the model under the "
                 "logged valve input; the equation-error method does not "
                 "need it");
  // RK4 steps per sample: a log sampled far slower than the hydraulics (a time column in ms
  // read as s: dt = 1000 s, 4e6 steps per sample) would integrate for hours, not fail.
  const double steps = std::ceil(log.dt / options.integration_step - 1e-9);
  if (!(steps <= kMaxStepsPerSample)) {
    throw LogError(fmt::format(
        "{}: sampling interval dt = {:.6g} s: {:.3g} RK4 steps of {:g} s per sample, at most {:g} "
        "(dt <= {:g} s): the hydraulic model needs a log that samples its dynamics (a time "
        "column in the wrong unit, ms read as s?); the equation-error method has no such limit",
        log.source, log.dt, steps, options.integration_step, kMaxStepsPerSample,
        kMaxStepsPerSample * options.integration_step));
  }
  RequireSamples(log,
                 std::max(2 * options.segment_samples,
                          options.min_samples_per_parameter * options.free.size()),
                 fmt::format("multiple shooting with {} free parameters and {}-sample segments",
                             options.free.size(), options.segment_samples));
}

namespace {

// The estimate without the window check and the verdict.
IdentificationResult Solve(const Log& log, const ShootingOptions& options) {
  const auto start = std::chrono::steady_clock::now();
  RequireShootingLog(log, options);
  const std::size_t n = log.size();
  const bool pressures = log.has_pressures();
  const internal::ParameterSet set(options.initial, options.free, ShootingParameters(),
                                   options.bounds, options.static_equals_coulomb,
                                   "ShootingOptions");
  std::vector<double> theta = set.InitialScaled();

  // Segment initial states from the measurements; the spool's (not measured) from the spool
  // alone driven by the logged u with the initial constants.
  const int nx = PlantStateSize(options.initial.valve);
  const double w_v = 2.0 * std::numbers::pi * options.initial.valve_bandwidth;
  std::array<double, internal::kMaxShootingStates> scale{};
  std::copy(kStateScale.begin(), kStateScale.end(), scale.begin());
  scale[kXv] = kSpoolScale;
  scale[kXvRate] = kSpoolScale * w_v;
  const std::size_t L = options.segment_samples;
  SegmentPlan plan = PlanSegments(log, options.joints, L);
  const std::size_t n_seg = plan.first.size();
  if (n_seg == 0) {
    throw LogError(
        fmt::format("{}: no record of at least 2 samples between the joints", log.source));
  }
  // Without joints, the last segment is the only one without a continuity (as ever).
  const std::vector<ValveState> spool = SpoolAlongTheLog(
      log, options.initial, IntegrationStep(options, set), plan.first, plan.record_start);
  std::vector<std::array<double, internal::kMaxShootingStates>> states(n_seg);
  const DifferentiatorOptions diff;
  const bool can_diff = n >= static_cast<std::size_t>(2 * diff.half_window + 3);
  // Whether the filter window about sample i (i - m ... i + m) crosses a joint.
  const auto window_crosses = [&](std::size_t i) {
    const std::size_t m = static_cast<std::size_t>(diff.half_window);
    return std::any_of(options.joints.begin(), options.joints.end(),
                       [&](std::size_t j) { return j + m > i && j <= i + m; });
  };
  // The velocity at the segment starts only (not the whole log's derivatives: long logs); a
  // difference forward within the record where the filter window would cross a joint.
  std::vector<double> v_start(n_seg, 0.0);
  {
    const Derivatives dy = can_diff ? Differentiate(log.y, log.dt, diff) : Derivatives{};
    for (std::size_t s = 0; s < n_seg; ++s) {
      const std::size_t i = plan.first[s];
      if (can_diff && i >= dy.first && i < dy.last && !window_crosses(i)) {
        v_start[s] = dy.dx[i];
      } else if (plan.count[s] > 1 || (i + 1 < n && !plan.record_start[s])) {
        v_start[s] = (log.y[i + 1] - log.y[i]) / (log.t[i + 1] - log.t[i]);
      }
    }
  }
  const double S = options.initial.S;
  const double p_mean = 0.5 * (options.initial.pP + options.initial.pT);
  for (std::size_t s = 0; s < n_seg; ++s) {
    const std::size_t i = plan.first[s];
    const double v = v_start[s];
    const double p1 = pressures ? log.p1[i] : p_mean + 0.5 * log.F[i] / S;
    const double p2 = pressures ? log.p2[i] : p_mean - 0.5 * log.F[i] / S;
    const std::array<double, internal::kMaxShootingStates> x = {log.y[i], v,           p1,
                                                                p2,       spool[s][0], spool[s][1]};
    for (std::size_t j = 0; j < static_cast<std::size_t>(nx); ++j) states[s][j] = x[j] / scale[j];
  }

  internal::SegmentData base;
  base.set = &set;
  base.log = &log;
  base.pressures = pressures;
  base.states = nx;
  base.integration_step = IntegrationStep(options, set);
  base.state_scale = scale;
  const double sigma_p = pressures ? options.sigma_p : options.sigma_F / S;
  const std::array<double, internal::kMaxShootingStates> sigma_state = {
      options.sigma_y, options.sigma_y / log.dt, sigma_p, sigma_p, kSpoolSigma, kSpoolSigma * w_v};
  for (std::size_t j = 0; j < static_cast<std::size_t>(nx); ++j) {
    base.continuity_weight[j] = options.continuity_weight / sigma_state[j];
  }
  base.w_y = 1.0 / options.sigma_y;
  base.w_p = 1.0 / options.sigma_p;
  base.w_F = 1.0 / options.sigma_F;
  base.loss = options.loss;
  base.loss_scale = options.loss_scale;

  std::vector<internal::SegmentData> segments;
  std::size_t residuals = 0;
  for (std::size_t s = 0; s < n_seg; ++s) {
    internal::SegmentData d = base;
    d.first = plan.first[s];
    d.count = plan.count[s];
    d.continuity = plan.continuity[s] != 0;
    segments.push_back(d);
    residuals += static_cast<std::size_t>(d.NumResiduals());
  }
  // The problem segment by segment (segment_solver.h): no Jacobian of the whole log is kept.
  internal::ShootingProblem problem;
  problem.segments = &segments;
  problem.n = static_cast<int>(set.size());
  problem.nx = nx;
  problem.num_threads = options.num_threads;
  for (std::size_t j = 0; j < set.size(); ++j) {
    const internal::FreeParameter& p = set.free()[j];
    problem.theta_lower.push_back(p.bounds.lower / p.scale);
    problem.theta_upper.push_back(p.bounds.upper / p.scale);
  }
  // Keep the segment pressures inside ]pT, pP[ and the position inside the stroke.
  constexpr double kInf = std::numeric_limits<double>::infinity();
  problem.state_lower.fill(-kInf);
  problem.state_upper.fill(kInf);
  const double half = 0.5 * options.initial.stroke / kStateScale[0];
  problem.state_lower[0] = -half;
  problem.state_upper[0] = half;
  for (int j : {2, 3}) {
    problem.state_lower[static_cast<std::size_t>(j)] = options.initial.pT / kStateScale[2];
    problem.state_upper[static_cast<std::size_t>(j)] = options.initial.pP / kStateScale[2];
  }
  if (nx > 4) {  // the spool near its stroke (|x_v| <= 1 opens fully; overshoot beyond)
    problem.state_lower[kXv] = -2.0 / kSpoolScale;
    problem.state_upper[kXv] = 2.0 / kSpoolScale;
  }

  internal::ShootingSolveOptions so;
  so.max_iterations = options.max_iterations;
  so.function_tolerance = options.function_tolerance;
  so.max_time = options.max_solver_time;
  so.stop = options.stop;
  const ceres::Solver::Summary summary = internal::SolveShooting(problem, so, &theta, &states);
  if (options.stop.stop_requested()) return internal::Cancelled();

  IdentificationResult result;
  internal::CovarianceOutcome cov;
  if (summary.IsSolutionUsable() && options.compute_covariance) {
    // The robust interval's residual blocks: one per segment (its outputs and continuity); the
    // kernel pairs the segments of one record only (records joined in a log are independent).
    if (options.covariance == CovarianceAlgorithm::kSchurComplement) {
      Eigen::MatrixXd scores;
      const Eigen::MatrixXd info = internal::ShootingMarginalInformation(
          problem, theta, states, options.uncertainty.robust ? &scores : nullptr);
      cov = internal::CovarianceFromInformation(info, scores, options.uncertainty.hac_bandwidth,
                                                &plan.record);
    } else {
      // The reference: ceres::Covariance on the whole problem at the solution (the Jacobian of
      // the whole log in memory).
      ceres::Problem whole;
      for (std::size_t s = 0; s < n_seg; ++s) {
        auto* cost = new internal::SegmentCost(segments[s]);
        if (segments[s].continuity) {
          whole.AddResidualBlock(cost, nullptr, theta.data(), states[s].data(),
                                 states[s + 1].data());
        } else {
          whole.AddResidualBlock(cost, nullptr, theta.data(), states[s].data());
        }
      }
      std::vector<double*> others;
      for (auto& s : states) others.push_back(s.data());
      internal::RobustRequest robust;
      robust.bandwidth = options.uncertainty.hac_bandwidth;
      if (options.uncertainty.robust) {
        for (const internal::SegmentData& d : segments)
          robust.block_rows.push_back(d.NumResiduals());
        robust.block_record = plan.record;
      }
      cov = internal::ComputeCovariance(whole, theta.data(), static_cast<int>(set.size()), others,
                                        options.covariance, ceres::SPARSE_QR, options.num_threads,
                                        &robust);
    }
  } else if (!options.compute_covariance) {
    cov.ok = true;
    cov.covariance = Eigen::MatrixXd::Zero(static_cast<Eigen::Index>(set.size()),
                                           static_cast<Eigen::Index>(set.size()));
  }
  internal::FillEstimates(set, theta, summary, cov, residuals,
                          options.scale_covariance_by_residual_variance, &result);
  if (!options.compute_covariance && result.ok()) {
    result.message += " (covariance not computed: compute_covariance = false)";
  }

  // Fit per channel from the segment predictions at the solution, over the samples used (a
  // record left out has no prediction: its measured values fill `fitted`, and the fit is over
  // the others).
  const std::size_t k = pressures ? 3 : 2;
  std::vector<std::vector<double>> model(k);
  for (std::vector<double>& m : model) m.reserve(n);
  std::vector<double> outputs, scratch;
  std::size_t used = 0;
  for (std::size_t s = 0; s < n_seg; ++s) {
    scratch.resize(segments[s].count * static_cast<std::size_t>(segments[s].Outputs()));
    outputs.clear();
    internal::IntegrateSegmentValues(segments[s], theta.data(), states[s].data(), scratch.data(),
                                     &outputs);
    for (std::size_t i = 0; i < outputs.size(); ++i) model[i % k].push_back(outputs[i]);
    used += segments[s].count;
  }
  std::vector<const std::vector<double>*> measured = {&log.y};
  if (pressures) {
    measured.push_back(&log.p1);
    measured.push_back(&log.p2);
  } else {
    measured.push_back(&log.F);
  }
  std::vector<std::vector<double>> measured_used;
  if (used < n) {
    measured_used.resize(k);
    for (std::size_t c = 0; c < k; ++c) {
      for (const LogRecord& rec : plan.records) {
        if (!rec.used) continue;
        measured_used[c].insert(measured_used[c].end(),
                                measured[c]->begin() + static_cast<std::ptrdiff_t>(rec.first),
                                measured[c]->begin() + static_cast<std::ptrdiff_t>(rec.last));
      }
      measured[c] = &measured_used[c];
    }
  }
  // The whiteness test's lag products within each record used.
  const int lags = options.uncertainty.whiteness_lags;
  std::vector<std::size_t> lengths;
  for (const LogRecord& rec : plan.records) {
    if (rec.used) lengths.push_back(rec.last - rec.first);
  }
  const auto fit = [&](const char* name, const char* unit, std::size_t c) {
    result.channels.push_back(
        internal::FitOf(name, unit, model[c], *measured[c], 1, lags, lengths));
  };
  fit("y", "m", 0);
  if (pressures) {
    fit("p1", "Pa", 1);
    fit("p2", "Pa", 2);
  } else {
    fit("F", "N", 1);
  }
  if (used < n) {
    // One value per log sample: the records left out keep their measured values.
    const std::vector<const std::vector<double>*> logged =
        pressures ? std::vector<const std::vector<double>*>{&log.y, &log.p1, &log.p2}
                  : std::vector<const std::vector<double>*>{&log.y, &log.F};
    for (std::size_t c = 0; c < k; ++c) {
      std::vector<double> full;
      full.reserve(n);
      std::size_t next = 0;
      for (const LogRecord& rec : plan.records) {
        for (std::size_t i = rec.first; i < rec.last; ++i) {
          full.push_back(rec.used ? model[c][next++] : (*logged[c])[i]);
        }
      }
      model[c] = std::move(full);
    }
  }
  result.fitted.y = std::move(model[0]);
  if (pressures) {
    result.fitted.p1 = std::move(model[1]);
    result.fitted.p2 = std::move(model[2]);
  } else {
    result.fitted.F = std::move(model[1]);
  }
  result.samples_used = used;
  result.records = std::move(plan.records);
  result.records_split = true;
  result.hac_block = L;
  result.solve_time =
      std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
  return result;
}

}  // namespace

IdentificationResult EstimateByShooting(const Log& log, const ShootingOptions& options) {
  return internal::EstimateWithChecks(log, options, "ShootingOptions", Solve);
}

}  // namespace bumpless::identification
