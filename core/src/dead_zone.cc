#include "bumpless/core/dead_zone.h"

#include <algorithm>
#include <cmath>
#include <limits>
#include <sstream>

#include <Eigen/Eigenvalues>

#include "bumpless/core/sampled_model.h"

namespace bumpless {

AnalyticDeadZoneModel PrepareAnalyticDeadZone(const PlantParams& model,
                                              const ControllerOptions& controller,
                                              const SwitchingOptions& switching, double y_sp,
                                              const PeakGains& kappa) {
  AnalyticDeadZoneModel m;
  m.kind = switching.residual_model;
  m.y_sp = y_sp;
  m.F0 = LoadForce(model, y_sp, 0.0);
  m.kappa = kappa;
  m.tolerances = TolerancesFromPeak(kappa, switching.F_tol, switching.eps_F);
  m.slow_projection.leftCols<2>().setIdentity();
  if (m.kind == ResidualModelKind::kPaper) {
    m.load = PaperResidualLoad(model);
    return m;
  }
  const SampledResidualModel sampled = AnalyseSampledForceLoop(model, model, controller, y_sp);
  m.load = sampled.load;
  // Slow-subspace projection of (y, v, e_F), see the header.
  const Eigen::EigenSolver<Eigen::Matrix3d> eig(sampled.Phi_r);
  const Eigen::Vector3cd z = eig.eigenvalues();
  int fast = 0;
  for (int i = 1; i < 3; ++i) {
    if (std::abs(std::log(z[i])) > std::abs(std::log(z[fast]))) fast = i;
  }
  const Eigen::Matrix3cd V = eig.eigenvectors();
  const Eigen::Matrix3cd W = V.inverse();
  Eigen::Matrix3cd slow = Eigen::Matrix3cd::Zero();
  for (int i = 0; i < 3; ++i) {
    if (i != fast) slow += V.col(i) * W.row(i);
  }
  m.slow_projection = slow.topRows<2>().real();
  return m;
}

AnalyticDeadZoneModel PrepareAnalyticDeadZone(const PlantParams& model,
                                              const ControllerOptions& controller,
                                              const SwitchingOptions& switching, double y_sp) {
  return PrepareAnalyticDeadZone(model, controller, switching, y_sp,
                                 ComputePeakGains(model, controller.position));
}

AnalyticDeadZone ComputeAnalyticDeadZone(const AnalyticDeadZoneModel& m, double y0, double v0,
                                         double e_F0) {
  AnalyticDeadZone out;
  const Eigen::Vector2d x = m.slow_projection * Eigen::Vector3d(y0, v0, e_F0);
  out.x_eff = {x[0], x[1]};
  out.convergence = ClosedFormConvergenceTime(m.load, m.tolerances, out.x_eff);
  out.feasible = out.convergence.ok();
  out.width = out.feasible ? out.convergence.T : std::numeric_limits<double>::infinity();
  return out;
}

std::string Describe(const AnalyticDeadZoneModel& m) {
  std::ostringstream s;
  s.precision(4);
  s << "analytic (" << ToString(m.kind) << ": M = " << m.load.M << " kg, b = " << m.load.b
    << " N s/m, k = " << m.load.k << " N/m; eps_y = " << m.tolerances.eps_y
    << " m, eps_v = " << m.tolerances.eps_v << " m/s, eps_F = " << m.tolerances.eps_F << " N)";
  return s.str();
}

}  // namespace bumpless
