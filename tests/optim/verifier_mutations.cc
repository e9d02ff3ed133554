#include "verifier_mutations.h"

#include <algorithm>
#include <cmath>
#include <limits>

#include <boost/math/special_functions/lambert_w.hpp>

namespace bumpless::optim::testing {
namespace {

double Crossing(double a, double c, double sigma, double delta, LambertBranch branch) {
  if (!(delta > 0.0)) return std::numeric_limits<double>::infinity();
  if (c <= 0.0) return a > delta ? std::log(a / delta) / sigma : 0.0;
  const double ratio = sigma * a / c;
  const double peak = ratio >= 1.0 ? a : c / sigma * std::exp(ratio - 1.0);
  if (peak <= delta) return 0.0;
  const double arg = -(sigma * delta / c) * std::exp(-ratio);
  const double w =
      branch == LambertBranch::kWm1 ? boost::math::lambert_wm1(arg) : boost::math::lambert_w0(arg);
  return std::max(0.0, -w / sigma - a / c);
}

}  // namespace

ConvergenceBound DoubleRootLambertBound(LambertBranch branch) {
  return [branch](const ResidualLoad& load, const ResidualTolerances& tol,
                  const ResidualState& x0) {
    if (ClassifyRoots(load) != RootCase::kDouble) {
      return CorrectedClosedFormBound()(load, tol, x0);
    }
    const ImpulseGains g = ImpulseResponseL1(load);
    const double sigma = load.b / (2.0 * load.M);
    const double y0 = std::abs(x0.y0), v0 = std::abs(x0.v0);
    const double T1 = Crossing(y0, sigma * y0 + v0, sigma, tol.eps_y - tol.eps_F * g.G_y, branch);
    const double T2 =
        Crossing(v0, sigma * v0 + sigma * sigma * y0, sigma, tol.eps_v - tol.eps_F * g.G_v, branch);
    return std::max(T1, T2);
  };
}

}  // namespace bumpless::optim::testing
