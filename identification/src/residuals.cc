#include "residuals.h"

namespace bumpless::identification::internal {

ceres::CostFunction* MakeEquationErrorCost(const ParameterSet* set, double y, double v, double a,
                                           double F, double weight) {
  auto* cost = new ceres::DynamicAutoDiffCostFunction<EquationErrorResidual, kEquationErrorStride>(
      new EquationErrorResidual(set, y, v, a, F, weight));
  cost->AddParameterBlock(static_cast<int>(set->size()));
  cost->SetNumResiduals(1);
  return cost;
}

EquationErrorChunkCost::EquationErrorChunkCost(const EquationErrorChunk& chunk) : c_(chunk) {
  set_num_residuals(c_.count);
  mutable_parameter_block_sizes()->push_back(static_cast<int>(c_.set->size()));
}

bool EquationErrorChunkCost::Evaluate(double const* const* parameters, double* residuals,
                                      double** jacobians) const {
  const int n = static_cast<int>(c_.set->size());
  if (jacobians == nullptr || jacobians[0] == nullptr) {
    const PlantParams p = c_.set->Assemble(parameters[0]);
    for (int i = 0; i < c_.count; ++i) {
      residuals[i] = (p.M * c_.a[i] + LoadForce(p, c_.y[i], c_.v[i]) - c_.F[i]) * c_.weight;
      if (!std::isfinite(residuals[i])) return false;
    }
    return true;
  }
  using J = ceres::Jet<double, kEquationErrorStride>;
  std::array<J, kEquationErrorStride> theta;
  for (int j = 0; j < n; ++j) theta[static_cast<std::size_t>(j)] = J(parameters[0][j], j);
  const PlantParamsT<J> p = c_.set->Assemble(theta.data());
  for (int i = 0; i < c_.count; ++i) {
    const J r =
        (p.M * J(c_.a[i]) + LoadForce(p, J(c_.y[i]), J(c_.v[i])) - J(c_.F[i])) * J(c_.weight);
    residuals[i] = r.a;
    if (!std::isfinite(r.a)) return false;
    for (int j = 0; j < n; ++j) jacobians[0][i * n + j] = r.v[j];
  }
  return true;
}

SegmentCost::SegmentCost(const SegmentData& data) : data_(data) {
  set_num_residuals(data_.NumResiduals());
  mutable_parameter_block_sizes()->push_back(static_cast<int>(data_.set->size()));
  mutable_parameter_block_sizes()->push_back(data_.states);
  if (data_.continuity) mutable_parameter_block_sizes()->push_back(data_.states);
}

void IntegrateSegmentValues(const SegmentData& d, const double* theta, const double* x0s,
                            double* out, std::vector<double>* outputs) {
  switch (d.states) {
    case 4:
      return IntegrateSegment<double, 4>(d, theta, x0s, out, nullptr, outputs);
    case 5:
      return IntegrateSegment<double, 5>(d, theta, x0s, out, nullptr, outputs);
    default:
      return IntegrateSegment<double, 6>(d, theta, x0s, out, nullptr, outputs);
  }
}

template <int NX>
bool SegmentCost::EvaluateValues(double const* const* parameters, double* residuals) const {
  const int n_out = static_cast<int>(data_.count) * data_.Outputs();
  PlantStateT<double, NX> x_end;
  IntegrateSegment<double, NX>(data_, parameters[0], parameters[1], residuals,
                               data_.continuity ? &x_end : nullptr);
  if (data_.continuity) {
    for (int j = 0; j < NX; ++j) {
      const auto u = static_cast<std::size_t>(j);
      residuals[n_out + j] =
          data_.continuity_weight[u] * (parameters[2][j] * data_.state_scale[u] - x_end[j]);
    }
  }
  for (int i = 0; i < num_residuals(); ++i) {
    if (!std::isfinite(residuals[i])) return false;
  }
  return true;
}

bool SegmentCost::Evaluate(double const* const* parameters, double* residuals,
                           double** jacobians) const {
  if (jacobians == nullptr) {
    switch (data_.states) {
      case 4:
        return EvaluateValues<4>(parameters, residuals);
      case 5:
        return EvaluateValues<5>(parameters, residuals);
      default:
        return EvaluateValues<6>(parameters, residuals);
    }
  }
  if (data_.states == 5) return EvaluateWithJets<kShootingJet, 5>(parameters, residuals, jacobians);
  if (data_.states == 6) return EvaluateWithJets<kShootingJet, 6>(parameters, residuals, jacobians);
  constexpr auto kSizes = kShootingJetSizes;
  switch (jet_size()) {
    case kSizes[0]:
      return EvaluateWithJets<kSizes[0], 4>(parameters, residuals, jacobians);
    case kSizes[1]:
      return EvaluateWithJets<kSizes[1], 4>(parameters, residuals, jacobians);
    case kSizes[2]:
      return EvaluateWithJets<kSizes[2], 4>(parameters, residuals, jacobians);
    default:
      return EvaluateWithJets<kSizes[3], 4>(parameters, residuals, jacobians);
  }
}

int SegmentCost::jet_size() const {
  if (data_.states != 4) return kShootingJet;
  const int lanes = static_cast<int>(data_.set->size()) + 4;
  for (int size : kShootingJetSizes) {
    if (lanes <= size) return size;
  }
  return kShootingJet;
}

template <int N, int NX>
BUMPLESS_FLATTEN bool SegmentCost::EvaluateWithJets(double const* const* parameters,
                                                    double* residuals, double** jacobians) const {
  static_assert(NX >= 4 && NX <= kMaxShootingStates);
  const int n = static_cast<int>(data_.set->size());
  const int n_out = static_cast<int>(data_.count) * data_.Outputs();
  const int n_res = num_residuals();
  using J = ceres::Jet<double, N>;
  std::array<J, kMaxShootingFree> theta;
  for (int i = 0; i < n; ++i) theta[static_cast<std::size_t>(i)] = J(parameters[0][i], i);
  std::array<J, NX> x0;
  for (int j = 0; j < NX; ++j) x0[static_cast<std::size_t>(j)] = J(parameters[1][j], n + j);
  std::vector<J> all(static_cast<std::size_t>(n_res));
  PlantStateT<J, NX> x_end;
  IntegrateSegment<J, NX>(data_, theta.data(), x0.data(), all.data(),
                          data_.continuity ? &x_end : nullptr);
  if (data_.continuity) {
    for (int j = 0; j < NX; ++j) {
      const auto u = static_cast<std::size_t>(j);
      all[static_cast<std::size_t>(n_out + j)] =
          J(data_.continuity_weight[u] * parameters[2][j] * data_.state_scale[u]) -
          J(data_.continuity_weight[u]) * x_end[j];
    }
  }
  for (int r = 0; r < n_res; ++r) {
    const J& v = all[static_cast<std::size_t>(r)];
    residuals[r] = v.a;
    if (!std::isfinite(v.a)) return false;
    if (jacobians[0] != nullptr) {
      for (int i = 0; i < n; ++i) jacobians[0][r * n + i] = v.v[i];
    }
    if (jacobians[1] != nullptr) {
      for (int j = 0; j < NX; ++j) jacobians[1][r * NX + j] = v.v[n + j];
    }
    if (data_.continuity && jacobians[2] != nullptr) {
      for (int j = 0; j < NX; ++j) {
        const auto u = static_cast<std::size_t>(j);
        jacobians[2][r * NX + j] =
            (r - n_out == j) ? data_.continuity_weight[u] * data_.state_scale[u] : 0.0;
      }
    }
  }
  return true;
}

}  // namespace bumpless::identification::internal
