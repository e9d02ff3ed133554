// The bounds under test (verifier.h): the corrected closed form, the paper's printed case 1 and
// a scaled bound (the mutations), and the computed peak gains.
#include <algorithm>
#include <cmath>
#include <utility>

#include "bumpless/core/dead_zone.h"
#include "bumpless/optim/verifier.h"

namespace bumpless::optim {

// ---------------------------------------------------------------------------------------------
// Bounds.

ConvergenceBound CorrectedClosedFormBound() {
  return [](const ResidualLoad& load, const ResidualTolerances& tol, const ResidualState& x0) {
    AnalyticDeadZoneModel m;
    m.load = load;
    m.tolerances = tol;
    m.slow_projection.setZero();
    m.slow_projection.leftCols<2>().setIdentity();
    return ComputeAnalyticDeadZone(m, x0.y0, x0.v0, 0.0).width;
  };
}

ConvergenceBound PaperPrintedCaseOneBound() {
  return [](const ResidualLoad& load, const ResidualTolerances& tol, const ResidualState& x0) {
    if (ClassifyRoots(load) != RootCase::kComplex) {
      return CorrectedClosedFormBound()(load, tol, x0);
    }
    const double sigma = load.b / (2.0 * load.M);  // |d|
    const double wn = std::sqrt(load.k / load.M);  // |lambda|
    const double wd = std::sqrt(wn * wn - sigma * sigma);
    const double abs_gamma = 1.0 / (2.0 * wd);  // |1 / (lambda_2 - lambda_1)|
    const double q = 2.0 * tol.eps_F / (load.M * sigma * abs_gamma);
    const double y0 = std::abs(x0.y0), v0 = std::abs(x0.v0);
    const double phi1 = q - 2.0 * y0 * wn / abs_gamma - 2.0 * v0 / abs_gamma;
    const double T1 = -std::log(std::abs((tol.eps_y - q) / phi1)) / sigma;
    const double phi2 = q * wn - 2.0 * wn * wn * y0 / abs_gamma - 2.0 * wn * v0 / abs_gamma;
    const double T2 = -std::log(std::abs((tol.eps_v - q * wn) / phi2)) / sigma;
    return std::max({0.0, T1, T2});
  };
}

ConvergenceBound ScaledBound(ConvergenceBound bound, double factor) {
  return [bound = std::move(bound), factor](const ResidualLoad& load, const ResidualTolerances& tol,
                                            const ResidualState& x0) {
    return bound(load, tol, x0) * factor;
  };
}

PeakGainBound ComputedPeakGainBound() {
  return [](const PlantParams& plant, const PositionGains& gains) {
    return ComputePeakGains(plant, gains);
  };
}

}  // namespace bumpless::optim
