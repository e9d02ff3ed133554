// The bounds that `bumpless verify` and commissioning put to the verifier (issue 12: this
// choice is library logic, one list for every caller), and the verification of several T_res
// bounds on one box that solves each distinct problem once (issue 15).
//
// T_res (verifier.h): the corrected closed form (CorrectedClosedFormBound), the one the exit
// status and commissioning depend on; with mutations also the paper's case 1 as printed
// (PaperPrintedCaseOneBound) and the closed form / 1.5 (ScaledBound), expected falsified.
// Friction (verifier_friction.h): TimeToRestBand; with mutations also a third of it.
//
// Reuse. The paper mutation is the corrected closed form wherever the roots are not complex
// (verifier.h). VerifyConvergenceBound's path (starts, Ipopt's iterates, re-simulations) depends
// on the bound only through its values, and is deterministic for a seed. So where every load at
// which the corrected bound was evaluated on a box has real or double roots, the mutation's
// verification on that box is the corrected one's, result for result, and
// VerifyConvergenceBounds copies it instead of solving again.
#pragma once

#include <functional>
#include <string>
#include <vector>

#include "bumpless/core/residual.h"
#include "bumpless/optim/verifier.h"
#include "bumpless/optim/verifier_friction.h"

namespace bumpless::optim {

/// A T_res bound under test.
struct NamedConvergenceBound {
  std::string name;
  ConvergenceBound bound;
  bool corrected = false;  // the exit status and the commissioning verdict depend on it
  /// Where this is true for a load, `bound` equals the first bound of the list at that load
  /// for every tolerance and initial state. Empty: nowhere.
  std::function<bool(const ResidualLoad&)> equals_first_at;
};

/// A friction time-to-rest bound under test.
struct NamedFrictionBound {
  std::string name;
  FrictionRestBound bound;
  bool corrected = false;  // the exit status depends on it
};

/// The T_res bounds, the corrected closed form first; with `mutations` the two mutations.
std::vector<NamedConvergenceBound> ConvergenceBoundsUnderTest(bool mutations);

/// The friction bounds, TimeToRestBand first; with `mutations` a third of it.
std::vector<NamedFrictionBound> FrictionBoundsUnderTest(bool mutations);

/// VerifyConvergenceBound of each bound on `box`, in the order of `bounds`.
struct ConvergenceVerifications {
  std::vector<ConvergenceVerification> results;  // one per bound
  std::vector<bool> reused;  // results[i] is results[0], not solved again (see above)
};
ConvergenceVerifications VerifyConvergenceBounds(const ResidualBox& box,
                                                 const std::vector<NamedConvergenceBound>& bounds,
                                                 const VerifierOptions& options);

}  // namespace bumpless::optim
