#include "bumpless/optim/simulation_check.h"

#include "bumpless/core/policy_comparison.h"
#include "bumpless/core/switch_floor.h"

#include <algorithm>
#include <cmath>
#include <span>
#include <stdexcept>
#include <string>
#include <variant>

namespace bumpless::optim {

namespace {
// The check reads the result's switches and dead zones only: the logged rows are dropped (a
// held series is 13 columns of 8 bytes per control sample, reserved and filled for nothing).
class DiscardingSink final : public SampleSink {
 public:
  void Headers(std::span<const std::string>) override {}
  void Append(std::span<const double>) override {}
};
}  // namespace

std::vector<SimulationCheckRow> CheckAgainstSimulation(const SimulationCheckOptions& options) {
  Validate(options.scenario);
  if (options.k.empty() || options.zeta.empty() || options.models.empty()) {
    throw std::invalid_argument("simulation_check: k, zeta and models must not be empty");
  }
  for (double k : options.k) {
    if (!(k > 0.0) || !std::isfinite(k)) {
      throw std::invalid_argument("simulation_check.k: must be finite numbers > 0 N/m (got " +
                                  std::to_string(k) + ")");
    }
  }
  for (double z : options.zeta) {
    if (!(z > 0.0) || !std::isfinite(z)) {
      throw std::invalid_argument("simulation_check.zeta: must be finite numbers > 0 (got " +
                                  std::to_string(z) + ")");
    }
  }
  std::vector<SimulationCheckRow> rows;
  const double k_ref = options.scenario.plant.k;
  DiscardingSink sink;
  for (double k : options.k) {
    for (double zeta : options.zeta) {
      Scenario bench = options.scenario;
      bench.model.reset();
      bench.plant.k = k;
      bench.plant.b = 2.0 * zeta * std::sqrt(k * bench.plant.M);
      bench.switching.policy = SwitchPolicy::kAnalytic;
      bench.switching.residual_model = options.models.front();
      const double amplitude_scale = k / k_ref;
      for (Segment& seg : bench.program.segments) {
        if (auto* f = std::get_if<ForceSineSegment>(&seg)) f->amplitude *= amplitude_scale;
      }
      // The run up to its first dead zone's decision does not depend on the residual model:
      // simulated once, then continued from a copy (a checkpoint) for each model. Every run is
      // the one Simulate would give, bit for bit; about a quarter of the check's plant steps.
      Simulation prefix(bench, &sink);
      prefix.RunUntilDeadZone(0);
      for (ResidualModelKind model : options.models) {
        Scenario s = bench;
        s.switching.residual_model = model;
        SimulationCheckRow row;
        row.k = k;
        row.zeta = zeta;
        row.b = s.plant.b;
        row.model = model;
        row.amplitude_scale = amplitude_scale;
        row.F_tol = s.switching.F_tol;
        Simulation run = prefix;
        run.SetResidualModel(model);
        run.Run();
        const SimulationResult r = std::move(run).Finish();
        row.status = r.status;
        row.message = r.message;
        for (const DeadZoneDecision& d : r.dead_zones) {
          row.widths.push_back(d.width);
          row.all_feasible = row.all_feasible && d.feasible;
        }
        const std::optional<SwitchPeaks> back = WorstSwitch(r.switches, Mode::kPosition);
        const std::optional<SwitchPeaks> to_force = WorstSwitch(r.switches, Mode::kForce);
        const std::optional<ToForceExcess> excess = WorstToForceExcess(r);
        row.measured = r.ok() && back && to_force && excess;
        if (row.measured) {
          row.peak = back->force_deviation;
          row.peak_to_force = to_force->force_deviation;
          row.excess_switch = excess->index;
          row.excess_switch_peak = excess->peak;
          row.floor_to_force = excess->floor;
          row.excess_to_force = excess->excess;
        }
        rows.push_back(std::move(row));
      }
    }
  }
  return rows;
}

}  // namespace bumpless::optim
