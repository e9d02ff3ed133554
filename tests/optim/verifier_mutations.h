// Deliberately wrong (and one right) T_res bounds for the verifier's tests: the verifier must
// falsify each mutation on a box of the shipped verification set (DESIGN.md section 7).
//
// The double-root form of DESIGN.md section 4 (lambda = -sigma, b^2 = 4 k M): with
//   a1 = |y0|, c1 = sigma |y0| + |v0|,  a2 = |v0|, c2 = sigma |v0| + sigma^2 |y0|,
//   delta_i = eps_i - eps_F G_i(inf)   [m], [m/s]
// the envelope exp(-sigma t)(a_i + c_i t) meets delta_i where
//   T_i = -W(-(sigma delta_i / c_i) exp(-sigma a_i / c_i)) / sigma - a_i / c_i   [s].
// The last crossing is on the W_{-1} branch (correct); W_0 gives the first crossing (wrong).
// T_i = 0 when the envelope's maximum is <= delta_i; +infinity when delta_i <= 0.
#pragma once

#include "bumpless/optim/verifier.h"

namespace bumpless::optim::testing {

enum class LambertBranch { kW0, kWm1 };

/// The double-root form on `branch` for loads ClassifyRoots calls kDouble; the corrected
/// closed form (CorrectedClosedFormBound) for the other root cases.
ConvergenceBound DoubleRootLambertBound(LambertBranch branch);

}  // namespace bumpless::optim::testing
