#include "bumpless/core/dead_zone.h"

#include <algorithm>
#include <cmath>
#include <limits>
#include <sstream>

#include "bumpless/core/sampled_model.h"

namespace bumpless {
namespace {

// Floor of the fast poles' share of the budget when eps_F = 0 [N] (1e-3 of the default F_tol).
constexpr double kFastShareFloor = 1e-3;
// eps_y of the rest dead zone: any position [m] (larger than any stroke).
constexpr double kUnboundedPosition = 1e3;

}  // namespace

AnalyticDeadZoneModel PrepareAnalyticDeadZone(const PlantParams& model,
                                              const ControllerOptions& controller,
                                              const SwitchingOptions& switching, double y_sp,
                                              const PeakGains& kappa) {
  AnalyticDeadZoneModel m;
  m.friction_band = model.k > 0.0 ? model.F_S / model.k : 0.0;
  PlantParams linear = model;  // the friction is not linearised (see the header)
  linear.F_C = 0.0;
  linear.F_S = 0.0;
  m.kind = switching.residual_model;
  m.y_sp = y_sp;
  m.F0 = LoadForce(model, y_sp, 0.0);  // h(0) = 0: the same with or without friction
  m.kappa = kappa;
  m.Ts = controller.Ts;
  m.slow_projection.leftCols<2>().setIdentity();
  if (m.kind == ResidualModelKind::kPaper) {
    m.load = PaperResidualLoad(linear);
    m.tolerances = SwitchBackBudget(kappa, switching.F_tol, switching.eps_F, m.force_gain);
    return m;
  }
  const SampledResidualModel sampled = AnalyseSampledForceLoop(linear, linear, controller, y_sp);
  m.load = sampled.load;
  m.slow_projection = sampled.slow_projection;  // see the header and sampled_model.h
  m.force_gain = sampled.force_gain;
  m.fast = sampled.fast;
  m.tolerances = SwitchBackBudget(kappa, switching.F_tol, switching.eps_F, m.force_gain);
  if (!sampled.stable || !sampled.mechanical_pair || !(sampled.load.M > 0.0) ||
      !(sampled.load.b > 0.0)) {
    std::ostringstream why;
    why.precision(4);
    if (!sampled.stable) {
      why << "the sampled force loop is unstable at y_sp = " << y_sp << " m (spectral radius "
          << sampled.spectral_radius << ", pole s = " << sampled.poles_s[sampled.poles_s.size() - 1]
          << " 1/s)";
    } else if (!sampled.mechanical_pair) {
      why << "the sampled force loop has no mechanical pole pair at y_sp = " << y_sp << " m";
    } else {
      why << "the sampled force loop leaves no positive effective load (M_eff = " << m.load.M
          << " kg, b_eff = " << m.load.b << " N s/m)";
    }
    m.unusable = why.str();
  }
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
  if (!m.unusable.empty()) {
    out.convergence.status = ConvergenceStatus::kInfeasible;
    out.convergence.message = m.unusable;
    out.feasible = false;
    out.width = std::numeric_limits<double>::infinity();
    return out;
  }
  const Eigen::Vector3d x0(y0, v0, e_F0);
  const Eigen::Vector2d x = m.slow_projection * x0;
  out.x_eff = {x[0], x[1]};
  ResidualTolerances tol = m.tolerances;  // the band takes its share of eps_y (see the header)
  tol.eps_y = std::max(0.0, tol.eps_y - m.friction_band);
  out.convergence = ClosedFormConvergenceTime(m.load, tol, out.x_eff);
  if (m.friction_band > 0.0 && m.friction_band >= m.tolerances.eps_y) {
    std::ostringstream msg;
    msg << "the friction band X_b = F_S / k = " << m.friction_band
        << " m (where the load comes to rest) does not fit eps_y = " << m.tolerances.eps_y
        << " m: no dead zone alone keeps the switch back within F_tol (use the re-initialised "
           "switch-back)";
    out.convergence.status = ConvergenceStatus::kInfeasible;
    out.convergence.message = msg.str();
  }
  out.feasible = out.convergence.ok();
  // The other poles' part must have decayed to kappa_F eps_F (see the header).
  const double phi_f = m.fast.Transient(m.kappa, x0);
  const double level = std::max(m.kappa.kappa_F * m.tolerances.eps_F, kFastShareFloor);
  const double rate = m.fast.SlowestRate();
  if (rate > 0.0 && rate < 1.0 && phi_f > level) {
    out.fast_time = m.Ts * std::ceil(std::log(phi_f / level) / std::log(1.0 / rate));
  }
  out.width = out.feasible ? std::max(out.convergence.T, out.fast_time)
                           : std::numeric_limits<double>::infinity();
  return out;
}

AnalyticDeadZone ComputeRestDeadZone(const AnalyticDeadZoneModel& m, double y0, double v0,
                                     double e_F0, double rest_velocity) {
  AnalyticDeadZoneModel rest = m;
  // Only the velocity matters: eps_y as wide as the stroke allows; the band needs no share.
  rest.tolerances.eps_y = kUnboundedPosition;
  // The path absorbs the position, not the velocity: the budget's velocity share still holds.
  rest.tolerances.eps_v = std::min(rest_velocity, m.tolerances.eps_v);
  rest.friction_band = 0.0;
  return ComputeAnalyticDeadZone(rest, y0, v0, e_F0);
}

std::string Describe(const AnalyticDeadZoneModel& m) {
  std::ostringstream s;
  s.precision(4);
  s << "analytic (" << ToString(m.kind) << ": M = " << m.load.M << " kg, b = " << m.load.b
    << " N s/m, k = " << m.load.k << " N/m; eps_y = " << m.tolerances.eps_y
    << " m, eps_v = " << m.tolerances.eps_v << " m/s, eps_F = " << m.tolerances.eps_F << " N";
  if (m.friction_band > 0.0) s << ", friction band X_b = " << m.friction_band << " m";
  if (m.kind == ResidualModelKind::kSampled) {
    s << "; e_F = " << m.force_gain.g_y << " N/m y + " << m.force_gain.g_v << " N s/m v";
  }
  s << ")";
  return s.str();
}

}  // namespace bumpless
