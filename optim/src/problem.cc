#include "problem.h"

#include "bumpless/core/dead_zone.h"
#include "bumpless/core/switch_floor.h"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <functional>
#include <limits>
#include <map>
#include <sstream>
#include <variant>

namespace bumpless::optim {
namespace {

constexpr double kInf = std::numeric_limits<double>::infinity();
// Stand-ins for a non-finite objective or constraint, so that NLopt's arithmetic stays finite.
constexpr double kBadObjective = 1e6;   // [s]
constexpr double kBadConstraint = 1e3;  // [-]
// Normalisation of the stability constraint: (rho - rho_max) / kRadiusScale, so that a pole 1 %
// outside the limit counts like a 100 % force-peak excess.
constexpr double kRadiusScale = 0.01;
// Floor of the peak and |u| in the logarithmic constraints [N] / [V].
constexpr double kTinyPeak = 1e-9;
// Log decimation of the width search's simulations: its verdict uses the switch metrics, which
// are computed at every control instant, never the log; a sparse log keeps checkpoints small.
constexpr int kSearchDecimation = 1000;
// Grid widths the scan evaluates at once (in parallel for a single scenario). Fixed, so that the
// search does the same simulations whatever the thread count.
constexpr int kScanBatch = 4;
// The model-margin constraint's scan goes this factor past the requirement and stops there
// (ModelMarginOptions::upper_reach), so that the constraint keeps a slope of ln 1.5 = 0.41 for
// COBYLA above the requirement at a fraction of the whole scan's cost: on the repro's b target
// (required 1.977, tests/apps/model_margin_cli_test.cc) 20 predictions instead of 83 at K_f =
// 1000 1/s and 33 instead of 119 at 3000 1/s (ModelMargin::evaluations, measured) [1].
constexpr double kMarginReach = 1.5;

Scenario WithGains(Scenario s, const ControllerOptions& c) {
  s.controller.position = c.position;
  s.controller.force = c.force;
  return s;
}

bool SameGains(const PositionGains& a, const PositionGains& b) {
  return a.c1 == b.c1 && a.c2 == b.c2 && a.c3 == b.c3 && a.valve_lead == b.valve_lead;
}

// The switch back of `phase` in a result, or nullptr.
const SwitchEvent* SwitchBack(const SimulationResult& r, int phase) {
  for (const SwitchEvent& e : r.switches) {
    if (e.phase == phase && e.to == Mode::kPosition) return &e;
  }
  return nullptr;
}

std::string Short(double v) {
  std::ostringstream s;
  s.precision(4);
  s << v;
  return s.str();
}

double Finite(double v, double stand_in) {
  return std::isfinite(v) ? v : stand_in;
}

double& LoadParameter(PlantParams& p, const std::string& name) {
  if (name == "k") return p.k;
  if (name == "M") return p.M;
  return p.b;
}

bool SameCycles(const std::vector<ForceCycle>& a, const std::vector<ForceCycle>& b) {
  if (a.size() != b.size()) return false;
  for (std::size_t i = 0; i < a.size(); ++i) {
    if (a[i].y_sp != b[i].y_sp || a[i].amplitude != b[i].amplitude ||
        a[i].frequency != b[i].frequency)
      return false;
  }
  return true;
}

bool SameModel(const PlantParams& a, const PlantParams& b) {
  std::vector<double> values;
  PlantParams x = a, y = b;
  ForEachField(x, [&](std::string_view, double& v, std::string_view) { values.push_back(v); });
  std::size_t i = 0;
  bool same = x.valve == y.valve;
  ForEachField(
      y, [&](std::string_view, double& v, std::string_view) { same = same && v == values[i++]; });
  return same;
}

}  // namespace

std::vector<MarginTarget> MarginTargets(const Scenario& base, const std::vector<Scenario>& grid,
                                        double safety) {
  std::vector<MarginTarget> out;
  const auto add = [&](const Scenario& sc, int index) {
    const std::vector<ForceCycle> cycles = ProgramForceCycles(sc.program);
    if (cycles.empty()) return;
    PlantParams plant = sc.plant;
    const PlantParams model = sc.model.value_or(sc.plant);
    for (const char* name : {"b", "k", "M"}) {
      PlantParams m = model;
      const double p = LoadParameter(plant, name), q = LoadParameter(m, name);
      // Exact: nothing to judge. About a model value <= 0 there is no ratio margin: the check
      // after the search (CheckModelMargin) calls that outside, so the tuning is not trusted.
      if (p == q || !(q > 0.0)) continue;
      MarginTarget t;
      t.report.scenario = index;
      t.report.stiffness = model.k;
      t.report.parameter = name;
      t.report.plant = p;
      t.report.model = q;
      t.report.ratio = p / q;
      t.report.required = t.report.ratio > 1.0 ? t.report.ratio * safety : t.report.ratio / safety;
      t.model = model;
      t.options.cycles = cycles;
      t.options.parameter = name;
      // Only the side of r, and only to kMarginReach past the requirement (model_margin.h,
      // upper_reach): whether the margin covers the requirement is the whole scan's answer.
      if (t.report.ratio > 1.0) {
        t.options.upper_reach = kMarginReach * t.report.required;
        t.options.lower_reach = 1.0;
      } else {
        t.options.lower_reach = t.report.required / kMarginReach;
        t.options.upper_reach = 1.0;
      }
      const bool seen = std::any_of(out.begin(), out.end(), [&](const MarginTarget& o) {
        return o.options.parameter == t.options.parameter && o.report.ratio == t.report.ratio &&
               SameModel(o.model, t.model) && SameCycles(o.options.cycles, t.options.cycles);
      });
      if (!seen) out.push_back(std::move(t));
    }
  };
  add(base, -1);
  for (std::size_t i = 0; i < grid.size(); ++i) add(grid[i], static_cast<int>(i));
  return out;
}

TuningProblem::TuningProblem(const TuneOptions& options)
    : options_(options),
      grid_(GridPoints(options.grid)),
      scenarios_(BuildScenarioGrid(options.base, options.grid)),
      y_sp_(ForcePhasePositions(options.base.program)),
      phases_(CountForcePhases(options.base.program)),
      caches_(scenarios_.size()),
      simulations_(scenarios_.size(), 0),
      pool_(options.threads) {
  for (Scenario& s : scenarios_) {
    if (options_.plant_step > 0.0) s.simulation.plant_step = options_.plant_step;
    s.simulation.decimation = options_.decimation;
  }
  options_.progress = nullptr;  // never called from here
  nominal_duration_ = ProgramDuration(options.base.program);
  margin_targets_ =
      MarginTargets(options.base, scenarios_, options.constraints.model_margin_safety);
}

int TuningProblem::simulations() const {
  int n = 0;
  for (int k : simulations_) n += k;
  return n;
}

ControllerOptions TuningProblem::StartController() const {
  ControllerOptions c = options_.base.controller;
  for (const DecisionVariable& v : options_.variables) {
    if (!v.initial) continue;
    switch (v.parameter) {
      case TunedParameter::kC1:
        c.position.c1 = *v.initial;
        break;
      case TunedParameter::kC2:
        c.position.c2 = *v.initial;
        break;
      case TunedParameter::kC3:
        c.position.c3 = *v.initial;
        break;
      case TunedParameter::kKf:
        c.force.K_f = *v.initial;
        break;
      case TunedParameter::kPositionValveLead:
        c.position.valve_lead = *v.initial;
        break;
      case TunedParameter::kForceValveLead:
        c.force.valve_lead = *v.initial;
        break;
      default:
        break;
    }
  }
  return c;
}

Candidate TuningProblem::Decode(const std::vector<double>& x) const {
  Candidate c;
  c.controller = options_.base.controller;
  for (std::size_t i = 0; i < options_.variables.size(); ++i) {
    const DecisionVariable& v = options_.variables[i];
    switch (v.parameter) {
      case TunedParameter::kC1:
        c.controller.position.c1 = x[i];
        break;
      case TunedParameter::kC2:
        c.controller.position.c2 = x[i];
        break;
      case TunedParameter::kC3:
        c.controller.position.c3 = x[i];
        break;
      case TunedParameter::kKf:
        c.controller.force.K_f = x[i];
        break;
      case TunedParameter::kPositionValveLead:
        c.controller.position.valve_lead = x[i];
        break;
      case TunedParameter::kForceValveLead:
        c.controller.force.valve_lead = x[i];
        break;
      case TunedParameter::kDeadZoneWidth:
        c.plan.kind = WidthPlan::Kind::kSupplied;
        c.plan.widths.resize(static_cast<std::size_t>(phases_), 0.0);
        if (v.phase < 0) {
          std::fill(c.plan.widths.begin(), c.plan.widths.end(), x[i]);
        } else {
          c.plan.widths[static_cast<std::size_t>(v.phase)] = x[i];
        }
        break;
      case TunedParameter::kAnalyticScale:
        c.plan.kind = WidthPlan::Kind::kAnalyticScale;
        c.plan.scale = x[i];
        break;
    }
  }
  return c;
}

double TuningProblem::PlanWidth(const WidthPlan& plan, const Scenario& sc, int phase,
                                const Simulation& sim) const {
  if (plan.kind == WidthPlan::Kind::kSupplied) return plan.widths[static_cast<std::size_t>(phase)];
  // kAnalyticScale: the analytic width at the state the supervisor would measure (noise-free).
  const double y_sp = y_sp_[static_cast<std::size_t>(phase)];
  const State& x = sim.state();
  const PlantParams model = sc.model.value_or(sc.plant);
  const AnalyticDeadZoneModel m = PrepareAnalyticDeadZone(model, sc.controller, sc.switching, y_sp);
  const AnalyticDeadZone a =
      ComputeAnalyticDeadZone(m, x[kY] - y_sp, x[kV], HydraulicForce(model, x) - m.F0);
  const double w = a.feasible ? plan.scale * a.width : sc.switching.max_dead_zone;
  return std::min(w, sc.switching.max_dead_zone);
}

double TuningProblem::SpectralRadius(const Scenario& sc) const {
  double rho = 0.0;
  for (double factor : options_.constraints.valve_gain_factors) {
    Scenario perturbed = sc;
    perturbed.model = sc.model.value_or(sc.plant);  // the controllers keep their model
    perturbed.plant.ra *= factor;
    for (double y_sp : y_sp_) {
      for (SampledLoop loop : {SampledLoop::kForce, SampledLoop::kPosition}) {
        rho = std::max(rho, AnalyseSampledLoop(perturbed.plant, *perturbed.model,
                                               perturbed.controller, y_sp, loop)
                                .spectral_radius);
      }
    }
  }
  return rho;
}

void PeakCommandSink::Headers(std::span<const std::string> headers) {
  for (std::size_t i = 0; i < headers.size(); ++i) {
    if (TimeSeries::NameOf(headers[i]) == "u") {
      u_ = i;
      have_u_ = true;
    }
  }
}

void PeakCommandSink::Append(std::span<const double> row) {
  if (target_ != nullptr && have_u_ && u_ < row.size()) {
    *target_ = std::max(*target_, std::abs(row[u_]));
  }
}

double TuningProblem::TrialPeak(const Simulation& checkpoint, int phase, double width) const {
  Simulation trial = checkpoint;
  const double Ts = options_.base.controller.Ts;
  trial.SetDeadZoneWidth(phase, width);
  trial.RunUntil(checkpoint.time() + width + options_.base.switching.metrics_window + 2.0 * Ts);
  const SimulationResult r = std::move(trial).Finish();
  const SwitchEvent* e = SwitchBack(r, phase);
  return r.ok() && e ? e->peak_force_deviation : kInf;
}

namespace {
double SettleMargin(const WidthSearchOptions& o, double width) {
  return std::max(o.settle_abs, o.settle_rel * width);
}
}  // namespace

TuningProblem::Run TuningProblem::RunScenario(std::size_t s, const Candidate& c) {
  ScenarioCache& cache = caches_[s];
  ++simulations_[s];
  if (!cache.valid || !SameGains(cache.position, c.controller.position) ||
      cache.force.K_f != c.controller.force.K_f ||
      cache.force.valve_lead != c.controller.force.valve_lead) {
    cache.valid = true;
    cache.position = c.controller.position;
    cache.force = c.controller.force;
    cache.scenario = WithGains(scenarios_[s], c.controller);
    cache.spectral_radius = SpectralRadius(cache.scenario);
    cache.at_phase.clear();
    cache.at_phase.resize(static_cast<std::size_t>(phases_));
  }
  Run out;
  out.settle_peaks.assign(static_cast<std::size_t>(phases_), 0.0);
  PeakCommandSink& sink = *cache.sink;
  // Whatever leaves this function, the sink points at no run afterwards.
  struct Untarget {
    PeakCommandSink& sink;
    ~Untarget() { sink.set_target(nullptr); }
  } untarget{sink};
  if (c.plan.kind == WidthPlan::Kind::kPolicy || phases_ == 0) {
    sink.set_target(&out.peak_u);
    out.result = Simulate(cache.scenario, sink);
    sink.set_target(nullptr);
    return out;
  }

  if (!cache.at_phase[0]) {
    double peak_u = 0.0;
    sink.set_target(&peak_u);
    Simulation sim(cache.scenario, &sink);
    sim.RunUntilDeadZone(0);
    cache.at_phase[0] = Checkpoint{{}, std::move(sim), peak_u};
  }
  // Follow the cached checkpoints as long as the widths before them are the candidate's.
  std::vector<double> widths;
  int q = 0;
  for (;;) {
    const Simulation& at = cache.at_phase[static_cast<std::size_t>(q)]->sim;
    widths.push_back(PlanWidth(c.plan, cache.scenario, q, at));
    if (q + 1 < phases_) {
      const std::optional<Checkpoint>& next = cache.at_phase[static_cast<std::size_t>(q + 1)];
      if (next && next->widths_before == widths) {
        ++q;
        continue;
      }
    }
    break;
  }
  Simulation work = cache.at_phase[static_cast<std::size_t>(q)]->sim;
  out.peak_u = cache.at_phase[static_cast<std::size_t>(q)]->peak_u;
  sink.set_target(&out.peak_u);
  if (!work.finished()) work.SetDeadZoneWidth(q, widths.back());
  // A checkpoint is valid for its gains and widths_before whenever it was made (the simulation
  // is deterministic), so entries are only ever replaced, never invalidated.
  for (int r = q + 1; r < phases_; ++r) {
    if (!work.RunUntilDeadZone(r)) break;
    cache.at_phase[static_cast<std::size_t>(r)] = Checkpoint{widths, work, out.peak_u};
    widths.push_back(PlanWidth(c.plan, cache.scenario, r, work));
    work.SetDeadZoneWidth(r, widths.back());
  }
  work.Run();
  out.result = std::move(work).Finish();
  sink.set_target(nullptr);  // the trials below: discarded
  // The settle check: the widths the minimal-width search checks above a width (tuner.h), each
  // from the phase's checkpoint, so that a candidate cannot sit in a narrow feasible window of
  // the oscillating peak.
  const WidthSearchOptions& ws = options_.width_search;
  for (int r = 0; r < static_cast<int>(widths.size()); ++r) {
    const std::optional<Checkpoint>& at = cache.at_phase[static_cast<std::size_t>(r)];
    if (!at || at->widths_before.size() != static_cast<std::size_t>(r)) continue;
    const double w = widths[static_cast<std::size_t>(r)];
    const double margin = SettleMargin(ws, w);
    double worst = 0.0;
    for (int i = 0; i < ws.checks; ++i) {
      const double dw = (i + 0.5) / ws.checks * margin;
      worst = std::max(worst, TrialPeak(at->sim, r, w + dw));
      ++simulations_[s];
    }
    out.settle_peaks[static_cast<std::size_t>(r)] = worst;
  }
  return out;
}

void TuningProblem::ScoreScenario(std::size_t s, const Run& run, ScenarioReport& rep,
                                  std::vector<double>& g, std::vector<double>& widths,
                                  std::vector<int>& switch_indices) const {
  const SimulationResult& r = run.result;
  const Scenario& sc = scenarios_[s];
  const PlantParams model = sc.model.value_or(sc.plant);
  const ObjectiveWeights& w = options_.weights;
  rep.index = static_cast<int>(s);
  rep.grid = grid_[s];
  rep.simulation_status = r.status;
  rep.simulation_message = r.message;
  widths.assign(static_cast<std::size_t>(phases_), 0.0);
  switch_indices.assign(static_cast<std::size_t>(phases_), -1);
  rep.peaks.assign(static_cast<std::size_t>(phases_), 0.0);
  rep.entry_peaks.assign(static_cast<std::size_t>(phases_), 0.0);
  rep.entry_floors.assign(static_cast<std::size_t>(phases_), 0.0);
  for (const DeadZoneDecision& d : r.dead_zones) {
    if (d.phase >= 0 && d.phase < phases_) widths[static_cast<std::size_t>(d.phase)] = d.width;
  }
  for (std::size_t i = 0; i < r.switches.size(); ++i) {
    const SwitchEvent& e = r.switches[i];
    if (e.phase < 0 || e.phase >= phases_) continue;
    if (e.to == Mode::kForce) {
      rep.entry_peaks[static_cast<std::size_t>(e.phase)] = e.peak_force_deviation;
      rep.entry_floors[static_cast<std::size_t>(e.phase)] = e.hold_ripple_floor;
      continue;
    }
    rep.peaks[static_cast<std::size_t>(e.phase)] = e.peak_force_deviation;
    switch_indices[static_cast<std::size_t>(e.phase)] = static_cast<int>(i);
  }
  rep.dead_zone_time = 0.0;
  for (double x : widths) rep.dead_zone_time += x;
  rep.position_rms_sum = 0.0;
  rep.force_rms_sum = 0.0;
  for (const PhaseMetrics& p : r.phases) {
    (p.mode == Mode::kPosition ? rep.position_rms_sum : rep.force_rms_sum) += p.rms_error;
  }
  rep.objective = w.dead_zone * rep.dead_zone_time + w.position_tracking * rep.position_rms_sum +
                  w.force_tracking * rep.force_rms_sum;
  rep.settle_peaks = run.settle_peaks;
  rep.max_peak = 0.0;
  for (double p : rep.peaks) rep.max_peak = std::max(rep.max_peak, p);
  double constrained_peak = rep.max_peak;
  for (double p : rep.settle_peaks) constrained_peak = std::max(constrained_peak, p);
  rep.peak_u = run.peak_u;
  rep.spectral_radius = caches_[s].spectral_radius;

  const ConstraintOptions& co = options_.constraints;
  g.assign(kConstraintsPerScenario, 0.0);
  // Ratios in logarithms: 0 at the limit, and the 100x excess of a naive switch is 4.6, not 99,
  // which keeps COBYLA's linear models of the constraints sensible.
  g[kPeak] = std::log(std::max(constrained_peak, kTinyPeak) / sc.switching.F_tol);
  g[kValve] = std::log(std::max(rep.peak_u, kTinyPeak) / ((1.0 - co.u_margin) * model.u_max));
  g[kDomain] =
      r.ok() ? -1.0
             : 1.0 + std::max(0.0, 1.0 - r.t_event / (nominal_duration_ + rep.dead_zone_time));
  g[kStability] = (rep.spectral_radius - co.max_spectral_radius) / kRadiusScale;
  for (double& v : g) v = Finite(v, kBadConstraint);
  rep.objective = Finite(rep.objective, kBadObjective);
  rep.max_violation = 0.0;
  for (double v : g) rep.max_violation = std::max(rep.max_violation, v);
}

Outcome TuningProblem::Evaluate(const Candidate& candidate) {
  const std::size_t n = scenarios_.size();
  Outcome out;
  Candidate c = candidate;
  if (options_.search_widths && c.plan.kind == WidthPlan::Kind::kPolicy && phases_ > 0) {
    // Bilevel: the minimal widths at these gains on every scenario, the largest per phase for all.
    DeadZoneSearchResult searched = SearchMinimalWidths(c.controller);
    c.plan.kind = WidthPlan::Kind::kSupplied;
    c.plan.widths.assign(static_cast<std::size_t>(phases_), 0.0);
    for (const DeadZoneReport& d : searched.dead_zones) {
      double& w = c.plan.widths[static_cast<std::size_t>(d.phase)];
      w = std::max(w, d.minimal_width);
    }
    out.searched = std::move(searched.dead_zones);
  }
  std::vector<Run> results(n);
  pool_.ParallelFor(n, [&](std::size_t s) { results[s] = RunScenario(s, c); });
  out.scenarios.resize(n);
  out.widths.resize(n);
  out.switch_indices.resize(n);
  out.constraints.reserve(n * kConstraintsPerScenario);
  double total = 0.0;
  for (std::size_t s = 0; s < n; ++s) {  // fixed order: independent of the thread count
    std::vector<double> g;
    ScoreScenario(s, results[s], out.scenarios[s], g, out.widths[s], out.switch_indices[s]);
    total += out.scenarios[s].objective;
    out.constraints.insert(out.constraints.end(), g.begin(), g.end());
  }
  // The model-margin constraints (tuner.h, `margin`), after the scenarios', in target order.
  const std::size_t m = margin_targets_.size();
  out.margins.resize(m);
  std::vector<double> gm(m, 0.0);
  if (m > 0)
    pool_.ParallelFor(m, [&](std::size_t i) {
      const MarginTarget& t = margin_targets_[i];
      ControllerOptions controller = options_.base.controller;
      controller.position = c.controller.position;
      controller.force = c.controller.force;
      const ModelMargin margin = ForceLoopModelMargin(t.model, controller, t.options);
      MarginConstraintReport& r = out.margins[i];
      r = t.report;
      r.nominal_passes = margin.nominal_passes;
      r.lower = margin.lower;
      r.upper = margin.upper;
      r.covered = MarginCovers(margin, r.required, r.required);
      const bool side_open = r.ratio > 1.0 ? margin.upper_open : margin.lower_open;
      const double reach = r.ratio > 1.0 ? t.options.upper_reach : t.options.lower_reach;
      std::ostringstream msg;
      msg.precision(4);
      msg << r.parameter << " / " << r.parameter << "_model ";
      if (!margin.nominal_passes) {
        msg << "margin none (the model itself fails: " << ToString(margin.upper_limit) << ")";
      } else if (r.ratio > 1.0) {
        msg << "upper bound " << (side_open ? ">= " : "") << margin.upper << " ("
            << (side_open ? "the scan stops past " + Short(reach)
                          : "above: " + std::string(ToString(margin.upper_limit)))
            << ")";
      } else {
        msg << "lower bound " << (side_open ? "<= " : "") << margin.lower << " ("
            << (side_open ? "the scan stops past " + Short(reach)
                          : "below: " + std::string(ToString(margin.lower_limit)))
            << ")";
      }
      r.message = msg.str();
      const bool above = r.ratio > 1.0;
      gm[i] =
          Finite(above ? std::log(r.required / margin.upper) : std::log(margin.lower / r.required),
                 kBadConstraint);
      r.best_bound = above ? margin.upper : margin.lower;
      r.covered_anywhere = r.covered;
    });
  out.constraints.insert(out.constraints.end(), gm.begin(), gm.end());
  out.objective = total / static_cast<double>(n);
  out.max_violation = 0.0;
  bool feasible = true;
  for (double v : out.constraints) {
    out.max_violation = std::max(out.max_violation, v);
    feasible = feasible && v <= 0.0;
  }
  out.feasible = feasible;
  return out;
}

// ---------------------------------------------------------------------------------------------
// Minimal-width search (tuner.h, WidthSearchOptions).

namespace {

class WidthSearch {
 public:
  using BatchPeaks = std::function<std::vector<double>(const std::vector<long>&)>;

  WidthSearch(const WidthSearchOptions& o, double Ts, double F_tol, double max_width, int batch,
              BatchPeaks peaks)
      : o_(o), Ts_(Ts), F_tol_(F_tol), batch_(std::max(batch, 1)), peaks_(std::move(peaks)) {
    grid_ = std::max(1L, std::lround(o.grid_step / Ts));
    max_ticks_ = static_cast<long>(std::floor(max_width / Ts + 1e-9));
  }

  struct Found {
    bool found = false;
    long ticks = 0;
    double peak = 0.0;
    double peak_below = 0.0;
  };

  Found Run() {
    Found out;
    // 1. Bracket: 0, then initial_width * 2^i up to max_width.
    Evaluate({0});
    bool bracketed = Feasible(0);
    for (double w = o_.initial_width; !bracketed; w *= 2.0) {
      const long t = std::min(max_ticks_, static_cast<long>(std::lround(w / Ts_)));
      Evaluate({t});
      bracketed = Feasible(t);
      if (t >= max_ticks_) break;
    }
    if (!bracketed) return out;  // P(w) > F_tol at 0, at every doubling and at max_width
    // 2-4. Scan for a settled run, bisect its left end, check its margin; resume on a failure.
    long j = 0;
    for (;;) {
      const std::optional<long> start = ScanFrom(j);
      if (!start) return out;
      const long b = Bisect(*start);
      const std::optional<long> bad = CheckMargin(b);
      if (!bad) {
        out.found = true;
        out.ticks = b;
        out.peak = memo_.at(b);
        out.peak_below = b > 0 ? memo_.at(b - 1) : 0.0;
        return out;
      }
      floor_ = *bad;
      j = *bad / grid_ + 1;
    }
  }

 private:
  long MarginTicks(long t) const {
    const double w = static_cast<double>(t) * Ts_;
    return static_cast<long>(std::ceil(std::max(o_.settle_abs, o_.settle_rel * w) / Ts_ - 1e-9));
  }
  bool Feasible(long t) const { return memo_.at(t) <= F_tol_; }

  void Evaluate(const std::vector<long>& ticks) {
    std::vector<long> todo;
    for (long t : ticks) {
      if (!memo_.count(t) && std::find(todo.begin(), todo.end(), t) == todo.end())
        todo.push_back(t);
    }
    if (todo.empty()) return;
    const std::vector<double> p = peaks_(todo);
    for (std::size_t i = 0; i < todo.size(); ++i) memo_[todo[i]] = p[i];
  }

  // The first grid index >= j starting a run of feasible grid widths of length margin, as ticks.
  std::optional<long> ScanFrom(long j) {
    long run_start = j;
    for (long i = j;; ++i) {
      const long t = i * grid_;
      if (t > max_ticks_) return std::nullopt;
      if (!memo_.count(t)) {
        std::vector<long> ahead;
        for (long k = i; k < i + batch_ && k * grid_ <= max_ticks_; ++k) ahead.push_back(k * grid_);
        Evaluate(ahead);
      }
      if (!Feasible(t)) {
        run_start = i + 1;
        continue;
      }
      const long start = run_start * grid_;
      if (t - start >= MarginTicks(start) || t + grid_ > max_ticks_) return start;
    }
  }

  // Bisection between the known infeasible width below `start` (the grid width below it, or the
  // width whose margin check failed) and `start`, on the control grid.
  long Bisect(long start) {
    if (start == 0) return 0;
    long a = std::max(start - grid_, floor_), b = start;  // P(a) > F_tol >= P(b)
    Evaluate({a});
    while (b - a > 1) {
      const long m = a + (b - a) / 2;
      Evaluate({m});
      (Feasible(m) ? b : a) = m;
    }
    Evaluate({b - 1});
    return b;
  }

  // The first infeasible width among `checks` widths spread over [b, b + margin(b)], if any.
  std::optional<long> CheckMargin(long b) {
    const long margin = MarginTicks(b);
    std::vector<long> ticks;
    for (int i = 0; i < o_.checks; ++i) {
      const double f = (i + 0.5) / o_.checks;
      const long offset = std::lround(f * static_cast<double>(margin));
      ticks.push_back(std::min(max_ticks_, b + offset));
    }
    Evaluate(ticks);
    for (long t : ticks) {
      if (!Feasible(t)) return t;
    }
    return std::nullopt;
  }

  WidthSearchOptions o_;
  double Ts_;
  double F_tol_;
  long batch_;
  BatchPeaks peaks_;
  long grid_ = 1;
  long max_ticks_ = 0;
  long floor_ = 0;               // a width known infeasible below the current scan [ticks]
  std::map<long, double> memo_;  // ticks -> switch-back peak [N]
};

}  // namespace

DeadZoneSearchResult TuningProblem::SearchMinimalWidths(const ControllerOptions& controller) {
  const auto t0 = std::chrono::steady_clock::now();
  const std::size_t n = scenarios_.size();
  DeadZoneSearchResult result;
  std::vector<std::vector<DeadZoneReport>> reports(n);
  // Per scenario: why its run ended before a dead zone (the simulation's message), else empty.
  std::vector<std::string> ended(n);
  // Parallel over scenarios when there are several (measured faster on 2 cores for 3 scenarios
  // than sequential scenarios with parallel scan batches), else over the widths of a batch.
  const bool inner_parallel = n == 1 && pool_.threads() > 1;
  const auto search_one = [&](std::size_t s) {
    Scenario sc = WithGains(scenarios_[s], controller);
    sc.simulation.decimation = kSearchDecimation;
    const double Ts = sc.controller.Ts;
    const double max_width = options_.width_search.max_width > 0.0 ? options_.width_search.max_width
                                                                   : sc.switching.max_dead_zone;
    const PlantParams model = sc.model.value_or(sc.plant);
    Simulation cp(sc);
    for (int p = 0; p < phases_; ++p) {
      DeadZoneReport rep;
      rep.scenario = static_cast<int>(s);
      rep.phase = p;
      rep.switch_index = 2 * p + 1;
      if (!cp.RunUntilDeadZone(p)) {
        rep.analytic_detail = "the run ended before this dead zone: " + cp.result().message;
        if (ended[s].empty()) ended[s] = cp.result().message;
        reports[s].push_back(rep);
        continue;
      }
      const double y_sp = y_sp_[static_cast<std::size_t>(p)];
      for (const SwitchEvent& e : cp.switches()) {
        if (e.phase == p && e.to == Mode::kForce) {
          rep.entry_peak = e.peak_force_deviation;
          rep.entry_floor = e.hold_ripple_floor;
        }
      }
      rep.entry_within = rep.entry_peak - rep.entry_floor <= sc.switching.F_tol;
      const AnalyticDeadZoneModel m =
          PrepareAnalyticDeadZone(model, sc.controller, sc.switching, y_sp);
      const State& x = cp.state();
      const AnalyticDeadZone a =
          ComputeAnalyticDeadZone(m, x[kY] - y_sp, x[kV], HydraulicForce(model, x) - m.F0);
      rep.analytic_width = a.width;
      rep.analytic_feasible = a.feasible;
      rep.analytic_detail = Describe(m);
      if (!a.feasible) rep.analytic_detail += ": infeasible: " + a.convergence.message;
      const auto peak_of = [&](long ticks) {
        return TrialPeak(cp, p, static_cast<double>(ticks) * Ts);
      };
      int& sims = simulations_[s];
      const auto batch = [&](const std::vector<long>& ticks) {
        std::vector<double> peaks(ticks.size());
        if (inner_parallel) {
          pool_.ParallelFor(ticks.size(), [&](std::size_t i) { peaks[i] = peak_of(ticks[i]); });
        } else {
          for (std::size_t i = 0; i < ticks.size(); ++i) peaks[i] = peak_of(ticks[i]);
        }
        sims += static_cast<int>(ticks.size());
        return peaks;
      };
      WidthSearch search(options_.width_search, Ts, sc.switching.F_tol, max_width, kScanBatch,
                         batch);
      const WidthSearch::Found f = search.Run();
      rep.minimal_found = f.found;
      rep.minimal_width = f.found ? static_cast<double>(f.ticks) * Ts : max_width;
      rep.peak_at_minimal = f.peak;
      rep.peak_below_minimal = f.peak_below;
      rep.tuned_width = rep.minimal_width;
      rep.peak = f.peak;
      cp.SetDeadZoneWidth(p, rep.minimal_width);
      reports[s].push_back(rep);
    }
  };
  if (inner_parallel) {
    search_one(0);
  } else {
    pool_.ParallelFor(n, search_one);
  }
  bool all = true;
  std::ostringstream missing;
  for (std::size_t s = 0; s < n; ++s) {
    for (DeadZoneReport& r : reports[s]) {
      if (!r.minimal_found) {
        if (!all) missing << ", ";
        all = false;
        missing << "scenario " << s << " phase " << r.phase;
      }
      result.dead_zones.push_back(std::move(r));
    }
  }
  result.status = all ? TuneStatus::kConverged : TuneStatus::kInfeasible;
  result.message =
      all ? "minimal width found for every dead zone"
          : "no width up to max_width keeps the switch-back peak <= F_tol for " + missing.str();
  // A run that ended before a dead zone searched no width there: not a verdict on the widths.
  std::ostringstream lost;
  for (std::size_t s = 0; s < n; ++s) {
    if (ended[s].empty()) continue;
    lost << (lost.tellp() > 0 ? "; " : "") << "scenario " << s << ": " << ended[s];
  }
  if (lost.tellp() > 0) {
    result.status = TuneStatus::kEvaluationFailed;
    result.message =
        "the run ended before a dead zone, so no width was searched there (" + lost.str() + ")";
  }
  result.simulations = simulations();
  result.wall_time = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  return result;
}

}  // namespace bumpless::optim
