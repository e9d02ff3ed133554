// Boxes from a bench (verifier.h): the hull of the residual loads and the tightest tolerances
// over a stiffness range.
#include <algorithm>
#include <vector>

#include "bumpless/core/dead_zone.h"
#include "bumpless/core/sampled_model.h"
#include "bumpless/optim/verifier.h"
#include "verifier_common.h"

namespace bumpless::optim {

using detail::kInf;
using detail::RequireRange;

// ---------------------------------------------------------------------------------------------
// Boxes from a bench.

namespace {

std::vector<double> Samples(const Range& k, int samples) {
  if (k.lo == k.hi || samples < 2) return {k.lo};
  std::vector<double> out;
  for (int i = 0; i < samples; ++i) {
    out.push_back(k.lo + (k.hi - k.lo) * i / (samples - 1.0));
  }
  out.back() = k.hi;
  return out;
}

void Extend(Range& r, double x, bool first) {
  if (first) {
    r = {x, x};
  } else {
    r.lo = std::min(r.lo, x);
    r.hi = std::max(r.hi, x);
  }
}

}  // namespace

LoadHull ResidualLoadHull(const PlantParams& plant, const ControllerOptions& controller,
                          ResidualModelKind kind, const Range& k, double y_sp, int samples) {
  RequireRange("ResidualLoadHull", "k", k, 0.0, true, "N/m");
  LoadHull hull;
  bool first = true;
  for (double ki : Samples(k, samples)) {
    PlantParams p = plant;
    p.k = ki;
    p.F_C = p.F_S = 0.0;  // linearised without the friction, as the dead zone is (dead_zone.h)
    const ResidualLoad load = kind == ResidualModelKind::kPaper
                                  ? PaperResidualLoad(p)
                                  : AnalyseSampledForceLoop(p, p, controller, y_sp).load;
    Extend(hull.M, load.M, first);
    Extend(hull.b, load.b, first);
    first = false;
  }
  return hull;
}

ResidualTolerances TolerancesOverStiffness(const PlantParams& plant,
                                           const ControllerOptions& controller,
                                           ResidualModelKind kind, const Range& k, double y_sp,
                                           double F_tol, double eps_F, int samples) {
  RequireRange("TolerancesOverStiffness", "k", k, 0.0, true, "N/m");
  ResidualTolerances worst{kInf, kInf, eps_F};
  SwitchingOptions switching;
  switching.residual_model = kind;
  switching.F_tol = F_tol;
  switching.eps_F = eps_F;
  for (double ki : Samples(k, samples)) {
    PlantParams p = plant;
    p.k = ki;
    const ResidualTolerances t = PrepareAnalyticDeadZone(p, controller, switching, y_sp).tolerances;
    worst.eps_y = std::min(worst.eps_y, t.eps_y);
    worst.eps_v = std::min(worst.eps_v, t.eps_v);
  }
  return worst;
}

}  // namespace bumpless::optim
