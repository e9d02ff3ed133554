// 04_verify_bound: attack the analytic convergence-time bound T_res with Ipopt on a box of
// loads and residual states. The verifier maximises the residual position and velocity at
// times tau >= T_res over the box; "holds" means no point it found (re-simulated
// independently) leaves the tolerances after the bound.
//
// Run: ./04_verify_bound
#include <cstdio>
#include <string>

#include "bumpless/optim/verifier.h"

namespace optim = bumpless::optim;

int main() {
  optim::ResidualBox box;
  box.name = "example: stiff, lightly damped loads";
  box.k = {1000.0, 10000.0};  // [N/m]
  box.M = {6.0, 6.0};         // [kg]
  box.b = {100.0, 100.0};     // [N s/m]
  box.y0 = {-0.05, 0.05};     // [m]
  box.v0 = {-0.5, 0.5};       // [m/s]
  box.eps_F = {0.0, 0.01};    // [N]
  box.eps_y = 1e-4;           // [m]
  box.eps_v = 1e-3;           // [m/s]

  optim::VerifierOptions options;
  options.starts = 2;  // a quick look; the CLI's `bumpless verify` uses 8
  options.seed = 1;    // deterministic for a given seed

  const optim::ConvergenceVerification v =
      optim::VerifyConvergenceBound(box, optim::CorrectedClosedFormBound(), options);
  std::printf("%s: %s (margins: %.3g m, %.3g m/s)\n", box.name.c_str(),
              std::string(optim::ToString(v.verdict)).c_str(), v.margin_y, v.margin_v);
  return v.ok() ? 0 : 1;
}
