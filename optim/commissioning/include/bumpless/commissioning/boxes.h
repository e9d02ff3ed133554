// The verification boxes around an identified bench (the verify step of commissioning.h).
//
// The load is known to within the identification; the boxes cover the stiffness range the
// commissioning verifies, k in k_hat x [min(1, f_min), max(1, f_max)] of the stiffness factors,
// and the residual state any dead zone of the program can leave:
//
//   residual boxes (one per residual model, sampled and paper; optim::ResidualBox)
//     k            the range above [N/m]
//     M, b         the hull of the residual model's (M, b) over k (optim::ResidualLoadHull)
//     y0, v0       +-kResidualPositionHalfWidth [m], +-kResidualVelocityHalfWidth [m/s]
//     eps_F        [0, switching.eps_F] [N]
//     eps_y, eps_v the tolerances that keep the switch-back peak below F_tol over k with the
//                  force error eps_F reserved (optim::TolerancesOverStiffness, the sound budget
//                  of residual.h's SwitchBackBudget, as the analytic dead zone uses them)
//   peak-gain box (optim::PeakGainBox): the model and the position gains of the bench, k as
//                  above, |y|, |v| within the residual half-widths, |e_F| <= kPeakGainForceError
//
// The residual boxes are derived at the static position y_sp of every force phase (program.h's
// ForcePhasePositions; y_start for a program without one): the sampled model's load and
// tolerances depend on it (the chambers' volumes), so each distinct position gets its box; a
// box equal to one already derived for the same model (the paper model's M, b are the plant's
// at any position) is not repeated but serves both phases. The half-widths cover what the default program leaves at t_ZM (-33 mm, 0.25 m/s and -24 mm, 0.002 m/s; data/README.md);
// data/verification/boxes.toml, the boxes of `bumpless verify`, declares the same y0 and v0.
#pragma once

#include <optional>
#include <string>
#include <vector>

#include "bumpless/core/simulator.h"
#include "bumpless/identification/estimation.h"
#include "bumpless/optim/verifier.h"

namespace bumpless::commissioning {

inline constexpr double kResidualPositionHalfWidth = 0.05;  // |y0| bound of the boxes [m]
inline constexpr double kResidualVelocityHalfWidth = 0.5;   // |v0| bound of the boxes [m/s]
inline constexpr double kPeakGainForceError = 10.0;         // |e_F| bound of the kappa box [N]

/// A residual box and the force phases it verifies.
struct BenchResidualBox {
  ResidualModelKind model = ResidualModelKind::kSampled;
  std::vector<int> phases;   // force phases (0-based) whose dead zone it covers; empty: none
  std::vector<double> y_sp;  // their static positions [m], distinct, in program order
  optim::ResidualBox box;
};

struct BenchBoxes {
  /// The sampled model's boxes, then the paper model's, each in the order of the phases.
  std::vector<BenchResidualBox> residual;
  optim::PeakGainBox peak_gains;
};

/// "dead zone 1 (y_sp = 0.05 m)", "dead zones 1, 2 (y_sp = 0.05, 0.02 m)": which dead zones of
/// the program a box covers (1-based, as the reports number them); "y_start" without a phase.
std::string DescribePhases(const BenchResidualBox& box);

/// The boxes around `bench` (its model, or its plant when the controllers have none) for the
/// stiffness factors [-] (each > 0). With `valve_bandwidth` [Hz] (issue 17: the 95 % interval
/// of an identified bandwidth; the model's valve must have spool dynamics), M, b, eps_y and
/// eps_v are taken over the stiffness x bandwidth grid (optim::ResidualLoadHull,
/// TolerancesOverStiffness); without it, at the model's valve_bandwidth.
/// @throws std::invalid_argument naming the field (a factor <= 0, a bandwidth range not > 0 or
///         with a static valve, a model the sampled analysis cannot linearise).
BenchBoxes BoxesAroundBench(const Scenario& bench, const std::vector<double>& stiffness_factors,
                            const std::optional<optim::Range>& valve_bandwidth = std::nullopt);

/// The bandwidth range of the boxes for an identification: the 95 % interval of
/// valve_bandwidth (the robust one where available, else the covariance one) when it was free
/// and identifiable, with its lower end kept > 0; nullopt otherwise (nullptr included).
std::optional<optim::Range> IdentifiedValveBandwidth(
    const identification::IdentificationResult* identification);

}  // namespace bumpless::commissioning
