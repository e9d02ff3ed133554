// Private: the force side of the equation-error method consistent with the zero-order-hold
// sampling (equation_error.cc).
//
// Why. The second difference of position samples is a weighted average of the acceleration
// over two sampling intervals (the hat function, h = dt):
//
//   (y_{i+1} - 2 y_i + y_{i-1}) / h^2 = (1 / h^2) int_{-h}^{h} (h - |tau|) a(t_i + tau) dtau,
//
// while the pressures, and so F = S (p1 - p2), are point samples. In a 1 kHz loop with a
// ZOH valve command and the 250 Hz hydraulic mode (a quarter period per sample), the force
// between samples is not what its samples say: every step of u changes the pressure rates, and
// the force rings at the hydraulic frequency within each interval. The point samples then
// under-represent the interval average systematically (measured on the project's noise-free
// closed loop: M -22 % with the sample-average kernel (1, 4, 1) / 6 of differentiator.h).
//
// What. The same hat average of the force, from its samples and its one-sided rates at the
// samples. On each interval [t_i, t_{i+1}] (s = (t - t_i) / h) the valve command is constant and
// the force is smooth; write
//
//   int_0^1 (1 - s) F ds = a0 F_i + a1 F_{i+1} + h (b0 dF_i+ + b1 dF_{i+1}-)           (*)
//
// with dF_i+ the rate just after t_i (under u_i) and dF_{i+1}- just before t_{i+1} (still under
// u_i). The weights are chosen exact for F in span{1, s, cos(x s), sin(x s)}, x = w_h h, with the
// hydraulic natural frequency w_h^2 = (k + Kh) / M, Kh = beta S^2 (1/V1 + 1/V2) at y_i
// (HydraulicNaturalFrequency, plant.h): the force inside an interval is its slow part plus the
// hydraulic ringing (F'' = -w_h^2 (F - F_slow) + slow terms). The four conditions, with I_c = (1 - cos x) / x^2 and I_s = 1/x - sin x / x^2,
//
//   a0 + a1 = 1/2,  a1 + b0 + b1 = 1/6,
//   a0 + a1 cos x - b1 x sin x = I_c,  a1 sin x + b0 x + b1 x cos x = I_s,
//
// are solved per sample (HatWeights); as x -> 0 they tend to the cubic Hermite weights
// (7/20, 3/20, 1/20, -1/30) used below x = 0.05. The left interval is the mirror image
// (F_{i-1}, rates -dF_i-, -dF_{i-1}+), and the hat average is the sum of both halves:
//
//   Fbar_i = a0 (2 F_i) + a1 (F_{i-1} + F_{i+1}) + h [b0 (dF_i+ - dF_i-) + b1 (dF_{i+1}- - dF_{i-1}+)]
//
// Only the hydraulic rates enter: dF = S (dp1/dt - dp2/dt) from PlantDerivative (plant.h) at the
// logged (y, p1, p2), the smoothed velocity and the held command, with the bench's beta, V0,
// S, ra, pP, pT; M enters only through x (the stage-1 estimate, one refinement). Measured by
// tests/identification/sampled_force_test.cc on the noise-free, friction-free closed loop of the
// commissioning run (1 kHz ZOH loop logged at every step, the true ra): M 5.8987 kg against
// 5.9 kg (-0.02 %); the kernel (1, 4, 1) / 6 gives 4.631 kg (-21.5 %). With the bench's nominal
// ra (10 % above the plant's) in the rates: M +0.44 % (`bumpless identify --method
// equation-error --zoh` on data/logs/rig.toml simulated without noise).
//
// Needs u, p1, p2 and a static valve (with spool dynamics the rates do not jump at the
// samples, and the spool state is not logged), and u held over each logged interval (a
// controller at the log rate): opt-in, EquationErrorOptions::zoh_force (identify --zoh). With a
// faster loop logged at a lower rate the rate jumps are not at the samples and the average is
// wrong (measured: M +21 % on the 10 kHz loop logged at 1 kHz of equation_error_test, where the
// kernel (1, 4, 1) / 6 of differentiator.h is right).
//
// Noise: this removes the sampled-data bias, not the errors-in-variables one. With the
// project's sensor noise (1 um, 0.1 bar) the Savitzky-Golay second difference carries noise
// that attenuates M, and noise fed back through the controller correlates the force with the
// motion (measured on data/logs/rig.toml, tests/identification/sampled_force_test.cc and the
// REPORT of issue 16): multiple shooting is the estimator for noisy closed-loop logs.
#pragma once

#include <array>
#include <cstddef>
#include <vector>

#include "bumpless/core/params.h"
#include "bumpless/identification/log.h"

namespace bumpless::identification::internal {

/// (a0, a1, b0, b1) of (*) for x = w_h h >= 0.
std::array<double, 4> HatWeights(double x);

/// Whether the log and the bench allow the ZOH-consistent force average.
bool CanAverageForce(const Log& log, const PlantParams& bench);

/// Fbar_i for i in [first + 1, last - 1) (0 elsewhere): F the force samples [N], v the
/// velocity at the samples [m/s] (valid on [first, last)), `bench` with the current M and k for
/// w_h [kg, N/m].
std::vector<double> ZohForceAverage(const PlantParams& bench, const Log& log,
                                    const std::vector<double>& F, const std::vector<double>& v,
                                    std::size_t first, std::size_t last);

}  // namespace bumpless::identification::internal
