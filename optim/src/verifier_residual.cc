// The T_res problem (verifier.h, 1.): the worst case of the residual state after the bound's
// T_res, and VerifyConvergenceBound.
#include "bumpless/optim/verifier.h"

#include <algorithm>
#include <array>
#include <cmath>
#include <cstring>
#include <limits>
#include <random>
#include <sstream>
#include <stdexcept>
#include <type_traits>
#include <utility>

#include <unsupported/Eigen/AutoDiff>

#include "bumpless/core/residual_step.h"
#include "bumpless/core/validation.h"
#include "ipopt_adapter.h"
#include "verifier_common.h"

namespace bumpless::optim {
namespace {

using detail::Format;
using detail::FromIpopt;
using detail::kInf;
using detail::kPi;
using detail::ReportOf;
using detail::RequireAtLeast;
using detail::RequireRange;
using detail::SettingsOf;
using detail::StartCounts;

// ---------------------------------------------------------------------------------------------
// The T_res problem.

// Box coordinates, in this order, then s_tau, then the N force weights.
enum BoxIndex : int { kK = 0, kMass = 1, kDamping = 2, kY0 = 3, kV0 = 4, kEpsF = 5 };
constexpr int kBoxDims = 6;
constexpr int kTauIndex = kBoxDims;  // s_tau, scaled by the horizon
constexpr int kFirstWeight = kBoxDims + 1;

// The physical coordinates q = (k, M, d, y0, v0, eps_F, tau) as active variables: first
// derivatives (Ad) and, nested, second derivatives (Ad2).
constexpr int kPhysical = kBoxDims + 1;
using Ad = Eigen::AutoDiffScalar<Eigen::Matrix<double, kPhysical, 1>>;
using Ad2 = Eigen::AutoDiffScalar<Eigen::Matrix<Ad, kPhysical, 1>>;

template <typename T>
T Active(double value, int index);
template <>
Ad Active<Ad>(double value, int index) {
  return Ad(value, kPhysical, index);
}
template <>
Ad2 Active<Ad2>(double value, int index) {
  Ad2 x;
  x.value() = Ad(value, kPhysical, index);
  x.derivatives().setZero();  // (inner derivatives of the outer ones: zero)
  for (int i = 0; i < kPhysical; ++i) x.derivatives()[i].derivatives().setZero();
  x.derivatives()[index].value() = 1.0;
  return x;
}

// x(tau) = Phi(h)^N x0 + sum_j Phi(h)^{N-1-j} Gamma(h) eps_F w_j, h = tau / N, on the scalar T
// with q active: the one forward recursion of the gradient and of the Hessian.
template <typename T>
std::array<T, 2> FinalState(const std::array<double, kPhysical>& q, DampingCoordinate damping,
                            const double* w, int N) {
  using std::sqrt;
  const T k = Active<T>(q[kK], kK), M = Active<T>(q[kMass], kMass);
  const T d = Active<T>(q[kDamping], kDamping);
  const T y0 = Active<T>(q[kY0], kY0), v0 = Active<T>(q[kV0], kV0);
  const T eps_F = Active<T>(q[kEpsF], kEpsF), tau = Active<T>(q[kBoxDims], kBoxDims);
  const T b = damping == DampingCoordinate::kRatio ? T(d * 2.0 * sqrt(k * M)) : d;
  const T h = tau / static_cast<double>(N);
  const ResidualStep<T> step = ExactResidualStep(k, b, M, h);
  T x0 = y0, x1 = v0;
  for (int j = 0; j < N; ++j) {
    const T e = eps_F * w[j];
    const T n0 = step.phi[0][0] * x0 + step.phi[0][1] * x1 + step.gamma[0] * e;
    const T n1 = step.phi[1][0] * x0 + step.phi[1][1] * x1 + step.gamma[1] * e;
    x0 = n0;
    x1 = n1;
  }
  return {x0, x1};
}

// Ipopt's internal variable for a force weight w_j is kWeightScaling w_j.
constexpr double kWeightScaling = 0.01;

// Everything the sub-problems of one box share.
struct ResidualSetup {
  const ResidualBox* box = nullptr;
  const ConvergenceBound* bound = nullptr;
  std::array<double, kBoxDims> lo{}, hi{};
  std::array<bool, kBoxDims> fixed{};
  double horizon = 0.0;    // [s]
  int intervals = 0;       // N
  bool symmetric = false;  // (y0, v0) box symmetric about 0: s = -1 mirrors s = +1

  std::array<double, kBoxDims> Decode(const double* u) const {
    std::array<double, kBoxDims> p{};
    for (int j = 0; j < kBoxDims; ++j) {
      const auto i = static_cast<size_t>(j);
      p[i] = fixed[i] ? lo[i] : lo[i] + (hi[i] - lo[i]) * u[j];
    }
    return p;
  }

  ResidualLoad Load(const std::array<double, kBoxDims>& p) const {
    const double b = box->damping == DampingCoordinate::kRatio
                         ? p[kDamping] * 2.0 * std::sqrt(p[kK] * p[kMass])
                         : p[kDamping];
    return {p[kMass], b, p[kK]};
  }

  ResidualTolerances Tolerances(const std::array<double, kBoxDims>& p) const {
    return {box->eps_y, box->eps_v, p[kEpsF]};
  }

  // The bound under test at p: max(T, 0), +inf when it claims nothing; NaN if it failed.
  double Bound(const std::array<double, kBoxDims>& p) const {
    try {
      const double T = (*bound)(Load(p), Tolerances(p), ResidualState{p[kY0], p[kV0]});
      if (std::isnan(T)) return T;
      return std::max(T, 0.0);
    } catch (...) {
      return std::numeric_limits<double>::quiet_NaN();
    }
  }
};

// The sub-problem of one (i, s). Formulation kEliminated (verifier.h): the variables are the 7
// head coordinates (box, s_tau), the weights are the sign vector w(q) = sign(s g(q)) of the
// closed-form inner maximum; kVariables: the 7 + N coordinates with the weights as variables
// (the reference formulation).
class ResidualProblem final : public detail::SmoothBoxProblem {
 public:
  ResidualProblem(const ResidualSetup& setup, ResidualComponent component, double sign,
                  WeightFormulation formulation)
      : setup_(setup),
        component_(component),
        sign_(sign),
        eps_(component == ResidualComponent::kPosition ? setup.box->eps_y : setup.box->eps_v),
        eliminated_(formulation == WeightFormulation::kEliminated) {}

  int Dimension() const override { return kFirstWeight + (eliminated_ ? 0 : setup_.intervals); }

  void Bounds(std::vector<double>& lo, std::vector<double>& hi) const override {
    lo.assign(static_cast<size_t>(Dimension()), -1.0);
    hi.assign(static_cast<size_t>(Dimension()), 1.0);
    for (int j = 0; j < kBoxDims; ++j) {
      const auto i = static_cast<size_t>(j);
      lo[i] = 0.0;
      hi[i] = setup_.fixed[i] ? 0.0 : 1.0;
    }
    lo[kTauIndex] = 0.0;
    hi[kTauIndex] = 1.0;
  }

  // The force weights enter linearly with small gradients: scaled down for Ipopt, so that its
  // quasi-Newton steps move them from one bound to the other in a few iterations instead of
  // crawling (identity-like initial Hessian, no curvature along w).
  void Scaling(std::vector<double>& scaling) const override {
    scaling.assign(static_cast<size_t>(Dimension()), 1.0);
    for (int j = kFirstWeight; j < Dimension(); ++j) {
      scaling[static_cast<size_t>(j)] = kWeightScaling;
    }
  }

  // f = -(s x_i(tau) - eps_i) / eps_i, x_i(tau) under the weights w (the variables, or the
  // inner maximiser w(q)).
  bool Evaluate(const double* z, double& f, double* gradient) override {
    const std::array<double, kBoxDims> p = setup_.Decode(z);
    const double T = setup_.Bound(p);
    if (!std::isfinite(T)) return false;
    const std::array<double, kBoxDims> dT = BoundSlope(z, T);
    Remember(z, T, dT);
    const std::array<double, kPhysical> q = Physical(p, T, z);
    const int N = setup_.intervals;
    const double* w = Weights(z, q);
    const std::array<Ad, 2> x = FinalState<Ad>(q, setup_.box->damping, w, N);
    const Ad& xi = x[static_cast<size_t>(component_)];
    const double violation = sign_ * xi.value() - eps_;
    if (!std::isfinite(violation)) return false;
    f = -violation / eps_;
    Track(z, w, violation);

    // df/dz = c J^T dx_i/dq with c = -s / eps_i and J = dq/dz (HeadJacobian). Eliminated:
    // the same formula at w = w(q) is the gradient of the inner maximum (Danskin: max over w
    // of a function linear in w; where a g_j = 0 the pieces w_j = +-1 agree in value and this
    // is the gradient of one of them).
    const double c = -sign_ / eps_;
    const auto& g = xi.derivatives();
    const Jacobian J = HeadJacobian(dT);
    for (int a = 0; a < kPhysical; ++a) {
      double sum = 0.0;
      for (int r = 0; r < kPhysical; ++r) sum += J[r][a] * g[r];
      gradient[a] = c * sum;
    }
    if (eliminated_) return true;
    // The weights: dx_i(tau)/dw_j = eps_F mu_{j+1}^T Gamma, mu_N = e_i, mu_j = Phi^T mu_{j+1}
    // (the adjoint; Weights below).
    const std::vector<double> dw = WeightSensitivities<double>(q, p[kEpsF]);
    for (int j = 0; j < N; ++j) gradient[kFirstWeight + j] = c * dw[static_cast<size_t>(j)];
    return true;
  }

  // The lower triangle of the Hessian: the dense block of the 7 head coordinates (box and
  // s_tau), and (kVariables) every weight against every head coordinate; f is linear in the
  // weights, so their own block is zero.
  std::vector<std::pair<int, int>> HessianStructure() const override {
    std::vector<std::pair<int, int>> out;
    for (int r = 0; r < kPhysical; ++r) {
      for (int col = 0; col <= r; ++col) out.emplace_back(r, col);
    }
    for (int j = kFirstWeight; j < Dimension(); ++j) {
      for (int col = 0; col < kPhysical; ++col) out.emplace_back(j, col);
    }
    return out;
  }

  // With q = q(z) (HeadJacobian J; q is linear in z but for tau = T(p(u)) + H s_tau):
  //   d2f/dz_head2   = c (J^T X_qq J + x_tau d2T/du2),
  //   d2f/dw_j dz_head = c J^T d/dq (dx_i/dw_j),
  // X_qq exact (nested automatic differentiation), d/dq of the adjoint exact (automatic
  // differentiation), dT/du and d2T/du2 by central differences of the black-box bound.
  // Eliminated: the head block at w = w(q), the Hessian of the piece w(q) is constant on
  // (w(q) changes only where a g_j crosses 0).
  bool EvaluateHessian(const double* z, double* values) override {
    const std::array<double, kBoxDims> p = setup_.Decode(z);
    // Ipopt asks for the Hessian at the iterate whose f and gradient it has just had: T and
    // dT/du of that evaluation (the same box coordinates, bit for bit) are reused.
    const bool known = Remembers(z);
    const double T = known ? remembered_T_ : setup_.Bound(p);
    if (!std::isfinite(T)) return false;
    const std::array<double, kBoxDims> dT = known ? remembered_dT_ : BoundSlope(z, T);
    const std::array<std::array<double, kBoxDims>, kBoxDims> d2T = BoundCurvature(z, T);
    const std::array<double, kPhysical> q = Physical(p, T, z);
    const int N = setup_.intervals;
    const std::array<Ad2, 2> x = FinalState<Ad2>(q, setup_.box->damping, Weights(z, q), N);
    const Ad2& xi = x[static_cast<size_t>(component_)];
    const double c = -sign_ / eps_;
    const Jacobian J = HeadJacobian(dT);
    double X[kPhysical][kPhysical];
    for (int r = 0; r < kPhysical; ++r) {
      for (int col = 0; col < kPhysical; ++col) {
        X[r][col] = xi.derivatives()[r].derivatives()[col];
      }
    }
    const double x_tau = xi.derivatives()[kBoxDims].value();
    size_t e = 0;
    for (int r = 0; r < kPhysical; ++r) {
      for (int col = 0; col <= r; ++col) {
        double sum = 0.0;
        for (int a = 0; a < kPhysical; ++a) {
          for (int b = 0; b < kPhysical; ++b) sum += J[a][r] * X[a][b] * J[b][col];
        }
        if (r < kBoxDims && col < kBoxDims) {
          sum += x_tau * d2T[static_cast<size_t>(r)][static_cast<size_t>(col)];
        }
        values[e++] = c * sum;
      }
    }
    if (eliminated_) return true;
    const std::vector<Ad> dw = WeightSensitivities<Ad>(q, p[kEpsF]);
    for (int j = 0; j < N; ++j) {
      const auto& g = dw[static_cast<size_t>(j)].derivatives();
      for (int col = 0; col < kPhysical; ++col) {
        double sum = 0.0;
        for (int a = 0; a < kPhysical; ++a) sum += J[a][col] * g[a];
        values[e++] = c * sum;
      }
    }
    return true;
  }

  bool has_best() const { return !best_z_.empty(); }
  double best_violation() const { return best_violation_; }
  // The best point in the 7 + N coordinates (eliminated: its head and w(q)).
  const std::vector<double>& best_z() const { return best_z_; }

  // The weights at z: the variables, or w(q) = sign(s g(q)) (eliminated).
  const double* Weights(const double* z, const std::array<double, kPhysical>& q) {
    if (!eliminated_) return z + kFirstWeight;
    // The sign of dx_i/dw_j = eps_F g_j with eps_F >= 0: g at eps_F = 1, so that the sign
    // (and with it the one-sided derivative in eps_F) is defined at eps_F = 0 too.
    const std::vector<double> g = WeightSensitivities<double>(q, 1.0);
    signs_.resize(g.size());
    for (size_t j = 0; j < g.size(); ++j) {
      const double sg = sign_ * g[j];
      signs_[j] = sg > 0.0 ? 1.0 : (sg < 0.0 ? -1.0 : 0.0);
    }
    return signs_.data();
  }

 private:
  // J[r][a] = dq_r / dz_a over the head coordinates (the box in [0, 1] and s_tau).
  using Jacobian = std::array<std::array<double, kPhysical>, kPhysical>;

  std::array<double, kPhysical> Physical(const std::array<double, kBoxDims>& p, double T,
                                         const double* z) const {
    std::array<double, kPhysical> q{};
    std::copy(p.begin(), p.end(), q.begin());
    q[kBoxDims] = T + setup_.horizon * z[kTauIndex];
    return q;
  }

  Jacobian HeadJacobian(const std::array<double, kBoxDims>& dT) const {
    Jacobian J{};
    for (int j = 0; j < kBoxDims; ++j) {
      const auto i = static_cast<size_t>(j);
      J[i][i] = setup_.fixed[i] ? 0.0 : setup_.hi[i] - setup_.lo[i];
      J[kBoxDims][i] = dT[i];  // dT is per unit of the scaled coordinate already
    }
    J[kBoxDims][kBoxDims] = setup_.horizon;
    return J;
  }

  // T at z with the box coordinates shifted by `du` (tau's coordinate is irrelevant to T).
  double BoundAt(const double* z, const std::array<double, kBoxDims>& du) const {
    return setup_.Bound(setup_.Decode(Shifted(z, du).data()));
  }

  static std::array<double, kBoxDims> Shifted(const double* z,
                                              const std::array<double, kBoxDims>& du) {
    std::array<double, kBoxDims> u{};
    for (size_t i = 0; i < u.size(); ++i) u[i] = z[i] + du[i];
    return u;
  }

  // The same box coordinates, bit for bit (T is a function of them alone).
  static bool SameBox(const double* a, const double* b) {
    return std::memcmp(a, b, sizeof(double) * kBoxDims) == 0;
  }

  // T and dT/du at the box coordinates of z, the last Evaluate's (one entry).
  void Remember(const double* z, double T, const std::array<double, kBoxDims>& dT) {
    std::copy(z, z + kBoxDims, remembered_z_.begin());
    remembered_T_ = T;
    remembered_dT_ = dT;
    have_remembered_ = true;
  }
  bool Remembers(const double* z) const {
    return have_remembered_ && SameBox(z, remembered_z_.data());
  }

  // dT/du_j by central differences of the black-box bound (one-sided at the box's faces or
  // where a neighbour claims no finite T).
  std::array<double, kBoxDims> BoundSlope(const double* z, double T) const {
    constexpr double kStep = 1e-6;  // in the scaled coordinate [1]
    std::array<double, kBoxDims> dT{};
    for (int j = 0; j < kBoxDims; ++j) {
      const auto i = static_cast<size_t>(j);
      if (setup_.fixed[i]) continue;
      const double up = std::min(z[j] + kStep, 1.0), down = std::max(z[j] - kStep, 0.0);
      std::array<double, kBoxDims> du{};
      du[i] = up - z[j];
      double T_up = BoundAt(z, du);
      du[i] = down - z[j];
      double T_down = BoundAt(z, du);
      double u_up = up, u_down = down;
      if (!std::isfinite(T_up)) {
        T_up = T;
        u_up = z[j];
      }
      if (!std::isfinite(T_down)) {
        T_down = T;
        u_down = z[j];
      }
      dT[i] = u_up > u_down ? (T_up - T_down) / (u_up - u_down) : 0.0;
    }
    return dT;
  }

  // d2T/du_i du_j by the four-point central stencil, the stencil shifted inside [0, 1]; an
  // entry whose stencil touches a point where the bound claims no finite T is 0 (the Hessian
  // is then approximate there, the gradient stays exact). A diagonal stencil's two middle
  // points are one point, often z itself (T_z, the bound there): evaluated once, and not at
  // all at z (a stencil point equal to an evaluated one bit for bit has its T).
  std::array<std::array<double, kBoxDims>, kBoxDims> BoundCurvature(const double* z,
                                                                    double T_z) const {
    constexpr double kStep = 1e-4;  // in the scaled coordinate: rounding ~ 1e-8 T
    std::array<double, kBoxDims> centre{};
    for (size_t i = 0; i < centre.size(); ++i) {
      centre[i] = std::clamp(z[i], kStep, 1.0 - kStep) - z[i];  // offset of the stencil
    }
    std::array<std::array<double, kBoxDims>, kBoxDims> d2T{};
    for (size_t i = 0; i < d2T.size(); ++i) {
      if (setup_.fixed[i]) continue;
      for (size_t j = 0; j <= i; ++j) {
        if (setup_.fixed[j]) continue;
        double sum = 0.0;
        bool finite = true;
        std::array<double, kBoxDims> middle{};  // the diagonal's first middle point
        double T_middle = 0.0;
        for (int si = -1; si <= 1; si += 2) {
          for (int sj = -1; sj <= 1; sj += 2) {
            std::array<double, kBoxDims> du = centre;
            du[i] += si * kStep;
            du[j] += sj * kStep;
            const std::array<double, kBoxDims> u = Shifted(z, du);
            double Tij = 0.0;
            if (SameBox(u.data(), z)) {
              Tij = T_z;
            } else if (i == j && si > 0 && sj < 0 && SameBox(u.data(), middle.data())) {
              Tij = T_middle;
            } else {
              Tij = setup_.Bound(setup_.Decode(u.data()));
            }
            if (i == j && si < 0 && sj > 0) {
              middle = u;
              T_middle = Tij;
            }
            finite = finite && std::isfinite(Tij);
            sum += si * sj * Tij;
          }
        }
        // (i == j: the stencil is T(+2h) - 2 T(0) + T(-2h) over (2h)^2, the same formula.)
        d2T[i][j] = d2T[j][i] = finite ? sum / (4.0 * kStep * kStep) : 0.0;
      }
    }
    return d2T;
  }

  // dx_i(tau)/dw_j = eps_F mu_{j+1}^T Gamma for every j, on the scalar S (double: the values;
  // Ad: also their derivatives in q), by the adjoint recursion mu_N = e_i,
  // mu_j = Phi^T mu_{j+1}.
  template <typename S>
  std::vector<S> WeightSensitivities(const std::array<double, kPhysical>& q,
                                     double eps_F_value) const {
    using std::sqrt;
    const int N = setup_.intervals;
    std::vector<S> out(static_cast<size_t>(N));
    const auto active = [](double v, int i) {
      if constexpr (std::is_same_v<S, double>) {
        (void)i;
        return v;
      } else {
        return Active<S>(v, i);
      }
    };
    const S k = active(q[kK], kK), M = active(q[kMass], kMass), d = active(q[kDamping], kDamping);
    const S eps_F = active(eps_F_value, kEpsF), tau = active(q[kBoxDims], kBoxDims);
    const S b = setup_.box->damping == DampingCoordinate::kRatio ? S(d * 2.0 * sqrt(k * M)) : d;
    const ResidualStep<S> step = ExactResidualStep(k, b, M, S(tau / static_cast<double>(N)));
    S mu0(component_ == ResidualComponent::kPosition ? 1.0 : 0.0);
    S mu1(component_ == ResidualComponent::kPosition ? 0.0 : 1.0);
    for (int j = N - 1; j >= 0; --j) {
      out[static_cast<size_t>(j)] = eps_F * (mu0 * step.gamma[0] + mu1 * step.gamma[1]);
      const S m0 = step.phi[0][0] * mu0 + step.phi[1][0] * mu1;
      const S m1 = step.phi[0][1] * mu0 + step.phi[1][1] * mu1;
      mu0 = m0;
      mu1 = m1;
    }
    return out;
  }

  void Track(const double* z, const double* w, double violation) {
    if (best_z_.empty() || violation > best_violation_) {
      best_violation_ = violation;
      best_z_.assign(z, z + kFirstWeight);
      best_z_.insert(best_z_.end(), w, w + setup_.intervals);
    }
  }

  const ResidualSetup& setup_;
  ResidualComponent component_;
  double sign_;
  double eps_;
  bool eliminated_;
  double best_violation_ = -kInf;
  std::vector<double> best_z_;
  std::array<double, kBoxDims> remembered_z_{}, remembered_dT_{};
  double remembered_T_ = 0.0;
  bool have_remembered_ = false;
  std::vector<double> signs_;  // w(q) of the last Weights call (eliminated)
};

// The point a scaled vector z stands for, with its e_F.
ResidualPoint PointOf(const ResidualSetup& setup, const std::vector<double>& z,
                      ResidualComponent component, double sign) {
  const std::array<double, kBoxDims> p = setup.Decode(z.data());
  ResidualPoint pt;
  pt.load = setup.Load(p);
  pt.x0 = {p[kY0], p[kV0]};
  pt.tolerances = setup.Tolerances(p);
  pt.T_bound = setup.Bound(p);
  pt.tau = pt.T_bound + setup.horizon * z[kTauIndex];
  pt.component = component;
  pt.sign = sign;
  const int N = setup.intervals;
  const double h = pt.tau / N;
  for (int j = 0; j < N; ++j) {
    pt.e_F.t.push_back(j * h);
    pt.e_F.value.push_back(p[kEpsF] * z[static_cast<size_t>(kFirstWeight + j)]);
  }
  pt.e_F.t.push_back(pt.tau);
  pt.e_F.value.push_back(0.0);
  return pt;
}

double Epsilon(const ResidualPoint& pt) {
  return pt.component == ResidualComponent::kPosition ? pt.tolerances.eps_y : pt.tolerances.eps_v;
}

// eps_i - |x_i(tau)| by a plain re-simulation of the residual model under the found e_F.
double ResimulatedMargin(const ResidualPoint& pt, int intervals, int steps_per_interval) {
  const double dt = pt.tau / (static_cast<double>(intervals) * steps_per_interval);
  if (!(pt.tau > 0.0)) {
    const double x = pt.component == ResidualComponent::kPosition ? pt.x0.y0 : pt.x0.v0;
    return Epsilon(pt) - std::abs(x);
  }
  const ResidualTrajectory traj = SimulateResidual(pt.load, pt.x0, pt.e_F, pt.tau, dt);
  return Epsilon(pt) - std::abs(traj.x.back()[static_cast<int>(pt.component)]);
}

// Slowest decay rate and shortest half-period of A over the corners of (k, M, damping).
struct TimeScales {
  double slowest = 0.0;         // largest 1 / |slowest root| [s]
  double shortest_half = kInf;  // smallest pi / wd over complex corners [s]
};

TimeScales ScalesOf(const ResidualSetup& s) {
  TimeScales t;
  for (int c = 0; c < 8; ++c) {
    std::array<double, kBoxDims> p = s.lo;
    if (c & 1) p[kK] = s.hi[kK];
    if (c & 2) p[kMass] = s.hi[kMass];
    if (c & 4) p[kDamping] = s.hi[kDamping];
    const ResidualLoad load = s.Load(p);
    const double sigma = load.b / (2.0 * load.M), wn2 = load.k / load.M;
    const double mu = sigma * sigma - wn2;
    const double rate = mu > 0.0 ? wn2 / (sigma + std::sqrt(mu)) : sigma;
    t.slowest = std::max(t.slowest, 1.0 / rate);
    if (mu < 0.0) t.shortest_half = std::min(t.shortest_half, kPi / std::sqrt(-mu));
  }
  return t;
}

bool Symmetric(const Range& r) {
  return r.lo == -r.hi;
}

ResidualSetup Prepare(const ResidualBox& box, const ConvergenceBound& bound,
                      const VerifierOptions& o) {
  constexpr double kHorizonTimeConstants = 5.0;
  // 8 intervals per half-period of the fastest oscillation: a sign switch of the worst-case
  // e_F falls inside an interval, which loses at most pi^2 / (8 * 8^2) ~ 2 % of that lobe's
  // integral of |h| (about 1 % on average, on the forced part only).
  constexpr int kIntervalsPerHalfPeriod = 8;
  constexpr int kMaxIntervals = 1024;
  ResidualSetup s;
  s.box = &box;
  s.bound = &bound;
  const std::array<Range, kBoxDims> ranges = {box.k, box.M, box.b, box.y0, box.v0, box.eps_F};
  for (size_t i = 0; i < ranges.size(); ++i) {
    s.lo[i] = ranges[i].lo;
    s.hi[i] = ranges[i].hi;
    s.fixed[i] = ranges[i].lo == ranges[i].hi;
  }
  const TimeScales scales = ScalesOf(s);
  s.horizon = box.horizon > 0.0 ? box.horizon : kHorizonTimeConstants * scales.slowest;
  // Longest tau: the bound at the corners and the centre, plus the horizon.
  double T_max = 0.0;
  for (int c = 0; c <= 64; ++c) {
    std::array<double, kBoxDims> u{};
    for (int j = 0; j < kBoxDims; ++j) {
      u[static_cast<size_t>(j)] = c == 64 ? 0.5 : ((c >> j) & 1 ? 1.0 : 0.0);
    }
    const double T = s.Bound(s.Decode(u.data()));
    if (std::isfinite(T)) T_max = std::max(T_max, T);
  }
  const double tau_max = T_max + s.horizon;
  s.intervals = o.intervals;
  if (std::isfinite(scales.shortest_half)) {
    const double needed = std::ceil(kIntervalsPerHalfPeriod * tau_max / scales.shortest_half);
    s.intervals = static_cast<int>(
        std::clamp(needed, static_cast<double>(o.intervals), static_cast<double>(kMaxIntervals)));
  }
  s.symmetric = Symmetric(box.y0) && Symmetric(box.v0);
  return s;
}

std::string_view UnitOf(ResidualComponent c) {
  return c == ResidualComponent::kPosition ? "m" : "m/s";
}

std::string_view NameOf(ResidualComponent c) {
  return c == ResidualComponent::kPosition ? "position" : "velocity";
}

}  // namespace

// ---------------------------------------------------------------------------------------------
// T_res.

ConvergenceVerification VerifyConvergenceBound(const ResidualBox& box,
                                               const ConvergenceBound& bound,
                                               const VerifierOptions& options) {
  Validate(box);
  Validate(options);
  if (!bound) throw std::invalid_argument("bound: must be callable (got an empty function)");
  // Initial |w_j| of the bang-bang start, inside the bounds (Ipopt pushes starts off them).
  constexpr double kWeightStart = 0.99;

  const ResidualSetup setup = Prepare(box, bound, options);
  ConvergenceVerification out;
  out.options = options;
  out.intervals = setup.intervals;
  out.horizon = setup.horizon;
  out.starts_total = options.starts;
  out.margin_y = kInf;
  out.margin_v = kInf;
  std::mt19937_64 rng(options.seed);
  std::uniform_real_distribution<double> unit(0.0, 1.0);
  // The eliminated formulation (verify's) with the adaptive barrier update from mu_init 0.01:
  // on the shipped boxes `bumpless verify` 2.81 -> 2.42 s CPU, every verdict the same
  // (verify_verdicts_test); its worst points are other points where the bound is as tight. The
  // 7 + N variable formulation (a test's reference) keeps Ipopt's monotone default: adaptive
  // made it slower (verifier_test's EliminatedAndVariableWeights... 1.14 -> 1.70 s CPU).
  detail::IpoptSettings settings = SettingsOf(options);
  if (options.weights == WeightFormulation::kEliminated) {
    settings.adaptive_mu = true;
    settings.mu_init = 0.01;
  }
  const int n = kFirstWeight + setup.intervals;

  struct Candidate {
    ResidualPoint point;
    double margin = 0.0;       // Ipopt's
    double resimulated = 0.0;  // re-simulation
  };
  bool have_worst = false;
  double worst_relative = -kInf;  // resimulated violation / eps_i of out.worst
  bool unconfirmed = false;       // a violation Ipopt and the re-simulation disagree on
  bool falsified = false;

  for (int start = 0; start < options.starts; ++start) {
    std::vector<double> z(static_cast<size_t>(n), 0.0);
    bool claims = false;
    for (int draw = 0; draw < options.vacuous_retries && !claims; ++draw) {
      for (int j = 0; j < kBoxDims; ++j) {
        z[static_cast<size_t>(j)] = setup.fixed[static_cast<size_t>(j)] ? 0.0 : unit(rng);
      }
      claims = std::isfinite(setup.Bound(setup.Decode(z.data())));
    }
    z[kTauIndex] = unit(rng);
    // (Drawn in both formulations, so that every start's head is the same in both; the
    // eliminated one does not use them.)
    for (int j = 0; j < setup.intervals; ++j) {
      z[static_cast<size_t>(kFirstWeight + j)] = 2.0 * unit(rng) - 1.0;
    }
    if (!claims) {
      ++out.starts_vacuous;
      ++out.starts_converged;
      SubProblemReport r;
      r.start = start;
      r.status = SolveStatus::kVacuous;
      r.message = "the bound claims no finite T_res at every draw of this start";
      r.violation = -kInf;
      out.sub_problems.push_back(std::move(r));
      continue;
    }
    bool start_converged = true;
    for (int sub = 0; sub < 4; ++sub) {
      const auto component = sub < 2 ? ResidualComponent::kPosition : ResidualComponent::kVelocity;
      const double sign = sub % 2 == 0 ? 1.0 : -1.0;
      if (sign < 0.0 && setup.symmetric) continue;  // the mirror image of s = +1
      ResidualProblem problem(setup, component, sign, options.weights);
      std::vector<double> start_z(z.begin(), z.begin() + problem.Dimension());
      if (options.weights == WeightFormulation::kVariables) {
        // The weights start at the bang-bang sign of the adjoint at the initial point (the
        // optimum in w for that p and tau); Ipopt then moves p, tau and w together.
        std::vector<double> gradient(static_cast<size_t>(n));
        double f0 = 0.0;
        if (problem.Evaluate(z.data(), f0, gradient.data())) {
          for (int j = 0; j < setup.intervals; ++j) {
            const auto i = static_cast<size_t>(kFirstWeight + j);
            start_z[i] =
                gradient[i] < 0.0 ? kWeightStart : (gradient[i] > 0.0 ? -kWeightStart : 0.0);
          }
        }
      }
      const detail::IpoptSolveResult solve = detail::SolveWithIpopt(problem, start_z, settings);
      SubProblemReport r = ReportOf(start, sub, solve, problem.best_violation());
      if (!IsConverged(r.status)) start_converged = false;
      if (r.status != SolveStatus::kConverged && r.status != SolveStatus::kAcceptable &&
          out.status == SolveStatus::kConverged) {
        out.status = r.status;
        out.status_message = "start " + std::to_string(start) + ", " +
                             std::string(NameOf(component)) + (sign > 0 ? " +" : " -") + ": " +
                             solve.message;
      }
      out.sub_problems.push_back(r);
      if (!problem.has_best()) continue;

      Candidate c;
      c.point = PointOf(setup, problem.best_z(), component, sign);
      c.margin = -problem.best_violation();
      c.resimulated =
          ResimulatedMargin(c.point, setup.intervals, options.resimulation_steps_per_interval);
      const double eps = Epsilon(c.point);
      double& margin_i = component == ResidualComponent::kPosition ? out.margin_y : out.margin_v;
      margin_i = std::min(margin_i, c.resimulated);
      // Beyond the rounding threshold in both: confirmed. Beyond it in only one: unconfirmed.
      // Within it: tight (the bound is attained), counted as holding.
      const bool ipopt_violates = c.margin < -detail::kConfirmRelative * eps;
      const bool resim_violates = c.resimulated < -detail::kConfirmRelative * eps;
      if (ipopt_violates && resim_violates) {
        falsified = true;
      } else if (ipopt_violates || resim_violates) {
        unconfirmed = true;
      }
      const double relative = -c.resimulated / eps;
      if (!have_worst || relative > worst_relative) {
        have_worst = true;
        worst_relative = relative;
        out.worst = c.point;
        out.margin = c.margin;
        out.resimulated_margin = c.resimulated;
      }
    }
    if (start_converged) ++out.starts_converged;
  }
  if (have_worst) {
    out.envelope_margin =
        Epsilon(out.worst) - WorstCaseEnvelope(out.worst.load, out.worst.tolerances.eps_F,
                                               out.worst.x0, out.worst.component, out.worst.tau);
  }
  if (!std::isfinite(out.margin_y)) out.margin_y = 0.0;
  if (!std::isfinite(out.margin_v)) out.margin_v = 0.0;
  if (out.status_message.empty()) out.status_message = "every sub-problem converged";

  std::ostringstream msg;
  const std::string counts = StartCounts(out.starts_converged, out.starts_total);
  if (falsified) {
    out.verdict = Verdict::kFalsified;
    msg << "falsified: at tau = " << Format(out.worst.tau)
        << " s >= T = " << Format(out.worst.T_bound) << " s the " << NameOf(out.worst.component)
        << " exceeds its tolerance by " << Format(-out.resimulated_margin) << " "
        << UnitOf(out.worst.component) << " (re-simulated; " << counts << ")";
  } else if (out.starts_vacuous == out.starts_total) {
    out.verdict = Verdict::kHolds;
    msg << "holds vacuously: the bound claims no finite T_res at every start (" << counts << ")";
  } else if (out.starts_converged == out.starts_total && !unconfirmed && have_worst) {
    out.verdict = Verdict::kHolds;
    msg << "holds: min margin " << Format(out.margin_y) << " m (position), " << Format(out.margin_v)
        << " m/s (velocity); " << counts;
  } else {
    out.verdict = Verdict::kInconclusive;
    if (unconfirmed) {
      msg << "inconclusive: a violation that Ipopt and the re-simulation disagree on; " << counts;
    } else {
      msg << "inconclusive: " << counts << "; " << out.status_message;
    }
  }
  out.message = msg.str();
  return out;
}

// ---------------------------------------------------------------------------------------------
// The sub-problems' derivatives, for tests.

namespace detail {

int SubProblemIntervals(const ResidualBox& box, const ConvergenceBound& bound,
                        const VerifierOptions& options) {
  Validate(box);
  Validate(options);
  return Prepare(box, bound, options).intervals;
}

SubProblemDerivatives EvaluateSubProblem(const ResidualBox& box, const ConvergenceBound& bound,
                                         const VerifierOptions& options, int sub_problem,
                                         const std::vector<double>& z) {
  Validate(box);
  Validate(options);
  if (sub_problem < 0 || sub_problem > 3) {
    throw std::invalid_argument("sub_problem: must be 0, 1, 2 or 3 (got " +
                                std::to_string(sub_problem) + ")");
  }
  const ResidualSetup setup = Prepare(box, bound, options);
  const auto component =
      sub_problem < 2 ? ResidualComponent::kPosition : ResidualComponent::kVelocity;
  ResidualProblem problem(setup, component, sub_problem % 2 == 0 ? 1.0 : -1.0, options.weights);
  const auto n = static_cast<size_t>(problem.Dimension());
  if (z.size() != n) {
    throw std::invalid_argument(
        std::string("z: must have ") +
        (options.weights == WeightFormulation::kEliminated ? "7" : "7 + N") + " = " +
        std::to_string(n) + " entries (got " + std::to_string(z.size()) + ")");
  }
  SubProblemDerivatives out;
  out.intervals = setup.intervals;
  out.gradient.assign(n, 0.0);
  out.hessian.assign(n * n, 0.0);
  if (!problem.Evaluate(z.data(), out.f, out.gradient.data())) return out;
  out.weights = problem.best_z();  // the one point evaluated: its head and weights
  out.weights.erase(out.weights.begin(), out.weights.begin() + kFirstWeight);
  const std::vector<std::pair<int, int>> structure = problem.HessianStructure();
  std::vector<double> values(structure.size());
  if (!problem.EvaluateHessian(z.data(), values.data())) return out;
  for (size_t e = 0; e < structure.size(); ++e) {
    const auto r = static_cast<size_t>(structure[e].first);
    const auto c = static_cast<size_t>(structure[e].second);
    out.hessian[r * n + c] = values[e];
    out.hessian[c * n + r] = values[e];
  }
  out.ok = true;
  return out;
}

}  // namespace detail
}  // namespace bumpless::optim
