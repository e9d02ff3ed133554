// Verification box files (TOML) for `bumpless verify --box FILE` (DESIGN.md section 7).
//
// A file declares the boxes on which the verifier attacks the analytic bounds. The residual
// loads come from the scenario (its plant and controllers) through the residual model named
// per box, so one box is verified once per model:
//
//   [defaults]         keys every [[box]] inherits unless it sets them (same keys as a box,
//                      except name)
//   [[box]]
//   name     = "complex"                 required, unique
//   models   = ["sampled", "paper"]      residual models (default: both)
//   k        = ["1 N/mm", "10 N/mm"]     stiffness [N/m], required
//   M        = [lo, hi]                  mass [kg]; absent: the model's, hull over k
//   b        = [lo, hi]                  viscous coefficient [N s/m]; absent: the model's
//   zeta     = [lo, hi]                  damping ratio instead of b: b = 2 zeta sqrt(k M)
//   y_sp     = "50 mm"                   static position of the sampled model's linearisation
//                                        (default: the program's first force phase, named in
//                                        verify's output; no force phase: required)
//   y0       = ["-5 mm", "5 mm"]         residual position at t_ZM [m], required
//   v0       = ["-50 mm/s", "50 mm/s"]   residual velocity at t_ZM [m/s], required
//   eps_F    = ["0 N", "0.01 N"]         force-error bound [N] (default: the scenario's)
//   F_tol    = "1 N"                     eps_y, eps_v = F_tol / (3 max kappa) over k
//                                        (default: the scenario's switching.F_tol)
//   eps_y, eps_v                         [m], [m/s]: both instead of F_tol
//   valve_bandwidth = ["100 Hz", "200 Hz"]  the valve's f_v [Hz] (issue 17; the scenario's
//                                        [plant] valve must have spool dynamics): M, b and
//                                        eps_y, eps_v derived over k x f_v (ResidualLoadHull);
//                                        absent: the scenario's valve_bandwidth. Bounded by
//                                        > 0 and 2 pi f_v simulation.plant_step <= 0.5
//   horizon  = "2 s"                     tau in [T, T + horizon] (default: automatic)
//   [peak_gains]       k = [lo, hi] (plant stiffness), y [m], v [m/s], e_F [N]: the symmetric
//                      box |y - y_sp| <= y, ... of the kappa verification
//   [simulation_check] k = [...] [N/m], zeta = [...], models = [...]: the closed-loop grid
//   [[friction_box]]   the friction time-to-rest bound (friction.h, verifier_friction.h; issue
//                      14): the residual motion M x'' + b x' + k x = -h(x') + d, |d| <= eps_F,
//                      with Coulomb/Stribeck friction known to the controllers. Keys (no
//                      [defaults]): name (required, unique), k [N/m] and zeta [1] (b = 2 zeta
//                      sqrt(k M)), F_C [N], y0 [m], v0 [m/s] (required ranges); M [kg] (default:
//                      the scenario's plant M), static_excess = F_S - F_C [N] (default 0),
//                      v_s, v_t [m/s] (default: the scenario's plant), eps_F [N] (default: the
//                      scenario's), eps_y [m], eps_v [m/s], horizon [s] (fixed values; defaults
//                      of optim::FrictionBox); the search: intervals, max_iterations, max_step
//                      [s], max_cpu_time [s] (defaults of optim::FrictionVerifierOptions; the
//                      command line gives starts and seed)
//
// A range is a quantity (a fixed value) or an array of two quantities [lo, hi]. Quantities are
// SI numbers or "<number> <unit>" strings (units.h). Errors are ConfigError with the message
// "file:line: key: what was expected" (keys as box[2].k, 0-based), including the range checks
// of the verifier's Validate functions mapped back to the key.
#pragma once

#include <filesystem>
#include <optional>
#include <string>
#include <string_view>
#include <vector>

#include "bumpless/io/config.h"
#include "bumpless/core/simulator.h"
#include "bumpless/optim/simulation_check.h"
#include "bumpless/optim/verifier.h"
#include "bumpless/optim/verifier_friction.h"

namespace bumpless::io {

/// One box verified for one residual model.
struct VerificationCase {
  optim::ResidualBox box;  // derived: M, b from the model when not declared
  ResidualModelKind model = ResidualModelKind::kSampled;
  SourceLocation where;                         // the [[box]] header
  std::optional<optim::Range> valve_bandwidth;  // [Hz] the box's valve_bandwidth, if declared
  double y_sp = 0.0;           // [m] where the loads and tolerances were derived (sampled model)
  bool y_sp_declared = false;  // the box's y_sp; false: the program's first force phase
};

/// One [[friction_box]]: the box and the search's options (starts and seed: the caller's).
struct FrictionCase {
  optim::FrictionBox box;
  optim::FrictionVerifierOptions options;
  SourceLocation where;  // the [[friction_box]] header
};

/// The closed-loop grid of [simulation_check].
struct SimulationGrid {
  std::vector<double> k;     // [N/m]
  std::vector<double> zeta;  // [1]
  std::vector<ResidualModelKind> models;
};

struct VerificationSet {
  std::string name;                        // display name of the file
  std::vector<VerificationCase> residual;  // in file order, each box's models in order
  std::optional<optim::PeakGainBox> peak_gains;
  std::optional<SimulationGrid> simulation;
  std::vector<FrictionCase> friction;         // in file order
  std::vector<std::filesystem::path> inputs;  // the file (for refusing to overwrite it)
};

/// Reads and derives the boxes of `file` for `scenario`.
/// @throws ConfigError
VerificationSet ReadVerificationBoxes(const std::filesystem::path& file, const Scenario& scenario);

/// The same from text; `name` names it in messages.
/// @throws ConfigError
VerificationSet ReadVerificationBoxesString(std::string_view toml, std::string_view name,
                                            const Scenario& scenario);

}  // namespace bumpless::io
