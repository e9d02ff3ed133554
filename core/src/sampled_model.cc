#include "bumpless/core/sampled_model.h"

#include <algorithm>
#include <array>
#include <cmath>
#include <limits>
#include <sstream>
#include <stdexcept>

#include <Eigen/Eigenvalues>
#include <unsupported/Eigen/AutoDiff>
#include <unsupported/Eigen/MatrixFunctions>

#include "bumpless/core/validation.h"

namespace bumpless {
namespace {

// Diagonal similarity D^-1 A D with comparable row and column norms (Osborne's iteration, as
// LAPACK's dgebal, with powers of 2 so the scaling itself is exact). Returns diag(D).
template <int N>
Eigen::Matrix<double, N, 1> BalancingScale(Eigen::Matrix<double, N, N> A) {
  constexpr double kRadix = 2.0;
  constexpr double kConvergence = 0.95;  // stop when a sweep improves no row by 5 %
  Eigen::Matrix<double, N, 1> d = Eigen::Matrix<double, N, 1>::Ones();
  bool converged = false;
  for (int sweep = 0; sweep < 200 && !converged; ++sweep) {
    converged = true;
    for (int i = 0; i < N; ++i) {
      double c = 0.0, r = 0.0;
      for (int j = 0; j < N; ++j) {
        if (j == i) continue;
        c += std::abs(A(j, i));
        r += std::abs(A(i, j));
      }
      if (c == 0.0 || r == 0.0) continue;
      const double s = c + r;
      double f = 1.0;
      while (c < r / kRadix) {
        f *= kRadix;
        c *= kRadix * kRadix;
      }
      while (c > r * kRadix) {
        f /= kRadix;
        c /= kRadix * kRadix;
      }
      if ((c + r) / f < kConvergence * s) {
        converged = false;
        d[i] *= f;
        A.row(i) /= f;
        A.col(i) *= f;
      }
    }
  }
  return d;
}

template <int N>
Eigen::Matrix<std::complex<double>, N, 1> Eigenvalues(const Eigen::Matrix<double, N, N>& A) {
  const Eigen::Matrix<double, N, 1> d = BalancingScale<N>(A);
  const Eigen::Matrix<double, N, N> B = d.cwiseInverse().asDiagonal() * A * d.asDiagonal();
  return Eigen::EigenSolver<Eigen::Matrix<double, N, N>>(B, false).eigenvalues();
}

}  // namespace

PlantLinearisation LinearisePlant(const PlantParams& plant, const State& x, double u) {
  using Ad = Eigen::AutoDiffScalar<Eigen::Matrix<double, 5, 1>>;
  const PlantParamsT<Ad> p = CastParams<Ad>(plant);
  StateT<Ad> xa;
  for (int i = 0; i < 4; ++i) xa[i] = Ad(x[i], 5, i);
  const Ad ua(u, 5, 4);
  const StateT<Ad> f = PlantDerivative(p, xa, ua);
  PlantLinearisation lin;
  for (int i = 0; i < 4; ++i) {
    lin.J.row(i) = f[i].derivatives().head<4>().transpose();
    lin.Bu[i] = f[i].derivatives()[4];
  }
  return lin;
}

Eigen::RowVector4d LineariseForceLaw(const PlantParams& model, const ControllerOptions& options,
                                     const State& x, const ForceReference& r, double* u) {
  // |num_F| below this many rounding units of its largest term counts as num_F = 0.
  constexpr double kRoundingUnits = 64.0;
  using Ad = Eigen::AutoDiffScalar<Eigen::Vector4d>;
  const PlantParamsT<Ad> m = CastParams<Ad>(model);
  StateT<Ad> xa;
  for (int i = 0; i < 4; ++i) xa[i] = Ad(x[i], 4, i);
  Ad num = ForceLawNumerator(m, options, xa, r);
  const double F = HydraulicForce(model, x);
  const double L = LoadForce(model, x[kY], x[kV]);
  const double Kh_over_S = VelocityPressureGain(model, x[kY]);  // beta S (1/V1 + 1/V2) [Pa/m]
  const double largest_term =
      std::max({options.force.K_f * (std::abs(F) + std::abs(r.F)) / model.S,
                std::abs(r.dF) / model.S,
                Kh_over_S * (std::abs(x[kV]) + 0.5 * options.Ts * (std::abs(F) + std::abs(L)) /
                                                   model.M)});
  if (std::abs(num.value()) <=
      kRoundingUnits * std::numeric_limits<double>::epsilon() * largest_term) {
    num.value() = 0.0;  // the rest point: take the num >= 0 branch, as the brief of the law
  }
  const Ad ua = InvertValve(m, xa, num);
  if (u != nullptr) *u = InvertValve(model, x, ForceLawNumerator(model, options, x, r));
  return ua.derivatives().transpose();
}

SampledResidualModel AnalyseSampledForceLoop(const PlantParams& plant, const PlantParams& model,
                                             const ControllerOptions& controller, double y_sp) {
  Validate(plant, "plant");
  Validate(model, "model");
  Validate(controller, "controller");
  if (!(plant.k > 0.0)) {
    FailField("plant", "k", "must be > 0 N/m for a residual model (no spring, no rest point)",
         plant.k);
  }
  if (!std::isfinite(y_sp) || !(std::abs(y_sp) < 0.5 * plant.stroke)) {
    FailField("AnalyseSampledForceLoop", "y_sp", "must be inside the stroke, |y_sp| < stroke / 2 m",
         y_sp);
  }
  SampledResidualModel out;
  out.Ts = controller.Ts;
  out.x_op = EquilibriumState(plant, y_sp);
  out.F0 = LoadForce(plant, y_sp, 0.0);
  const ForceReference reference{out.F0, 0.0};
  out.plant_jacobian = LinearisePlant(plant, out.x_op, 0.0);
  out.K = LineariseForceLaw(model, controller, out.x_op, reference, &out.u_op);

  // Exact ZOH: exp([[J, Bu], [0, 0]] Ts) = [[Ad, Bd], [0, 1]], computed balanced.
  using Matrix5d = Eigen::Matrix<double, 5, 5>;
  Matrix5d aug = Matrix5d::Zero();
  aug.topLeftCorner<4, 4>() = out.plant_jacobian.J * controller.Ts;
  aug.topRightCorner<4, 1>() = out.plant_jacobian.Bu * controller.Ts;
  const Eigen::Matrix<double, 5, 1> d = BalancingScale<5>(aug);
  const Matrix5d balanced = d.cwiseInverse().asDiagonal() * aug * d.asDiagonal();
  const Matrix5d exp_aug = d.asDiagonal() * Matrix5d(balanced.exp()) * d.cwiseInverse().asDiagonal();
  const Eigen::Matrix4d Ad = exp_aug.topLeftCorner<4, 4>();
  const Eigen::Vector4d Bd = exp_aug.topRightCorner<4, 1>();
  out.Phi = Ad + Bd * out.K;

  // z = P x = (y, v, F, Sigma).
  const double S = plant.S;
  Eigen::Matrix4d P, P_inv;
  P << 1, 0, 0, 0,  //
      0, 1, 0, 0,   //
      0, 0, S, -S,  //
      0, 0, 1, 1;
  P_inv << 1, 0, 0, 0,            //
      0, 1, 0, 0,                 //
      0, 0, 0.5 / S, 0.5,         //
      0, 0, -0.5 / S, 0.5;
  const Eigen::Matrix4d Phi_z = P * out.Phi * P_inv;
  out.Phi_r = Phi_z.topLeftCorner<3, 3>();
  out.sum_mode_z = Phi_z(3, 3);

  const Eigen::Vector3cd z = Eigenvalues<3>(out.Phi_r);
  std::array<int, 3> order{0, 1, 2};
  Eigen::Vector3cd s;
  for (int i = 0; i < 3; ++i) s[i] = std::log(z[i]) / controller.Ts;
  std::sort(order.begin(), order.end(),
            [&](int a, int b) { return std::abs(s[a]) < std::abs(s[b]); });
  out.stable = true;
  for (int i = 0; i < 3; ++i) {
    out.poles_z[i] = z[order[static_cast<size_t>(i)]];
    out.poles_s[i] = s[order[static_cast<size_t>(i)]];
    out.stable = out.stable && std::abs(out.poles_z[i]) < 1.0;
  }

  // The reduction is exact if the 3x3 block keeps three of the four eigenvalues of Phi.
  const Eigen::Vector4cd z_full = Eigenvalues<4>(out.Phi);
  out.reduction_error = 0.0;
  for (int i = 0; i < 3; ++i) {
    out.reduction_error =
        std::max(out.reduction_error, (z_full.array() - out.poles_z[i]).abs().minCoeff());
  }

  const std::complex<double> s1 = out.poles_s[0], s2 = out.poles_s[1];
  const double M_eff = plant.k / (s1 * s2).real();
  out.load = {M_eff, -(s1 + s2).real() * M_eff, plant.k};
  out.added_mass = M_eff - plant.M;
  return out;
}

ResidualLoad PaperResidualLoad(const PlantParams& plant) {
  Validate(plant, "plant");
  return {plant.M, plant.b, plant.k};
}

}  // namespace bumpless
