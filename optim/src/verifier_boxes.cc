// Boxes from a bench (verifier.h): the hull of the residual loads and the tightest tolerances
// over a stiffness range.
#include <algorithm>
#include <optional>
#include <string>
#include <string_view>
#include <vector>

#include "bumpless/core/dead_zone.h"
#include "bumpless/core/sampled_model.h"
#include "bumpless/core/validation.h"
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

// The plants of the grid: `samples` stiffnesses of k times `samples` valve bandwidths of
// `valve_bandwidth` (or plant.valve_bandwidth alone), checked with the caller's name.
std::vector<PlantParams> Grid(std::string_view caller, const PlantParams& plant, const Range& k,
                              int samples, const std::optional<Range>& valve_bandwidth) {
  RequireRange(caller, "k", k, 0.0, true, "N/m");
  std::vector<double> bandwidths = {plant.valve_bandwidth};
  if (valve_bandwidth) {
    RequireRange(caller, "valve_bandwidth", *valve_bandwidth, 0.0, true, "Hz");
    if (plant.valve == ValveModel::kStatic) {
      throw FieldError(std::string(caller) + ".valve_bandwidth",
                       "needs spool dynamics in plant.valve", "static");
    }
    bandwidths = Samples(*valve_bandwidth, samples);
  }
  std::vector<PlantParams> out;
  for (double ki : Samples(k, samples)) {
    for (double f : bandwidths) {
      PlantParams p = plant;
      p.k = ki;
      p.valve_bandwidth = f;
      out.push_back(p);
    }
  }
  return out;
}

}  // namespace

LoadHull ResidualLoadHull(const PlantParams& plant, const ControllerOptions& controller,
                          ResidualModelKind kind, const Range& k, double y_sp, int samples,
                          const std::optional<Range>& valve_bandwidth) {
  LoadHull hull;
  bool first = true;
  for (PlantParams p : Grid("ResidualLoadHull", plant, k, samples, valve_bandwidth)) {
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
                                           double F_tol, double eps_F, int samples,
                                           const std::optional<Range>& valve_bandwidth) {
  ResidualTolerances worst{kInf, kInf, eps_F};
  SwitchingOptions switching;
  switching.residual_model = kind;
  switching.F_tol = F_tol;
  switching.eps_F = eps_F;
  for (const PlantParams& p : Grid("TolerancesOverStiffness", plant, k, samples, valve_bandwidth)) {
    const ResidualTolerances t = PrepareAnalyticDeadZone(p, controller, switching, y_sp).tolerances;
    worst.eps_y = std::min(worst.eps_y, t.eps_y);
    worst.eps_v = std::min(worst.eps_v, t.eps_v);
  }
  return worst;
}

void DeriveResidualBox(ResidualBox& box, const PlantParams& plant,
                       const ControllerOptions& controller, const ResidualBoxDerivation& d) {
  if (d.load) {
    const LoadHull hull =
        ResidualLoadHull(plant, controller, d.model, box.k, d.y_sp, d.samples, d.valve_bandwidth);
    box.M = hull.M;
    box.b = hull.b;
  }
  if (d.tolerances) {
    const ResidualTolerances tol =
        TolerancesOverStiffness(plant, controller, d.model, box.k, d.y_sp, d.F_tol,
                                d.eps_F_reserved, d.samples, d.valve_bandwidth);
    box.eps_y = tol.eps_y;
    box.eps_v = tol.eps_v;
  }
}

}  // namespace bumpless::optim
