// The settings of a commissioning (commissioning.h): what to identify, where to verify, and the
// limits of the specification. A bench file's [commission] table (bumpless_io, config.h) is read
// into this struct; the header needs nothing but the standard library and identification's
// free_parameters.h (standard library only).
#pragma once

#include <cstddef>
#include <string>
#include <vector>

#include "bumpless/identification/free_parameters.h"

namespace bumpless::commissioning {

/// The settings of a commissioning (the [commission] table of a bench file).
struct CommissionSettings {
  /// Limit on max |y - y_d| over every position phase of the simulated program [m], > 0.
  double position_max_error = 0.5e-3;
  /// Limit on the RMS of F - F_d of every force phase of the simulated program [N], > 0.
  double force_rms_error = 5.0;
  /// Parameters identified from the log (ShootingOptions::free; F_S is tied to F_C).
  std::vector<std::string> free = identification::DefaultShootingFree();
  /// The verification grid: the identified load stiffness times each factor [-], each > 0.
  std::vector<double> verify_stiffness_factors = {0.8, 1.0, 1.25};
  /// The robustness study and robust dead zone (issue 18; commissioning.h, CommissionRobustness):
  /// P(switch-back peak > F_tol) allowed per force phase, in ]0, 1[; 0: no study [1].
  double robust_target = 0.0;
  /// Rigs drawn from the identified estimates' covariance, >= 1 [-].
  std::size_t robust_samples = 200;
  /// Confidence of the probability's (Wilson) interval, in ]0, 1[ [1].
  double robust_confidence = 0.95;
};

}  // namespace bumpless::commissioning
