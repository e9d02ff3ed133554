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
//
// A set (VerifySet): every residual box under every T_res bound, every friction box under
// every friction bound, the peak gains and the simulation check, as `bumpless verify` runs a
// box file. Its verdict (ok()) is the corrected bounds' and the peak gains': the mutations are
// expected to be falsified, and the simulation check's rows are reported, not judged here.
#pragma once

#include <functional>
#include <optional>
#include <string>
#include <vector>

#include "bumpless/core/residual.h"
#include "bumpless/optim/simulation_check.h"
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

/// A friction box and its search's options; VerifySet sets their starts and seed to
/// VerificationSetOptions::options' (the command line gives both).
struct FrictionCheck {
  FrictionBox box;
  FrictionVerifierOptions options;
};

struct VerificationSetOptions {
  std::vector<ResidualBox> residual;      // each verified under every T_res bound, in this order
  std::vector<FrictionCheck> friction;    // each under every friction bound, in this order
  std::optional<PeakGainBox> peak_gains;  // absent: no kappa verification
  std::optional<SimulationCheckOptions> simulation;  // absent: no simulation check
  bool mutations = false;   // also the mutated bounds (ConvergenceBoundsUnderTest(true))
  VerifierOptions options;  // of the T_res and kappa searches; starts, seed: also friction's
};

/// @throws FieldError "verify.options.<field>" (Validate(VerifierOptions)).
void Validate(const VerificationSetOptions& o);

struct VerificationSetResult {
  std::vector<NamedConvergenceBound> bounds;  // ConvergenceBoundsUnderTest(mutations)
  /// residual[b * residual boxes + c]: bound b on residual box c (bound-major).
  std::vector<ConvergenceVerification> residual;
  std::vector<NamedFrictionBound> friction_bounds;  // FrictionBoundsUnderTest(mutations)
  /// friction[b * friction boxes + c]: friction bound b on friction box c (bound-major).
  std::vector<FrictionVerification> friction;
  std::optional<PeakGainVerification> peak_gains;
  std::vector<SimulationCheckRow> simulation;  // empty without a simulation check
  std::string message = "VerifySet was not called.";

  /// Every corrected bound holds on every box, and so do the peak gains when verified.
  bool ok() const;
};

/// The set, each distinct T_res solve once per box (VerifyConvergenceBounds). Deterministic for
/// the seed. @throws FieldError (Validate), and the verifiers' for an invalid box.
VerificationSetResult VerifySet(const VerificationSetOptions& o);

}  // namespace bumpless::optim
