// Residual dynamics of the force loop and the convergence time T_res that sets the dead zone.
//
// DESIGN.md section 4 (it corrects the paper's eqs. 33-47). In the dead zone the force loop
// holds F_d = F0 and the uncontrolled mechanical part obeys, with x = (y - y_sp, v),
//
//   dx/dt = A x + B e_F,  A = [[0, 1], [-k/M, -b/M]],  B = (0, 1/M),  |e_F(t)| <= eps_F.
//
// (M, b) are the mechanical constants (the "paper" residual model) or (M_eff, b_eff) of the
// sampled force loop (the "sampled" model, sampled_model.h).
//
// Status: API declared, implementation in progress (issue 3).
#pragma once

#include <string>

namespace bumpless {

/// The second-order residual load [kg], [N s/m], [N/m]; requires M, b, k > 0.
struct ResidualLoad {
  double M = 0.0;  // (effective) mass [kg]
  double b = 0.0;  // (effective) viscous coefficient [N s/m]
  double k = 0.0;  // stiffness [N/m]
};

/// Convergence tolerances: |y - y_sp| <= eps_y [m], |v| <= eps_v [m/s], force bound eps_F [N].
struct ResidualTolerances {
  double eps_y = 0.0;  // [m]
  double eps_v = 0.0;  // [m/s]
  double eps_F = 0.0;  // [N]
};

/// Residual state at the start of the dead zone: y0 = y(t_ZM) - y_sp [m], v0 = v(t_ZM) [m/s].
struct ResidualState {
  double y0 = 0.0;  // [m]
  double v0 = 0.0;  // [m/s]
};

}  // namespace bumpless
