#include "bumpless/core/policy_comparison.h"

#include <algorithm>

namespace bumpless {
namespace {

PolicyRun Run(const Scenario& base, std::string name, const SwitchingOptions& switching) {
  Scenario s = base;
  s.switching = switching;
  const SimulationResult r = Simulate(s);
  PolicyRun run;
  run.name = std::move(name);
  run.switching = switching;
  run.status = r.status;
  run.message = r.message;
  run.cycle_time = r.series.rows() > 0 ? r.series.column("t").back() : 0.0;
  for (const SwitchEvent& e : r.switches) {
    if (e.to != Mode::kPosition) continue;
    run.peak_force_deviation = std::max(run.peak_force_deviation, e.peak_force_deviation);
    run.peak_velocity = std::max(run.peak_velocity, e.peak_velocity);
    run.acceleration_jump = std::max(run.acceleration_jump, e.acceleration_jump);
  }
  for (const DeadZoneDecision& d : r.dead_zones) {
    run.dead_zone += d.width;
    run.all_feasible = run.all_feasible && d.feasible;
  }
  run.switches = r.switches;
  return run;
}

}  // namespace

std::vector<PolicyRun> ComparePolicies(const Scenario& base,
                                       const PolicyComparisonOptions& options) {
  Validate(base);
  std::vector<PolicyRun> runs;
  SwitchingOptions o = base.switching;
  o.policy = SwitchPolicy::kNaive;
  runs.push_back(Run(base, "naive", o));
  o.policy = SwitchPolicy::kHysteresis;
  runs.push_back(Run(base, "hysteresis", o));
  o.policy = SwitchPolicy::kFixed;
  runs.push_back(Run(base, "fixed", o));
  o.policy = SwitchPolicy::kAnalytic;
  o.residual_model = ResidualModelKind::kPaper;
  runs.push_back(Run(base, "analytic-paper", o));
  o.residual_model = ResidualModelKind::kSampled;
  runs.push_back(Run(base, "analytic", o));
  if (options.tuned_widths) {
    o.policy = SwitchPolicy::kSupplied;
    o.supplied_widths = *options.tuned_widths;
    runs.push_back(Run(base, "tuned", o));
  }
  return runs;
}

}  // namespace bumpless
