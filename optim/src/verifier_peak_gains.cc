// The kappa problem (verifier.h, 2.): the worst case of the switch-back transient against the
// peak-gain bound, and VerifyPeakGains.
#include "bumpless/optim/verifier.h"

#include <algorithm>
#include <array>
#include <cmath>
#include <random>
#include <sstream>
#include <stdexcept>
#include <utility>
#include <vector>

#include <unsupported/Eigen/MatrixFunctions>

#include "ipopt_adapter.h"
#include "verifier_common.h"

namespace bumpless::optim {
namespace {

using detail::Format;
using detail::FromIpopt;
using detail::kInf;
using detail::ReportOf;
using detail::RequireAtLeast;
using detail::RequireRange;
using detail::SettingsOf;
using detail::StartCounts;

// ---------------------------------------------------------------------------------------------
// The kappa problem.

constexpr int kKappaDims = 4;  // u_t, a_y, a_v, a_e

struct KappaSetup {
  PositionErrorSystem system;
  PeakGains kappa;
  std::array<double, 3> max_abs{};  // y_max [m], v_max [m/s], e_max [N]
  double t_max = 0.0;               // [s]
  double scale = 1.0;               // objective scale: the bound at the corner [N]
};

class KappaProblem final : public detail::SmoothBoxProblem {
 public:
  KappaProblem(const KappaSetup& setup, int orthant) : setup_(setup) {
    for (int j = 0; j < 3; ++j) sign_[static_cast<size_t>(j)] = (orthant >> j) & 1 ? -1.0 : 1.0;
  }
  int Dimension() const override { return kKappaDims; }
  void Bounds(std::vector<double>& lo, std::vector<double>& hi) const override {
    lo.assign(kKappaDims, 0.0);
    hi.assign(kKappaDims, 1.0);
    for (size_t j = 0; j < 3; ++j) {
      if (!(setup_.max_abs[j] > 0.0)) hi[j + 1] = 0.0;
    }
  }
  bool Evaluate(const double* z, double& f, double* gradient) override {
    const Point p = At(z);
    const Eigen::RowVector3d& CE = p.CE;
    const Eigen::RowVector3d& CAE = p.CAE;
    const Eigen::Vector3d& e0 = p.e0;
    const double bound = p.bound;
    const double output = CE.dot(e0);
    const double violation = output - bound;
    // The claim is homogeneous in (y, v, e): the relative violation output / bound - 1 is
    // maximised (at the origin the absolute one is 0 = its sup for a correct bound, which says
    // nothing). Undefined where bound = 0.
    if (!(bound > 0.0) || !std::isfinite(violation)) return false;
    f = -(output / bound - 1.0);
    gradient[0] = -CAE.dot(e0) * setup_.t_max / bound;
    for (size_t j = 0; j < 3; ++j) {
      const double d_output = CE.dot(*p.d[j]) * sign_[j] * setup_.max_abs[j];
      const double d_bound = p.kappa[j] * setup_.max_abs[j];
      gradient[j + 1] = -(d_output * bound - output * d_bound) / (bound * bound);
    }
    if (best_z_.empty() || output / bound - 1.0 > best_relative_) {
      best_relative_ = output / bound - 1.0;
      best_violation_ = violation;
      best_z_.assign(z, z + kKappaDims);
      best_output_ = output;
      best_bound_ = bound;
    }
    return true;
  }
  // The Hessian of f = -(r - 1), r = o / b, o = C E(t) e0 (e0 linear in a = z[1..3], t =
  // t_max z[0]), b = sum_j kappa_j m_j a_j (linear in a): with o_t = C A E e0 t_max,
  // o_tt = C A^2 E e0 t_max^2, o_j = C E d_j s_j m_j, o_tj = C A E d_j s_j m_j t_max,
  // o_jk = 0, b_j = kappa_j m_j, b_t = 0 and no second derivatives of b,
  //   r_xy = o_xy / b - (o_x b_y + o_y b_x) / b^2 + 2 o b_x b_y / b^3.
  // Dense 4 x 4 (lower triangle).
  std::vector<std::pair<int, int>> HessianStructure() const override {
    std::vector<std::pair<int, int>> out;
    for (int r = 0; r < kKappaDims; ++r) {
      for (int c = 0; c <= r; ++c) out.emplace_back(r, c);
    }
    return out;
  }
  bool EvaluateHessian(const double* z, double* values) override {
    const Point p = At(z);
    const Eigen::RowVector3d& CE = p.CE;
    const Eigen::RowVector3d& CAE = p.CAE;
    const Eigen::RowVector3d CAAE = CAE * setup_.system.A_e;  // = C A^2 E: E commutes with A
    const Eigen::Vector3d& e0 = p.e0;
    const double b = p.bound;
    const auto& d = p.d;
    const auto& kappa = p.kappa;
    if (!(b > 0.0)) return false;
    const double o = CE.dot(e0);
    std::array<double, kKappaDims> o1{}, b1{};
    std::array<std::array<double, kKappaDims>, kKappaDims> o2{};
    o1[0] = CAE.dot(e0) * setup_.t_max;
    o2[0][0] = CAAE.dot(e0) * setup_.t_max * setup_.t_max;
    for (size_t j = 0; j < 3; ++j) {
      const double scale = sign_[j] * setup_.max_abs[j];
      o1[j + 1] = CE.dot(*d[j]) * scale;
      o2[j + 1][0] = o2[0][j + 1] = CAE.dot(*d[j]) * scale * setup_.t_max;
      b1[j + 1] = kappa[j] * setup_.max_abs[j];
    }
    size_t e = 0;
    for (size_t r = 0; r < kKappaDims; ++r) {
      for (size_t c = 0; c <= r; ++c) {
        const double r_xy = o2[r][c] / b - (o1[r] * b1[c] + o1[c] * b1[r]) / (b * b) +
                            2.0 * o * b1[r] * b1[c] / (b * b * b);
        values[e++] = -r_xy;
      }
    }
    return true;
  }
  double best_violation() const { return best_violation_; }
  double best_relative() const { return best_relative_; }
  const std::vector<double>& best_z() const { return best_z_; }
  double best_output() const { return best_output_; }
  double best_bound() const { return best_bound_; }
  const std::array<double, 3>& sign() const { return sign_; }

 private:
  // What the objective, gradient and Hessian share at z: the output map C E(t), its time
  // derivative C A E(t), the initial error e0 and the claimed bound sum_j kappa_j m_j z_j.
  struct Point {
    Eigen::RowVector3d CE, CAE;
    Eigen::Vector3d e0 = Eigen::Vector3d::Zero();
    double bound = 0.0;  // [N]
    std::array<const Eigen::Vector3d*, 3> d{};
    std::array<double, 3> kappa{};
  };
  Point At(const double* z) const {
    const PositionErrorSystem& sys = setup_.system;
    Point p;
    const Eigen::Matrix3d E = (sys.A_e * (setup_.t_max * z[0])).exp();
    p.CE = sys.C * E;
    p.CAE = sys.C * sys.A_e * E;
    p.d = {&sys.d_y, &sys.d_v, &sys.d_F};
    p.kappa = {setup_.kappa.kappa_y, setup_.kappa.kappa_v, setup_.kappa.kappa_F};
    for (size_t j = 0; j < 3; ++j) {
      const double mag = setup_.max_abs[j] * z[j + 1];
      p.e0 += *p.d[j] * (sign_[j] * mag);
      p.bound += p.kappa[j] * mag;
    }
    return p;
  }

  const KappaSetup& setup_;
  std::array<double, 3> sign_{};
  double best_violation_ = -kInf;
  double best_relative_ = -kInf;
  double best_output_ = 0.0, best_bound_ = 0.0;
  std::vector<double> best_z_;
};

// C e(t) by classical RK4 on de/dt = A_e e from e(0) = e0, fine steps (the re-simulation).
double ResimulatedOutput(const PositionErrorSystem& sys, const Eigen::Vector3d& e0, double t) {
  constexpr double kStepsPerFastTimeConstant = 200.0;
  const double fastest = (-sys.A_e.diagonal()).maxCoeff();
  const int n = std::max(1, static_cast<int>(std::ceil(t * fastest * kStepsPerFastTimeConstant)));
  const double h = t / n;
  Eigen::Vector3d e = e0;
  for (int i = 0; i < n; ++i) {
    const Eigen::Vector3d k1 = sys.A_e * e;
    const Eigen::Vector3d k2 = sys.A_e * (e + 0.5 * h * k1);
    const Eigen::Vector3d k3 = sys.A_e * (e + 0.5 * h * k2);
    const Eigen::Vector3d k4 = sys.A_e * (e + h * k3);
    e += h / 6.0 * (k1 + 2.0 * k2 + 2.0 * k3 + k4);
  }
  return sys.C.dot(e);
}

}  // namespace

// ---------------------------------------------------------------------------------------------
// kappa.

PeakGainVerification VerifyPeakGains(const PeakGainBox& box, const PeakGainBound& bound,
                                     const VerifierOptions& options) {
  Validate(box);
  Validate(options);
  if (!bound) throw std::invalid_argument("bound: must be callable (got an empty function)");
  constexpr double kTimeConstants = 40.0;  // as PeakGain: the modes have died out

  PeakGainVerification out;
  out.options = options;
  out.starts_total = options.starts;
  std::mt19937_64 rng(options.seed);
  std::uniform_real_distribution<double> unit(0.0, 1.0);
  const detail::IpoptSettings settings = SettingsOf(options);
  const auto max_abs = [](const Range& r) { return std::max(std::abs(r.lo), std::abs(r.hi)); };
  bool have_worst = false, falsified = false, unconfirmed = false;
  double worst_relative = -kInf;

  for (int start = 0; start < options.starts; ++start) {
    KappaSetup setup;
    PlantParams plant = box.plant;
    plant.k = box.k.lo == box.k.hi ? box.k.lo : box.k.lo + (box.k.hi - box.k.lo) * unit(rng);
    setup.system = BuildPositionErrorSystem(plant, box.gains);
    setup.kappa = bound(plant, box.gains);
    setup.max_abs = {max_abs(box.y), max_abs(box.v), max_abs(box.e_F)};
    setup.t_max = kTimeConstants / std::min({box.gains.c1, box.gains.c2, box.gains.c3});
    setup.scale = setup.kappa.kappa_y * setup.max_abs[0] + setup.kappa.kappa_v * setup.max_abs[1] +
                  setup.kappa.kappa_F * setup.max_abs[2];
    if (!(setup.scale > 0.0) || !std::isfinite(setup.scale)) setup.scale = 1.0;
    // t from the first 4 slowest time constants (where the transients peak; the search may
    // still go to t_max), magnitudes away from the origin.
    constexpr double kStartTimeFraction = 4.0 / kTimeConstants;
    std::vector<double> z(kKappaDims);
    z[0] = kStartTimeFraction * unit(rng);
    for (size_t j = 1; j < z.size(); ++j) z[j] = 0.1 + 0.9 * unit(rng);
    bool start_converged = true;
    for (int orthant = 0; orthant < 8; ++orthant) {
      // An orthant with a sign on an identically zero coordinate repeats another one.
      bool redundant = false;
      for (size_t j = 0; j < 3; ++j) {
        redundant = redundant || (((orthant >> j) & 1) != 0 && !(setup.max_abs[j] > 0.0));
      }
      if (redundant) continue;
      KappaProblem problem(setup, orthant);
      const detail::IpoptSolveResult solve = detail::SolveWithIpopt(problem, z, settings);
      SubProblemReport r = ReportOf(start, orthant, solve, problem.best_violation());
      if (!IsConverged(r.status)) {
        start_converged = false;
        if (out.status == SolveStatus::kConverged) {
          out.status = r.status;
          out.status_message = "start " + std::to_string(start) + ", orthant " +
                               std::to_string(orthant) + ": " + solve.message;
        }
      }
      out.sub_problems.push_back(r);
      if (problem.best_z().empty()) continue;
      const std::vector<double>& bz = problem.best_z();
      PeakGainPoint pt;
      pt.k = plant.k;
      pt.t = setup.t_max * bz[0];
      pt.y = problem.sign()[0] * setup.max_abs[0] * bz[1];
      pt.v = problem.sign()[1] * setup.max_abs[1] * bz[2];
      pt.e_F = problem.sign()[2] * setup.max_abs[2] * bz[3];
      pt.kappa = setup.kappa;
      pt.output = problem.best_output();
      pt.bound = problem.best_bound();
      const Eigen::Vector3d e0 =
          setup.system.d_y * pt.y + setup.system.d_v * pt.v + setup.system.d_F * pt.e_F;
      const double margin = pt.bound - pt.output;
      const double resimulated = pt.bound - std::abs(ResimulatedOutput(setup.system, e0, pt.t));
      const double tol = detail::kConfirmRelative * std::max(pt.bound, 1e-300);
      if (margin < -tol && resimulated < -tol) {
        falsified = true;
      } else if (margin < -tol || resimulated < -tol) {
        unconfirmed = true;
      }
      const double relative = problem.best_relative();
      if (!have_worst || relative > worst_relative) {
        have_worst = true;
        worst_relative = relative;
        out.worst = pt;
        out.margin = margin;
        out.resimulated_margin = resimulated;
        out.relative_margin = pt.bound > 0.0 ? resimulated / pt.bound : 0.0;
      }
    }
    if (start_converged) ++out.starts_converged;
  }
  if (out.status_message.empty()) out.status_message = "every sub-problem converged";
  std::ostringstream msg;
  const std::string counts = StartCounts(out.starts_converged, out.starts_total);
  if (falsified) {
    out.verdict = Verdict::kFalsified;
    msg << "falsified: at t = " << Format(out.worst.t) << " s, k = " << Format(out.worst.k)
        << " N/m the switch-back transient exceeds the kappa bound by "
        << Format(-out.resimulated_margin) << " N (re-simulated; " << counts << ")";
  } else if (out.starts_converged == out.starts_total && !unconfirmed && have_worst) {
    out.verdict = Verdict::kHolds;
    msg << "holds: min relative margin " << Format(out.relative_margin) << " ("
        << Format(out.resimulated_margin) << " N at the worst point); " << counts;
  } else {
    out.verdict = Verdict::kInconclusive;
    msg << "inconclusive: " << counts << "; "
        << (unconfirmed ? "a violation that Ipopt and the re-simulation disagree on"
                        : out.status_message);
  }
  out.message = msg.str();
  return out;
}

}  // namespace bumpless::optim
