// The pieces of `bumpless robustness` (apps/src/robustness_command.cc) that tests reach.
#pragma once

#include "bumpless/core/params.h"
#include "bumpless/io/config.h"
#include "bumpless/optim/robustness.h"

namespace bumpless::app {

/// The multivariate normal of an identified bench (`--bench`): names u.names, means the
/// plant's values of those fields, covariance io::CovarianceOf(u) = D R D.
/// @throws FieldError (io::Validate(u)).
optim::ParameterGaussian BenchGaussian(const PlantParams& plant, const io::PlantUncertainty& u);

}  // namespace bumpless::app
