#include "sampled_stability.h"

#include <cmath>
#include <variant>

#include <Eigen/Eigenvalues>

#include "bumpless/core/integrator.h"

namespace bumpless::optim {
namespace {

// Central-difference steps in (y, v, dP, Sigma): small against the operating point and the
// loop's scales (1 um, 10 um/s, 100 Pa on ~1e7 Pa), large against rounding (relative error of
// the Jacobian ~ 1e-16 * |x| / step < 1e-10).
constexpr std::array<double, 4> kSteps = {1e-6, 1e-5, 1e2, 1e2};

State FromReduced(const Eigen::Vector4d& z) {
  State x;
  x << z[0], z[1], 0.5 * (z[3] + z[2]), 0.5 * (z[3] - z[2]);
  return x;
}

Eigen::Vector4d ToReduced(const State& x) {
  return {x[kY], x[kV], x[kP1] - x[kP2], x[kP1] + x[kP2]};
}

template <typename Law>
SampledLoopPoles Linearise(const Scenario& s, double y_sp, const Law& law) {
  const PlantParams& plant = s.plant;
  const double Ts = s.controller.Ts;
  const int substeps = static_cast<int>(std::lround(Ts / s.simulation.plant_step));
  const double h = Ts / substeps;
  const auto step = [&](const Eigen::Vector4d& z) {
    State x = FromReduced(z);
    const double u = law(x);
    const auto rhs = [&plant, u](const State& q) { return PlantDerivative(plant, q, u); };
    for (int i = 0; i < substeps; ++i) x = Rk4Step(rhs, x, h);
    return ToReduced(x);
  };
  const Eigen::Vector4d z0 = ToReduced(EquilibriumState(plant, y_sp));
  Eigen::Matrix3d J;
  for (int j = 0; j < 3; ++j) {
    Eigen::Vector4d zp = z0, zm = z0;
    zp[j] += kSteps[static_cast<std::size_t>(j)];
    zm[j] -= kSteps[static_cast<std::size_t>(j)];
    const Eigen::Vector4d d = (step(zp) - step(zm)) / (2.0 * kSteps[static_cast<std::size_t>(j)]);
    J.col(j) = d.head<3>();
  }
  SampledLoopPoles out;
  const Eigen::EigenSolver<Eigen::Matrix3d> eig(J, false);
  for (int i = 0; i < 3; ++i) {
    out.poles[static_cast<std::size_t>(i)] = eig.eigenvalues()[i];
    out.spectral_radius = std::max(out.spectral_radius, std::abs(eig.eigenvalues()[i]));
  }
  if (eig.info() != Eigen::Success) out.spectral_radius = INFINITY;
  return out;
}

}  // namespace

SampledLoopPoles ForceLoopPoles(const Scenario& s, double y_sp) {
  const PlantParams model = s.model.value_or(s.plant);
  const ForceController law(model, s.controller);
  const ForceReference r{HydraulicForce(s.plant, EquilibriumState(s.plant, y_sp)), 0.0};
  return Linearise(s, y_sp, [&](const State& x) { return law.Compute(x, r).u; });
}

SampledLoopPoles PositionLoopPoles(const Scenario& s, double y_sp) {
  const PlantParams model = s.model.value_or(s.plant);
  const PositionController law(model, s.controller);
  const PositionReference r{y_sp, 0.0, 0.0, 0.0};
  return Linearise(s, y_sp, [&](const State& x) { return law.Compute(x, r).u; });
}

std::vector<double> ForcePhasePositions(const Program& program) {
  std::vector<double> out;
  double y = program.y_start;
  for (const Segment& seg : program.segments) {
    if (const auto* m = std::get_if<MoveSegment>(&seg)) y = m->target;
    if (std::holds_alternative<ForceSineSegment>(seg)) out.push_back(y);
  }
  return out;
}

}  // namespace bumpless::optim
