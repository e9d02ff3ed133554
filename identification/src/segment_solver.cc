#include "segment_solver.h"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <limits>

#include <Eigen/Cholesky>
#include <fmt/format.h>

#include "bumpless/core/thread_pool.h"

namespace bumpless::identification::internal {
namespace {

constexpr int kX = kMaxShootingStates;
constexpr int kT = kMaxShootingFree;
// Fixed-capacity blocks: no heap allocation per segment.
using XX = Eigen::Matrix<double, Eigen::Dynamic, Eigen::Dynamic, Eigen::ColMajor, kX, kX>;
using XT = Eigen::Matrix<double, Eigen::Dynamic, Eigen::Dynamic, Eigen::ColMajor, kX, kT + 1>;
using TT = Eigen::Matrix<double, Eigen::Dynamic, Eigen::Dynamic, Eigen::ColMajor, kT, kT>;
using XV = Eigen::Matrix<double, Eigen::Dynamic, 1, Eigen::ColMajor, kX, 1>;
using TV = Eigen::Matrix<double, Eigen::Dynamic, 1, Eigen::ColMajor, kT, 1>;
using RowMajor = Eigen::Matrix<double, Eigen::Dynamic, Eigen::Dynamic, Eigen::RowMajor>;
using States = std::vector<std::array<double, kMaxShootingStates>>;

// Ceres' Levenberg-Marquardt constants (ceres::Solver::Options defaults).
constexpr double kInitialRadius = 1e4;
constexpr double kMaxRadius = 1e16;
constexpr double kMinRadius = 1e-32;
constexpr double kMinDiagonal = 1e-6;
constexpr double kMaxDiagonal = 1e32;
constexpr double kMinRelativeDecrease = 1e-3;

// One segment's part of J^T J and J^T r: t the free parameters, a its own state x_s, b the next
// segment's x_{s+1} (continuity rows only).
struct SegmentNormal {
  TT tt;
  TV t;
  XX aa, ab, bb;
  XT at, bt;
  XV a, b;
  double cost = 0.0;  // 1/2 r^T r
  bool ok = false;
};

// J^T J and J^T r of the whole problem: the theta block, and per state s the diagonal block D,
// the block O coupling s with s + 1, the coupling C with theta (nx x n) and the gradient g.
struct Normal {
  TT tt;
  TV t;
  std::vector<XX> D, O;
  std::vector<XT> C;
  std::vector<XV> g;
  double cost = 0.0;
};

const double* Next(const ShootingProblem& p, const States& x, std::size_t s) {
  return (*p.segments)[s].continuity ? x[s + 1].data() : nullptr;
}

// Cost only (no Jacobian); false if the segment cannot be evaluated (a non-finite residual).
bool SegmentCostValue(const ShootingProblem& p, const double* theta, const States& x, std::size_t s,
                      double* cost) {
  const SegmentCost f((*p.segments)[s]);
  std::vector<double> r(static_cast<std::size_t>(f.num_residuals()));
  const double* params[3] = {theta, x[s].data(), Next(p, x, s)};
  if (!f.Evaluate(params, r.data(), nullptr)) return false;
  double c = 0.0;
  for (double v : r) c += v * v;
  *cost = 0.5 * c;
  return std::isfinite(*cost);
}

SegmentNormal SegmentNormalAt(const ShootingProblem& p, const double* theta, const States& x,
                              std::size_t s) {
  SegmentNormal out;
  const SegmentData& d = (*p.segments)[s];
  const SegmentCost f(d);
  const int R = f.num_residuals(), n = p.n, nx = p.nx;
  std::vector<double> r(static_cast<std::size_t>(R));
  std::vector<double> jt(static_cast<std::size_t>(R * n)), ja(static_cast<std::size_t>(R * nx)),
      jb(d.continuity ? static_cast<std::size_t>(R * nx) : 0);
  const double* params[3] = {theta, x[s].data(), Next(p, x, s)};
  double* jac[3] = {jt.data(), ja.data(), d.continuity ? jb.data() : nullptr};
  if (!f.Evaluate(params, r.data(), jac)) return out;
  const Eigen::Map<const RowMajor> Jt(jt.data(), R, n), Ja(ja.data(), R, nx);
  const Eigen::Map<const Eigen::VectorXd> res(r.data(), R);
  out.tt.noalias() = Jt.transpose() * Jt;
  out.t.noalias() = Jt.transpose() * res;
  out.aa.noalias() = Ja.transpose() * Ja;
  out.at.noalias() = Ja.transpose() * Jt;
  out.a.noalias() = Ja.transpose() * res;
  if (d.continuity) {
    // J_b is zero outside the last nx (continuity) rows.
    const Eigen::Map<const RowMajor> Jb(jb.data() + static_cast<std::ptrdiff_t>((R - nx) * nx), nx,
                                        nx);
    const auto rc = res.tail(nx);
    out.bb.noalias() = Jb.transpose() * Jb;
    out.ab.noalias() = Ja.bottomRows(nx).transpose() * Jb;
    out.bt.noalias() = Jb.transpose() * Jt.bottomRows(nx);
    out.b.noalias() = Jb.transpose() * rc;
  } else {
    out.bb.setZero(nx, nx);
    out.ab.setZero(nx, nx);
    out.bt.setZero(nx, n);
    out.b.setZero(nx);
  }
  out.cost = 0.5 * res.squaredNorm();
  out.ok = std::isfinite(out.cost) && out.tt.allFinite() && out.aa.allFinite();
  return out;
}

// Evaluates every segment (in parallel) and sums in segment order. `pieces`, if not null, keeps
// the segments' own parts (for the scores).
bool Assemble(const ShootingProblem& p, ThreadPool& pool, const std::vector<double>& theta,
              const States& x, Normal* A, std::vector<SegmentNormal>* pieces = nullptr) {
  const std::size_t S = p.segments->size();
  std::vector<SegmentNormal> local;
  std::vector<SegmentNormal>& e = pieces != nullptr ? *pieces : local;
  e.assign(S, SegmentNormal{});
  pool.ParallelFor(S, [&](std::size_t s) { e[s] = SegmentNormalAt(p, theta.data(), x, s); });
  const int n = p.n;
  A->tt.setZero(n, n);
  A->t.setZero(n);
  A->D.resize(S);
  A->O.resize(S);
  A->C.resize(S);
  A->g.resize(S);
  A->cost = 0.0;
  for (std::size_t s = 0; s < S; ++s) {
    if (!e[s].ok) return false;
    A->tt += e[s].tt;
    A->t += e[s].t;
    A->cost += e[s].cost;
    A->D[s] = e[s].aa;
    A->O[s] = e[s].ab;
    A->C[s] = e[s].at;
    A->g[s] = e[s].a;
    if (s > 0) {
      A->D[s] += e[s - 1].bb;
      A->C[s] += e[s - 1].bt;
      A->g[s] += e[s - 1].b;
    }
  }
  return true;
}

bool CostAt(const ShootingProblem& p, ThreadPool& pool, const std::vector<double>& theta,
            const States& x, double* cost) {
  const std::size_t S = p.segments->size();
  std::vector<double> c(S, 0.0);
  std::vector<char> ok(S, 0);
  pool.ParallelFor(S, [&](std::size_t s) {
    ok[s] = static_cast<char>(SegmentCostValue(p, theta.data(), x, s, &c[s]));
  });
  double sum = 0.0;
  for (std::size_t s = 0; s < S; ++s) {
    if (ok[s] == 0) return false;
    sum += c[s];
  }
  *cost = sum;
  return std::isfinite(sum);
}

// Solves T Z = B for the symmetric positive definite block-tridiagonal T (diagonal blocks D,
// upper blocks O[s] between s and s + 1), B[s] nx x k, by the block Cholesky factor (lower
// blocks L[s] on the diagonal and M[s] = T(s, s-1) L[s-1]^-T below it). Z overwrites B.
bool ChainSolve(std::vector<XX>& D, const std::vector<XX>& O, std::vector<XT>& B) {
  const std::size_t S = D.size();
  std::vector<XX> M(S);
  for (std::size_t s = 0; s < S; ++s) {
    if (s > 0) {
      // M_s = O_{s-1}^T L_{s-1}^-T, i.e. M_s L_{s-1}^T = O_{s-1}^T.
      XX m = O[s - 1].transpose();
      D[s - 1].triangularView<Eigen::Lower>().transpose().solveInPlace<Eigen::OnTheRight>(m);
      M[s] = m;
      D[s].noalias() -= M[s] * M[s].transpose();
    }
    const Eigen::LLT<XX> llt(D[s]);
    if (llt.info() != Eigen::Success) return false;
    D[s] = llt.matrixL();  // D[s] receives L[s]
    // Forward substitution: y_s = L_s^-1 (B_s - M_s y_{s-1}).
    if (s > 0) B[s].noalias() -= M[s] * B[s - 1];
    D[s].triangularView<Eigen::Lower>().solveInPlace(B[s]);
  }
  for (std::size_t s = S; s-- > 0;) {
    if (s + 1 < S) B[s].noalias() -= M[s + 1].transpose() * B[s + 1];
    D[s].triangularView<Eigen::Lower>().transpose().solveInPlace(B[s]);
  }
  return true;
}

}  // namespace

ceres::Solver::Summary SolveShooting(const ShootingProblem& p, const ShootingSolveOptions& o,
                                     std::vector<double>* theta_io, States* states_io) {
  const auto start = std::chrono::steady_clock::now();
  const auto elapsed = [&] {
    return std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
  };
  const std::size_t S = p.segments->size();
  const int n = p.n, nx = p.nx;
  std::vector<double>& theta = *theta_io;
  States& x = *states_io;
  ThreadPool pool(std::max(1, std::min<int>(p.num_threads, static_cast<int>(S))));

  ceres::Solver::Summary summary;
  summary.num_residuals_reduced = 0;
  for (const SegmentData& d : *p.segments) summary.num_residuals_reduced += d.NumResiduals();
  summary.num_effective_parameters_reduced = n + nx * static_cast<int>(S);
  summary.num_parameters_reduced = summary.num_effective_parameters_reduced;
  summary.linear_solver_type_used = ceres::DENSE_SCHUR;
  const auto finish = [&](ceres::TerminationType type, std::string message, double cost) {
    summary.termination_type = type;
    summary.message = std::move(message);
    summary.final_cost = cost;
    summary.total_time_in_seconds = elapsed();
    return summary;
  };

  // Clamp the start into the box (Ceres requires a feasible start; the caller's is feasible).
  const auto clamp_theta = [&](int j, double v) {
    return std::clamp(v, p.theta_lower[static_cast<std::size_t>(j)],
                      p.theta_upper[static_cast<std::size_t>(j)]);
  };
  const auto clamp_state = [&](int j, double v) {
    return std::clamp(v, p.state_lower[static_cast<std::size_t>(j)],
                      p.state_upper[static_cast<std::size_t>(j)]);
  };

  Normal A;
  if (!Assemble(p, pool, theta, x, &A)) {
    summary.initial_cost = std::numeric_limits<double>::infinity();
    return finish(ceres::FAILURE, "Residual and Jacobian evaluation failed at the start.",
                  summary.initial_cost);
  }
  summary.initial_cost = A.cost;
  summary.iterations.emplace_back();
  // Jacobi scaling of the columns from the first Jacobian: 1 / (1 + |J_j|).
  TV st(n);
  for (int j = 0; j < n; ++j) st[j] = 1.0 / (1.0 + std::sqrt(A.tt(j, j)));
  std::vector<XV> sx(S);
  for (std::size_t s = 0; s < S; ++s) {
    sx[s].resize(nx);
    for (int j = 0; j < nx; ++j) sx[s][j] = 1.0 / (1.0 + std::sqrt(A.D[s](j, j)));
  }

  // Projected gradient max norm |x - P(x - g)|.
  const auto gradient_norm = [&] {
    double m = 0.0;
    for (int j = 0; j < n; ++j) {
      const double v = theta[static_cast<std::size_t>(j)];
      m = std::max(m, std::abs(v - clamp_theta(j, v - A.t[j])));
    }
    for (std::size_t s = 0; s < S; ++s) {
      for (int j = 0; j < nx; ++j) {
        const double v = x[s][static_cast<std::size_t>(j)];
        m = std::max(m, std::abs(v - clamp_state(j, v - A.g[s][j])));
      }
    }
    return m;
  };
  if (gradient_norm() <= o.gradient_tolerance) {
    return finish(ceres::CONVERGENCE, "Gradient tolerance reached.", A.cost);
  }

  double radius = kInitialRadius, decrease = 2.0;
  std::vector<XX> Dt(S);
  std::vector<XT> Z(S);
  std::vector<double> theta_new(static_cast<std::size_t>(n));
  States x_new(S);
  for (int iteration = 1;; ++iteration) {
    if (o.stop.stop_requested()) {
      return finish(ceres::USER_FAILURE, "User callback returned SOLVER_ABORT.", A.cost);
    }
    if (iteration > o.max_iterations) {
      return finish(ceres::NO_CONVERGENCE, "Maximum number of iterations reached.", A.cost);
    }
    if (elapsed() > o.max_time) {
      return finish(ceres::NO_CONVERGENCE, "Maximum solver time reached.", A.cost);
    }
    // The scaled, regularised system (S A S + diag(clamp(diag(S A S)) / radius)) d = -S g, by the
    // block-tridiagonal Cholesky of the state part and the Schur complement on theta.
    const auto reg = [&](double diag) {
      return std::clamp(diag, kMinDiagonal, kMaxDiagonal) / radius;
    };
    bool solved = true;
    for (std::size_t s = 0; s < S; ++s) {
      Dt[s] = sx[s].asDiagonal() * A.D[s] * sx[s].asDiagonal();
      for (int j = 0; j < nx; ++j) Dt[s](j, j) += reg(Dt[s](j, j));
      Z[s].resize(nx, n + 1);
      Z[s].leftCols(n) = sx[s].asDiagonal() * A.C[s] * st.asDiagonal();
      Z[s].col(n) = sx[s].cwiseProduct(A.g[s]);
    }
    std::vector<XX> Ot(S);
    for (std::size_t s = 0; s + 1 < S; ++s) {
      Ot[s] = sx[s].asDiagonal() * A.O[s] * sx[s + 1].asDiagonal();
    }
    // Keep C~ for the Schur complement: Z receives T^-1 [C~, g~].
    std::vector<XT> Ct(Z);
    solved = ChainSolve(Dt, Ot, Z);
    TV dt(n);
    if (solved) {
      TT R = st.asDiagonal() * A.tt * st.asDiagonal();
      for (int j = 0; j < n; ++j) R(j, j) += reg(R(j, j));
      TV rhs = -st.cwiseProduct(A.t);
      for (std::size_t s = 0; s < S; ++s) {
        R.noalias() -= Ct[s].leftCols(n).transpose() * Z[s].leftCols(n);
        rhs.noalias() += Ct[s].leftCols(n).transpose() * Z[s].col(n);
      }
      const Eigen::LDLT<TT> ldlt(R);
      dt = ldlt.solve(rhs);
      solved = ldlt.info() == Eigen::Success && dt.allFinite();
    }
    double step2 = 0.0, x2 = 0.0, model_change = 0.0;
    if (solved) {
      // The projected step, and its model cost change -(g^T d + 1/2 d^T A d).
      TV pt(n);
      for (int j = 0; j < n; ++j) {
        const auto u = static_cast<std::size_t>(j);
        theta_new[u] = clamp_theta(j, theta[u] + st[j] * dt[j]);
        pt[j] = theta_new[u] - theta[u];
        x2 += theta[u] * theta[u];
      }
      std::vector<XV> px(S);
      for (std::size_t s = 0; s < S; ++s) {
        const XV dxs = -(Z[s].col(n) + Z[s].leftCols(n) * dt);
        px[s].resize(nx);
        for (int j = 0; j < nx; ++j) {
          const auto u = static_cast<std::size_t>(j);
          x_new[s][u] = clamp_state(j, x[s][u] + sx[s][j] * dxs[j]);
          px[s][j] = x_new[s][u] - x[s][u];
          x2 += x[s][u] * x[s][u];
        }
      }
      double quad = pt.dot(A.tt * pt), lin = pt.dot(A.t);
      for (std::size_t s = 0; s < S; ++s) {
        lin += px[s].dot(A.g[s]);
        quad += px[s].dot(A.D[s] * px[s]) + 2.0 * px[s].dot(A.C[s] * pt);
        if (s + 1 < S) quad += 2.0 * px[s].dot(A.O[s] * px[s + 1]);
        step2 += px[s].squaredNorm();
      }
      step2 += pt.squaredNorm();
      model_change = -(lin + 0.5 * quad);
      if (std::sqrt(step2) <= o.parameter_tolerance * (std::sqrt(x2) + o.parameter_tolerance)) {
        return finish(ceres::CONVERGENCE,
                      fmt::format("Parameter tolerance reached. Relative step_norm: {:e} <= {:e}.",
                                  std::sqrt(step2) / (std::sqrt(x2) + o.parameter_tolerance),
                                  o.parameter_tolerance),
                      A.cost);
      }
    }
    double candidate = std::numeric_limits<double>::infinity();
    if (solved && !CostAt(p, pool, theta_new, x_new, &candidate)) {
      candidate = std::numeric_limits<double>::infinity();
    }
    if (solved && std::isfinite(candidate) &&
        std::abs(A.cost - candidate) <= o.function_tolerance * A.cost) {
      double cost = A.cost;
      if (candidate < A.cost) {
        theta = theta_new;
        x = x_new;
        cost = candidate;
      }
      return finish(ceres::CONVERGENCE,
                    fmt::format("Function tolerance reached. |cost_change|/cost: {:e} <= {:e}",
                                std::abs(A.cost - candidate) / A.cost, o.function_tolerance),
                    cost);
    }
    // The iteration ends here unless a tolerance ended the solve (Ceres counts it then too).
    summary.iterations.emplace_back();
    const double quality = model_change > 0.0 ? (A.cost - candidate) / model_change : -1.0;
    if (solved && std::isfinite(candidate) && quality > kMinRelativeDecrease) {
      const std::vector<double> theta_old = theta;
      const States x_old = x;
      theta = theta_new;
      x = x_new;
      Normal next;
      if (!Assemble(p, pool, theta, x, &next)) {
        // The values evaluated but a Jacobian did not: stay where the last Jacobian is.
        theta = theta_old;
        x = x_old;
        radius /= decrease;
        decrease *= 2.0;
      } else {
        A = std::move(next);
        radius = std::min(kMaxRadius,
                          radius / std::max(1.0 / 3.0, 1.0 - std::pow(2.0 * quality - 1.0, 3)));
        decrease = 2.0;
        if (gradient_norm() <= o.gradient_tolerance) {
          return finish(ceres::CONVERGENCE, "Gradient tolerance reached.", A.cost);
        }
        continue;
      }
    } else {
      radius /= decrease;
      decrease *= 2.0;
    }
    if (radius < kMinRadius) {
      return finish(ceres::CONVERGENCE, "Minimum trust region radius reached.", A.cost);
    }
  }
}

Eigen::MatrixXd ShootingMarginalInformation(const ShootingProblem& p,
                                            const std::vector<double>& theta, const States& x,
                                            Eigen::MatrixXd* scores) {
  const std::size_t S = p.segments->size();
  const int n = p.n, nx = p.nx;
  ThreadPool pool(std::max(1, std::min<int>(p.num_threads, static_cast<int>(S))));
  Normal A;
  std::vector<SegmentNormal> e;
  if (!Assemble(p, pool, theta, x, &A, &e)) {
    throw std::runtime_error("MarginalInformation: a residual block could not be evaluated");
  }
  // X = A_xx^-1 A_x,theta; a tiny relative ridge keeps the factorisation defined if a state
  // itself is unobservable (as MarginalInformation does).
  std::vector<XT> X = A.C;
  for (std::size_t s = 0; s < S; ++s) {
    for (int j = 0; j < nx; ++j) A.D[s](j, j) *= 1.0 + 1e-12;
  }
  if (!ChainSolve(A.D, A.O, X)) {
    throw std::runtime_error("MarginalInformation: the states' information is not positive");
  }
  Eigen::MatrixXd info = A.tt;
  for (std::size_t s = 0; s < S; ++s) info.noalias() -= A.C[s].transpose() * X[s];
  if (scores != nullptr) {
    scores->resize(static_cast<Eigen::Index>(S), n);
    for (std::size_t s = 0; s < S; ++s) {
      TV g = e[s].t - X[s].transpose() * e[s].a;
      if (s + 1 < S && (*p.segments)[s].continuity) g.noalias() -= X[s + 1].transpose() * e[s].b;
      scores->row(static_cast<Eigen::Index>(s)) = g.transpose();
    }
  }
  return info;
}

}  // namespace bumpless::identification::internal
