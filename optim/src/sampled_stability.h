// Discrete-time stability of the sampled closed loops, by linearisation of the code that runs.
//
// The sampled map over one control period Ts: u = law(x_k) held (zero-order hold, saturated),
// then Ts / h RK4 steps of PlantDerivative (the simulator's own integration). It is linearised
// by central differences about rest at y_sp (EquilibriumState of the plant), for
//   the force loop:    F_d = S dP at rest, dF_d = 0 (the dead zone's hold);
//   the position loop: y_d = y_sp, v_d = a_d = j_d = 0 (a static phase).
// Coordinates (y, v, dP, Sigma = p1 + p2). At rest u = 0, so the valve flows do not depend on
// Sigma to first order and Sigma does not feed back: the Jacobian is block triangular with the
// neutral eigenvalue 1 in the Sigma direction, and the poles of the loop are the eigenvalues of
// the (y, v, dP) block. With a controller model different from the plant the linearisation
// point is the plant's rest, not the loop's exact fixed point (an approximation).
//
// This is the tuner's check until the sampled-data residual model (core sampled_model.h) lands.
#pragma once

#include <array>
#include <complex>

#include "bumpless/core/simulator.h"

namespace bumpless::optim {

struct SampledLoopPoles {
  std::array<std::complex<double>, 3> poles;  // discrete poles z of the (y, v, dP) block [-]
  double spectral_radius = 0.0;               // max |z| [-]
};

/// Poles of the sampled force loop holding F0 at y_sp [m].
SampledLoopPoles ForceLoopPoles(const Scenario& scenario, double y_sp);
/// Poles of the sampled position loop holding y_sp [m].
SampledLoopPoles PositionLoopPoles(const Scenario& scenario, double y_sp);

/// The static position y_sp [m] of every force phase of the program, in order.
std::vector<double> ForcePhasePositions(const Program& program);

}  // namespace bumpless::optim
