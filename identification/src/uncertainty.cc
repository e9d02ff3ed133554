#include "uncertainty.h"

#include <algorithm>
#include <cmath>
#include <stdexcept>
#include <unordered_map>
#include <utility>

#include <Eigen/Dense>
#include <Eigen/Sparse>
#include <boost/math/distributions/chi_squared.hpp>
#include <fmt/format.h>

#include "bumpless/core/validation.h"
#include "bumpless/identification/free_parameters.h"

namespace bumpless::identification {

// z_{0.975} of the standard normal distribution.
constexpr double kZ95 = 1.959963984540054;

Bounds DefaultBounds(std::string_view name, double initial) {
  if (name == "F_offset") return {-1e5, 1e5};
  // A datasheet gives the spool's class: the fit searches a factor 4 about it (and the RK4 step
  // must resolve the upper end, Validate(ShootingOptions)).
  if (name == "valve_bandwidth") return {initial / 4.0, 4.0 * initial};
  if (name == "valve_damping") return {0.1, 2.0};
  if (name == "F_C" || name == "F_S") return {0.0, std::max(1e4, 100.0 * std::abs(initial))};
  if (name == "b" || name == "k") {
    return {0.0, 100.0 * std::max(std::abs(initial), internal::TypicalMagnitude(name))};
  }
  const double a = std::max(std::abs(initial), internal::TypicalMagnitude(name));
  return {a / 100.0, 100.0 * a};
}

void Validate(const UncertaintyOptions& o, std::string_view prefix) {
  const auto field = [&](std::string_view name) { return fmt::format("{}.{}", prefix, name); };
  if (o.hac_bandwidth < 0) {
    throw FieldError(field("hac_bandwidth"), "must be >= 0 (0: automatic)",
                     std::to_string(o.hac_bandwidth));
  }
  if (o.windows < 0 || o.windows == 1 || o.windows > 100) {
    throw FieldError(field("windows"), "must be 0 (no check) or 2 ... 100",
                     std::to_string(o.windows));
  }
  if (!(o.max_nrmse > 0.0) || !std::isfinite(o.max_nrmse)) {
    throw FieldError(field("max_nrmse"), "must be a finite number > 0",
                     fmt::format("{}", o.max_nrmse));
  }
  if (o.whiteness_lags < 0 || o.whiteness_lags > 1000) {
    throw FieldError(field("whiteness_lags"), "must be 0 ... 1000",
                     std::to_string(o.whiteness_lags));
  }
}

std::string_view ToString(IdentificationStatus s) {
  switch (s) {
    case IdentificationStatus::kConverged:
      return "converged";
    case IdentificationStatus::kNoConvergence:
      return "no convergence";
    case IdentificationStatus::kNotIdentifiable:
      return "not identifiable";
    case IdentificationStatus::kAtBound:
      return "not identified (at a bound)";
    case IdentificationStatus::kFailed:
      return "failed";
    case IdentificationStatus::kCancelled:
      return "cancelled";
  }
  return "unknown";
}

const ParameterEstimate& IdentificationResult::Parameter(std::string_view name) const {
  for (const ParameterEstimate& p : parameters) {
    if (p.name == name) return p;
  }
  throw std::out_of_range(fmt::format("IdentificationResult: no parameter '{}'", name));
}

const ChannelFit& IdentificationResult::Channel(std::string_view name) const {
  for (const ChannelFit& c : channels) {
    if (c.name == name) return c;
  }
  throw std::out_of_range(fmt::format("IdentificationResult: no channel '{}'", name));
}

std::string IdentificationResult::BriefReport() const {
  std::string out = fmt::format("status: {} ({})\n", ToString(status), message);
  for (const ParameterEstimate& p : parameters) {
    if (!p.free) continue;
    if (p.identifiable && !p.ci_contradicted.empty()) {
      // No interval that the log's windows contradict (estimation.h).
      out += fmt::format("  {:<9} = {:.6g} {}  95 % CI n/a ({}){}\n", p.name, p.value, p.unit,
                         p.ci_contradicted, p.at_bound ? "  (at bound)" : "");
    } else if (p.identifiable) {
      out += fmt::format("  {:<9} = {:.6g} {}  95 % CI [{:.6g}, {:.6g}]{}\n", p.name, p.value,
                         p.unit, p.ci_lower, p.ci_upper, p.at_bound ? "  (at bound)" : "");
    } else {
      out += fmt::format("  {:<9} = {:.6g} {}  not identifiable\n", p.name, p.value, p.unit);
    }
  }
  for (const ChannelFit& c : channels) {
    out += fmt::format("  fit {:<3} RMS {:.4g} {}, NRMSE {:.4g}\n", c.name, c.rms, c.unit, c.nrmse);
  }
  out += fmt::format("  {} iterations, {:.3g} s, {}\n", iterations, solve_time, termination);
  return out;
}

namespace internal {

double TypicalMagnitude(std::string_view name) {
  if (name == "M") return 1.0;
  if (name == "b") return 100.0;
  if (name == "k") return 1000.0;
  if (name == "F_offset" || name == "F_C" || name == "F_S") return 10.0;
  if (name == "v_s") return 0.01;
  if (name == "V0") return 1e-4;
  if (name == "beta") return 1e9;
  if (name == "ra") return 1e-8;
  if (name == "valve_bandwidth") return 100.0;
  return 1.0;
}

ParameterSet::ParameterSet(const PlantParams& base, const std::vector<std::string>& free,
                           const std::vector<std::string_view>& allowed,
                           const std::map<std::string, Bounds>& bounds, bool static_equals_coulomb,
                           std::string_view prefix)
    : base_(base), tie_(static_equals_coulomb) {
  PlantParams copy = base;
  std::vector<std::pair<std::string, std::pair<std::string, double>>> fields;
  ForEachField(copy, [&](const char* name, double& value, const char* unit) {
    fields.push_back({name, {unit, value}});
  });
  field_to_free_.assign(fields.size(), -1);
  for (std::size_t i = 0; i < free.size(); ++i) {
    const std::string& name = free[i];
    if (std::find(allowed.begin(), allowed.end(), name) == allowed.end()) {
      std::string list;
      for (std::string_view a : allowed) list += (list.empty() ? "" : ", ") + std::string(a);
      throw FieldError(
          fmt::format("{}.free[{}]", prefix, i),
          fmt::format("'{}' cannot be estimated by this method (allowed: {})", name, list));
    }
    if (tie_ && name == "F_S") {
      throw FieldError(fmt::format("{}.free[{}]", prefix, i),
                       "F_S cannot be free with static_equals_coulomb");
    }
    std::size_t f = 0;
    while (fields[f].first != name) ++f;
    if (field_to_free_[f] >= 0) {
      throw FieldError(fmt::format("{}.free[{}]", prefix, i),
                       fmt::format("'{}' is listed twice", name));
    }
    field_to_free_[f] = static_cast<int>(free_.size());
    FreeParameter p;
    p.name = name;
    p.unit = fields[f].second.first;
    p.field = static_cast<int>(f);
    p.initial = fields[f].second.second;
    p.scale = std::abs(p.initial) > 0.0 ? std::abs(p.initial) : TypicalMagnitude(name);
    const auto it = bounds.find(name);
    p.bounds = it != bounds.end() ? it->second : DefaultBounds(name, p.initial);
    if (!(p.bounds.lower < p.bounds.upper) || !std::isfinite(p.bounds.lower) ||
        !std::isfinite(p.bounds.upper)) {
      throw FieldError(fmt::format("{}.bounds[{}]", prefix, name),
                       fmt::format("need finite lower < upper (got [{}, {}]) {}", p.bounds.lower,
                                   p.bounds.upper, p.unit));
    }
    if (p.bounds.lower < 0.0 && !MayBeNegative(name)) {
      throw FieldError(
          fmt::format("{}.bounds[{}]", prefix, name),
          fmt::format("the lower bound must be >= 0 {} ({} cannot be negative)", p.unit, name),
          fmt::format("{} {}", p.bounds.lower, p.unit));
    }
    if (p.initial < p.bounds.lower || p.initial > p.bounds.upper) {
      throw FieldError(fmt::format("{}.initial.{}", prefix, name),
                       fmt::format("{} {} is outside its bounds [{}, {}]", p.initial, p.unit,
                                   p.bounds.lower, p.bounds.upper));
    }
    free_.push_back(p);
  }
  for (const auto& [name, b] : bounds) {
    if (IndexOf(name) < 0) {
      throw FieldError(fmt::format("{}.bounds[{}]", prefix, name), "not a free parameter");
    }
  }
}

int ParameterSet::IndexOf(std::string_view name) const {
  for (std::size_t i = 0; i < free_.size(); ++i) {
    if (free_[i].name == name) return static_cast<int>(i);
  }
  return -1;
}

std::vector<double> ParameterSet::InitialScaled() const {
  std::vector<double> x(free_.size());
  for (std::size_t i = 0; i < free_.size(); ++i) x[i] = free_[i].initial / free_[i].scale;
  return x;
}

Eigen::MatrixXd MarginalInformation(ceres::Problem& problem, double* theta, int n,
                                    const std::vector<double*>& others,
                                    const std::vector<int>* block_rows, Eigen::MatrixXd* scores) {
  // One residual block at a time (no global Jacobian: its CRS copy took about 1 KB per sample
  // of a shooting log): A = J^T J accumulated as A_tt (dense n x n), A_st (dense m x n) and the
  // sparse A_ss; per HAC block, u = J_b^T res_b (its theta part into `scores`, its state part
  // kept as the few (column, value) pairs the block touches).
  using Sparse = Eigen::SparseMatrix<double>;
  using RowMajor = Eigen::Matrix<double, Eigen::Dynamic, Eigen::Dynamic, Eigen::RowMajor>;
  std::unordered_map<const double*, int> offset;
  offset[theta] = 0;
  int cols = n;
  for (double* b : others) {
    offset[b] = cols;
    cols += problem.ParameterBlockTangentSize(b);
  }
  const int m = cols - n;
  const bool want_scores = block_rows != nullptr && scores != nullptr && !block_rows->empty();
  Eigen::MatrixXd Att = Eigen::MatrixXd::Zero(n, n);
  Eigen::MatrixXd Ast = Eigen::MatrixXd::Zero(m, n);
  std::vector<Eigen::Triplet<double>> ass;
  std::vector<std::vector<std::pair<int, double>>> u_s;
  std::size_t hac_block = 0;
  int hac_left = 0;
  if (want_scores) {
    scores->setZero(static_cast<Eigen::Index>(block_rows->size()), n);
    u_s.resize(block_rows->size());
    hac_left = block_rows->front();
  }
  std::vector<ceres::ResidualBlockId> ids;
  problem.GetResidualBlocks(&ids);
  std::vector<double*> blocks;
  std::vector<int> block_offset, block_size;
  std::vector<RowMajor> jac;
  std::vector<double*> jac_ptr;
  std::vector<double> res;
  for (const ceres::ResidualBlockId id : ids) {
    problem.GetParameterBlocksForResidualBlock(id, &blocks);
    const int rows = problem.GetCostFunctionForResidualBlock(id)->num_residuals();
    const std::size_t nb = blocks.size();
    block_offset.assign(nb, -1);
    block_size.assign(nb, 0);
    jac.resize(nb);
    jac_ptr.assign(nb, nullptr);
    res.resize(static_cast<std::size_t>(rows));
    for (std::size_t k = 0; k < nb; ++k) {
      const auto it = offset.find(blocks[k]);
      block_size[k] = problem.ParameterBlockTangentSize(blocks[k]);
      jac[k].resize(rows, block_size[k]);
      if (it == offset.end()) continue;  // held constant here: no Jacobian
      block_offset[k] = it->second;
      jac_ptr[k] = jac[k].data();
    }
    double cost = 0.0;
    if (!problem.EvaluateResidualBlock(id, true, &cost, res.data(), jac_ptr.data())) {
      throw std::runtime_error("MarginalInformation: a residual block could not be evaluated");
    }
    for (std::size_t p = 0; p < nb; ++p) {
      if (block_offset[p] < 0) continue;
      for (std::size_t q = 0; q < nb; ++q) {
        if (block_offset[q] < 0) continue;
        const int op = block_offset[p], oq = block_offset[q];
        if (op < n && oq < n) {
          Att.noalias() += jac[p].transpose() * jac[q];
        } else if (op >= n && oq < n) {
          Ast.block(op - n, 0, block_size[p], n).noalias() += jac[p].transpose() * jac[q];
        } else if (op >= n && oq >= n) {
          const Eigen::MatrixXd c = jac[p].transpose() * jac[q];
          for (Eigen::Index i = 0; i < c.rows(); ++i) {
            for (Eigen::Index j = 0; j < c.cols(); ++j) {
              ass.emplace_back(op - n + static_cast<int>(i), oq - n + static_cast<int>(j), c(i, j));
            }
          }
        }
      }
    }
    if (!want_scores) continue;
    for (int r = 0; r < rows; ++r) {
      while (hac_left == 0 && hac_block + 1 < block_rows->size()) {
        hac_left = (*block_rows)[++hac_block];
      }
      if (hac_left == 0) break;  // rows beyond the blocks given
      --hac_left;
      const double e = res[static_cast<std::size_t>(r)];
      auto g = scores->row(static_cast<Eigen::Index>(hac_block));
      for (std::size_t k = 0; k < nb; ++k) {
        const int o = block_offset[k];
        if (o < 0) continue;
        for (int c = 0; c < block_size[k]; ++c) {
          const double v = jac[k](r, c) * e;
          if (o < n) {
            g[o + c] += v;
          } else {
            auto& list = u_s[hac_block];
            const int col = o - n + c;
            auto at = std::find_if(list.begin(), list.end(),
                                   [&](const std::pair<int, double>& x) { return x.first == col; });
            if (at == list.end()) {
              list.emplace_back(col, v);
            } else {
              at->second += v;
            }
          }
        }
      }
    }
  }
  Eigen::MatrixXd X;  // A_ss^-1 A_st (m x n)
  if (m > 0) {
    Sparse Ass(m, m);
    Ass.setFromTriplets(ass.begin(), ass.end());
    std::vector<Eigen::Triplet<double>>().swap(ass);
    // A tiny relative ridge keeps the factorisation defined if a state itself is unobservable.
    for (int i = 0; i < m; ++i) Ass.coeffRef(i, i) *= 1.0 + 1e-12;
    Eigen::SimplicialLDLT<Sparse> ldlt(Ass);
    X = ldlt.solve(Ast);
    Att -= Ast.transpose() * X;
  }
  if (want_scores && m > 0) {
    // g_b = u_theta - X^T u_s.
    for (std::size_t b = 0; b < u_s.size(); ++b) {
      auto g = scores->row(static_cast<Eigen::Index>(b));
      for (const auto& [c, v] : u_s[b]) g -= v * X.row(c);
    }
  }
  return Att;
}

int AndrewsBandwidth(const Eigen::MatrixXd& scores, const std::vector<int>* record) {
  // Andrews (1991), eq. (6.4) with AR(1) approximations of each score component:
  //   alpha = sum_j 4 rho_j^2 s_j^4 / ((1 - rho_j)^6 (1 + rho_j)^2) / sum_j s_j^4 / (1 - rho_j)^4,
  //   S = 1.1447 (alpha T)^(1/3),
  // rho_j the lag-1 autoregression of column j, s_j^2 its innovation variance; rho clipped to
  // [-0.97, 0.97] and S to [0, T / 2]. With records, the lag-1 pairs are those within a record.
  const Eigen::Index T = scores.rows();
  if (T < 4) return 0;
  const bool joined = record != nullptr && !record->empty() && record->front() != record->back();
  // Whether row t (t >= 1) and row t - 1 are of one record.
  const auto paired = [&](Eigen::Index t) {
    return (*record)[static_cast<std::size_t>(t)] == (*record)[static_cast<std::size_t>(t - 1)];
  };
  double num = 0.0, den = 0.0;
  for (Eigen::Index j = 0; j < scores.cols(); ++j) {
    const Eigen::VectorXd g = scores.col(j);
    double sxx = 0.0, sxy = 0.0, pairs = 0.0;
    if (!joined) {
      sxx = g.head(T - 1).squaredNorm();
      sxy = g.head(T - 1).dot(g.tail(T - 1));
      pairs = static_cast<double>(T - 1);
    } else {
      for (Eigen::Index t = 1; t < T; ++t) {
        if (!paired(t)) continue;
        sxx += g[t - 1] * g[t - 1];
        sxy += g[t - 1] * g[t];
        pairs += 1.0;
      }
    }
    if (!(sxx > 0.0)) continue;
    const double rho = std::clamp(sxy / sxx, -0.97, 0.97);
    double s2 = 0.0;
    if (!joined) {
      s2 = (g.tail(T - 1) - rho * g.head(T - 1)).squaredNorm() / pairs;
    } else {
      for (Eigen::Index t = 1; t < T; ++t) {
        if (paired(t)) s2 += (g[t] - rho * g[t - 1]) * (g[t] - rho * g[t - 1]);
      }
      s2 /= pairs;
    }
    const double s4 = s2 * s2;
    num += 4.0 * rho * rho * s4 / (std::pow(1.0 - rho, 6) * std::pow(1.0 + rho, 2));
    den += s4 / std::pow(1.0 - rho, 4);
  }
  if (!(den > 0.0)) return 0;
  const double S = 1.1447 * std::cbrt(num / den * static_cast<double>(T));
  return static_cast<int>(std::min(std::ceil(S), static_cast<double>(T / 2)));
}

Eigen::MatrixXd HacCovariance(const Eigen::MatrixXd& information, const Eigen::MatrixXd& scores,
                              int bandwidth, int* used, const std::vector<int>* record) {
  const Eigen::Index T = scores.rows(), n = scores.cols();
  const int S = bandwidth > 0 ? static_cast<int>(std::min<Eigen::Index>(bandwidth, T - 1))
                              : AndrewsBandwidth(scores, record);
  if (used != nullptr) *used = S;
  Eigen::MatrixXd B = scores.transpose() * scores;
  // The runs of rows of one record [begin, end): the kernel pairs rows within a run only.
  std::vector<std::pair<Eigen::Index, Eigen::Index>> runs;
  if (record == nullptr || record->empty()) {
    runs.emplace_back(0, T);
  } else {
    for (Eigen::Index r = 0; r < T; ++r) {
      if (r == 0 ||
          (*record)[static_cast<std::size_t>(r)] != (*record)[static_cast<std::size_t>(r - 1)]) {
        runs.emplace_back(r, r);
      }
      runs.back().second = r + 1;
    }
  }
  for (int l = 1; l <= S; ++l) {
    const double w = 1.0 - static_cast<double>(l) / (S + 1.0);
    for (const auto& [begin, end] : runs) {
      const Eigen::Index len = end - begin - l;
      if (len <= 0) continue;
      const Eigen::MatrixXd G =
          scores.middleRows(begin, len).transpose() * scores.middleRows(begin + l, len);
      B += w * (G + G.transpose());
    }
  }
  if (T > n) B *= static_cast<double>(T) / static_cast<double>(T - n);
  const Eigen::LDLT<Eigen::MatrixXd> ldlt(information);
  const Eigen::MatrixXd inv = ldlt.solve(Eigen::MatrixXd::Identity(n, n));
  Eigen::MatrixXd C = inv * B * inv;
  return 0.5 * (C + C.transpose());
}

std::vector<int> NullSpaceParameters(const Eigen::MatrixXd& information, int* rank) {
  const auto n = information.rows();
  Eigen::VectorXd d = information.diagonal().cwiseAbs().cwiseSqrt();
  for (Eigen::Index i = 0; i < n; ++i) d[i] = d[i] > 0.0 ? 1.0 / d[i] : 1.0;
  const Eigen::MatrixXd R = d.asDiagonal() * information * d.asDiagonal();
  Eigen::SelfAdjointEigenSolver<Eigen::MatrixXd> eig(R);
  const double largest = eig.eigenvalues().cwiseAbs().maxCoeff();
  std::vector<int> out;
  int r = 0;
  for (Eigen::Index k = 0; k < n; ++k) {
    if (eig.eigenvalues()[k] > 1e-10 * largest) {
      ++r;
      continue;
    }
    for (Eigen::Index i = 0; i < n; ++i) {
      if (std::abs(eig.eigenvectors()(i, k)) > 0.3 &&
          std::find(out.begin(), out.end(), static_cast<int>(i)) == out.end()) {
        out.push_back(static_cast<int>(i));
      }
    }
  }
  // A zero column (a parameter with no effect at all) is not identifiable either.
  for (Eigen::Index i = 0; i < n; ++i) {
    if (!(information(i, i) > 0.0) &&
        std::find(out.begin(), out.end(), static_cast<int>(i)) == out.end()) {
      out.push_back(static_cast<int>(i));
    }
  }
  std::sort(out.begin(), out.end());
  if (rank != nullptr) *rank = r;
  return out;
}

bool InverseOfInformation(const Eigen::MatrixXd& info, Eigen::MatrixXd* covariance) {
  const Eigen::VectorXd d = info.diagonal().cwiseSqrt().cwiseInverse();
  const Eigen::MatrixXd R = d.asDiagonal() * info * d.asDiagonal();
  const Eigen::LDLT<Eigen::MatrixXd> ldlt(R);
  *covariance = d.asDiagonal() * ldlt.solve(Eigen::MatrixXd::Identity(info.rows(), info.cols())) *
                d.asDiagonal();
  return ldlt.info() == Eigen::Success && covariance->allFinite();
}

CovarianceOutcome CovarianceFromInformation(const Eigen::MatrixXd& info,
                                            const Eigen::MatrixXd& scores, int bandwidth,
                                            const std::vector<int>* record) {
  CovarianceOutcome out;
  const auto n = static_cast<int>(info.rows());
  int rank = 0;
  out.not_identifiable = NullSpaceParameters(info, &rank);
  if (!out.not_identifiable.empty() || rank < n) {
    out.detail = fmt::format("rank {} of {}", rank, n);
    return out;
  }
  // It passed the eigenvalue test above (smallest > 1e-10 largest).
  out.ok = InverseOfInformation(info, &out.covariance);
  out.covariance = 0.5 * (out.covariance + out.covariance.transpose()).eval();
  out.ok = out.ok && out.covariance.allFinite();
  if (out.ok && scores.rows() > n + 1) {
    out.robust = HacCovariance(info, scores, bandwidth, &out.bandwidth, record);
    if (!out.robust.allFinite()) out.robust.resize(0, 0);
  }
  if (out.ok) return out;
  out.detail = "the marginal information matrix could not be inverted";
  return out;
}

CovarianceOutcome ComputeCovariance(ceres::Problem& problem, double* theta, int n,
                                    const std::vector<double*>& others, CovarianceAlgorithm method,
                                    ceres::CovarianceAlgorithmType algorithm, int num_threads,
                                    const RobustRequest* robust) {
  // Diagnose first: ceres::Covariance reports a rank-deficient Jacobian through glog (it would
  // print), so it is only called on a problem known to be of full rank.
  Eigen::MatrixXd scores;
  const Eigen::MatrixXd info = MarginalInformation(
      problem, theta, n, others, robust != nullptr ? &robust->block_rows : nullptr, &scores);
  const int bandwidth = robust != nullptr ? robust->bandwidth : 0;
  const std::vector<int>* record = robust != nullptr ? &robust->block_record : nullptr;
  if (method == CovarianceAlgorithm::kSchurComplement) {
    return CovarianceFromInformation(info, scores, bandwidth, record);
  }
  CovarianceOutcome out;
  int rank = 0;
  out.not_identifiable = NullSpaceParameters(info, &rank);
  if (!out.not_identifiable.empty() || rank < n) {
    out.detail = fmt::format("rank {} of {}", rank, n);
    return out;
  }
  ceres::Covariance::Options co;
  co.algorithm_type = algorithm;
  co.num_threads = num_threads;
  co.min_reciprocal_condition_number = 1e-12;
  co.apply_loss_function = true;
  ceres::Covariance covariance(co);
  const std::vector<std::pair<const double*, const double*>> blocks = {{theta, theta}};
  if (covariance.Compute(blocks, &problem)) {
    out.covariance.resize(n, n);
    Eigen::Matrix<double, Eigen::Dynamic, Eigen::Dynamic, Eigen::RowMajor> c(n, n);
    covariance.GetCovarianceBlock(theta, theta, c.data());
    out.covariance = c;
    out.ok = out.covariance.allFinite();
    if (out.ok && scores.rows() > n + 1) {
      out.robust = HacCovariance(info, scores, bandwidth, &out.bandwidth, record);
      if (!out.robust.allFinite()) out.robust.resize(0, 0);
    }
    if (out.ok) return out;
  }
  out.ok = false;
  out.detail = "ceres::Covariance failed on a Jacobian of full numerical rank";
  return out;
}

IdentificationStatus StatusOf(const ceres::Solver::Summary& summary, const CovarianceOutcome& cov) {
  switch (summary.termination_type) {
    case ceres::CONVERGENCE:
      return cov.ok ? IdentificationStatus::kConverged : IdentificationStatus::kNotIdentifiable;
    case ceres::NO_CONVERGENCE:
      return cov.ok ? IdentificationStatus::kNoConvergence : IdentificationStatus::kNotIdentifiable;
    default:
      return IdentificationStatus::kFailed;
  }
}

ceres::Solver::Summary ClosedFormSummary(bool finite, const char* message, double cost,
                                         std::size_t residuals, std::size_t parameters) {
  ceres::Solver::Summary summary;
  summary.termination_type = finite ? ceres::CONVERGENCE : ceres::FAILURE;
  summary.message = message;
  summary.iterations.resize(1);
  summary.initial_cost = summary.final_cost = cost;
  summary.num_residuals_reduced = static_cast<int>(residuals);
  summary.num_effective_parameters_reduced = static_cast<int>(parameters);
  return summary;
}

void FillEstimates(const ParameterSet& set, const std::vector<double>& theta_scaled,
                   const ceres::Solver::Summary& summary, const CovarianceOutcome& cov,
                   std::size_t residuals, bool scale_by_residual_variance,
                   IdentificationResult* result) {
  result->residuals = residuals;
  result->iterations = static_cast<int>(summary.iterations.size()) - 1;
  result->initial_cost = summary.initial_cost;
  result->final_cost = summary.final_cost;
  const double dof = static_cast<double>(summary.num_residuals_reduced) -
                     static_cast<double>(summary.num_effective_parameters_reduced);
  result->residual_variance = dof > 0.0 ? 2.0 * summary.final_cost / dof : 0.0;
  result->termination = fmt::format(
      "{}: {}", ceres::TerminationTypeToString(summary.termination_type), summary.message);
  const double variance_factor = scale_by_residual_variance ? result->residual_variance : 1.0;
  result->plant = set.Assemble(theta_scaled.data());
  result->parameters.clear();
  result->not_identifiable.clear();
  result->at_bound.clear();
  result->hac_bandwidth = cov.robust.size() > 0 ? cov.bandwidth : 0;
  std::string bound_list;
  for (std::size_t i = 0; i < set.size(); ++i) {
    const FreeParameter& f = set.free()[i];
    ParameterEstimate e;
    e.name = f.name;
    e.unit = f.unit;
    e.free = true;
    e.initial = f.initial;
    e.bounds = f.bounds;
    e.value = theta_scaled[i] * f.scale;
    // Without a covariance and without a diagnosis (numerical failure), nothing is certified.
    e.identifiable = cov.ok || (!cov.not_identifiable.empty() &&
                                std::find(cov.not_identifiable.begin(), cov.not_identifiable.end(),
                                          static_cast<int>(i)) == cov.not_identifiable.end());
    const double tol = 1e-6 * f.scale;
    const bool at_lower = e.value <= f.bounds.lower + tol;
    e.at_bound = at_lower || e.value >= f.bounds.upper - tol;
    const auto k = static_cast<Eigen::Index>(i);
    if (cov.ok) {
      e.std_error = f.scale * std::sqrt(std::max(0.0, cov.covariance(k, k) * variance_factor));
      if (cov.robust.size() > 0) {
        // Never narrower than the classical interval: correlation and model error only widen
        // the true uncertainty.
        e.robust_std_error =
            std::max(e.std_error, f.scale * std::sqrt(std::max(0.0, cov.robust(k, k))));
      }
    }
    e.ci_lower = e.value - kZ95 * e.std_error;
    e.ci_upper = e.value + kZ95 * e.std_error;
    e.robust_ci_lower = e.value - kZ95 * e.robust_std_error;
    e.robust_ci_upper = e.value + kZ95 * e.robust_std_error;
    // The parameter cannot leave its bounds: an interval reaching past one is cut there, and
    // says so (the normal approximation does not hold at that end).
    auto clip = [&](double& lo, double& hi) {
      const bool cut = lo < f.bounds.lower || hi > f.bounds.upper;
      lo = std::max(lo, f.bounds.lower);
      hi = std::min(hi, f.bounds.upper);
      return cut;
    };
    if (e.std_error > 0.0) e.ci_clipped = clip(e.ci_lower, e.ci_upper);
    if (e.robust_std_error > 0.0) {
      e.robust_ci_clipped = clip(e.robust_ci_lower, e.robust_ci_upper);
    }
    if (!e.identifiable) result->not_identifiable.push_back(e.name);
    if (e.at_bound) {
      result->at_bound.push_back(e.name);
      bound_list += fmt::format("{}{} = {:.6g} {} ({} bound)", bound_list.empty() ? "" : ", ",
                                e.name, e.value, e.unit, at_lower ? "lower" : "upper");
    }
    result->parameters.push_back(e);
  }
  result->correlation.resize(0, 0);
  if (cov.ok) {
    // Scale-free: the correlation of the scaled parameters is the parameters' own.
    const Eigen::MatrixXd& c = cov.robust.size() > 0 ? cov.robust : cov.covariance;
    const Eigen::Index n = c.rows();
    result->correlation = Eigen::MatrixXd::Identity(n, n);
    for (Eigen::Index i = 0; i < n; ++i) {
      for (Eigen::Index j = 0; j < i; ++j) {
        const double d = std::sqrt(c(i, i) * c(j, j));
        const double r = d > 0.0 ? std::clamp(0.5 * (c(i, j) + c(j, i)) / d, -1.0, 1.0) : 0.0;
        result->correlation(i, j) = result->correlation(j, i) = r;
      }
    }
  }
  result->status = StatusOf(summary, cov);
  if (result->status == IdentificationStatus::kFailed) {
    result->message = "solver failed: " + summary.message;
  } else if (!cov.ok) {
    std::string names;
    for (const std::string& s : result->not_identifiable) names += (names.empty() ? "" : ", ") + s;
    result->message =
        fmt::format("the log cannot resolve {} (information matrix {})", names, cov.detail);
  } else if (!result->at_bound.empty()) {
    result->status = IdentificationStatus::kAtBound;
    result->message = fmt::format(
        "{}: an estimate at a bound is not identified (the best fit lies at or beyond the "
        "bound; widen the bounds if such a value is plausible)",
        bound_list);
  } else {
    result->message = fmt::format(
        "{} after {} iterations; 95 % CI from the covariance{}",
        summary.termination_type == ceres::CONVERGENCE ? "converged" : "stopped",
        result->iterations,
        scale_by_residual_variance
            ? fmt::format(" scaled by the residual variance {:.4g}", result->residual_variance)
            : std::string());
  }
}

ChannelFit FitOf(std::string name, std::string unit, const std::vector<double>& model,
                 const std::vector<double>& measured, int first_lag, int lags,
                 const std::vector<std::size_t>& records) {
  ChannelFit c;
  c.name = std::move(name);
  c.unit = std::move(unit);
  c.samples = measured.size();
  if (measured.empty()) return c;
  const std::size_t N = measured.size();
  // The records' runs [begin, end) of the samples (one without `records`).
  std::vector<std::pair<std::size_t, std::size_t>> runs;
  if (records.empty()) {
    runs.emplace_back(0, N);
  } else {
    std::size_t begin = 0;
    for (const std::size_t len : records) {
      if (len > 0) runs.emplace_back(begin, begin + len);
      begin += len;
    }
    if (begin != N) {
      throw std::logic_error(
          fmt::format("FitOf: records of {} samples in all, {} given", begin, N));
    }
  }
  double mean = 0.0;
  for (double x : measured) mean += x;
  mean /= static_cast<double>(N);
  double se = 0.0, sv = 0.0;
  std::vector<double> emean(runs.size(), 0.0);  // the residual's mean in each record
  for (std::size_t r = 0; r < runs.size(); ++r) {
    for (std::size_t i = runs[r].first; i < runs[r].second; ++i) {
      se += (model[i] - measured[i]) * (model[i] - measured[i]);
      sv += (measured[i] - mean) * (measured[i] - mean);
      emean[r] += model[i] - measured[i];
    }
  }
  c.rms = std::sqrt(se / static_cast<double>(N));
  c.nrmse = sv > 0.0 ? std::sqrt(se / sv) : 0.0;
  c.fit_percent = 100.0 * (1.0 - c.nrmse);
  // Whiteness of e = model - measured, each record's mean removed, the lag products within each
  // record: rho_l = c_l / (c_0 q_l), c_l = sum over the records of sum_i e_i e_{i-l}, c_0 =
  // sum_i e_i^2, and q_l = P_l / (N - l), P_l = sum_r max(0, N_r - l) the pairs at lag l that
  // the records hold, as a fraction of one N-sample record's. rho_l is then the pooled
  // autocorrelation of the records on the scale of one record's (q_l = 1 for one record), with
  // the bound 1.96 / sqrt(N q_l) and the Ljung-Box weight q_l / (N - l) (i.e. 1 / P_l times
  // rho_l^2 q_l^2) of the pairs actually used.
  first_lag = std::max(first_lag, 1);
  const std::size_t last_lag = static_cast<std::size_t>(first_lag + lags - 1);
  const auto pairs = [&](std::size_t l) {
    std::size_t p = 0;
    for (const auto& [begin, end] : runs) p += end - begin > l ? end - begin - l : 0;
    return p;
  };
  // Too few samples for the lags: the pairs at the last lag and that lag, 4 times the lags
  // (N >= 4 (first_lag + lags) for one record).
  if (lags <= 0 || pairs(last_lag) + last_lag < static_cast<std::size_t>(first_lag + lags) * 4) {
    return c;
  }
  for (std::size_t r = 0; r < runs.size(); ++r) {
    emean[r] /= static_cast<double>(runs[r].second - runs[r].first);
  }
  double c0 = 0.0, sum_rho2 = 0.0;
  for (std::size_t r = 0; r < runs.size(); ++r) {
    for (std::size_t i = runs[r].first; i < runs[r].second; ++i) {
      const double e = model[i] - measured[i] - emean[r];
      c0 += e * e;
    }
  }
  c.first_lag = first_lag;
  c.lags = lags;
  const double n = static_cast<double>(N);
  const double one_record_bound = 1.959963984540054 / std::sqrt(n);
  // The widest of the lags' bounds (the last lag's, with the fewest pairs; 1.96 / sqrt(N) for
  // one record).
  const double q_last = static_cast<double>(pairs(last_lag)) / (n - static_cast<double>(last_lag));
  c.autocorrelation_bound = one_record_bound / std::sqrt(q_last);
  if (!(c0 > 0.0)) return c;
  for (int l = first_lag; l < first_lag + lags; ++l) {
    const auto lag = static_cast<std::size_t>(l);
    double cl = 0.0;
    for (std::size_t r = 0; r < runs.size(); ++r) {
      const auto& [begin, end] = runs[r];
      for (std::size_t i = begin + lag; i < end; ++i) {
        cl += (model[i] - measured[i] - emean[r]) * (model[i - lag] - measured[i - lag] - emean[r]);
      }
    }
    const double q = static_cast<double>(pairs(lag)) / (n - l);
    if (!(q > 0.0)) continue;
    const double rho = cl / c0 / q;
    c.max_autocorrelation = std::max(c.max_autocorrelation, std::abs(rho));
    c.lags_outside += std::abs(rho) > one_record_bound / std::sqrt(q);
    c.ljung_box += rho * rho / (n - l) * q;
    sum_rho2 += rho * rho;
  }
  c.predictable_fraction = std::min(1.0, sum_rho2);
  c.systematic_nrmse = c.nrmse * std::sqrt(c.predictable_fraction);
  c.ljung_box *= n * (n + 2.0);
  c.ljung_box_limit = boost::math::quantile(boost::math::chi_squared(lags), 0.95);
  c.white = c.ljung_box <= c.ljung_box_limit;
  return c;
}

ceres::Solver::Options SolverOptions(int max_iterations, double function_tolerance, double max_time,
                                     int num_threads, StopOnRequest* stop) {
  ceres::Solver::Options o;
  o.callbacks.push_back(stop);
  o.logging_type = ceres::SILENT;
  o.minimizer_progress_to_stdout = false;
  o.max_num_iterations = max_iterations;
  o.function_tolerance = function_tolerance;
  o.gradient_tolerance = 1e-14;
  o.parameter_tolerance = 1e-12;
  o.max_solver_time_in_seconds = max_time;
  o.num_threads = num_threads;
  return o;
}

IdentificationResult Cancelled() {
  IdentificationResult r;
  r.status = IdentificationStatus::kCancelled;
  r.message = "cancelled: a stop request ended the estimation";
  r.termination = "USER_FAILURE: stop requested";
  return r;
}

}  // namespace internal
}  // namespace bumpless::identification
