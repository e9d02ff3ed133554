// Private: the multiple-shooting least-squares problem solved segment by segment (issue 16, long
// logs).
//
// The unknowns are the scaled free parameters theta (n <= kMaxShootingFree) and the scaled
// segment initial states x_0 ... x_{S-1} (nx each); segment s has residuals r_s(theta, x_s,
// x_{s+1}) (SegmentCost: its outputs, and its continuity rows when a next segment exists). So
// J^T J is an arrow: a dense n x n theta block, an (nx S) x n coupling, and a block-tridiagonal
// state part. Handing all residuals to Ceres kept the whole Jacobian (12 doubles per residual
// row, three rows per sample) and its copies, about 730 B per sample. Here every evaluation
// forms the segment's own J^T J and J^T r blocks from its Jacobian and drops the Jacobian; the
// Levenberg-Marquardt step is solved by a block-tridiagonal Cholesky of the state part and the
// Schur complement on theta. Memory: about 40 B per sample, whatever the log's length.
//
// The iteration is Ceres' Levenberg-Marquardt as the shooting estimate used it (trust-region
// radius 1e4, Jacobi column scaling from the first Jacobian, diagonal regularisation diag(A) /
// radius clamped to [1e-6, 1e32], step quality > 1e-3, the same function, gradient and parameter
// tolerances); bounds are kept by projecting the step onto the box (as Ceres' Plus does). The
// evaluation of the segments runs on `num_threads` threads; every sum is taken in segment order,
// so the result does not depend on the thread count.
#pragma once

#include <array>
#include <stop_token>
#include <vector>

#include <Eigen/Core>
#include <ceres/ceres.h>

#include "residuals.h"

namespace bumpless::identification::internal {

struct ShootingProblem {
  const std::vector<SegmentData>* segments = nullptr;  // segment s joins states s and s + 1
  int n = 0;                                           // free parameters [-]
  int nx = 4;                                          // states per segment [-]
  std::vector<double> theta_lower, theta_upper;        // scaled bounds of theta (n each)
  std::array<double, kMaxShootingStates> state_lower{}, state_upper{};  // scaled, per component
  int num_threads = 1;
};

struct ShootingSolveOptions {
  int max_iterations = 50;
  double function_tolerance = 1e-10;
  double gradient_tolerance = 1e-14;
  double parameter_tolerance = 1e-12;
  double max_time = 1e6;  // [s]
  std::stop_token stop;
};

/// Levenberg-Marquardt from (theta, states), which receive the solution. The summary carries what
/// FillEstimates reads (termination, message, iterations, costs, residual and parameter counts).
ceres::Solver::Summary SolveShooting(const ShootingProblem& problem,
                                     const ShootingSolveOptions& options,
                                     std::vector<double>* theta,
                                     std::vector<std::array<double, kMaxShootingStates>>* states);

/// MarginalInformation (uncertainty.h) of the shooting problem at (theta, states): the Schur
/// complement of the states in J^T J, and with `scores` one row per segment, its efficient score
/// g_s = J_theta,s^T r_s - X^T J_x,s^T r_s with X = A_xx^-1 A_x,theta. The same matrices, segment
/// by segment.
Eigen::MatrixXd ShootingMarginalInformation(
    const ShootingProblem& problem, const std::vector<double>& theta,
    const std::vector<std::array<double, kMaxShootingStates>>& states, Eigen::MatrixXd* scores);

}  // namespace bumpless::identification::internal
