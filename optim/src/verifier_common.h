// The pieces the verifier's problems share (verifier.cc): validation helpers, Ipopt's outcome
// and settings in the verifier's words, and the number format of the verdict messages. Private
// to optim/src. One file per problem: verifier_residual.cc (T_res), verifier_peak_gains.cc
// (kappa), verifier_bounds.cc (the bounds under test), verifier_boxes.cc (boxes from a bench).
#pragma once

#include <limits>
#include <numbers>
#include <string>
#include <string_view>

#include "bumpless/optim/verifier.h"
#include "ipopt_adapter.h"

namespace bumpless::optim::detail {

inline constexpr double kInf = std::numeric_limits<double>::infinity();
// A violation counts (is confirmed) only above this fraction of its limit (verifier.h).
using optim::kConfirmRelative;
inline constexpr double kPi = std::numbers::pi;

/// Throws (FailField) unless r is finite, r.lo > min (strict) or >= min, and r.hi >= r.lo.
void RequireRange(std::string_view prefix, std::string_view field, const Range& r, double min,
                  bool strict, std::string_view unit);
/// Throws (FailField) unless value >= min.
void RequireAtLeast(std::string_view prefix, std::string_view field, int value, int min);

SolveStatus FromIpopt(IpoptOutcome o);
SubProblemReport ReportOf(int start, int sub_problem, const IpoptSolveResult& solve,
                          double violation);
/// "c/t starts converged", for the verdict messages.
std::string StartCounts(int converged, int total);
IpoptSettings SettingsOf(const VerifierOptions& o);
/// x with 4 significant digits, for the verdict messages.
std::string Format(double x);

}  // namespace bumpless::optim::detail
