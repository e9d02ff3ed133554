// `bumpless verify`: attack the analytic bounds with the verifier (Ipopt) on declared boxes and
// check the analytic dead zone against the nonlinear closed loop (DESIGN.md section 7).
//
// Output (stdout): one row per T_res box and residual model (verdict, margin with its unit,
// starts converged, worst case), the peak-gain row, optionally the mutation rows, then the
// simulation check table (realised switch-back peak against F_tol). JSON (--json) holds the
// same with every coordinate, written atomically.
//
// Exit status: 0 when every corrected bound (T_res closed form, peak gains) holds; 1 when one
// is falsified or inconclusive, or an output cannot be written; 2 for bad input (scenario or
// box file, options). Mutation rows and the simulation check are reported, not judged.
#pragma once

#include <cstdint>
#include <filesystem>
#include <optional>
#include <ostream>

#include "bumpless/app/command.h"

namespace bumpless::app {

struct VerifyArgs {
  std::optional<std::filesystem::path> file;  // scenario; absent: core's DefaultScenario()
  std::optional<std::filesystem::path> box;   // boxes; absent: the built-in default boxes
  std::optional<std::filesystem::path> json;
  int starts = 8;            // multi-start initial points per verification, >= 1
  std::uint64_t seed = 1;    // std::mt19937_64 seed, echoed
  int max_iterations = 400;  // Ipopt max_iter per sub-problem, >= 1
  bool mutations = false;    // also verify the wrong bounds (expected: falsified)
  bool simulation = true;    // run the simulation check
};

/// Runs the command; prints on `out`, "bumpless: <message>" lines on `err`. Never throws.
int RunVerify(const VerifyArgs& args, std::ostream& out, std::ostream& err);

}  // namespace bumpless::app
