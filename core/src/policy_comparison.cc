#include "bumpless/core/policy_comparison.h"

#include <algorithm>
#include <cmath>
#include <span>
#include <string>
#include <utility>

#include "bumpless/core/thread_pool.h"
#include "bumpless/core/validation.h"

namespace bumpless {
namespace {

/// Drops the rows: the comparison needs the metrics only.
class DiscardingSink final : public SampleSink {
 public:
  void Headers(std::span<const std::string>) override {}
  void Append(std::span<const double>) override {}
};

PolicyRun Run(const Scenario& base, const std::string& name, const SwitchingOptions& switching,
              const std::optional<SwitchTraceOptions>& traces, std::stop_token stop) {
  Scenario s = base;
  s.switching = switching;
  PolicyRun run;
  SimulationResult r;
  if (traces) {
    SwitchTraceSink sink(s, *traces);
    r = Simulate(s, sink, std::move(stop));
    run.traces = sink.TakeTraces();
    MatchTracesToSwitches(run.traces, r.switches, s.controller.Ts * s.simulation.decimation);
    run.traces_omitted = sink.omitted();
  } else {
    DiscardingSink sink;
    r = Simulate(s, sink, std::move(stop));
  }
  run.name = name;
  run.switching = switching;
  run.status = r.status;
  run.message = r.message;
  run.cycle_time = r.samples > 0 ? r.t_last : 0.0;
  run.move_peak_jerk = r.move_peak_jerk;
  bool feasible = true;
  for (const DeadZoneDecision& d : r.dead_zones) {
    run.dead_zone += d.width;
    feasible = feasible && d.feasible;
    run.residual_rests = run.residual_rests && d.residual_as_predicted;
  }
  if (r.ok()) {
    run.switch_back = WorstSwitch(r.switches, Mode::kPosition);
    run.switch_to_force = WorstSwitch(r.switches, Mode::kForce);
    if (const std::optional<ToForceExcess> x = WorstToForceExcess(r)) {
      run.switch_to_force_floor = x->floor;
      run.switch_to_force_excess = x->excess;
      if (x->count > 0) {
        run.switch_to_force_excess_index = x->index;
        run.switch_to_force_excess_peak = x->peak;
      }
    }
    run.all_feasible = feasible;
  }
  run.switches = r.switches;
  return run;
}

}  // namespace

std::optional<double> PolicyRun::peak_force_deviation() const {
  if (!switch_back || !switch_to_force) return std::nullopt;
  return std::max(switch_back->force_deviation, switch_to_force->force_deviation);
}

bool PolicyRun::WithinTolerance(double F_tol) const {
  return status == SimulationStatus::kCompleted && residual_rests && model_within_margin &&
         switch_back && switch_to_force_excess && switch_back->force_deviation <= F_tol &&
         *switch_to_force_excess <= F_tol;
}

std::vector<PhaseFriction> AnalysePhaseFriction(const Scenario& s) {
  std::vector<PhaseFriction> out;
  const PlantParams& model = s.model ? *s.model : s.plant;
  const std::vector<double> y_sp = ForcePhasePositions(s.program);
  for (std::size_t i = 0; i < y_sp.size(); ++i) {
    out.push_back(
        {static_cast<int>(i), y_sp[i],
         AnalyseResidualFriction(s.plant, model, s.controller, y_sp[i], s.switching.eps_F)});
  }
  return out;
}

void Validate(const PolicyComparisonOptions& options, const Scenario& base) {
  if (options.threads < 0 || options.threads > MaxThreads()) {
    throw FieldError("compare.threads",
                     "must be in [0, " + std::to_string(MaxThreads()) +
                         "] (0: all cores; at most " + std::to_string(kMaxThreadsPerCore) +
                         " per core)",
                     std::to_string(options.threads));
  }
  if (options.traces) Validate(*options.traces, "compare.traces");
  const int phases = CountForcePhases(base.program);
  for (const auto& [widths, field] : {std::pair{&options.tuned_widths, "compare.tuned_widths"},
                                      std::pair{&options.robust_widths, "compare.robust_widths"}}) {
    if (!*widths) continue;
    const std::vector<double>& w = **widths;
    if (static_cast<int>(w.size()) != phases) {
      throw FieldError(field,
                       "must have one width per force phase (" + std::to_string(phases) + ")",
                       std::to_string(w.size()));
    }
    for (std::size_t i = 0; i < w.size(); ++i) {
      if (!(w[i] >= 0.0) || !std::isfinite(w[i])) {
        throw FieldError(std::string(field) + "[" + std::to_string(i) + "]",
                         "must be a finite width >= 0 s", FieldValueText(w[i]));
      }
    }
  }
}

std::vector<PolicyRun> ComparePolicies(const Scenario& base, const PolicyComparisonOptions& options,
                                       ModelMarginCheck* margin) {
  Validate(base, SeriesStorage::kStreamed);  // the runs stream their rows (Run)
  Validate(options, base);
  // The model against the force loop's margin, before the runs: outside it, no policy claims
  // F_tol.
  ModelMarginCheck check = CheckModelMargin(base);
  std::vector<std::pair<std::string, SwitchingOptions>> policies;
  SwitchingOptions o = base.switching;
  o.policy = SwitchPolicy::kNaive;
  policies.emplace_back("naive", o);
  o.policy = SwitchPolicy::kHysteresis;
  policies.emplace_back("hysteresis", o);
  o.policy = SwitchPolicy::kFixed;
  policies.emplace_back("fixed", o);
  o.policy = SwitchPolicy::kAnalytic;
  o.residual_model = ResidualModelKind::kPaper;
  policies.emplace_back("analytic-paper", o);
  o.residual_model = ResidualModelKind::kSampled;
  policies.emplace_back("analytic", o);
  o.policy = SwitchPolicy::kReinitialised;
  policies.emplace_back("reinitialised", o);
  if (options.tuned_widths) {
    o.policy = SwitchPolicy::kSupplied;
    o.supplied_widths = *options.tuned_widths;
    policies.emplace_back("tuned", o);
  }
  if (options.robust_widths) {
    o.policy = SwitchPolicy::kSupplied;
    o.supplied_widths = *options.robust_widths;
    policies.emplace_back("robust", o);
  }
  // One run per policy, each in its own slot (in the order above, whatever the thread count).
  std::vector<PolicyRun> runs =
      ParallelMap<PolicyRun>(policies.size(), options.threads, [&](std::size_t i) {
        return Run(base, policies[i].first, policies[i].second, options.traces, options.stop);
      });
  // Where the analysis says the residual motion does not come to rest, no policy claims F_tol.
  bool rests = true;
  for (const PhaseFriction& f : AnalysePhaseFriction(base))
    rests = rests && ComesToRest(f.analysis.rest);
  for (PolicyRun& r : runs) {
    r.residual_rests = r.residual_rests && rests;
    r.model_within_margin = check.inside;
  }
  if (margin != nullptr) *margin = std::move(check);
  return runs;
}

}  // namespace bumpless
