// Private: covariance of the free parameters, identifiability diagnosis, result assembly.
#pragma once

#include <stop_token>
#include <string>
#include <vector>

#include <Eigen/Core>
#include <ceres/ceres.h>

#include "bumpless/identification/estimation.h"
#include "parameter_set.h"

namespace bumpless::identification::internal {

struct CovarianceOutcome {
  bool ok = false;
  Eigen::MatrixXd covariance;         // of the scaled free parameters (unscaled weights)
  Eigen::MatrixXd robust;             // HAC sandwich of the scaled parameters (empty: none)
  int bandwidth = 0;                  // its Bartlett bandwidth [blocks]
  std::vector<int> not_identifiable;  // indices into the free parameters
  std::string detail;
};

/// What the robust (HAC) covariance needs: the number of residuals of each consecutive block
/// (in the order the residual blocks were added to the problem), and the bandwidth (0: auto).
/// `block_record`: the continuous record (log.h) of each block, non-decreasing; blocks of
/// different records are independent and not paired by the kernel (empty: one record).
struct RobustRequest {
  std::vector<int> block_rows;
  std::vector<int> block_record;
  int bandwidth = 0;
};

/// Covariance of the block `theta` (size n), the (theta, theta) block of (J^T J)^-1 over all
/// non-constant blocks. First the marginal information I_theta (Schur complement of `others`,
/// the remaining non-constant parameter blocks of `problem`) is analysed; on a rank-deficient
/// I_theta the unidentifiable parameters are named and no covariance is returned. Otherwise
/// C = I_theta^-1 (kSchurComplement: the same matrix, inverted after scaling to unit diagonal),
/// or ceres::Covariance with `algorithm` (kCeres, the reference; about 4 s on 1e5 samples).
/// With `robust` (non-empty block_rows), also the HAC sandwich (uncertainty.cc, Robust()).
CovarianceOutcome ComputeCovariance(ceres::Problem& problem, double* theta, int n,
                                    const std::vector<double*>& others, CovarianceAlgorithm method,
                                    ceres::CovarianceAlgorithmType algorithm, int num_threads,
                                    const RobustRequest* robust = nullptr);

/// C = I^-1 for an information matrix I that passed NullSpaceParameters' rank test, as
/// D (D I D)^-1 D with D = diag(I)^-1/2 (the scaled matrix has unit diagonal, so LDLT is
/// accurate). False when the factorisation fails or C is not finite.
bool InverseOfInformation(const Eigen::MatrixXd& info, Eigen::MatrixXd* covariance);

/// The diagnosis and the kSchurComplement covariance (and, with scores of more than n + 1 rows,
/// the HAC interval of `bandwidth`, 0: automatic) from the marginal information `info` and the
/// block scores (ComputeCovariance's, from matrices computed elsewhere: the shooting solver's).
CovarianceOutcome CovarianceFromInformation(const Eigen::MatrixXd& info,
                                            const Eigen::MatrixXd& scores, int bandwidth,
                                            const std::vector<int>* record = nullptr);

/// Marginal information of the first n columns of J^T J (Schur complement of the others).
/// With `block_rows`, `scores` receives one row per block: the block's efficient score
/// g_b = sum_{rows r of b} (J_theta,r - J_s,r X)^T res_r, X = A_ss^-1 A_s,theta.
Eigen::MatrixXd MarginalInformation(ceres::Problem& problem, double* theta, int n,
                                    const std::vector<double*>& others,
                                    const std::vector<int>* block_rows = nullptr,
                                    Eigen::MatrixXd* scores = nullptr);

/// The HAC sandwich I^-1 B I^-1 from the block scores G (T x n) with Bartlett weights,
/// B = sum_{|l| <= S} (1 - |l| / (S + 1)) sum_b g_b g_{b+l}^T, times T / (T - n); S =
/// `bandwidth`, or Andrews' (1991) AR(1) plug-in when 0. `used` receives S. With `record`
/// (one entry per row of G, non-decreasing; null or empty: one record), only blocks of the
/// same continuous record are paired (by the kernel and by the bandwidth's AR(1) fit): records
/// joined in a log are independent runs. T / (T - n) is a degrees-of-freedom correction (as
/// HC1's) over all T rows of G, every record's, not per record: the n parameters are one
/// estimate shared by every record, so the fit uses up n of the log's T degrees of freedom
/// once, not n per record. Two copies of a record of T blocks thus have 2T / (2T - n), and
/// robust standard errors of the record's times sqrt((2T / (2T - n)) / (T / (T - n)) / 2)
/// (80 blocks, n = 4: 0.69798, not 1 / sqrt(2) = 0.70711; DiscontinuityTest.
/// ShootingsRobustIntervalPairsNoSegmentsAcrossAJoint), as any more data shrinks the factor.
Eigen::MatrixXd HacCovariance(const Eigen::MatrixXd& information, const Eigen::MatrixXd& scores,
                              int bandwidth, int* used, const std::vector<int>* record = nullptr);

/// Andrews' AR(1) plug-in bandwidth for the Bartlett kernel on the rows of G; with `record` (as
/// HacCovariance's), the AR(1) fit pairs consecutive rows of one record only.
int AndrewsBandwidth(const Eigen::MatrixXd& scores, const std::vector<int>* record = nullptr);

/// Indices whose component in the numerical null space of `information` (scaled to unit
/// diagonal) exceeds 0.3; `rank` receives the numerical rank.
std::vector<int> NullSpaceParameters(const Eigen::MatrixXd& information, int* rank);

/// Maps a Ceres summary to a status; `cov` decides kNotIdentifiable.
IdentificationStatus StatusOf(const ceres::Solver::Summary& summary, const CovarianceOutcome& cov);

/// The summary FillEstimates reads for a closed-form (one-step) estimate: converged when the
/// estimate is finite, one iteration, cost [N^2 or the residual's unit squared].
ceres::Solver::Summary ClosedFormSummary(bool finite, const char* message, double cost,
                                         std::size_t residuals, std::size_t parameters);

/// Fills parameters, plant, not_identifiable, CI, status and message.
void FillEstimates(const ParameterSet& set, const std::vector<double>& theta_scaled,
                   const ceres::Solver::Summary& summary, const CovarianceOutcome& cov,
                   std::size_t residuals, bool scale_by_residual_variance,
                   IdentificationResult* result);

/// RMS, NRMSE and fit % of model - measured, and the whiteness of the residual at lags
/// first_lag ... first_lag + lags - 1 (lags = 0: not tested). `records`: the lengths of the
/// continuous records that model and measured join, in order (summing to their size; empty:
/// one record): the lag products stay within a record, each record's mean removed, the bound
/// and the Ljung-Box weights from the pairs the records hold (uncertainty.cc). @throws
/// std::logic_error when the lengths do not add up.
ChannelFit FitOf(std::string name, std::string unit, const std::vector<double>& model,
                 const std::vector<double>& measured, int first_lag = 1, int lags = 0,
                 const std::vector<std::size_t>& records = {});

/// Ends a Ceres solve at its next iteration once `stop` is requested (SOLVER_ABORT, termination
/// USER_FAILURE). Outlives the solve it is handed to.
class StopOnRequest final : public ceres::IterationCallback {
 public:
  explicit StopOnRequest(std::stop_token stop) : stop_(std::move(stop)) {}
  ceres::CallbackReturnType operator()(const ceres::IterationSummary& /*summary*/) override {
    return stop_.stop_requested() ? ceres::SOLVER_ABORT : ceres::SOLVER_CONTINUE;
  }

 private:
  std::stop_token stop_;
};

/// ceres::Solver::Options shared by both methods (silent, deterministic); `stop` (not null) is
/// called after every iteration.
ceres::Solver::Options SolverOptions(int max_iterations, double function_tolerance, double max_time,
                                     int num_threads, StopOnRequest* stop);

/// The result of an estimation that a stop request ended (kCancelled, no estimate).
IdentificationResult Cancelled();

}  // namespace bumpless::identification::internal
