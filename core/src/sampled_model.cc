#include "bumpless/core/sampled_model.h"

#include <algorithm>
#include <array>
#include <cmath>
#include <limits>
#include <sstream>
#include <stdexcept>
#include <string>
#include <string_view>

#include <Eigen/Eigenvalues>
#include <unsupported/Eigen/AutoDiff>
#include <unsupported/Eigen/MatrixFunctions>

#include "bumpless/core/integrator.h"
#include "bumpless/core/validation.h"

namespace bumpless {
namespace {

// Diagonal similarity D^-1 A D with comparable row and column norms (Osborne's iteration, as
// LAPACK's dgebal, with powers of 2 so the scaling itself is exact). Returns diag(D). A row or
// column with a non-finite norm is left unscaled (the callers refuse such a matrix; on an
// infinite column norm the iteration below would never end).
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
      if (c == 0.0 || r == 0.0 || !std::isfinite(c + r)) continue;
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

// @throws FieldError "plant: must give a sampled loop whose <matrix> ... (<why>)": the plant's
// loop at these settings cannot be decomposed (every field valid on its own, yet J Ts so large
// that exp(J Ts) overflows).
[[noreturn]] void FailDecomposition(std::string_view matrix, std::string_view why) {
  throw FieldError("plant", "must give a sampled loop whose matrix " + std::string(matrix) +
                                " has an eigen-decomposition (" + std::string(why) + ")");
}

// The eigenvalues of A (balanced). @throws FieldError (FailDecomposition) naming `matrix` when A
// is not finite or Eigen's QR iteration does not converge on it.
template <int N>
Eigen::Matrix<std::complex<double>, N, 1> Eigenvalues(const Eigen::Matrix<double, N, N>& A,
                                                      std::string_view matrix) {
  if (!A.allFinite()) FailDecomposition(matrix, "it has an inf or NaN entry");
  const Eigen::Matrix<double, N, 1> d = BalancingScale<N>(A);
  const Eigen::Matrix<double, N, N> B = d.cwiseInverse().asDiagonal() * A * d.asDiagonal();
  const Eigen::EigenSolver<Eigen::Matrix<double, N, N>> eig(B, false);
  if (eig.info() != Eigen::Success) FailDecomposition(matrix, "Eigen's QR iteration failed");
  return eig.eigenvalues();
}

// exp(X) and exp(X) - I by scaling and squaring (X balanced): the Taylor series of exp(X0) - I
// on X0 = X / 2^q with |X0|_inf <= 1/2 (kExpTerms terms: 0.5^16 / 16! ~ 7e-19), then q
// doublings, exp(2t) = exp(t)^2 and E(2t) = E(t)^2 + 2 E(t) for E = exp - I (as the sampled
// law's SampledForceLawLinear, controllers.h). E keeps the digits of the entries that exp rounds
// against the identity (a pole z = 1 - 1e-20: b = 1e20 N s/m), exp the small entries that E
// rounds against -1 (a pole z ~ 1e-25). A non-finite X gives non-finite results (the callers
// refuse them).
constexpr int kExpTerms = 16;
template <int N>
void ExpAndExpm1(const Eigen::Matrix<double, N, N>& X, Eigen::Matrix<double, N, N>& F,
                 Eigen::Matrix<double, N, N>& E) {
  using Mat = Eigen::Matrix<double, N, N>;
  const double norm = X.cwiseAbs().rowwise().sum().maxCoeff();
  if (!std::isfinite(norm)) {
    F.setConstant(std::numeric_limits<double>::quiet_NaN());
    E = F;
    return;
  }
  const int q = norm > 0.5 ? static_cast<int>(std::ceil(std::log2(norm / 0.5))) : 0;
  const Mat X0 = X * std::ldexp(1.0, -q);
  Mat term = Mat::Identity();
  E.setZero();
  for (int n = 1; n <= kExpTerms; ++n) {
    term = (term * X0 / static_cast<double>(n)).eval();
    E += term;
  }
  F = E + Mat::Identity();
  for (int i = 0; i < q; ++i) {
    E = (E * E + 2.0 * E).eval();
    F = (F * F).eval();
  }
}

// Eigenvalues of A (balanced) with a first-order estimate of each one's error [units of A]:
// |dlambda_i| <= |y_i|^T dA |x_i| / |y_i^H x_i| for |dA| <= `entry_error` entrywise (x_i, y_i
// the right and left eigenvectors; the componentwise condition number, invariant under the
// balancing), plus the eigensolver's own backward error, N eps |A| entrywise. Infinite when the
// eigenvector matrix is singular (a defective eigenvalue). @throws FieldError
// (FailDecomposition) as Eigenvalues.
template <int N>
struct SpectrumN {
  Eigen::Matrix<std::complex<double>, N, 1> values;
  Eigen::Matrix<double, N, 1> error;
  Eigen::Matrix<std::complex<double>, N, N> vectors;  // right eigenvectors of A (columns)
  Eigen::Matrix<std::complex<double>, N, N> left;     // V^-1: its rows are the left ones
};

template <int N>
SpectrumN<N> EigenvaluesWithErrors(const Eigen::Matrix<double, N, N>& A,
                                   const Eigen::Matrix<double, N, N>& entry_error,
                                   std::string_view matrix) {
  using CMat = Eigen::Matrix<std::complex<double>, N, N>;
  if (!A.allFinite()) FailDecomposition(matrix, "it has an inf or NaN entry");
  const Eigen::Matrix<double, N, 1> d = BalancingScale<N>(A);
  const Eigen::Matrix<double, N, N> B = d.cwiseInverse().asDiagonal() * A * d.asDiagonal();
  const Eigen::EigenSolver<Eigen::Matrix<double, N, N>> eig(B, true);
  if (eig.info() != Eigen::Success) FailDecomposition(matrix, "Eigen's QR iteration failed");
  SpectrumN<N> out;
  out.values = eig.eigenvalues();
  const CMat V = eig.eigenvectors();
  const Eigen::PartialPivLU<CMat> lu(V);
  const CMat W = lu.inverse();
  const Eigen::Matrix<double, N, N> dB =
      d.cwiseInverse().asDiagonal() * entry_error * d.asDiagonal() +
      static_cast<double>(N) * std::numeric_limits<double>::epsilon() * B.cwiseAbs();
  const bool invertible = W.allFinite() && std::abs(lu.determinant()) > 0.0;
  for (int i = 0; i < N; ++i) {
    out.error[i] = invertible ? (W.row(i).cwiseAbs() * dB * V.col(i).cwiseAbs()).value()
                              : std::numeric_limits<double>::infinity();
  }
  out.vectors = d.template cast<std::complex<double>>().asDiagonal() * V;
  out.left = W * d.cwiseInverse().template cast<std::complex<double>>().asDiagonal();
  return out;
}

// log(1 + w) for complex w without cancellation near w = 0 (|1 + w| >= 1/2; the plain log
// further away, where 2 Re w + |w|^2 would round against -1) [1].
std::complex<double> Log1p(std::complex<double> w) {
  const std::complex<double> z = 1.0 + w;
  if (!(std::abs(z) >= 0.5)) return std::log(z);
  return {0.5 * std::log1p(2.0 * w.real() + std::norm(w)), std::atan2(w.imag(), z.real())};
}

// NaN (0 / 0, inf / inf of an unresolved pole) as +inf: an error estimate that says nothing.
double ErrorOrInfinity(double e) {
  return std::isnan(e) ? std::numeric_limits<double>::infinity() : e;
}

// Jacobians of the N-state plant at (x, u) by AutoDiff over the N states and u.
template <int N>
void LinearisePlantN(const PlantParams& plant, const PlantStateT<double, N>& x, double u,
                     Eigen::Matrix<double, N, N>& J, Eigen::Matrix<double, N, 1>& Bu) {
  using Ad = Eigen::AutoDiffScalar<Eigen::Matrix<double, N + 1, 1>>;
  const PlantParamsT<Ad> p = CastParams<Ad>(plant);
  PlantStateT<Ad, N> xa;
  for (int i = 0; i < N; ++i) xa[i] = Ad(x[i], N + 1, i);
  const Ad ua(u, N + 1, N);
  const PlantStateT<Ad, N> f = PlantDerivative(p, xa, ua);
  for (int i = 0; i < N; ++i) {
    J.row(i) = f[i].derivatives().template head<N>().transpose();
    Bu[i] = f[i].derivatives()[N];
  }
}

// Rounding units of a loop matrix's entries beyond those of forming it (the exponential's own,
// see the header, "Conditioning").
constexpr double kEntryErrorUnits = 8.0;

// |num| below this many rounding units of its largest term counts as num = 0 (the rest point:
// the num >= 0 branch of InvertValve is taken).
constexpr double kRoundingUnits = 64.0;

template <typename Numerator>
Eigen::RowVector4d LineariseLaw(const PlantParams& model, const State& x, double largest_term,
                                const Numerator& numerator, double* u) {
  using Ad = Eigen::AutoDiffScalar<Eigen::Vector4d>;
  const PlantParamsT<Ad> m = CastParams<Ad>(model);
  StateT<Ad> xa;
  for (int i = 0; i < 4; ++i) xa[i] = Ad(x[i], 4, i);
  Ad num = numerator(m, xa);
  if (std::abs(num.value()) <=
      kRoundingUnits * std::numeric_limits<double>::epsilon() * largest_term) {
    num.value() = 0.0;
  }
  const Ad ua = InvertValve(m, xa, num);
  if (u != nullptr) *u = InvertValve(model, x, numerator(model, x));
  return ua.derivatives().transpose();
}

// The loop at y_sp on the N-state plant (N = 4 + valve states), `K` the law's row in (y, v, p1,
// p2). Fills everything but loop, F0, u_op and K.
template <int N>
void AnalyseLoopN(const PlantParams& plant, double Ts, SampledLoopModel& out) {
  constexpr int R = N - 1;  // reduced: (y, v, F, valve states)
  Eigen::Matrix<double, N, N> J;
  Eigen::Matrix<double, N, 1> Bu;
  LinearisePlantN<N>(plant, JoinState<N>(out.x_op, ValveState::Zero()), 0.0, J, Bu);
  out.plant_jacobian.J = J;
  out.plant_jacobian.Bu = Bu;
  Eigen::Matrix<double, 1, N> K = Eigen::Matrix<double, 1, N>::Zero();
  K.template head<4>() = out.K;

  // Exact ZOH: exp([[J, Bu], [0, 0]] Ts) = [[Ad, Bd], [0, 1]], computed balanced, and its
  // exp - I, [[Ad - I, Bd], [0, 0]], without the cancellation against I (see the header,
  // "Conditioning").
  using Aug = Eigen::Matrix<double, N + 1, N + 1>;
  using Mat = Eigen::Matrix<double, N, N>;
  using RMat = Eigen::Matrix<double, R, R>;
  constexpr double kEps = std::numeric_limits<double>::epsilon();
  Aug aug = Aug::Zero();
  aug.template topLeftCorner<N, N>() = J * Ts;
  aug.template topRightCorner<N, 1>() = Bu * Ts;
  const Eigen::Matrix<double, N + 1, 1> d = BalancingScale<N + 1>(aug);
  const Aug balanced = d.cwiseInverse().asDiagonal() * aug * d.asDiagonal();
  Aug exp_b, expm1_b;
  ExpAndExpm1<N + 1>(balanced, exp_b, expm1_b);
  const Aug exp_aug = d.asDiagonal() * exp_b * d.cwiseInverse().asDiagonal();
  const Aug expm1_aug = d.asDiagonal() * expm1_b * d.cwiseInverse().asDiagonal();
  const Mat Ad = exp_aug.template topLeftCorner<N, N>();
  const Mat Em = expm1_aug.template topLeftCorner<N, N>();  // Ad - I
  const Eigen::Matrix<double, N, 1> Bd = expm1_aug.template topRightCorner<N, 1>();
  const Mat Phi = Ad + Bd * K;
  const Mat Phi_minus_I = Em + Bd * K;
  out.Phi = Phi;
  out.Bd = Bd;

  // z = P x = (y, v, F, valve states, Sigma).
  const double S = plant.S;
  Mat P = Mat::Zero();
  Mat P_inv = Mat::Zero();
  P(0, 0) = 1;
  P(1, 1) = 1;
  P(2, 2) = S;
  P(2, 3) = -S;
  P(N - 1, 2) = 1;
  P(N - 1, 3) = 1;
  P_inv(0, 0) = 1;
  P_inv(1, 1) = 1;
  P_inv(2, 2) = 0.5 / S;
  P_inv(2, N - 1) = 0.5;
  P_inv(3, 2) = -0.5 / S;
  P_inv(3, N - 1) = 0.5;
  for (int j = 0; j < N - 4; ++j) {
    P(3 + j, 4 + j) = 1;
    P_inv(4 + j, 3 + j) = 1;
  }
  const Mat Phi_z = P * Phi * P_inv;
  const RMat Phi_r = Phi_z.template topLeftCorner<R, R>();
  const RMat W_r = (P * Phi_minus_I * P_inv).template topLeftCorner<R, R>();
  out.Phi_r = Phi_r;
  out.Phi_r_minus_I = W_r;
  out.sum_mode_z = Phi_z(N - 1, N - 1);

  // Entry errors (see the header, "Conditioning"): the rounding of forming A + Bd K and of the
  // reduction, eps |P| (|A| + |Bd| |K|) |P^-1|, times kEntryErrorUnits for the exponential's own.
  const auto entry_error = [&](const Mat& A) -> RMat {
    const Mat formed = A.cwiseAbs() + Bd.cwiseAbs() * K.cwiseAbs();
    return kEntryErrorUnits * kEps *
           (P.cwiseAbs() * formed * P_inv.cwiseAbs()).template topLeftCorner<R, R>();
  };
  const SpectrumN<R> near_one = EigenvaluesWithErrors<R>(W_r, entry_error(Em), "Phi_r - I");
  const SpectrumN<R> near_zero = EigenvaluesWithErrors<R>(Phi_r, entry_error(Ad), "Phi_r");

  // Each pole from the matrix that keeps its digits: w = z - 1 from Phi_r - I (s = log1p(w) /
  // Ts) unless z from Phi_r (s = log(z) / Ts) has the smaller estimated error in s; the two
  // spectra matched by distance.
  std::array<bool, R> taken{};
  Eigen::Matrix<std::complex<double>, R, 1> z, w, s;
  Eigen::Matrix<double, R, 1> s_error;
  std::array<bool, R> from_phi{};
  for (int i = 0; i < R; ++i) {
    int best = -1;
    double best_distance = INFINITY;
    for (int j = 0; j < R; ++j) {
      const double distance = std::abs(near_zero.values[j] - (1.0 + near_one.values[i]));
      if (!taken[static_cast<std::size_t>(j)] && !(distance >= best_distance)) {
        best = j;
        best_distance = distance;
      }
    }
    taken[static_cast<std::size_t>(best)] = true;
    const std::complex<double> wi = near_one.values[i], zi = near_zero.values[best];
    // |ds| / |s| = |dz| / (|z| |ln z|), dz = dw.
    const double error_w =
        ErrorOrInfinity(near_one.error[i] / (std::abs(1.0 + wi) * std::abs(Log1p(wi))));
    const double error_z =
        ErrorOrInfinity(near_zero.error[best] / (std::abs(zi) * std::abs(std::log(zi))));
    if (error_w <= error_z) {
      w[i] = wi;
      z[i] = 1.0 + wi;
      s[i] = Log1p(wi) / Ts;
      s_error[i] = error_w;
    } else {
      z[i] = zi;
      w[i] = zi - 1.0;
      s[i] = std::log(zi) / Ts;
      s_error[i] = near_zero.error[best];  // |dz|, made relative to s below
      from_phi[static_cast<std::size_t>(i)] = true;
    }
    // z = 0: a mode that decays within one period below double precision (exp(s Ts) underflows,
    // e.g. b = 1e50 N s/m on 5.9 kg at 1 ms); its pole s = -inf makes every derived figure
    // (the residual load, T_res) inf or NaN.
    if (!std::isfinite(s[i].real()) || !std::isfinite(s[i].imag())) {
      std::ostringstream why;
      why << "must give a sampled loop whose poles are finite (Phi_r has an eigenvalue of "
          << "modulus " << std::abs(z[i]) << " at Ts = " << Ts
          << " s: a mode that decays within one period below double precision)";
      throw FieldError("plant", why.str());
    }
  }
  // The poles taken from Phi_r, checked against its determinant (see the header): their product
  // against det(Phi) / (z_sum prod of the others), det(Phi) = det(Ad) + K adj(Ad) Bd (rank one),
  // det(Ad) = exp(tr(J) Ts), adj(Ad) = exp(tr(J Ts) I - J Ts); the discrepancy and the dot
  // product's rounding are each pole's relative error.
  {
    std::complex<double> product_eig = 1.0, product_others = 1.0;
    bool any = false;
    for (int i = 0; i < R; ++i) {
      if (from_phi[static_cast<std::size_t>(i)]) {
        product_eig *= z[i];
        any = true;
      } else {
        product_others *= z[i];
      }
    }
    if (any) {
      const Mat X = J * Ts;
      const Eigen::Matrix<double, N, 1> dx = BalancingScale<N>(X);
      Mat Y = -(dx.cwiseInverse().asDiagonal() * X * dx.asDiagonal());
      for (int i = 0; i < N; ++i) {
        double others = 0.0;  // tr(X) - X_ii without the cancellation
        for (int j = 0; j < N; ++j) {
          if (j != i) others += X(j, j);
        }
        Y(i, i) = others;
      }
      Mat exp_Y, expm1_Y;
      ExpAndExpm1<N>(Y, exp_Y, expm1_Y);
      const Mat adj = dx.asDiagonal() * exp_Y * dx.cwiseInverse().asDiagonal();
      const double det_Ad = std::exp(X.trace());
      const double det_Phi = det_Ad + (K * adj * Bd).value();
      const double det_rounding =
          kEntryErrorUnits * kEps *
          (det_Ad + (K.cwiseAbs() * adj.cwiseAbs() * Bd.cwiseAbs()).value());
      const std::complex<double> product_det = det_Phi / (out.sum_mode_z * product_others);
      const double relative = std::abs(product_eig - product_det) / std::abs(product_det) +
                              det_rounding / std::abs(det_Phi);
      for (int i = 0; i < R; ++i) {
        if (!from_phi[static_cast<std::size_t>(i)]) continue;
        // |ds| / |s| = |dz| / (|z| |log z|).
        const double dz = std::max(s_error[i], relative * std::abs(z[i]));
        s_error[i] = ErrorOrInfinity(dz / (std::abs(z[i]) * std::abs(std::log(z[i]))));
      }
    }
  }
  std::array<int, R> order;
  for (int i = 0; i < R; ++i) order[static_cast<std::size_t>(i)] = i;
  std::sort(order.begin(), order.end(),
            [&](int a, int b) { return std::abs(s[a]) < std::abs(s[b]); });
  out.poles_z.resize(R);
  out.poles_w.resize(R);
  out.poles_s.resize(R);
  out.poles_s_error.resize(R);
  out.stable = true;
  out.spectral_radius = 0.0;
  for (int i = 0; i < R; ++i) {
    const int k = order[static_cast<size_t>(i)];
    out.poles_z[i] = z[k];
    out.poles_w[i] = w[k];
    out.poles_s[i] = s[k];
    out.poles_s_error[i] = s_error[k];
    // |z| < 1, decided on Re s (z rounds to 1 where w = z - 1 is below eps).
    out.stable = out.stable && s[k].real() < 0.0;
    out.spectral_radius = std::max(out.spectral_radius, std::abs(z[k]));
  }

  // The reduction is exact if the reduced block keeps N - 1 of the N eigenvalues of Phi.
  const Eigen::Matrix<std::complex<double>, N, 1> z_full = Eigenvalues<N>(Phi, "Phi");
  out.reduction_error = 0.0;
  for (int i = 0; i < R; ++i) {
    out.reduction_error =
        std::max(out.reduction_error, (z_full.array() - out.poles_z[i]).abs().minCoeff());
  }
}

template <typename F>
void DispatchOnValve(ValveModel valve, const F& f) {
  switch (valve) {
    case ValveModel::kStatic:
      f(std::integral_constant<int, 4>{});
      return;
    case ValveModel::kFirstOrder:
      f(std::integral_constant<int, 5>{});
      return;
    case ValveModel::kSecondOrder:
      f(std::integral_constant<int, 6>{});
      return;
  }
}

void ValidateLoopInputs(const PlantParams& plant, const PlantParams& model,
                        const ControllerOptions& controller, double y_sp) {
  Validate(plant, "plant");
  Validate(model, "model");
  Validate(controller, "controller");
  if (!std::isfinite(y_sp) || !(std::abs(y_sp) < 0.5 * plant.stroke)) {
    FailField("AnalyseSampledForceLoop", "y_sp", "must be inside the stroke, |y_sp| < stroke / 2 m",
              y_sp);
  }
}

// @throws FieldError "plant: must give a sampled loop whose poles are finite and resolved to
// ..." when a pole's estimated relative error in s exceeds kSampledPoleTolerance (the header,
// "Conditioning").
void RequireResolvedPoles(const PlantParams& plant, const SampledLoopModel& m) {
  for (Eigen::Index i = 0; i < m.poles_s.size(); ++i) {
    if (m.poles_s_error[i] <= kSampledPoleTolerance) continue;
    const std::complex<double> z = m.poles_z[i];
    const bool near_one = std::abs(m.poles_w[i]) <= std::abs(z);
    std::ostringstream why;
    why.precision(3);
    why << "must give a sampled loop whose poles are finite and resolved to "
        << kSampledPoleTolerance << " relative in s = ln(z) / Ts (Phi_r's pole z = " << z.real()
        << (z.imag() < 0 ? " - " : " + ") << std::abs(z.imag()) << " i, s = " << m.poles_s[i].real()
        << (m.poles_s[i].imag() < 0 ? " - " : " + ") << std::abs(m.poles_s[i].imag())
        << " i 1/s at Ts = " << m.Ts << " s, has an estimated relative error of "
        << m.poles_s_error[i] << " in s: "
        << (near_one ? "a mode too slow to move within one period beyond the rounding of the "
                       "loop matrix"
                     : "a mode that decays within one period to the rounding of the loop matrix")
        << "; plant.b Ts / plant.M = " << plant.b * m.Ts / plant.M << ")";
    throw FieldError("plant", why.str());
  }
}

SampledLoopModel AnalyseLoop(const PlantParams& plant, const PlantParams& model,
                             const ControllerOptions& controller, double y_sp, SampledLoop loop) {
  SampledLoopModel out;
  out.loop = loop;
  out.Ts = controller.Ts;
  out.plant_states = PlantStateSize(plant.valve);
  out.x_op = EquilibriumState(plant, y_sp);
  out.F0 = LoadForce(plant, y_sp, 0.0);
  if (loop == SampledLoop::kForce) {
    out.K = LineariseForceLaw(model, controller, out.x_op, ForceReference{out.F0, 0.0}, &out.u_op);
  } else {
    out.K = LinearisePositionLaw(model, controller, out.x_op, PositionReference{y_sp, 0, 0, 0},
                                 &out.u_op);
  }
  DispatchOnValve(plant.valve,
                  [&](auto n) { AnalyseLoopN<decltype(n)::value>(plant, controller.Ts, out); });
  return out;
}

// The mechanical pair, the effective load and the slow projection of the force loop (R poles).
template <int R>
void MechanicalPart(const PlantParams& plant, SampledResidualModel& m) {
  // The pair: the slowest pole with its conjugate, or with the next real pole.
  const std::complex<double> s0 = m.poles_s[0];
  int partner = -1;
  for (int i = 1; i < R && partner < 0; ++i) {
    const std::complex<double> si = m.poles_s[i];
    if (s0.imag() != 0.0 ? std::abs(si - std::conj(s0)) <= 1e-9 * std::abs(s0) : si.imag() == 0.0) {
      partner = i;
    }
  }
  m.mechanical_pair = partner > 0;
  if (!m.mechanical_pair) return;
  m.pair[0] = 0;
  m.pair[1] = partner;
  const std::complex<double> s1 = m.poles_s[0], s2 = m.poles_s[partner];
  const double M_eff = plant.k / (s1 * s2).real();
  m.load = {M_eff, -(s1 + s2).real() * M_eff, plant.k};
  m.added_mass = M_eff - plant.M;

  // Slow-subspace projection of (y, v, e_F[, valve]) onto the pair (dead_zone.h): the
  // eigenvectors of Phi_r (those of Phi_r - I, whose eigenvalues w = z - 1 keep the digits of
  // a pole near 1) whose eigenvalues are the pair's.
  const Eigen::Matrix<double, R, R> W_r = m.Phi_r_minus_I;
  // Phi_r - I is finite and its balanced eigenvalues converged (AnalyseLoopN), so neither guard
  // below is known to be reachable; they keep a failure from reading unset eigenvectors or
  // V.col(-1).
  const Eigen::EigenSolver<Eigen::Matrix<double, R, R>> eig(W_r);
  if (eig.info() != Eigen::Success) FailDecomposition("Phi_r - I", "Eigen's QR iteration failed");
  const Eigen::Matrix<std::complex<double>, R, 1> z = eig.eigenvalues();  // w = z - 1
  std::array<int, 2> slow_index{-1, -1};
  for (int k = 0; k < 2; ++k) {
    const std::complex<double> target = m.poles_w[m.pair[k]];
    double best = INFINITY;
    for (int i = 0; i < R; ++i) {
      if (k == 1 && i == slow_index[0]) continue;
      const double dist = std::abs(z[i] - target);
      if (dist < best) {
        best = dist;
        slow_index[static_cast<std::size_t>(k)] = i;
      }
    }
    if (slow_index[static_cast<std::size_t>(k)] < 0) {
      FailDecomposition("Phi_r - I",
                        "no eigenvalue of it is at a finite distance from the "
                        "mechanical pair's pole w = z - 1 = " +
                            FieldValueText(target.real()) + " + " + FieldValueText(target.imag()) +
                            " i");
    }
  }
  const Eigen::Matrix<std::complex<double>, R, R> V = eig.eigenvectors();
  const Eigen::Matrix<std::complex<double>, R, R> W = V.inverse();
  Eigen::Matrix<std::complex<double>, R, R> slow =
      Eigen::Matrix<std::complex<double>, R, R>::Zero();
  for (int i = 0; i < R; ++i) {
    if (i == slow_index[0] || i == slow_index[1]) slow += V.col(i) * W.row(i);
  }
  const Eigen::Matrix<double, 2, R> slow_yv = slow.template topRows<2>().real();
  // The completion of the measured (y0, v0, e_F0) to the R reduced states.
  Eigen::Matrix<double, R, 3> completion = Eigen::Matrix<double, R, 3>::Zero();
  completion.template topRows<3>().setIdentity();
  if constexpr (R > 3) {
    // Quasi-static spool at t_ZM: x_v = u / u_max with u = K x, x = P^-1 (y0, v0, e_F0, ...);
    // K P^-1 on (y, v, F) is (K_y, K_v, (K_p1 - K_p2) / (2 S)); dx_v/dt = 0.
    const Eigen::RowVector3d x_v(m.K[kY], m.K[kV], (m.K[kP1] - m.K[kP2]) / (2.0 * plant.S));
    completion.row(3) = x_v / plant.u_max;
  }
  m.slow_projection = slow_yv * completion;

  // e_F on the pair's subspace (dead_zone.h): a real basis of it, g = b_F B^-1.
  Eigen::Matrix<double, R, 2> basis;
  const Eigen::Matrix<std::complex<double>, R, 1> v0 = V.col(slow_index[0]);
  if (std::abs(z[slow_index[0]].imag()) > 0.0) {
    basis.col(0) = v0.real();
    basis.col(1) = v0.imag();
  } else {
    basis.col(0) = v0.real();
    basis.col(1) = V.col(slow_index[1]).real();
  }
  const Eigen::Matrix2d B = basis.template topRows<2>();
  const Eigen::RowVector2d g = basis.row(2) * B.inverse();
  m.force_gain = {g[0], g[1]};
  // The other modes: their (y, v, e_F) part per completed (y0, v0, e_F0) (dead_zone.h).
  m.fast.count = 0;
  for (int i = 0; i < R && m.fast.count < FastModes::kMax; ++i) {
    if (i == slow_index[0] || i == slow_index[1]) continue;
    const Eigen::Matrix<std::complex<double>, 3, R> rows =
        (V.col(i) * W.row(i)).template topRows<3>();
    // |z| of the pole this mode is (poles_z keeps the digits of a z near 0 that 1 + w loses).
    Eigen::Index pole = 0;
    (m.poles_w.array() - z[i]).abs().minCoeff(&pole);
    m.fast.rate[static_cast<std::size_t>(m.fast.count)] = std::abs(m.poles_z[pole]);
    m.fast.map[static_cast<std::size_t>(m.fast.count)] =
        rows * completion.template cast<std::complex<double>>();
    ++m.fast.count;
  }
}

}  // namespace

std::string_view ToString(SampledLoop loop) {
  return loop == SampledLoop::kForce ? "force" : "position";
}

PlantLinearisation LinearisePlant(const PlantParams& plant, const State& x, double u,
                                  const ValveState& valve) {
  PlantLinearisation lin;
  DispatchOnValve(plant.valve, [&](auto n) {
    constexpr int N = decltype(n)::value;
    Eigen::Matrix<double, N, N> J;
    Eigen::Matrix<double, N, 1> Bu;
    LinearisePlantN<N>(plant, JoinState<N>(x, valve), u, J, Bu);
    lin.J = J;
    lin.Bu = Bu;
  });
  return lin;
}

Eigen::RowVector4d LineariseForceLaw(const PlantParams& model, const ControllerOptions& options,
                                     const State& x, const ForceReference& r, double* u) {
  const double F = HydraulicForce(model, x);
  const double L = LoadForce(model, x[kY], x[kV]);
  const double Kh_over_S = VelocityPressureGain(model, x[kY]);  // beta S (1/V1 + 1/V2) [Pa/m]
  const double largest_term = std::max(
      {options.force.K_f * (std::abs(F) + std::abs(r.F)) / model.S, std::abs(r.dF) / model.S,
       Kh_over_S * (std::abs(x[kV]) + 0.5 * options.Ts * (std::abs(F) + std::abs(L)) / model.M)});
  return LineariseLaw(
      model, x, largest_term,
      [&](const auto& m, const auto& s) { return ForceLawNumerator(m, options, s, r); }, u);
}

Eigen::RowVector4d LinearisePositionLaw(const PlantParams& model, const ControllerOptions& options,
                                        const State& x, const PositionReference& r, double* u) {
  const double F = HydraulicForce(model, x);
  const double L = LoadForce(model, x[kY], x[kV]);
  const double Kh_over_S = VelocityPressureGain(model, x[kY]);
  const double largest_term = std::max(
      {options.position.c3 * (std::abs(F) + std::abs(L)) / model.S,
       Kh_over_S * (std::abs(x[kV]) + 0.5 * options.Ts * (std::abs(F) + std::abs(L)) / model.M)});
  return LineariseLaw(
      model, x, largest_term,
      [&](const auto& m, const auto& s) { return PositionLawNumerator(m, options, s, r); }, u);
}

SampledLoopModel AnalyseSampledLoop(const PlantParams& plant, const PlantParams& model,
                                    const ControllerOptions& controller, double y_sp,
                                    SampledLoop loop) {
  ValidateLoopInputs(plant, model, controller, y_sp);
  return AnalyseLoop(plant, model, controller, y_sp, loop);
}

SampledResidualModel AnalyseSampledForceLoop(const PlantParams& plant, const PlantParams& model,
                                             const ControllerOptions& controller, double y_sp) {
  ValidateLoopInputs(plant, model, controller, y_sp);
  if (!(plant.k > 0.0)) {
    FailField("plant", "k", "must be > 0 N/m for a residual model (no spring, no rest point)",
              plant.k);
  }
  SampledResidualModel out;
  static_cast<SampledLoopModel&>(out) =
      AnalyseLoop(plant, model, controller, y_sp, SampledLoop::kForce);
  RequireResolvedPoles(plant, out);
  DispatchOnValve(plant.valve, [&](auto n) { MechanicalPart<decltype(n)::value - 1>(plant, out); });
  return out;
}

namespace {

template <int N>
LoopGrowth GrowthN(const PlantParams& plant, const PlantParams& model,
                   const ControllerOptions& controller, double y_sp, SampledLoop loop, int periods,
                   int skip, double plant_step) {
  constexpr int kWindow = 50;
  const ForceController force(model, controller);
  const PositionController position(model, controller);
  State x0 = EquilibriumState(plant, y_sp);
  const double F0 = HydraulicForce(plant, x0);
  x0[kP1] += 0.25 / plant.S;  // F0 + 0.5 N
  x0[kP2] -= 0.25 / plant.S;
  PlantStateT<double, N> x = JoinState<N>(x0, ValveState::Zero());
  const int sub = std::max(1, static_cast<int>(std::lround(controller.Ts / plant_step)));
  const double h = controller.Ts / sub;
  LoopGrowth out;
  for (int k = 0; k < periods; ++k) {
    const State measured = x.template head<4>();
    const double u = loop == SampledLoop::kForce
                         ? force.Compute(measured, ForceReference{F0, 0.0}).u
                         : position.Compute(measured, PositionReference{y_sp, 0.0, 0.0, 0.0}).u;
    const auto f = [&](const PlantStateT<double, N>& s) { return PlantDerivative(plant, s, u); };
    for (int i = 0; i < sub; ++i) x = Rk4Step(f, x, h);
    if (CheckDomain(plant, x) != DomainViolation::kNone) {
      out.left_domain = true;
      out.per_period = std::numeric_limits<double>::infinity();
      return out;
    }
    const double e = loop == SampledLoop::kForce ? std::abs(HydraulicForce(plant, x) - F0)
                                                 : std::abs(x[kY] - y_sp);
    if (k >= skip && k < skip + kWindow) out.initial = std::max(out.initial, e);
    if (k >= periods - kWindow) out.final = std::max(out.final, e);
  }
  out.per_period =
      std::log(out.final / out.initial) / static_cast<double>(periods - kWindow - skip);
  return out;
}

}  // namespace

LoopGrowth SimulatedLoopGrowth(const PlantParams& plant, const PlantParams& model,
                               const ControllerOptions& controller, double y_sp, SampledLoop loop,
                               int periods, int skip, double plant_step) {
  ValidateLoopInputs(plant, model, controller, y_sp);
  if (skip < 0) FailField("SimulatedLoopGrowth", "skip", "must be >= 0", skip);
  if (periods < skip + 100) {
    FailField("SimulatedLoopGrowth", "periods", "must be >= skip + 100", periods);
  }
  if (!(plant_step > 0.0) || !(plant_step <= controller.Ts)) {
    FailField("SimulatedLoopGrowth", "plant_step", "must lie in (0, controller.Ts] s", plant_step);
  }
  LoopGrowth out;
  DispatchOnValve(plant.valve, [&](auto n) {
    out = GrowthN<decltype(n)::value>(plant, model, controller, y_sp, loop, periods, skip,
                                      plant_step);
  });
  return out;
}

ResidualLoad PaperResidualLoad(const PlantParams& plant) {
  Validate(plant, "plant");
  return {plant.M, plant.b, plant.k};
}

}  // namespace bumpless
