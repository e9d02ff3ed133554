#include "sampled_force.h"

#include <cmath>
#include <numbers>

#include <Eigen/Dense>

#include "bumpless/core/plant.h"

namespace bumpless::identification::internal {

std::array<double, 4> HatWeights(double x) {
  if (x < 0.05) return {7.0 / 20.0, 3.0 / 20.0, 1.0 / 20.0, -1.0 / 30.0};
  Eigen::Matrix4d A;
  A << 1.0, 1.0, 0.0, 0.0,                      //
      0.0, 1.0, 1.0, 1.0,                       //
      1.0, std::cos(x), 0.0, -x * std::sin(x),  //
      0.0, std::sin(x), x, x * std::cos(x);
  const Eigen::Vector4d b(0.5, 1.0 / 6.0, (1.0 - std::cos(x)) / (x * x),
                          1.0 / x - std::sin(x) / (x * x));
  const Eigen::Vector4d w = A.partialPivLu().solve(b);
  return {w[0], w[1], w[2], w[3]};
}

bool CanAverageForce(const Log& log, const PlantParams& bench) {
  return log.has_u() && log.has_pressures() && bench.valve == ValveModel::kStatic &&
         bench.beta > 0.0 && bench.V0 > 0.0 && bench.S > 0.0;
}

std::vector<double> ZohForceAverage(const PlantParams& bench, const Log& log,
                                    const std::vector<double>& F, const std::vector<double>& v,
                                    std::size_t first, std::size_t last) {
  const std::size_t n = log.size();
  std::vector<double> out(n, 0.0);
  if (last < first + 3) return out;
  const double h = log.dt;
  // dF/dt at sample j under command u [N/s] (pressure rates only: M does not enter).
  auto rate = [&](std::size_t j, double u) {
    State x;
    x << log.y[j], v[j], log.p1[j], log.p2[j];
    const State dx = PlantDerivative(bench, x, u);
    return bench.S * (dx[kP1] - dx[kP2]);
  };
  for (std::size_t i = first + 1; i + 1 < last; ++i) {
    const double x = bench.M > 0.0
                         ? 2.0 * std::numbers::pi * HydraulicNaturalFrequency(bench, log.y[i]) * h
                         : 0.0;
    const std::array<double, 4> w = HatWeights(x);
    const double jump = rate(i, log.u[i]) - rate(i, log.u[i - 1]);
    const double ends = rate(i + 1, log.u[i]) - rate(i - 1, log.u[i - 1]);
    out[i] = w[0] * 2.0 * F[i] + w[1] * (F[i - 1] + F[i + 1]) + h * (w[2] * jump + w[3] * ends);
  }
  return out;
}

}  // namespace bumpless::identification::internal
