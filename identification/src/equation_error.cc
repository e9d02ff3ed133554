// Equation-error estimate of the mechanical parameters (estimation.h).
#include <algorithm>
#include <array>
#include <chrono>
#include <map>
#include <cmath>
#include <memory>
#include <stdexcept>
#include <string>

#include <Eigen/Dense>
#include <boost/math/distributions/normal.hpp>
#include <fmt/format.h>

#include "bumpless/core/validation.h"

#include "bumpless/identification/estimation.h"
#include "checks.h"
#include "parameter_set.h"
#include "past_instruments.h"
#include "residuals.h"
#include "sampled_force.h"
#include "uncertainty.h"

namespace bumpless::identification {

const std::vector<std::string_view>& EquationErrorParameters() {
  static const std::vector<std::string_view> names = {"M",   "b",   "k",  "F_offset",
                                                      "F_C", "F_S", "v_s"};
  return names;
}

namespace {

const std::vector<std::string_view> kLinear = {"M", "b", "k", "F_offset", "F_C"};

}  // namespace

void Validate(const EquationErrorOptions& o, std::string_view prefix) {
  const auto field = [&](std::string_view name) { return fmt::format("{}.{}", prefix, name); };
  if (o.free.empty()) throw FieldError(field("free"), "no free parameter");
  Validate(o.differentiator, field("differentiator"));
  if (!(o.sigma_F > 0.0) || !std::isfinite(o.sigma_F)) {
    throw FieldError(field("sigma_F"), "must be a finite number > 0 N",
                     fmt::format("{}", o.sigma_F));
  }
  if (!(o.loss_scale > 0.0)) {
    throw FieldError(field("loss_scale"), "must be > 0", fmt::format("{}", o.loss_scale));
  }
  if (o.max_iterations < 1) {
    throw FieldError(field("max_iterations"), "must be >= 1", std::to_string(o.max_iterations));
  }
  if (!(o.function_tolerance > 0.0)) {
    throw FieldError(field("function_tolerance"), "must be > 0",
                     fmt::format("{}", o.function_tolerance));
  }
  if (o.min_samples_per_parameter < 1) {
    throw FieldError(field("min_samples_per_parameter"), "must be >= 1");
  }
  Validate(o.uncertainty, field("uncertainty"));
  Validate(o.discontinuities, field("discontinuities"));
  ValidateJoints(o.joints, field("joints"));
  if (o.filter_check_factor < 0 || o.filter_check_factor == 1) {
    throw FieldError(field("filter_check_factor"), "must be 0 (no check) or >= 2",
                     std::to_string(o.filter_check_factor));
  }
  if (o.instrument_lag < 0) {
    throw FieldError(field("instrument_lag"), "must be >= 0 samples",
                     std::to_string(o.instrument_lag));
  }
  if (o.instrument_lag > 0) {
    if (!o.reference.empty()) {
      throw FieldError(field("instrument_lag"),
                       "give the reference or a lag as instruments, not both");
    }
    const int m = o.differentiator.half_window;
    const int minimum = o.zoh_force ? 4 * m + 6 : 2 * m + 3;
    if (o.instrument_lag < minimum) {
      throw FieldError(field("instrument_lag"),
                       fmt::format("at least {} samples (2 m + 3{}, m = {}): a shorter lag is "
                                   "within the filter windows, its instruments not independent "
                                   "of the equation error",
                                   minimum, o.zoh_force ? ", 4 m + 6 with zoh_force" : "", m),
                       std::to_string(o.instrument_lag));
    }
  }
  if (o.past_instruments < 0) {
    throw FieldError(field("past_instruments"), "must be >= 0 lags",
                     std::to_string(o.past_instruments));
  }
  if (o.past_instruments > 0 && (!o.reference.empty() || o.instrument_lag > 0)) {
    throw FieldError(field("past_instruments"),
                     "give one instrument: the reference, a lag or the past samples");
  }
  if (o.past_instruments > 64) {
    throw FieldError(field("past_instruments"), "at most 64 lags",
                     std::to_string(o.past_instruments));
  }
  if (!o.reference.empty() || o.instrument_lag > 0 || o.past_instruments > 0) {
    if (std::find(o.free.begin(), o.free.end(), "v_s") != o.free.end()) {
      throw FieldError(field("reference"),
                       "instrumental variables need a model linear in the free parameters; v_s "
                       "cannot be free");
    }
    if (o.loss != RobustLoss::kNone) {
      throw FieldError(field("reference"),
                       "instrumental variables take no robust loss (loss must be none)");
    }
    for (std::size_t i = 0; i < o.reference.size(); ++i) {
      if (!std::isfinite(o.reference[i])) {
        throw FieldError(fmt::format("{}.reference[{}]", prefix, i), "not a finite number");
      }
    }
  }
  internal::ParameterSet(o.initial, o.free, EquationErrorParameters(), o.bounds,
                         o.static_equals_coulomb, prefix);
}

void RequireEquationErrorLog(const Log& log, const EquationErrorOptions& options) {
  if (log.y.size() != log.size()) throw LogError(log.source + ": missing required column 'y'");
  if (!log.has_force() && !log.has_pressures()) {
    throw LogError(log.source + ": missing required column 'F' (or both 'p1' and 'p2')");
  }
  const std::size_t m = static_cast<std::size_t>(options.differentiator.half_window);
  // The ZOH-consistent force side (sampled_force.h) when u, p1, p2 and a static valve allow it:
  // it needs one more sample on each side and a second filter window.
  const bool zoh = options.zoh_force;
  if (zoh && !internal::CanAverageForce(log, options.initial)) {
    throw LogError(log.source +
                   ": the zero-order-hold force average (zoh_force) needs the "
                   "channels u, p1 and p2 and a static valve");
  }
  const std::size_t past =
      options.past_instruments > 0
          ? PastInstrumentLag(options) + static_cast<std::size_t>(options.past_instruments)
          : 0;
  const std::size_t span =
      (zoh ? 4 * m + 5 : 2 * m + 3) + static_cast<std::size_t>(options.instrument_lag) + past;
  RequireSamples(log, span + options.min_samples_per_parameter * options.free.size(),
                 fmt::format("the equation-error method with {} free parameters and a {}-sample "
                             "window",
                             options.free.size(), span));
}

namespace internal {

// The rows of each record, for the whiteness test (FitOf): consecutive ranges of one record that
// meet are one run of rows.
std::vector<std::size_t> RecordLengths(const std::vector<RowRange>& ranges) {
  std::vector<std::size_t> lengths;
  for (std::size_t k = 0; k < ranges.size(); ++k) {
    const RowRange& r = ranges[k];
    if (k > 0 && ranges[k - 1].record == r.record && ranges[k - 1].last == r.first) {
      lengths.back() += r.last - r.first;
    } else {
      lengths.push_back(r.last - r.first);
    }
  }
  return lengths;
}

ChannelFit ForceChannelFit(const PlantParams& plant, const Derivatives& y,
                           const std::vector<double>& force, const std::vector<RowRange>& ranges,
                           const EquationErrorOptions& options) {
  const std::size_t N = CountRows(ranges);
  std::vector<double> predicted, measured;
  predicted.reserve(N);
  measured.reserve(N);
  for (const RowRange& range : ranges) {
    for (std::size_t i = range.first; i < range.last; ++i) {
      predicted.push_back(plant.M * y.ddx[i] + LoadForce(plant, y.x[i], y.dx[i]));
      measured.push_back(force[i]);
    }
  }
  // Whiteness beyond the filter window (the filter correlates the residuals within 2 m + 1).
  const int m = options.differentiator.half_window;
  return FitOf("F", "N", predicted, measured, 2 * m + 2, options.uncertainty.whiteness_lags,
               RecordLengths(ranges));
}

}  // namespace internal

namespace {

using internal::CountRows;
using internal::RecordLengths;
using internal::RowRange;

// Instrumental variables with the reference as instrument (estimation.h, "Instrumental
// variables"). The model is linear in the free parameters (v_s fixed), so the weighted residual
// is r = w (e0 + J theta~ - force), J_j = w (model(unit_j) - model(0)) at the measured
// (y, v, a), theta~ the scaled parameters; the instruments Z_j are the same columns at the
// reference's (y_d, v_d, a_d) from the same filter, and Jh = Z (Z^T Z)^-1 Z^T J:
//   theta~ = (Jh^T J)^-1 Jh^T (w force - w e0),  C = s^2 (Jh^T Jh)^-1,  C_rob = HAC over Jh.
// Streamed (long logs: no N x n matrix is held). Pass 1: the QR of the rows [Z J rhs], chunks of
// rows stacked under the running triangle R = [R11 R12 R13; 0 ...] and re-factored (Householder,
// unpivoted: column scaling does not change it). With Z = Q1 R11, Q1^T J = R12 and Q1^T rhs =
// R13, so Jh^T J = Jh^T Jh = R12^T R12 and Jh^T rhs = R12^T R13: theta~ solves R12 theta~ = R13.
// Pass 2: the rows again, the structural residual res = J theta~ - rhs and per filter window
// the sum g = Z^T res; the window's score sum Jh^T res = R12^T R11^-T g. Z^T Z = R11^T R11 and
// Z^T J = R11^T R12 hold whatever the rank of Z; with Z rank deficient (fewer independent
// instruments than parameters) the information is J^T Z (Z^T Z)^+ Z^T J, not identifiable.
IdentificationResult InstrumentalEstimate(const Log& log, const EquationErrorOptions& options,
                                          const Derivatives& y, const std::vector<double>& force,
                                          std::vector<RowRange> ranges,
                                          std::chrono::steady_clock::time_point start) {
  const internal::ParameterSet set(options.initial, options.free, EquationErrorParameters(),
                                   options.bounds, options.static_equals_coulomb,
                                   "EquationErrorOptions");
  const auto n = static_cast<Eigen::Index>(set.size());
  const double w = 1.0 / options.sigma_F;
  const bool lagged = options.reference.empty();
  const std::size_t L = lagged ? static_cast<std::size_t>(options.instrument_lag) : 0;
  if (!lagged && options.reference.size() != log.size()) {
    throw std::invalid_argument(fmt::format(
        "EquationErrorOptions.reference: {} samples, the log {} has {} (one reference position "
        "per log sample)",
        options.reference.size(), log.source, log.size()));
  }
  const Derivatives yr =
      lagged ? Derivatives{} : Differentiate(options.reference, log.dt, options.differentiator);
  // The instruments' sample: the reference at i, or the measured regressors L samples before.
  const Derivatives& zd = lagged ? y : yr;
  for (RowRange& r : ranges) r.first += L;  // Solve kept only records longer than L rows
  auto model = [&](const std::vector<double>& theta, const Derivatives& d, std::size_t i) {
    const PlantParams p = set.Assemble(theta.data());
    return p.M * d.ddx[i] + LoadForce(p, d.x[i], d.dx[i]);
  };
  const std::size_t N = CountRows(ranges);
  const auto rows = static_cast<Eigen::Index>(N);
  const std::vector<double> zero(set.size(), 0.0);
  std::vector<double> unit(set.size(), 0.0);
  // Row i of [Z J rhs] (2 n + 1 columns).
  auto row_of = [&](std::size_t i, double* out) {
    const double e0 = model(zero, y, i);
    const double z0 = model(zero, zd, i - L);
    for (Eigen::Index j = 0; j < n; ++j) {
      unit[static_cast<std::size_t>(j)] = 1.0;
      out[j] = w * (model(unit, zd, i - L) - z0);
      out[n + j] = w * (model(unit, y, i) - e0);
      unit[static_cast<std::size_t>(j)] = 0.0;
    }
    out[2 * n] = w * (force[i] - e0);
  };
  const Eigen::Index width = 2 * n + 1;
  constexpr Eigen::Index kChunk = 1024;
  Eigen::MatrixXd R = Eigen::MatrixXd::Zero(width, width);
  {
    Eigen::MatrixXd stack(width + kChunk, width);
    Eigen::RowVectorXd row(width);
    Eigen::Index count = 0;
    auto fold = [&]() {
      stack.topRows(width) = R;
      const Eigen::HouseholderQR<Eigen::MatrixXd> qr(stack.topRows(width + count));
      R = qr.matrixQR().topRows(width).triangularView<Eigen::Upper>();
      count = 0;
    };
    for (const RowRange& range : ranges) {
      for (std::size_t i = range.first; i < range.last; ++i) {
        row_of(i, row.data());
        stack.row(width + count) = row;
        if (++count == kChunk) fold();
      }
    }
    if (count > 0) fold();
  }
  const Eigen::MatrixXd R11 = R.topLeftCorner(n, n);
  const Eigen::MatrixXd R12 = R.block(0, n, n, n);
  const Eigen::VectorXd R13 = R.block(0, 2 * n, n, 1);
  // Column scaling of Z (its column norms are R11's) for the rank and the triangular solves.
  Eigen::VectorXd zn = R11.colwise().norm().transpose();
  for (Eigen::Index j = 0; j < n; ++j) zn[j] = zn[j] > 0.0 ? 1.0 / zn[j] : 1.0;
  const Eigen::MatrixXd R11s = R11 * zn.asDiagonal();
  const Eigen::ColPivHouseholderQR<Eigen::MatrixXd> zqr(R11s);
  const bool full_rank_z = zqr.rank() == n;
  Eigen::MatrixXd info;
  Eigen::VectorXd theta_v;
  if (full_rank_z) {
    info = R12.transpose() * R12;
    theta_v = R12.colPivHouseholderQr().solve(R13);
  } else {
    // P_Z J from the Gram matrices with the pseudo-inverse of the scaled Z^T Z.
    const Eigen::MatrixXd G = zn.asDiagonal() * R11.transpose() * R12;  // Zs^T J
    const Eigen::VectorXd h = zn.asDiagonal() * R11.transpose() * R13;  // Zs^T rhs
    const Eigen::CompleteOrthogonalDecomposition<Eigen::MatrixXd> zz(R11s.transpose() * R11s);
    info = G.transpose() * zz.solve(G);
    theta_v = info.colPivHouseholderQr().solve(G.transpose() * zz.solve(h));
  }
  std::vector<double> theta(theta_v.data(), theta_v.data() + n);

  // Pass 2: the structural residual (weighted), its sum of squares and, per filter window
  // (blocks within a record, none across a joint), Z^T res.
  const std::size_t mw = static_cast<std::size_t>(options.differentiator.half_window);
  const auto block = static_cast<Eigen::Index>(2 * mw + 1);
  Eigen::Index blocks = 0;
  for (const RowRange& range : ranges) {
    blocks += (static_cast<Eigen::Index>(range.last - range.first) + block - 1) / block;
  }
  const bool robust = options.uncertainty.robust && full_rank_z && theta_v.allFinite();
  Eigen::MatrixXd g = Eigen::MatrixXd::Zero(robust ? blocks : 0, n);
  std::vector<int> block_record;
  double cost = 0.0;
  {
    Eigen::RowVectorXd row(width);
    Eigen::Index b0 = 0;
    for (const RowRange& range : ranges) {
      const auto len = static_cast<Eigen::Index>(range.last - range.first);
      for (Eigen::Index k = 0; k < len; ++k) {
        row_of(range.first + static_cast<std::size_t>(k), row.data());
        const double res = row.segment(n, n).dot(theta_v) - row[2 * n];
        cost += 0.5 * res * res;
        if (robust) g.row(b0 + k / block) += res * row.head(n);
      }
      const Eigen::Index nb = (len + block - 1) / block;
      block_record.insert(block_record.end(), static_cast<std::size_t>(nb), range.record);
      b0 += nb;
    }
  }

  internal::CovarianceOutcome cov;
  int rank = 0;
  cov.not_identifiable = internal::NullSpaceParameters(info, &rank);
  if (cov.not_identifiable.empty() && rank == n && theta_v.allFinite()) {
    cov.ok = internal::InverseOfInformation(info, &cov.covariance);
    if (cov.ok && robust && blocks > n + 1) {
      // scores = g R11^-1 R12, R11^-1 = diag(zn) R11s^-1.
      const Eigen::MatrixXd gs = g * zn.asDiagonal();
      const Eigen::MatrixXd x =
          R11s.triangularView<Eigen::Upper>().transpose().solve(gs.transpose()).transpose();
      const Eigen::MatrixXd scores = x * R12;
      cov.robust = internal::HacCovariance(info, scores, options.uncertainty.hac_bandwidth,
                                           &cov.bandwidth, &block_record);
      if (!cov.robust.allFinite()) cov.robust.resize(0, 0);
    }
  } else {
    cov.detail = fmt::format("rank {} of {}", rank, n);
  }
  const ceres::Solver::Summary summary = internal::ClosedFormSummary(
      theta_v.allFinite(), "instrumental variables (closed form)", cost, rows, n);

  IdentificationResult result;
  internal::FillEstimates(set, theta, summary, cov, N,
                          options.scale_covariance_by_residual_variance, &result);
  result.hac_block = 2 * static_cast<std::size_t>(options.differentiator.half_window) + 1;
  result.channels.push_back(internal::ForceChannelFit(result.plant, y, force, ranges, options));
  result.samples_used = N;
  result.solve_time =
      std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
  return result;
}

// The estimate without the window check and the verdict.
IdentificationResult Solve(const Log& log, const EquationErrorOptions& options) {
  const auto start = std::chrono::steady_clock::now();
  RequireEquationErrorLog(log, options);
  const std::size_t m = static_cast<std::size_t>(options.differentiator.half_window);
  const bool zoh = options.zoh_force;

  // Force: logged F, or S (p1 - p2) through the plant's own HydraulicForce.
  std::vector<double> F(log.size());
  for (std::size_t i = 0; i < log.size(); ++i) {
    if (log.has_force()) {
      F[i] = log.F[i];
    } else {
      State x;
      x << log.y[i], 0.0, log.p1[i], log.p2[i];
      F[i] = HydraulicForce(options.initial, x);
    }
  }
  const Derivatives y = Differentiate(log.y, log.dt, options.differentiator);
  // The force side of M a + ... = F, filtered as y.ddx is: y.ddx = c0 * (D2 y / dt^2) and
  // D2 y / dt^2 is the hat average of a over [t_{i-1}, t_{i+1}], so the force is c0 * (the hat
  // average of F) (sampled_force.h), or else the sample-average kernel of differentiator.h.
  std::size_t first = y.first, last = y.last;
  auto zoh_force = [&](const PlantParams& p) {
    return Smooth(internal::ZohForceAverage(p, log, F, y.dx, y.first, y.last),
                  options.differentiator);
  };
  std::vector<double> force;
  if (zoh) {
    force = zoh_force(options.initial);
    first = y.first + 1 + m;
    last = y.last - 1 - m;
  } else {
    force = Differentiate(F, log.dt, options.differentiator).x;
  }
  // The records (log.h, "Discontinuities"; EquationErrorOptions::joints): the filters run over
  // the whole log, and a row is used only where its whole stencil (first samples before it,
  // n - last after it, and the instrument's lag) lies inside one record, so that no filter
  // window crosses a joint; a record too short for one row is left out. Without joints: the
  // rows [first, last), as ever.
  std::vector<LogRecord> records = Records(log, options.joints);
  std::vector<RowRange> ranges;
  {
    const std::size_t before = first, after = log.size() - last;
    // The instruments' reach before a row: the lagged regressors' L, or the past samples'
    // L + K - 1 raw samples where it reaches beyond the filter stencil.
    const std::size_t past_reach =
        options.past_instruments > 0 ? internal::PastInstrumentReach(options) : 0;
    const std::size_t lag =
        options.past_instruments > 0 ? (past_reach > before ? past_reach - before : 0)
        : options.reference.empty()  ? static_cast<std::size_t>(options.instrument_lag)
                                     : 0;
    for (std::size_t k = 0; k < records.size(); ++k) {
      LogRecord& rec = records[k];
      const std::size_t a = rec.first + before;
      const std::size_t b = rec.last >= after ? rec.last - after : 0;
      if (b > a + lag) {
        ranges.push_back({a, b, static_cast<int>(k)});
      } else {
        rec.used = false;
      }
    }
    const std::size_t required = options.min_samples_per_parameter * options.free.size();
    const std::size_t rows = CountRows(ranges);
    if (rows - (ranges.size() * lag) < required) {
      // The records left out, the first five named.
      std::string left_out;
      std::size_t count = 0;
      for (const LogRecord& rec : records) {
        if (rec.used || ++count > 5) continue;
        const std::size_t end = rec.last - 1;
        const int end_line = end < log.line.size() ? log.line[end] : static_cast<int>(end) + 1;
        left_out += fmt::format("{}{}-{} ({} samples)", left_out.empty() ? "" : ", ",
                                log.Where(rec.first), end_line, rec.last - rec.first);
      }
      if (count > 5) left_out += fmt::format(" and {} more", count - 5);
      throw LogError(fmt::format(
          "{}: {} continuous records ({} joints): {} rows whose {}-sample window lies inside one "
          "record, but at least {} are required for the equation-error method with {} free "
          "parameters{}",
          log.source, records.size(), records.size() - 1, rows - ranges.size() * lag,
          before + after + 1 + lag, required, options.free.size(),
          left_out.empty()
              ? ""
              : fmt::format("; records shorter than the window, left out: {}", left_out)));
    }
  }
  const std::size_t n_used = CountRows(ranges);

  // Stage 1: linear least squares on the linear subset, F_S tied to F_C, v_s held.
  std::vector<std::string> linear;
  for (const std::string& name : options.free) {
    if (std::find(kLinear.begin(), kLinear.end(), name) != kLinear.end()) linear.push_back(name);
  }
  const bool tie1 =
      options.static_equals_coulomb ||
      std::find(options.free.begin(), options.free.end(), "F_S") != options.free.end();
  PlantParams start_params = options.initial;
  auto stage1 = [&]() {
    if (linear.empty()) return;
    // Unbounded least squares; the given bounds only so that a start value outside the
    // default bounds but inside the given ones is accepted (a window of the check starts at
    // the whole record's estimate, e.g. M = 0.0066 kg with --bound M=0:10).
    std::map<std::string, Bounds> given;
    for (const std::string& name : linear) {
      const auto it = options.bounds.find(name);
      if (it != options.bounds.end()) given.insert(*it);
    }
    const internal::ParameterSet lin(options.initial, linear, kLinear, given, tie1,
                                     "EquationErrorOptions");
    const auto nl = static_cast<Eigen::Index>(lin.size());
    auto model = [&](const std::vector<double>& theta, std::size_t i) {
      const PlantParams p = lin.Assemble(theta.data());
      return p.M * y.ddx[i] + LoadForce(p, y.x[i], y.dx[i]);
    };
    // Phi theta = rhs by a column-scaled QR, streamed: the rows of [Phi rhs] are computed
    // twice (column norms, then chunks of rows stacked under the running triangle R and
    // re-factored), so no N x n matrix is held (long logs; the same R as the QR of the whole).
    const std::vector<double> zero(lin.size(), 0.0);
    std::vector<double> unit(lin.size(), 0.0);
    auto row_of = [&](std::size_t i, double* phi) {
      const double e0 = model(zero, i);
      for (Eigen::Index j = 0; j < nl; ++j) {
        unit[static_cast<std::size_t>(j)] = 1.0;
        phi[j] = model(unit, i) - e0;
        unit[static_cast<std::size_t>(j)] = 0.0;
      }
      phi[nl] = force[i] - e0;
    };
    Eigen::VectorXd row(nl + 1);
    Eigen::VectorXd norms = Eigen::VectorXd::Zero(nl);
    for (const RowRange& range : ranges) {
      for (std::size_t i = range.first; i < range.last; ++i) {
        row_of(i, row.data());
        norms += row.head(nl).cwiseAbs2();
      }
    }
    norms = norms.cwiseSqrt();
    for (Eigen::Index j = 0; j < nl; ++j) norms[j] = norms[j] > 0.0 ? norms[j] : 1.0;
    constexpr Eigen::Index kChunk = 4096;
    Eigen::MatrixXd R = Eigen::MatrixXd::Zero(nl, nl + 1);  // [R Q^T rhs], top nl rows
    Eigen::MatrixXd stack(nl + kChunk, nl + 1);
    // Chunks of kChunk rows, filled across the records' row ranges.
    Eigen::Index rows = 0;
    const auto factor = [&]() {
      const Eigen::HouseholderQR<Eigen::MatrixXd> qr(stack.topRows(nl + rows));
      R = qr.matrixQR().topRows(nl).triangularView<Eigen::Upper>();
      rows = 0;
    };
    stack.topRows(nl) = R;
    for (const RowRange& range : ranges) {
      for (std::size_t i = range.first; i < range.last; ++i) {
        row_of(i, row.data());
        stack.row(nl + rows).head(nl) = row.head(nl).cwiseQuotient(norms).transpose();
        stack(nl + rows, nl) = row[nl];
        if (++rows == kChunk) {
          factor();
          stack.topRows(nl) = R;
        }
      }
    }
    if (rows > 0) factor();
    const Eigen::MatrixXd Rt = R.leftCols(nl);
    const Eigen::VectorXd sol =
        Rt.colPivHouseholderQr().solve(Eigen::VectorXd(R.col(nl))).cwiseQuotient(norms);
    std::vector<double> theta(lin.size());
    for (Eigen::Index j = 0; j < nl; ++j) {
      theta[static_cast<std::size_t>(j)] = std::isfinite(sol[j]) ? sol[j] : 0.0;
    }
    start_params = lin.Assemble(theta.data());
    if (!options.static_equals_coulomb)
      start_params.F_S = std::max(start_params.F_S, start_params.F_C);
  };
  stage1();
  // The hat average depends on M and k only through the hydraulic frequency (weakly: +0.4 /
  // -0.2 % in M for M off by -30 / +30 %): one refinement with the stage-1 values.
  if (zoh && !linear.empty()) {
    PlantParams refined = options.initial;
    refined.M = start_params.M > 0.0 ? start_params.M : options.initial.M;
    refined.k = std::max(start_params.k, 0.0);
    force = zoh_force(refined);
    start_params = options.initial;
    stage1();
  }
  // Clamp the stage-1 values into the bounds of stage 2.
  {
    const internal::ParameterSet probe(options.initial, options.free, EquationErrorParameters(),
                                       options.bounds, options.static_equals_coulomb,
                                       "EquationErrorOptions");
    ForEachField(start_params, [&](const char* name, double& value, const char*) {
      const int j = probe.IndexOf(name);
      if (j < 0) return;
      const Bounds& b = probe.free()[static_cast<std::size_t>(j)].bounds;
      value = std::clamp(value, b.lower, b.upper);
    });
  }

  if (options.past_instruments > 0) {
    // Each record's rows start where the instruments' samples lie inside it (Solve kept only
    // records longer than that).
    const std::size_t before = first, reach = internal::PastInstrumentReach(options);
    if (reach > before) {
      for (RowRange& r : ranges) r.first += reach - before;
    }
    IdentificationResult result =
        internal::PastInstrumentEstimate(log, options, y, force, ranges, start);
    result.records = std::move(records);
    result.records_split = true;
    return result;
  }
  if (!options.reference.empty() || options.instrument_lag > 0) {
    IdentificationResult result = InstrumentalEstimate(log, options, y, force, ranges, start);
    result.records = std::move(records);
    result.records_split = true;
    return result;
  }

  // Stage 2: Ceres on the full model.
  std::map<std::string, Bounds> bounds;
  {
    const internal::ParameterSet probe(options.initial, options.free, EquationErrorParameters(),
                                       options.bounds, options.static_equals_coulomb,
                                       "EquationErrorOptions");
    for (const internal::FreeParameter& p : probe.free()) bounds[p.name] = p.bounds;
  }
  const internal::ParameterSet set(start_params, options.free, EquationErrorParameters(), bounds,
                                   options.static_equals_coulomb, "EquationErrorOptions");
  std::vector<double> theta = set.InitialScaled();
  ceres::Problem::Options po;
  po.enable_fast_removal = false;
  ceres::Problem problem(po);
  const double w = 1.0 / options.sigma_F;
  if (options.loss == RobustLoss::kNone) {
    // Chunks of samples per residual block (residuals.h, EquationErrorChunkCost).
    constexpr std::size_t kChunk = 1024;
    for (const RowRange& range : ranges) {
      for (std::size_t i = range.first; i < range.last; i += kChunk) {
        internal::EquationErrorChunk c;
        c.set = &set;
        c.y = y.x.data() + i;
        c.v = y.dx.data() + i;
        c.a = y.ddx.data() + i;
        c.F = force.data() + i;
        c.count = static_cast<int>(std::min(kChunk, range.last - i));
        c.weight = w;
        problem.AddResidualBlock(new internal::EquationErrorChunkCost(c), nullptr, theta.data());
      }
    }
  } else {
    // A robust loss applies per sample: one residual block each.
    for (const RowRange& range : ranges) {
      for (std::size_t i = range.first; i < range.last; ++i) {
        ceres::LossFunction* loss = nullptr;
        if (options.loss == RobustLoss::kHuber) loss = new ceres::HuberLoss(options.loss_scale);
        if (options.loss == RobustLoss::kCauchy) loss = new ceres::CauchyLoss(options.loss_scale);
        problem.AddResidualBlock(
            internal::MakeEquationErrorCost(&set, y.x[i], y.dx[i], y.ddx[i], force[i], w), loss,
            theta.data());
      }
    }
  }
  for (std::size_t j = 0; j < set.size(); ++j) {
    const internal::FreeParameter& p = set.free()[j];
    problem.SetParameterLowerBound(theta.data(), static_cast<int>(j), p.bounds.lower / p.scale);
    problem.SetParameterUpperBound(theta.data(), static_cast<int>(j), p.bounds.upper / p.scale);
  }
  internal::StopOnRequest stop(options.stop);
  ceres::Solver::Options so =
      internal::SolverOptions(options.max_iterations, options.function_tolerance, 1e6, 1, &stop);
  so.linear_solver_type = ceres::DENSE_NORMAL_CHOLESKY;
  ceres::Solver::Summary summary;
  ceres::Solve(so, &problem, &summary);
  if (options.stop.stop_requested()) return internal::Cancelled();

  IdentificationResult result;
  internal::CovarianceOutcome cov;
  // The robust interval's residual blocks: one filter window (2 m + 1 samples) each, since the
  // filtered residuals are correlated over a window by construction.
  internal::RobustRequest robust;
  robust.bandwidth = options.uncertainty.hac_bandwidth;
  const int block = static_cast<int>(2 * m + 1);
  if (options.uncertainty.robust) {
    // Blocks within a record (none across a joint), the kernel pairing blocks of one record.
    for (const RowRange& range : ranges) {
      const std::size_t len = range.last - range.first;
      for (std::size_t i = 0; i < len; i += static_cast<std::size_t>(block)) {
        robust.block_rows.push_back(static_cast<int>(std::min<std::size_t>(block, len - i)));
        robust.block_record.push_back(range.record);
      }
    }
  }
  if (summary.IsSolutionUsable()) {
    cov = internal::ComputeCovariance(problem, theta.data(), static_cast<int>(set.size()), {},
                                      options.covariance, ceres::DENSE_SVD, 1, &robust);
  }
  internal::FillEstimates(set, theta, summary, cov, n_used,
                          options.scale_covariance_by_residual_variance, &result);
  // Report the user's initial values, not the stage-1 start.
  for (ParameterEstimate& p : result.parameters) {
    PlantParams copy = options.initial;
    ForEachField(copy, [&](const char* name, double& value, const char*) {
      if (p.name == name) p.initial = value;
    });
  }
  result.channels.push_back(internal::ForceChannelFit(result.plant, y, force, ranges, options));
  result.samples_used = n_used;
  result.records = std::move(records);
  result.records_split = true;
  result.hac_block = static_cast<std::size_t>(block);
  result.solve_time =
      std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
  return result;
}

}  // namespace

namespace {

std::string Join(const std::vector<std::string>& items) {
  std::string list;
  for (const std::string& m : items) list += (list.empty() ? "" : ", ") + m;
  return list;
}

// A check's re-estimate `other` against `result`, parameter by parameter (the names):
// |x - x'| <= z sqrt(s^2 + s'^2), s the robust errors, z the normal quantile at
// 1 - 0.025 / n_free; a parameter that moves gets `agree` false. One that `other` does not
// resolve (at a bound, not identifiable, no error) is skipped.
struct Comparison {
  std::vector<double> value, robust_std_error, limit;  // of `other`, per name [unit]
  std::vector<std::string> moved, skipped;             // descriptions, names
};
Comparison Compare(const IdentificationResult& other, const std::vector<std::string>& names,
                   bool ParameterEstimate::*agree, IdentificationResult* result) {
  Comparison c;
  const double n = static_cast<double>(names.size());
  const double z = boost::math::quantile(boost::math::normal(), 1.0 - 0.025 / n);
  for (const std::string& name : names) {
    ParameterEstimate& p =
        *std::find_if(result->parameters.begin(), result->parameters.end(),
                      [&](const ParameterEstimate& e) { return e.name == name; });
    const ParameterEstimate& q = other.Parameter(name);
    const double s = p.has_robust() ? p.robust_std_error : p.std_error;
    const double s_other = q.has_robust() ? q.robust_std_error : q.std_error;
    c.value.push_back(q.value);
    c.robust_std_error.push_back(s_other);
    if (q.at_bound || !q.identifiable || !(s > 0.0) || !(s_other > 0.0)) {
      c.limit.push_back(0.0);
      c.skipped.push_back(name);
      continue;
    }
    const double limit = z * std::sqrt(s * s + s_other * s_other);
    c.limit.push_back(limit);
    if (std::abs(p.value - q.value) > limit) {
      p.*agree = false;
      c.moved.push_back(fmt::format("{} {:.4g} -> {:.4g} {} (|d| {:.3g} > {:.3g})", name, p.value,
                                    q.value, p.unit, std::abs(p.value - q.value), limit));
    }
  }
  return c;
}

// The force-sampling check (estimation.h, "Force-sampling check"): with the sample kernel, on
// a log that allows it, the estimate with the ZOH force average, started from the kernel's
// estimate within the same bounds, compared parameter by parameter.
void AddSamplingCheck(const Log& log, const EquationErrorOptions& options,
                      IdentificationResult* result) {
  SamplingCheck& check = result->sampling_check;
  check = SamplingCheck{};
  if (!options.sampling_check || options.zoh_force ||
      result->status != IdentificationStatus::kConverged ||
      !internal::CanAverageForce(log, options.initial)) {
    return;
  }
  EquationErrorOptions o = internal::ReestimationOptions(options, *result, &check.names);
  o.zoh_force = true;
  IdentificationResult zoh;
  try {
    Validate(o, "EquationErrorOptions");
    zoh = Solve(log, o);
  } catch (const std::exception& e) {
    // Too short a log for the ZOH average's wider span, or an instrument lag within it.
    check = SamplingCheck{};
    check.message = fmt::format("force-sampling check not run: {}", e.what());
    return;
  }
  if (zoh.status != IdentificationStatus::kConverged) {
    check = SamplingCheck{};
    check.message =
        fmt::format("force-sampling check not run: the estimate with the ZOH force average is {}",
                    ToString(zoh.status));
    return;
  }
  check.run = true;
  const Comparison c = Compare(zoh, check.names, &ParameterEstimate::sampling_agree, result);
  check.value = c.value;
  check.robust_std_error = c.robust_std_error;
  check.limit = c.limit;
  if (!c.moved.empty()) {
    check.consistent = false;
    check.message = fmt::format(
        "the estimate depends on the force between samples (sample kernel -> ZOH average): {}",
        Join(c.moved));
  } else {
    check.message = "the estimates with the ZOH force average agree within their robust intervals";
  }
  if (!c.skipped.empty()) {
    check.message +=
        fmt::format("; not resolved with the ZOH average (not compared): {}", Join(c.skipped));
  }
}

// The filter-window check (estimation.h, "Filter-window check"): the estimate with the half
// window times filter_check_factor, started from the full estimate within the same bounds,
// compared parameter by parameter; then the verdict again.
void AddFilterCheck(const Log& log, const EquationErrorOptions& options,
                    IdentificationResult* result) {
  FilterCheck& check = result->filter_check;
  check = FilterCheck{};
  if (options.filter_check_factor == 0 || result->status != IdentificationStatus::kConverged) {
    return;
  }
  EquationErrorOptions o = internal::ReestimationOptions(options, *result, &check.names);
  o.differentiator.half_window = options.differentiator.half_window * options.filter_check_factor;
  // The instruments' lag grows with the window it must clear (L >= 2 m + 3).
  o.instrument_lag = options.instrument_lag * options.filter_check_factor;
  IdentificationResult wide;
  try {
    Validate(o, "EquationErrorOptions");
    wide = Solve(log, o);
  } catch (const std::exception& e) {
    // Too short a log for the wider window, or an instrument lag within it: no check.
    check = FilterCheck{};
    check.message = fmt::format("filter check not run (half window {}): {}",
                                o.differentiator.half_window, e.what());
    return;
  }
  check.half_window = o.differentiator.half_window;
  // A wider window that cannot resolve a parameter (at a bound, not identifiable: the others
  // then compensate for it) or did not converge says nothing about a bias: no comparison.
  if (wide.status != IdentificationStatus::kConverged) {
    const int m_wide = check.half_window;
    std::string which;
    for (const std::string& name : wide.at_bound) which += (which.empty() ? ": " : ", ") + name;
    for (const std::string& name : wide.not_identifiable) {
      which += (which.empty() ? ": " : ", ") + name;
    }
    check = FilterCheck{};
    check.message = fmt::format("filter check not run: the estimate with half window {} is {}{}",
                                m_wide, ToString(wide.status), which);
    return;
  }
  const Comparison c = Compare(wide, check.names, &ParameterEstimate::filter_agree, result);
  check.value = c.value;
  check.robust_std_error = c.robust_std_error;
  check.limit = c.limit;
  const std::vector<std::string>& moved = c.moved;
  const std::vector<std::string>& skipped = c.skipped;
  if (!moved.empty()) {
    check.consistent = false;
    check.message =
        fmt::format("the estimate moves with the filter window (half window {} -> {}): {}",
                    options.differentiator.half_window, check.half_window, Join(moved));
  } else {
    check.message = fmt::format(
        "the estimates with half window {} agree within their robust intervals", check.half_window);
  }
  if (!skipped.empty()) {
    check.message += fmt::format("; not resolved with half window {} (not compared): {}",
                                 check.half_window, Join(skipped));
  }
}

}  // namespace

IdentificationResult EstimateMechanical(const Log& log, const EquationErrorOptions& options) {
  const auto start = std::chrono::steady_clock::now();
  IdentificationResult result =
      internal::EstimateWithChecks(log, options, "EquationErrorOptions", Solve);
  if (options.stop.stop_requested() || result.status == IdentificationStatus::kCancelled) {
    return result;
  }
  // The filter and sampling checks re-estimate over the same records: the joints found and
  // given (result.discontinuities, sorted).
  const EquationErrorOptions* checked = &options;
  EquationErrorOptions split;
  if (!result.discontinuities.empty()) {
    split = options;
    split.joints.clear();
    for (const Discontinuity& d : result.discontinuities) split.joints.push_back(d.sample);
    checked = &split;
  }
  AddFilterCheck(log, *checked, &result);
  if (options.stop.stop_requested()) return internal::Cancelled();
  AddSamplingCheck(log, *checked, &result);
  if (options.stop.stop_requested()) return internal::Cancelled();
  result.adequacy = internal::Assess(result, options.uncertainty);
  result.solve_time =
      std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
  return result;
}

}  // namespace bumpless::identification
