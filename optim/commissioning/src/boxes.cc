#include "bumpless/commissioning/boxes.h"

#include <algorithm>
#include <stdexcept>
#include <string>
#include <utility>
#include <vector>

#include <fmt/format.h>
#include <fmt/ranges.h>

#include "bumpless/core/program.h"

namespace bumpless::commissioning {

std::optional<optim::Range> IdentifiedValveBandwidth(
    const identification::IdentificationResult* identification) {
  if (identification == nullptr) return std::nullopt;
  for (const identification::ParameterEstimate& p : identification->parameters) {
    if (p.name != "valve_bandwidth" || !p.free || !p.identifiable || p.at_bound) continue;
    const bool robust = p.has_robust() && p.windows_agree;
    optim::Range r{robust ? p.robust_ci_lower : p.ci_lower,
                   robust ? p.robust_ci_upper : p.ci_upper};
    r.lo = std::max(r.lo, 0.5 * p.value);  // an interval reaching 0 Hz: kept > 0
    r.lo = std::min(r.lo, p.value);
    r.hi = std::max(r.hi, p.value);
    return r;
  }
  return std::nullopt;
}

std::string DescribePhases(const BenchResidualBox& box) {
  std::vector<int> numbers;
  for (int p : box.phases) numbers.push_back(p + 1);
  const std::string zones = box.phases.empty()
                                ? "y_start"
                                : fmt::format("dead zone{} {}", box.phases.size() > 1 ? "s" : "",
                                              fmt::join(numbers, ", "));
  return fmt::format("{} (y_sp = {:.6g} m)", zones, fmt::join(box.y_sp, ", "));
}

BenchBoxes BoxesAroundBench(const Scenario& bench, const std::vector<double>& stiffness_factors,
                            const std::optional<optim::Range>& valve_bandwidth) {
  const PlantParams model = bench.model.value_or(bench.plant);
  double lo = 1.0, hi = 1.0;
  for (std::size_t i = 0; i < stiffness_factors.size(); ++i) {
    const double f = stiffness_factors[i];
    if (!(f > 0.0)) {
      throw std::invalid_argument(
          fmt::format("verify_stiffness_factors[{}]: must be > 0 (got {})", i, f));
    }
    lo = std::min(lo, f);
    hi = std::max(hi, f);
  }
  const optim::Range k{model.k * lo, model.k * hi};
  const std::vector<double> positions = ForcePhasePositions(bench.program);
  const double F_tol = bench.switching.F_tol;
  const double eps_F = bench.switching.eps_F;

  BenchBoxes boxes;
  for (ResidualModelKind kind : {ResidualModelKind::kSampled, ResidualModelKind::kPaper}) {
    const std::size_t first_of_kind = boxes.residual.size();
    // Every force phase's position; y_start when the program has none.
    const std::size_t phases = std::max<std::size_t>(positions.size(), 1);
    for (std::size_t p = 0; p < phases; ++p) {
      const double y_sp = positions.empty() ? bench.program.y_start : positions[p];
      optim::ResidualBox box;
      box.k = k;
      box.y0 = {-kResidualPositionHalfWidth, kResidualPositionHalfWidth};
      box.v0 = {-kResidualVelocityHalfWidth, kResidualVelocityHalfWidth};
      box.eps_F = {0.0, eps_F};
      optim::ResidualBoxDerivation derive;
      derive.model = kind;
      derive.y_sp = y_sp;
      derive.F_tol = F_tol;
      derive.eps_F_reserved = eps_F;  // the box's largest force error
      derive.valve_bandwidth = valve_bandwidth;
      optim::DeriveResidualBox(box, model, bench.controller, derive);
      // The same box as one of this model's already derived: it covers this phase too.
      BenchResidualBox* same = nullptr;
      for (std::size_t i = first_of_kind; i < boxes.residual.size(); ++i) {
        const optim::ResidualBox& b = boxes.residual[i].box;
        if (b.M.lo == box.M.lo && b.M.hi == box.M.hi && b.b.lo == box.b.lo && b.b.hi == box.b.hi &&
            b.eps_y == box.eps_y && b.eps_v == box.eps_v) {
          same = &boxes.residual[i];
        }
      }
      if (same == nullptr) {
        boxes.residual.push_back({kind, {}, {}, std::move(box)});
        same = &boxes.residual.back();
      }
      if (!positions.empty()) same->phases.push_back(static_cast<int>(p));
      if (std::find(same->y_sp.begin(), same->y_sp.end(), y_sp) == same->y_sp.end()) {
        same->y_sp.push_back(y_sp);
      }
    }
    for (std::size_t i = first_of_kind; i < boxes.residual.size(); ++i) {
      BenchResidualBox& r = boxes.residual[i];
      r.box.name = fmt::format("{}, {} model, {}",
                               valve_bandwidth ? "identified load and valve" : "identified load",
                               ToString(kind), DescribePhases(r));
    }
  }
  optim::PeakGainBox& peak = boxes.peak_gains;
  peak.name = "identified load, position loop";
  peak.plant = model;
  peak.gains = bench.controller.position;
  peak.k = k;
  peak.y = {-kResidualPositionHalfWidth, kResidualPositionHalfWidth};
  peak.v = {-kResidualVelocityHalfWidth, kResidualVelocityHalfWidth};
  peak.e_F = {-kPeakGainForceError, kPeakGainForceError};
  return boxes;
}

}  // namespace bumpless::commissioning
