// Past-sample instruments for the equation-error method (estimation.h).
#include "past_instruments.h"

#include <algorithm>
#include <cmath>
#include <stdexcept>
#include <string>

#include <Eigen/Dense>
#include <fmt/format.h>

#include "bumpless/core/plant.h"

#include "parameter_set.h"
#include "uncertainty.h"

namespace bumpless::identification::internal {

namespace {

constexpr std::size_t kBlock = 2048;  // rows per cross-fitting block, about [-]
constexpr int kFolds = 5;             // cross-fitting folds [-]

}  // namespace

std::size_t CountRows(const std::vector<RowRange>& ranges) {
  std::size_t n = 0;
  for (const RowRange& r : ranges) n += r.last - r.first;
  return n;
}

std::size_t PastInstrumentReach(const EquationErrorOptions& options) {
  return PastInstrumentLag(options) + static_cast<std::size_t>(options.past_instruments) - 1;
}

namespace {

// The instrument channels of `log`: y, u (when logged), p1 and p2, or F.
std::vector<const std::vector<double>*> InstrumentChannels(const Log& log) {
  std::vector<const std::vector<double>*> channels = {&log.y};
  if (log.u.size() == log.size()) channels.push_back(&log.u);
  if (log.has_pressures()) {
    channels.push_back(&log.p1);
    channels.push_back(&log.p2);
  } else {
    channels.push_back(&log.F);
  }
  return channels;
}

// The cross-fitting folds of the rows of one range: its rows cut into 5 q blocks of near-equal
// length, q = max(1, round(rows / (5 kBlock))), block k in fold k mod 5; so every fold holds a
// fifth of every record, and a record's folds do not depend on where it lies in the log.
class Folds {
 public:
  explicit Folds(const RowRange& r)
      : first_(r.first), rows_(r.last - r.first), blocks_(kFolds * Quotient(rows_)) {}
  int Of(std::size_t i) const {
    return static_cast<int>(((i - first_) * blocks_ / rows_) % kFolds);
  }

 private:
  static std::size_t Quotient(std::size_t rows) {
    const std::size_t per = kFolds * kBlock;
    return std::max<std::size_t>(1, (rows + per / 2) / per);
  }
  std::size_t first_, rows_, blocks_;
};

}  // namespace

}  // namespace bumpless::identification::internal

namespace bumpless::identification {

std::size_t PastInstrumentLag(const EquationErrorOptions& options) {
  const auto m = static_cast<std::size_t>(options.differentiator.half_window);
  return options.zoh_force ? 2 * m + 3 : m + 2;
}

std::string PastInstrumentChannels(const Log& log) {
  std::string out = "y";
  if (log.u.size() == log.size()) out += ", u";
  out += log.has_pressures() ? ", p1, p2" : ", F";
  return out;
}

}  // namespace bumpless::identification

namespace bumpless::identification::internal {

IdentificationResult PastInstrumentEstimate(const Log& log, const EquationErrorOptions& options,
                                            const Derivatives& y, const std::vector<double>& force,
                                            const std::vector<RowRange>& ranges,
                                            std::chrono::steady_clock::time_point start) {
  const ParameterSet set(options.initial, options.free, EquationErrorParameters(), options.bounds,
                         options.static_equals_coulomb, "EquationErrorOptions");
  const auto n = static_cast<Eigen::Index>(set.size());
  const double w = 1.0 / options.sigma_F;
  const auto K = static_cast<std::size_t>(options.past_instruments);
  const std::size_t gap = PastInstrumentLag(options);

  // The instrument channels, centred and scaled by their standard deviation over the log.
  const std::vector<const std::vector<double>*> channels = InstrumentChannels(log);
  std::vector<double> mean(channels.size(), 0.0), scale(channels.size(), 1.0);
  for (std::size_t c = 0; c < channels.size(); ++c) {
    const std::vector<double>& x = *channels[c];
    double s = 0.0, s2 = 0.0;
    for (const double v : x) s += v;
    mean[c] = s / static_cast<double>(x.size());
    for (const double v : x) s2 += (v - mean[c]) * (v - mean[c]);
    const double sd = std::sqrt(s2 / static_cast<double>(x.size()));
    scale[c] = sd > 0.0 ? 1.0 / sd : 1.0;
  }
  const auto nz = static_cast<Eigen::Index>(1 + channels.size() * K);
  const std::size_t N = CountRows(ranges);
  if (N <= static_cast<std::size_t>(nz + n)) {
    throw LogError(
        fmt::format("{}: {} rows, too few for {} past-sample instruments", log.source, N, nz));
  }
  Eigen::VectorXd z(nz);
  auto instruments = [&](std::size_t i) {
    z[0] = 1.0;
    Eigen::Index k = 1;
    for (std::size_t c = 0; c < channels.size(); ++c) {
      const std::vector<double>& x = *channels[c];
      for (std::size_t l = 0; l < K; ++l) z[k++] = (x[i - gap - l] - mean[c]) * scale[c];
    }
  };
  // The weighted regressor row J_i (scaled parameters) and right-hand side, as the reference IV.
  const std::vector<double> zero(set.size(), 0.0);
  std::vector<double> unit(set.size(), 0.0);
  Eigen::VectorXd row(n + 1);
  auto regressors = [&](std::size_t i) {
    auto model = [&](const std::vector<double>& theta) {
      const PlantParams p = set.Assemble(theta.data());
      return p.M * y.ddx[i] + LoadForce(p, y.x[i], y.dx[i]);
    };
    const double e0 = model(zero);
    for (Eigen::Index j = 0; j < n; ++j) {
      unit[static_cast<std::size_t>(j)] = 1.0;
      row[j] = w * (model(unit) - e0);
      unit[static_cast<std::size_t>(j)] = 0.0;
    }
    row[n] = w * (force[i] - e0);
  };

  // Pass 1: per fold, Z^T Z and Z^T [J rhs].
  std::vector<Eigen::MatrixXd> zz(kFolds, Eigen::MatrixXd::Zero(nz, nz));
  std::vector<Eigen::MatrixXd> zx(kFolds, Eigen::MatrixXd::Zero(nz, n + 1));
  for (const RowRange& range : ranges) {
    const Folds folds(range);
    for (std::size_t i = range.first; i < range.last; ++i) {
      instruments(i);
      regressors(i);
      const auto f = static_cast<std::size_t>(folds.Of(i));
      zz[f].selfadjointView<Eigen::Lower>().rankUpdate(z);
      zx[f].noalias() += z * row.transpose();
    }
  }
  Eigen::MatrixXd zz_all = Eigen::MatrixXd::Zero(nz, nz), zx_all = Eigen::MatrixXd::Zero(nz, n + 1);
  for (int f = 0; f < kFolds; ++f) {
    Eigen::MatrixXd& m = zz[static_cast<std::size_t>(f)];
    m = m.selfadjointView<Eigen::Lower>();
    zz_all += m;
    zx_all += zx[static_cast<std::size_t>(f)];
  }
  // The cross-fitted first stages Pi_{-f} (nz x n), the normal matrix A and zh zh^T.
  std::vector<Eigen::MatrixXd> pi(kFolds);
  Eigen::MatrixXd A = Eigen::MatrixXd::Zero(n, n), H = Eigen::MatrixXd::Zero(n, n);
  Eigen::VectorXd b = Eigen::VectorXd::Zero(n);
  for (int f = 0; f < kFolds; ++f) {
    const auto fs = static_cast<std::size_t>(f);
    const Eigen::CompleteOrthogonalDecomposition<Eigen::MatrixXd> cod(zz_all - zz[fs]);
    pi[fs] = cod.solve(Eigen::MatrixXd((zx_all - zx[fs]).leftCols(n)));
    A += pi[fs].transpose() * zx[fs].leftCols(n);
    b += pi[fs].transpose() * zx[fs].col(n);
    H += pi[fs].transpose() * zz[fs] * pi[fs];
  }
  const Eigen::ColPivHouseholderQR<Eigen::MatrixXd> qr(A);
  const Eigen::VectorXd theta_v = qr.solve(b);
  std::vector<double> theta(theta_v.data(), theta_v.data() + n);

  // Pass 2: residuals, the scores over filter windows (blocks within a record).
  const std::size_t block = 2 * static_cast<std::size_t>(options.differentiator.half_window) + 1;
  Eigen::Index blocks = 0;
  for (const RowRange& range : ranges) {
    blocks += static_cast<Eigen::Index>((range.last - range.first + block - 1) / block);
  }
  Eigen::MatrixXd scores = Eigen::MatrixXd::Zero(blocks, n);
  std::vector<int> block_record;
  block_record.reserve(static_cast<std::size_t>(blocks));
  double ss = 0.0;
  {
    Eigen::Index b0 = 0;
    for (const RowRange& range : ranges) {
      const Folds folds(range);
      for (std::size_t i = range.first; i < range.last; ++i) {
        instruments(i);
        regressors(i);
        const double res = row.head(n).dot(theta_v) - row[n];
        ss += res * res;
        const Eigen::VectorXd zh = pi[static_cast<std::size_t>(folds.Of(i))].transpose() * z;
        scores.row(b0 + static_cast<Eigen::Index>((i - range.first) / block)) +=
            zh.transpose() * res;
      }
      const auto nb = static_cast<Eigen::Index>((range.last - range.first + block - 1) / block);
      block_record.insert(block_record.end(), static_cast<std::size_t>(nb), range.record);
      b0 += nb;
    }
  }

  CovarianceOutcome cov;
  int rank = 0;
  Eigen::MatrixXd info;  // A^T H^-1 A: the inverse of the classical covariance (unit s^2)
  {
    const Eigen::LDLT<Eigen::MatrixXd> h(H);
    info = A.transpose() * h.solve(A);
    info = 0.5 * (info + info.transpose());
  }
  cov.not_identifiable = NullSpaceParameters(info, &rank);
  if (cov.not_identifiable.empty() && rank == n && theta_v.allFinite()) {
    cov.ok = InverseOfInformation(info, &cov.covariance);
    if (cov.ok && options.uncertainty.robust && blocks > n + 1) {
      // A^-1 B A^-T as HacCovariance's I^-1 B I^-1 with I = 1 and the scores times A^-T.
      const Eigen::MatrixXd Ainv = qr.inverse();
      const Eigen::MatrixXd transformed = scores * Ainv.transpose();
      cov.robust = HacCovariance(Eigen::MatrixXd::Identity(n, n), transformed,
                                 options.uncertainty.hac_bandwidth, &cov.bandwidth, &block_record);
      if (!cov.robust.allFinite()) cov.robust.resize(0, 0);
    }
  } else {
    cov.detail = fmt::format("rank {} of {}", rank, n);
  }
  const ceres::Solver::Summary summary = ClosedFormSummary(
      theta_v.allFinite(), "instrumental variables, past samples (closed form)", 0.5 * ss, N, n);

  IdentificationResult result;
  FillEstimates(set, theta, summary, cov, N, options.scale_covariance_by_residual_variance,
                &result);
  result.hac_block = block;
  result.channels.push_back(ForceChannelFit(result.plant, y, force, ranges, options));
  result.samples_used = N;
  result.solve_time =
      std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
  return result;
}

}  // namespace bumpless::identification::internal
