#include "bumpless/commissioning/verification.h"

#include <algorithm>
#include <cmath>
#include <limits>
#include <string_view>
#include <utility>

#include <fmt/format.h>

#include "bumpless/commissioning/boxes.h"
#include "bumpless/optim/bounds_under_test.h"
#include "bumpless/optim/tuner.h"
#include "bumpless/core/program.h"
#include "bumpless/core/switch_floor.h"
#include "bumpless/core/thread_pool.h"

namespace bumpless::commissioning {
namespace {

constexpr double kNaN = std::numeric_limits<double>::quiet_NaN();

/// Switch-back peaks per force phase [N]; NaN for a phase without a switch back.
std::vector<double> SwitchBackPeaks(const SimulationResult& r, int phases) {
  std::vector<double> peaks(static_cast<std::size_t>(phases), kNaN);
  for (const SwitchEvent& e : r.switches) {
    if (e.to == Mode::kPosition && e.phase >= 0 && e.phase < phases) {
      peaks[static_cast<std::size_t>(e.phase)] = e.peak_force_deviation;
    }
  }
  return peaks;
}

/// Per force phase, the largest excess of a position-to-force switch's peak over its
/// hold-ripple floor [N] (bumpless/core/switch_floor.h, the rule compare, tune, verify and the
/// specification apply); NaN for a phase without a switch to force or with an incomplete window.
std::vector<double> ToForceExcesses(const SimulationResult& r, int phases) {
  std::vector<double> excess(static_cast<std::size_t>(phases), kNaN);
  std::vector<bool> unknown(excess.size(), false);
  for (const SwitchEvent& e : r.switches) {
    if (e.to != Mode::kForce || e.phase < 0 || e.phase >= phases) continue;
    const auto p = static_cast<std::size_t>(e.phase);
    if (!e.window_complete) unknown[p] = true;
    const double x = e.peak_force_deviation - e.hold_ripple_floor;
    if (std::isnan(excess[p]) || x > excess[p]) excess[p] = x;
  }
  for (std::size_t p = 0; p < excess.size(); ++p) {
    if (unknown[p]) excess[p] = kNaN;
  }
  return excess;
}

/// The case's stiffness, and its valve when it has spool dynamics (the check simulates it).
std::string FormatCase(const PlantParams& p) {
  if (p.valve == ValveModel::kStatic) return fmt::format("k = {:.6g} N/m", p.k);
  return fmt::format("k = {:.6g} N/m, {} valve f_v = {:.6g} Hz", p.k, ToString(p.valve),
                     p.valve_bandwidth);
}

std::string_view ModelLabel(ResidualModelKind kind) {
  return kind == ResidualModelKind::kSampled ? "sampled (M_eff, b_eff)" : "paper (M, b)";
}

VerificationRow RowOf(const optim::ConvergenceVerification& v, std::string_view model) {
  VerificationRow row;
  row.bound = "T_res closed form (corrected; the analytic dead zone)";
  row.residual_model = std::string(model);
  row.verdict = v.verdict;
  // The smaller relative margin of the two components, in the unit of the worst one.
  const bool position = v.worst.component == ResidualComponent::kPosition;
  row.margin = position ? v.margin_y : v.margin_v;
  row.margin_unit = position ? "m" : "m/s";
  row.worst_case = fmt::format(
      "k = {:.6g} N/m, M = {:.6g} kg, b = {:.6g} N s/m, y0 = {:.4g} m, "
      "v0 = {:.4g} m/s, tau = {:.4g} s",
      v.worst.load.k, v.worst.load.M, v.worst.load.b, v.worst.x0.y0, v.worst.x0.v0, v.worst.tau);
  row.starts = v.starts_total;
  row.converged = v.starts_converged;
  return row;
}

}  // namespace

std::vector<Scenario> StiffnessCases(const Scenario& scenario,
                                     const std::vector<double>& stiffness_factors) {
  optim::ScenarioGrid grid;  // frequency and amplitude x1: the program as it is
  for (double f : stiffness_factors) grid.stiffness.push_back(f * scenario.plant.k);
  return optim::BuildScenarioGrid(scenario, grid);
}

VerificationReport SimulationCheck(const VerificationInput& input) {
  VerificationReport report;
  report.method = kSimulationCheckMethod;
  const Scenario& base = input.scenario;
  const int phases = CountForcePhases(base.program);
  const std::vector<Scenario> cases = StiffnessCases(base, input.stiffness_factors);
  const std::vector<SimulationResult> runs = ParallelMap<SimulationResult>(
      cases.size(), input.threads, [&](std::size_t i) { return Simulate(cases[i], input.stop); });
  if (input.stop.stop_requested()) {
    report.cancelled = true;
    return report;
  }

  const double F_tol = base.switching.F_tol;
  const std::string model(ModelLabel(base.switching.residual_model));
  // One row per force phase and direction: the switch back by its peak, the switch to force by
  // its peak above its hold-ripple floor (switch_floor.h), each against F_tol on every case.
  std::vector<std::vector<double>> back(runs.size()), to_force(runs.size());
  for (std::size_t i = 0; i < runs.size(); ++i) {
    back[i] = SwitchBackPeaks(runs[i], phases);
    to_force[i] = ToForceExcesses(runs[i], phases);
  }
  const auto add_row = [&](std::string bound, const std::vector<std::vector<double>>& judged,
                           int p) {
    VerificationRow row;
    row.bound = std::move(bound);
    row.residual_model = model;
    row.margin_unit = std::string("N");  // (GCC 12: -Wrestrict false positive on a literal)
    row.margin = std::numeric_limits<double>::infinity();
    bool incomplete = false;
    for (std::size_t i = 0; i < runs.size(); ++i) {
      ++row.starts;
      const double value = judged[i][static_cast<std::size_t>(p)];
      if (!runs[i].ok() || !std::isfinite(value)) {
        incomplete = true;
        if (!std::isfinite(row.margin) && row.worst_case.empty()) {
          row.worst_case = FormatCase(cases[i].plant) + " (did not complete)";
        }
        continue;
      }
      ++row.converged;
      const double margin = F_tol - value;
      if (margin < row.margin) {
        row.margin = margin;
        row.worst_case = FormatCase(cases[i].plant);
      }
    }
    if (!std::isfinite(row.margin)) row.margin = kNaN;
    if (std::isfinite(row.margin) && row.margin < 0.0) {
      row.verdict = Verdict::kFalsified;
    } else if (incomplete || !std::isfinite(row.margin)) {
      row.verdict = Verdict::kInconclusive;
    } else {
      row.verdict = Verdict::kHolds;
    }
    report.rows.push_back(std::move(row));
  };
  for (int p = 0; p < phases; ++p) {
    add_row(fmt::format("dead zone {}: switch-back peak <= F_tol = {:.6g} N", p + 1, F_tol), back,
            p);
  }
  for (int p = 0; p < phases; ++p) {
    add_row(fmt::format("force phase {}: switch-to-force peak - hold-ripple floor {} <= F_tol = "
                        "{:.6g} N",
                        p + 1, kHoldRippleFloorFormula, F_tol),
            to_force, p);
  }
  return report;
}

VerificationReport IpoptVerification(const VerificationInput& input) {
  // The Ipopt verifier on the boxes around the identified load (boxes.h); then the peak gains;
  // then the simulation check, which realises the whole loop.
  VerificationReport report;
  report.method =
      "Ipopt verifier (optim/verifier.h): tries to break the corrected T_res bound and the peak "
      "gains kappa on boxes around the identified load (4 seeded starts each), then the "
      "simulation check: the realised switch-back peak of every dead zone, and every "
      "switch-to-force peak above its hold-ripple floor, against F_tol, at the load stiffnesses "
      "k_hat x verify_stiffness_factors";
  // An identified valve bandwidth: the boxes cover its 95 % interval (issue 17, deliver 5).
  const BenchBoxes boxes = BoxesAroundBench(input.scenario, input.stiffness_factors,
                                            IdentifiedValveBandwidth(input.identification));
  optim::VerifierOptions options;
  options.starts = 4;
  const auto cancelled = [&] {
    report.cancelled = input.stop.stop_requested();
    return report.cancelled;
  };
  // The corrected T_res bound, the first of `bumpless verify`'s list (bounds_under_test.h).
  const optim::ConvergenceBound corrected = optim::ConvergenceBoundsUnderTest(false).front().bound;
  for (const BenchResidualBox& r : boxes.residual) {
    if (cancelled()) return report;
    const optim::ConvergenceVerification v =
        optim::VerifyConvergenceBound(r.box, corrected, options);
    VerificationRow row = RowOf(v, ModelLabel(r.model));
    row.bound += ", " + DescribePhases(r);
    report.rows.push_back(std::move(row));
  }
  if (cancelled()) return report;
  const optim::PeakGainVerification g =
      optim::VerifyPeakGains(boxes.peak_gains, optim::ComputedPeakGainBound(), options);
  VerificationRow row;
  row.bound = "switch-back force transient <= kappa_y |y| + kappa_v |v| + kappa_F |e_F|";
  row.residual_model = "position error system (A_e)";
  row.verdict = g.verdict;
  row.margin = g.resimulated_margin;
  row.margin_unit = std::string("N");
  row.worst_case = fmt::format(
      "k = {:.6g} N/m, t = {:.4g} s, y = {:.4g} m, v = {:.4g} m/s, "
      "e_F = {:.4g} N",
      g.worst.k, g.worst.t, g.worst.y, g.worst.v, g.worst.e_F);
  row.starts = g.starts_total;
  row.converged = g.starts_converged;
  report.rows.push_back(std::move(row));

  if (cancelled()) return report;
  const VerificationReport simulated = SimulationCheck(input);
  for (const VerificationRow& r : simulated.rows) report.rows.push_back(r);
  report.cancelled = simulated.cancelled;
  return report;
}

Verifier DefaultVerifier() {
  return IpoptVerification;
}

}  // namespace bumpless::commissioning
