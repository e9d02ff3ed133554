// Private: covariance of the free parameters, identifiability diagnosis, result assembly.
#pragma once

#include <string>
#include <vector>

#include <Eigen/Core>
#include <ceres/ceres.h>

#include "bumpless/identification/estimation.h"
#include "parameter_set.h"

namespace bumpless::identification::internal {

struct CovarianceOutcome {
  bool ok = false;
  Eigen::MatrixXd covariance;          // of the scaled free parameters (unscaled weights)
  std::vector<int> not_identifiable;   // indices into the free parameters
  std::string detail;
};

/// Covariance of the block `theta` (size n), the (theta, theta) block of (J^T J)^-1 over all
/// non-constant blocks. First the marginal information I_theta (Schur complement of `others`,
/// the remaining non-constant parameter blocks of `problem`) is analysed; on a rank-deficient
/// I_theta the unidentifiable parameters are named and no covariance is returned. Otherwise
/// C = I_theta^-1 (kSchurComplement: the same matrix, inverted after scaling to unit diagonal),
/// or ceres::Covariance with `algorithm` (kCeres, the reference; about 4 s on 1e5 samples).
CovarianceOutcome ComputeCovariance(ceres::Problem& problem, double* theta, int n,
                                    const std::vector<double*>& others,
                                    CovarianceAlgorithm method,
                                    ceres::CovarianceAlgorithmType algorithm, int num_threads);

/// Marginal information of the first n columns of J^T J (Schur complement of the others).
Eigen::MatrixXd MarginalInformation(ceres::Problem& problem, double* theta, int n,
                                    const std::vector<double*>& others);

/// Indices whose component in the numerical null space of `information` (scaled to unit
/// diagonal) exceeds 0.3; `rank` receives the numerical rank.
std::vector<int> NullSpaceParameters(const Eigen::MatrixXd& information, int* rank);

/// Maps a Ceres summary to a status; `cov` decides kNotIdentifiable.
IdentificationStatus StatusOf(const ceres::Solver::Summary& summary, const CovarianceOutcome& cov);

/// Fills parameters, plant, not_identifiable, CI, status and message.
void FillEstimates(const ParameterSet& set, const std::vector<double>& theta_scaled,
                   const ceres::Solver::Summary& summary, const CovarianceOutcome& cov,
                   std::size_t residuals, bool scale_by_residual_variance,
                   IdentificationResult* result);

/// RMS and NRMSE of model - measured.
ChannelFit FitOf(std::string name, std::string unit, const std::vector<double>& model,
                 const std::vector<double>& measured);

/// ceres::Solver::Options shared by both methods (silent, deterministic).
ceres::Solver::Options SolverOptions(int max_iterations, double function_tolerance,
                                     double max_time, int num_threads);

}  // namespace bumpless::identification::internal
