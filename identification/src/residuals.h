// Private: the residual block types of the two estimators (templated on the scalar, evaluated
// on ceres::Jet for the Jacobians). Tests check each with ceres::GradientChecker.
//
// EquationErrorResidual, one sample i:
//   r = w (M a_i + L(y_i, v_i; theta) - F_i)                      [-], w = 1 / sigma_F [1/N]
//
// SegmentCost, one shooting segment s of n samples starting at sample i0, parameter blocks
// (theta~ [n_free], x~_s [N], x~_{s+1} [N], the last one absent for the last segment), N the
// plant's state size (4, or 5 / 6 with spool dynamics: the spool states are segment states too,
// not measured):
//   x(t_i0) = D x~_s, D = diag(state_scale);  x(t_{i+1}) = RK4^m(x(t_i); u_i) (ZOH, m substeps)
//   r_out,i = rho((output(x(t_i)) - measured_i) / sigma)          one per output channel
//   r_cont  = w_c (D x~_{s+1} - x(t_{i0+n})) / sigma_state        N residuals
// with rho the optional robust transformation r -> sign(r) sqrt(rho(r^2)) (Huber or Cauchy of
// scale delta), so that sum r^2 = sum rho(e^2).
#pragma once

// Inline the whole Jet evaluation of a segment (GCC otherwise leaves Eigen's Jet kernels as
// calls, half the shooting time). Not under AddressSanitizer: flattening the instrumented code
// makes one translation unit compile for tens of minutes.
#if defined(__SANITIZE_ADDRESS__)
#define BUMPLESS_FLATTEN
#else
#define BUMPLESS_FLATTEN [[gnu::flatten]]
#endif

#include <algorithm>
#include <array>
#include <cmath>
#include <vector>

#include <ceres/ceres.h>

#include "bumpless/core/integrator.h"
#include "bumpless/core/plant.h"
#include "bumpless/identification/estimation.h"
#include "bumpless/identification/log.h"
#include "parameter_set.h"

namespace bumpless::identification::internal {

/// Stride of the dynamic autodiff of the equation-error residual (max free parameters: 7).
inline constexpr int kEquationErrorStride = 8;

class EquationErrorResidual {
 public:
  EquationErrorResidual(const ParameterSet* set, double y, double v, double a, double F,
                        double weight)
      : set_(set), y_(y), v_(v), a_(a), F_(F), weight_(weight) {}

  template <typename T>
  bool operator()(T const* const* parameters, T* residual) const {
    const PlantParamsT<T> p = set_->Assemble(parameters[0]);
    residual[0] = (p.M * T(a_) + LoadForce(p, T(y_), T(v_)) - T(F_)) * T(weight_);
    return true;
  }

 private:
  const ParameterSet* set_;
  double y_, v_, a_, F_, weight_;
};

/// Consecutive samples of the equation-error residual in one residual block (no loss): one
/// cost function per chunk instead of per sample keeps Ceres' per-block objects off long logs
/// (issue 16: about 300 B per sample). The residuals are EquationErrorResidual's, the
/// parameters assembled once per evaluation; Jacobians from Jet<double, kEquationErrorStride>.
struct EquationErrorChunk {
  const ParameterSet* set = nullptr;
  const double* y = nullptr;  // filtered position [m]
  const double* v = nullptr;  // [m/s]
  const double* a = nullptr;  // [m/s^2]
  const double* F = nullptr;  // filtered force side [N]
  int count = 0;              // samples [-]
  double weight = 1.0;        // 1 / sigma_F [1/N]
};

class EquationErrorChunkCost : public ceres::CostFunction {
 public:
  explicit EquationErrorChunkCost(const EquationErrorChunk& chunk);
  bool Evaluate(double const* const* parameters, double* residuals,
                double** jacobians) const override;

 private:
  EquationErrorChunk c_;
};

ceres::CostFunction* MakeEquationErrorCost(const ParameterSet* set, double y, double v, double a,
                                           double F, double weight);

/// Maximum free parameters of the shooting method and the largest Jet size (free + 4 state
/// entries). SegmentCost uses the smallest of the Jet sizes kShootingJetSizes that holds
/// free + 4 derivative lanes: the cost of a Jet operation grows with its size, so 4 free
/// parameters run on Jet<8> instead of Jet<14> (about 40 % less work per Jacobian). With spool
/// states (N = 5, 6) the segment runs on Jet<14> only (free + N <= 14), so that the flattened
/// evaluation is instantiated six times, not twelve.
inline constexpr int kMaxShootingFree = 10;
inline constexpr int kShootingJet = kMaxShootingFree + 4;
inline constexpr std::array<int, 4> kShootingJetSizes = {8, 10, 12, kShootingJet};
inline constexpr int kMaxShootingStates = 6;

/// Everything a segment needs besides the parameters.
struct SegmentData {
  const ParameterSet* set = nullptr;
  const Log* log = nullptr;
  std::size_t first = 0;             // first sample
  std::size_t count = 0;             // samples whose outputs are compared
  bool continuity = true;            // a next segment exists (its state is sample first + count)
  bool pressures = true;             // outputs y, p1, p2 (else y, F)
  int states = 4;                    // N = PlantStateSize(set->base().valve) [-]
  double integration_step = 2.5e-4;  // [s]
  std::array<double, kMaxShootingStates> state_scale{};        // D [m, m/s, Pa, Pa[, 1[, 1/s]]]
  std::array<double, kMaxShootingStates> continuity_weight{};  // w_c / sigma_state [1/unit]
  double w_y = 1.0, w_p = 1.0, w_F = 1.0;                      // 1 / sigma [1/unit]
  RobustLoss loss = RobustLoss::kNone;
  double loss_scale = 3.0;
  int Outputs() const { return pressures ? 3 : 2; }
  int NumResiduals() const {
    return static_cast<int>(count) * Outputs() + (continuity ? states : 0);
  }
};

/// sign(r) sqrt(rho(r^2)) for the robust option.
template <typename T>
T Robustify(const T& r, RobustLoss loss, double delta) {
  using std::abs;
  using std::log;
  using std::sqrt;
  if (loss == RobustLoss::kNone) return r;
  const T a = abs(r);
  if (loss == RobustLoss::kHuber) {
    if (a <= T(delta)) return r;
    const T s = sqrt(T(2.0 * delta) * a - T(delta * delta));
    return r < T(0) ? -s : s;
  }
  if (a < T(1e-8 * delta)) return r;
  const T s = T(delta) * sqrt(log(T(1) + (r * r) / T(delta * delta)));
  return r < T(0) ? -s : s;
}

/// Integrates the segment from the scaled state x0s (NX = d.states entries); writes the output
/// residuals (count * Outputs()) to `out` and the state at the end into `x_end` (physical units,
/// if continuity). Optionally records the model outputs (physical) into `outputs`.
template <typename T, int NX>
void IntegrateSegment(const SegmentData& d, const T* theta, const T* x0s, T* out,
                      PlantStateT<T, NX>* x_end, std::vector<double>* outputs = nullptr) {
  const PlantParamsT<T> p = d.set->Assemble(theta);
  const Log& log = *d.log;
  PlantStateT<T, NX> x;
  for (int j = 0; j < NX; ++j) x[j] = x0s[j] * T(d.state_scale[static_cast<std::size_t>(j)]);
  const std::size_t last = d.first + d.count;
  for (std::size_t i = d.first; i < last; ++i) {
    const std::size_t k = (i - d.first) * static_cast<std::size_t>(d.Outputs());
    const T ry = (x[kY] - T(log.y[i])) * T(d.w_y);
    out[k] = Robustify(ry, d.loss, d.loss_scale);
    if (d.pressures) {
      out[k + 1] = Robustify(T((x[kP1] - T(log.p1[i])) * T(d.w_p)), d.loss, d.loss_scale);
      out[k + 2] = Robustify(T((x[kP2] - T(log.p2[i])) * T(d.w_p)), d.loss, d.loss_scale);
    } else {
      out[k + 1] =
          Robustify(T((HydraulicForce(p, x) - T(log.F[i])) * T(d.w_F)), d.loss, d.loss_scale);
    }
    if (outputs != nullptr) {
      outputs->push_back(ValueOf(x[kY]));
      if (d.pressures) {
        outputs->push_back(ValueOf(x[kP1]));
        outputs->push_back(ValueOf(x[kP2]));
      } else {
        outputs->push_back(ValueOf(HydraulicForce(p, x)));
      }
    }
    if (i + 1 == last && !d.continuity) break;
    // Zero-order hold of u_i over [t_i, t_i+1), m RK4 substeps.
    const double dt = log.t[i + 1] - log.t[i];
    const int m = std::max(1, static_cast<int>(std::ceil(dt / d.integration_step - 1e-9)));
    const double h = dt / m;
    const T u(log.u[i]);
    auto f = [&](const PlantStateT<T, NX>& s) { return PlantDerivative(p, s, u); };
    for (int s = 0; s < m; ++s) x = Rk4Step(f, x, h);
  }
  if (x_end != nullptr) *x_end = x;
}

/// IntegrateSegment<double, N> with N = d.states.
void IntegrateSegmentValues(const SegmentData& d, const double* theta, const double* x0s,
                            double* out, std::vector<double>* outputs);

/// Shooting segment residual block; Jacobians from Jets (theta, x_s) of the smallest size in
/// kShootingJetSizes that fits, the identity block of x_{s+1} added exactly.
class SegmentCost : public ceres::CostFunction {
 public:
  explicit SegmentCost(const SegmentData& data);
  bool Evaluate(double const* const* parameters, double* residuals,
                double** jacobians) const override;
  const SegmentData& data() const { return data_; }
  /// The Jet size used for the Jacobians [-].
  int jet_size() const;

 private:
  // Flattened: everything it calls (the RK4 steps, the plant on Jets, the Jets' Eigen kernels)
  // is inlined into it; without, GCC leaves the Jet additions as calls and they take half of
  // the time (perf, Jet<8>).
  template <int N, int NX>
  BUMPLESS_FLATTEN bool EvaluateWithJets(double const* const* parameters, double* residuals,
                                         double** jacobians) const;
  template <int NX>
  bool EvaluateValues(double const* const* parameters, double* residuals) const;
  SegmentData data_;
};

}  // namespace bumpless::identification::internal
