#include "bumpless/optim/tuner.h"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstring>
#include <exception>
#include <iomanip>
#include <map>
#include <optional>
#include <nlopt.hpp>
#include <sstream>
#include <stdexcept>
#include <string>
#include <variant>

#include "bumpless/core/validation.h"
#include "bumpless/optim/solvers.h"
#include "problem.h"

namespace bumpless::optim {
namespace {

using Clock = std::chrono::steady_clock;

double Seconds(Clock::time_point since) {
  return std::chrono::duration<double>(Clock::now() - since).count();
}

[[noreturn]] void Fail(const std::string& field, const std::string& what) {
  throw FieldError("tune." + field, what);
}

std::string Num(double v) {
  std::ostringstream s;
  s << v;
  return s.str();
}

bool IsGain(TunedParameter p) {
  return p == TunedParameter::kC1 || p == TunedParameter::kC2 || p == TunedParameter::kC3 ||
         p == TunedParameter::kKf;
}

double BaseValue(const ControllerOptions& c, TunedParameter p) {
  switch (p) {
    case TunedParameter::kC1:
      return c.position.c1;
    case TunedParameter::kC2:
      return c.position.c2;
    case TunedParameter::kC3:
      return c.position.c3;
    case TunedParameter::kKf:
      return c.force.K_f;
    case TunedParameter::kPositionValveLead:
      return c.position.valve_lead;
    case TunedParameter::kForceValveLead:
      return c.force.valve_lead;
    case TunedParameter::kAnalyticScale:
      return 1.0;
    case TunedParameter::kDeadZoneWidth:
      return 0.0;
  }
  return 0.0;
}

void ValidateList(const std::vector<double>& v, const std::string& field, const char* unit) {
  if (v.empty()) Fail(field, "must not be empty");
  for (std::size_t i = 0; i < v.size(); ++i) {
    if (!(v[i] > 0.0) || !std::isfinite(v[i])) {
      Fail(field + "[" + std::to_string(i) + "]",
           std::string("must be > 0 ") + unit + " (got " + Num(v[i]) + ")");
    }
  }
}

void ValidateNonNegative(double v, const std::string& field, const char* unit) {
  if (!(v >= 0.0) || !std::isfinite(v)) {
    Fail(field, std::string("must be >= 0 ") + unit + " (got " + Num(v) + ")");
  }
}

// z in [0, 1] <-> x in [lower, upper] (tuner.h).
double ToPhysical(const DecisionVariable& v, double z) {
  z = std::clamp(z, 0.0, 1.0);
  if (v.log_scale) return v.lower * std::pow(v.upper / v.lower, z);
  return v.lower + z * (v.upper - v.lower);
}
double ToNormalised(const DecisionVariable& v, double x) {
  if (v.upper == v.lower) return 0.0;
  if (v.log_scale) return std::log(x / v.lower) / std::log(v.upper / v.lower);
  return (x - v.lower) / (v.upper - v.lower);
}

nlopt::algorithm ToNlopt(TuneAlgorithm a) {
  switch (a) {
    case TuneAlgorithm::kCobyla:
      return nlopt::LN_COBYLA;
    case TuneAlgorithm::kAuglagBobyqa:
    case TuneAlgorithm::kAuglagSbplx:
      return nlopt::AUGLAG;
  }
  return nlopt::LN_COBYLA;
}

// Keeps, per margin target, the bound nearest its requirement over the points evaluated.
void TrackMargins(std::vector<MarginConstraintReport>& best, const Outcome& o,
                  const std::vector<double>& x) {
  if (best.empty()) {
    best = o.margins;
    for (MarginConstraintReport& b : best) b.best_x = x;
    return;
  }
  for (std::size_t i = 0; i < best.size() && i < o.margins.size(); ++i) {
    const MarginConstraintReport& m = o.margins[i];
    MarginConstraintReport& b = best[i];
    const bool nearer = m.ratio > 1.0 ? m.best_bound > b.best_bound : m.best_bound < b.best_bound;
    if (nearer) {
      b.best_bound = m.best_bound;
      b.best_x = x;
    }
    b.covered_anywhere = b.covered_anywhere || m.covered;
  }
}

// "b / b_model = 1.977 (required 1.977, safety 1) on the base scenario (k_model = 1000 N/m)".
std::string DescribeTarget(const MarginConstraintReport& m, double safety) {
  std::ostringstream s;
  s << m.parameter << " / " << m.parameter << "_model = " << std::setprecision(4) << m.ratio
    << " (required " << m.required << ", safety factor " << safety << ") on "
    << (m.scenario < 0 ? std::string("the base scenario")
                       : "grid scenario " + std::to_string(m.scenario))
    << " (k_model = " << m.stiffness << " N/m)";
  return s.str();
}

// The NLopt side of one Tune call: the evaluation cache, the history, the best point and what
// stopped the search. The C callbacks below only ever touch it inside try/catch.
struct Search {
  const TuneOptions* options = nullptr;
  TuningProblem* problem = nullptr;
  std::vector<std::size_t> active;  // indices of the free variables (lower < upper)
  std::vector<double> x_fixed;      // full x with the fixed variables' values
  Clock::time_point t0;
  nlopt::opt* opt = nullptr;

  struct Cached {
    double objective;
    std::vector<double> constraints;
  };
  std::map<std::vector<double>, Cached> cache;  // by z, exact
  std::vector<EvaluationRecord> history;
  /// Per margin target, the bound nearest its requirement over every evaluated point (best_*).
  std::vector<MarginConstraintReport> margin_best;
  std::optional<Outcome> best;
  std::vector<double> best_x;
  int budget = 0;
  bool budget_exhausted = false;
  bool cancelled = false;
  std::exception_ptr error;

  std::vector<double> FullX(const double* z) const {
    std::vector<double> x = x_fixed;
    for (std::size_t i = 0; i < active.size(); ++i) {
      x[active[i]] = ToPhysical(options->variables[active[i]], z[i]);
    }
    return x;
  }

  static bool Better(const Outcome& a, const Outcome& b) {
    if (a.feasible != b.feasible) return a.feasible;
    if (a.feasible) return a.objective < b.objective;
    return a.max_violation < b.max_violation ||
           (a.max_violation == b.max_violation && a.objective < b.objective);
  }

  // Evaluates x (full), records it; returns the cached entry.
  const Cached& EvaluateFull(const std::vector<double>& key, const std::vector<double>& x) {
    if (auto it = cache.find(key); it != cache.end()) return it->second;
    Outcome o = problem->Evaluate(problem->Decode(x));
    EvaluationRecord rec;
    rec.index = static_cast<int>(history.size());
    rec.x = x;
    rec.objective = o.objective;
    rec.max_violation = o.max_violation;
    rec.feasible = o.feasible;
    history.push_back(rec);
    TrackMargins(margin_best, o, x);
    Cached& c = cache[key] = Cached{o.objective, o.constraints};
    if (!best || Better(o, *best)) {
      best = std::move(o);
      best_x = x;
    }
    if (options->progress) {
      TuneProgress p;
      p.evaluations = static_cast<int>(history.size());
      p.best_objective = best->objective;
      p.feasible = best->feasible;
      p.elapsed = Seconds(t0);
      if (!options->progress(p)) cancelled = true;
    }
    if (static_cast<int>(history.size()) >= budget) budget_exhausted = true;
    return c;
  }

  const Cached& EvaluateZ(unsigned n, const double* z) {
    return EvaluateFull(std::vector<double>(z, z + n), FullX(z));
  }

  void Stop() noexcept {
    try {
      if (opt) opt->force_stop();
    } catch (...) {
      // force_stop only sets a flag; nothing to recover.
    }
  }
};

double ObjectiveCallback(unsigned n, const double* z, double* grad, void* data) noexcept {
  Search* s = static_cast<Search*>(data);
  (void)grad;  // derivative-free algorithms only
  try {
    if (s->cancelled || s->budget_exhausted) {
      s->Stop();
      return HUGE_VAL;
    }
    const double f = s->EvaluateZ(n, z).objective;
    if (s->cancelled || s->budget_exhausted) s->Stop();
    return f;
  } catch (...) {
    s->error = std::current_exception();
    s->Stop();
    return HUGE_VAL;
  }
}

void ConstraintCallback(unsigned m, double* result, unsigned n, const double* z, double* grad,
                        void* data) noexcept {
  Search* s = static_cast<Search*>(data);
  (void)grad;
  try {
    const Search::Cached& c = s->EvaluateZ(n, z);
    for (unsigned i = 0; i < m; ++i) result[i] = c.constraints[i];
    if (s->cancelled || s->budget_exhausted) s->Stop();
  } catch (...) {
    s->error = std::current_exception();
    for (unsigned i = 0; i < m; ++i) result[i] = HUGE_VAL;
    s->Stop();
  }
}

std::string DescribeWorst(const Outcome& o, const TuningProblem& problem) {
  static const char* kNames[] = {"switch-back peak > F_tol", "valve |u| above the margin",
                                 "left the physical domain", "sampled loop unstable"};
  const std::vector<GridPoint>& grid = problem.grid();
  std::size_t worst = 0;
  for (std::size_t i = 1; i < o.constraints.size(); ++i) {
    if (o.constraints[i] > o.constraints[worst]) worst = i;
  }
  const std::size_t per_scenario = problem.scenario_count() * kConstraintsPerScenario;
  if (worst >= per_scenario) {  // a model-margin constraint (tuner.h, `margin`)
    const MarginConstraintReport& m = o.margins[worst - per_scenario];
    std::ostringstream msg;
    msg << "the force loop's model-error margin does not cover "
        << DescribeTarget(m, problem.model_margin_safety()) << ": " << m.message
        << ": normalised violation " << o.constraints[worst];
    return msg.str();
  }
  const std::size_t s = worst / kConstraintsPerScenario;
  const ScenarioReport& r = o.scenarios[s];
  std::ostringstream msg;
  msg << kNames[worst % kConstraintsPerScenario] << " on scenario " << s
      << " (k = " << grid[s].stiffness << " N/m, frequency x" << grid[s].frequency_scale
      << ", amplitude x" << grid[s].amplitude_scale << "): normalised violation "
      << o.constraints[worst] << " (peak " << r.max_peak << " N, |u| " << r.peak_u
      << " V, spectral radius " << r.spectral_radius << ", " << r.simulation_message << ")";
  return msg.str();
}

ControllerOptions GainsOf(const TuningProblem& problem, const std::vector<double>& x) {
  return problem.Decode(x).controller;
}

void FillResultAt(TuneResult& r, const TuningProblem& problem, const Outcome& o,
                  const std::vector<double>& x, const DeadZoneSearchResult* search) {
  r.x_best = x;
  r.objective_best = o.objective;
  r.max_violation_best = o.max_violation;
  r.best_feasible = o.feasible;
  r.gains_after = GainsOf(problem, x);
  r.scenarios = o.scenarios;
  r.margins = o.margins;
  r.model_margin_safety = problem.model_margin_safety();
  r.dead_zones.clear();
  for (std::size_t s = 0; s < o.scenarios.size(); ++s) {
    for (int p = 0; p < problem.phase_count(); ++p) {
      DeadZoneReport d;
      if (search) {
        for (const DeadZoneReport& m : search->dead_zones) {
          if (m.scenario == static_cast<int>(s) && m.phase == p) d = m;
        }
      }
      for (const DeadZoneReport& m : o.searched) {  // at the result's gains (search_widths)
        if (m.scenario == static_cast<int>(s) && m.phase == p) {
          d.analytic_width = m.analytic_width;
          d.analytic_feasible = m.analytic_feasible;
          d.analytic_detail = m.analytic_detail;
          d.minimal_width = m.minimal_width;
          d.minimal_found = m.minimal_found;
          d.peak_at_minimal = m.peak_at_minimal;
          d.peak_below_minimal = m.peak_below_minimal;
        }
      }
      d.scenario = static_cast<int>(s);
      d.phase = p;
      d.switch_index = o.switch_indices[s][static_cast<std::size_t>(p)];
      d.tuned_width = o.widths[s][static_cast<std::size_t>(p)];
      d.peak = o.scenarios[s].peaks[static_cast<std::size_t>(p)];
      d.entry_peak = o.scenarios[s].entry_peaks[static_cast<std::size_t>(p)];
      d.entry_floor = o.scenarios[s].entry_floors[static_cast<std::size_t>(p)];
      d.entry_within = d.entry_peak - d.entry_floor <= problem.scenarios()[s].switching.F_tol;
      r.dead_zones.push_back(std::move(d));
    }
  }
}

// The initial x: given values, base gains, searched widths, scale 1; clamped to the bounds.
std::vector<double> InitialX(const TuneOptions& o, const DeadZoneSearchResult* search) {
  std::vector<double> x;
  for (const DecisionVariable& v : o.variables) {
    double value = BaseValue(o.base.controller, v.parameter);
    if (v.initial) {
      value = *v.initial;
    } else if (v.parameter == TunedParameter::kDeadZoneWidth && search) {
      value = 0.0;
      for (const DeadZoneReport& d : search->dead_zones) {
        if (v.phase < 0 || d.phase == v.phase) value = std::max(value, d.minimal_width);
      }
    }
    x.push_back(std::clamp(value, v.lower, v.upper));
  }
  return x;
}

}  // namespace

std::string_view ToString(TunedParameter p) {
  switch (p) {
    case TunedParameter::kC1:
      return "c1";
    case TunedParameter::kC2:
      return "c2";
    case TunedParameter::kC3:
      return "c3";
    case TunedParameter::kKf:
      return "K_f";
    case TunedParameter::kPositionValveLead:
      return "position_valve_lead";
    case TunedParameter::kForceValveLead:
      return "force_valve_lead";
    case TunedParameter::kDeadZoneWidth:
      return "width";
    case TunedParameter::kAnalyticScale:
      return "analytic_scale";
  }
  return "unknown";
}

std::string_view UnitOf(TunedParameter p) {
  if (IsGain(p)) return "1/s";
  return p == TunedParameter::kDeadZoneWidth ? "s" : "-";
}

std::string VariableName(const DecisionVariable& v) {
  std::string name(ToString(v.parameter));
  if (v.parameter == TunedParameter::kDeadZoneWidth && v.phase >= 0) {
    name += "[" + std::to_string(v.phase) + "]";
  }
  return name;
}

std::string_view ToString(TuneAlgorithm a) {
  switch (a) {
    case TuneAlgorithm::kCobyla:
      return "cobyla";
    case TuneAlgorithm::kAuglagBobyqa:
      return "auglag-bobyqa";
    case TuneAlgorithm::kAuglagSbplx:
      return "auglag-sbplx";
  }
  return "unknown";
}

std::string_view ToString(TuneStatus s) {
  switch (s) {
    case TuneStatus::kConverged:
      return "converged";
    case TuneStatus::kMaxEvaluations:
      return "max evaluations";
    case TuneStatus::kMaxTime:
      return "max time";
    case TuneStatus::kRoundoffLimited:
      return "roundoff limited";
    case TuneStatus::kInfeasible:
      return "infeasible";
    case TuneStatus::kCancelled:
      return "cancelled";
    case TuneStatus::kEvaluationFailed:
      return "evaluation failed";
    case TuneStatus::kSolverFailed:
      return "solver failed";
    case TuneStatus::kNotRun:
      return "not run";
  }
  return "unknown";
}

std::vector<GridPoint> GridPoints(const ScenarioGrid& grid) {
  std::vector<GridPoint> out;
  for (double k : grid.stiffness) {
    for (double f : grid.frequency_scale) {
      for (double a : grid.amplitude_scale) out.push_back({k, f, a});
    }
  }
  return out;
}

std::vector<Scenario> BuildScenarioGrid(const Scenario& base, const ScenarioGrid& grid) {
  std::vector<Scenario> out;
  for (const GridPoint& g : GridPoints(grid)) {
    Scenario s = base;
    s.plant.k = g.stiffness;
    if (s.model) s.model->k = g.stiffness;
    for (Segment& seg : s.program.segments) {
      if (auto* f = std::get_if<ForceSineSegment>(&seg)) {
        f->frequency *= g.frequency_scale;
        f->amplitude *= g.amplitude_scale;
      }
    }
    out.push_back(std::move(s));
  }
  return out;
}

TunedMarginCheck CheckTunedModelMargin(const Scenario& tuned, const ScenarioGrid& grid) {
  ValidateList(grid.stiffness, "grid.stiffness", "N/m");
  ValidateList(grid.frequency_scale, "grid.frequency_scale", "");
  ValidateList(grid.amplitude_scale, "grid.amplitude_scale", "");
  TunedMarginCheck out;
  out.tuned = CheckModelMargin(tuned);
  if (!out.tuned.inside) {
    out.first_outside = -1;
    out.outside = "the tuned scenario";
    out.message = out.tuned.message;
  }
  const std::vector<GridPoint> points = GridPoints(grid);
  const std::vector<Scenario> scenarios = BuildScenarioGrid(tuned, grid);
  for (std::size_t i = 0; i < scenarios.size(); ++i) {
    GridMarginCheck c;
    c.index = static_cast<int>(i);
    c.grid = points[i];
    std::ostringstream name;  // %g, as the CLI's {:g}
    name << "grid scenario " << i << " (k = " << c.grid.stiffness << " N/m, frequency x"
         << c.grid.frequency_scale << ", amplitude x" << c.grid.amplitude_scale << ")";
    c.name = name.str();
    c.check = CheckModelMargin(scenarios[i]);
    if (!c.check.inside && !out.first_outside) {
      out.first_outside = c.index;
      out.outside = c.name;
      out.message = c.name + ": " + c.check.message;
    }
    out.grid.push_back(std::move(c));
  }
  out.trustworthy = !out.first_outside.has_value();
  if (out.trustworthy) {
    out.message =
        "inside the force loop's model-error margin on the tuned scenario and on every grid "
        "scenario (" +
        std::to_string(out.grid.size()) + ")";
  }
  return out;
}

TuneOptions DefaultTuneOptions(const Scenario& base) {
  TuneOptions o;
  o.base = base;
  o.grid.stiffness = {base.plant.k};
  const ControllerOptions& c = base.controller;
  const auto gain = [](TunedParameter p, double value) {
    DecisionVariable v;
    v.parameter = p;
    v.lower = 0.3 * value;
    v.upper = 3.0 * value;
    v.log_scale = true;
    return v;
  };
  o.variables = {gain(TunedParameter::kC1, c.position.c1), gain(TunedParameter::kC2, c.position.c2),
                 gain(TunedParameter::kC3, c.position.c3), gain(TunedParameter::kKf, c.force.K_f)};
  if (base.model.value_or(base.plant).valve != ValveModel::kStatic) {
    // The laws know the valve: how much of its lag each compensates.
    for (const auto& [p, value] :
         {std::pair{TunedParameter::kPositionValveLead, c.position.valve_lead},
          std::pair{TunedParameter::kForceValveLead, c.force.valve_lead}}) {
      DecisionVariable lead;
      lead.parameter = p;
      lead.lower = 0.0;
      lead.upper = 1.0;
      lead.initial = std::clamp(value, 0.0, 1.0);
      o.variables.push_back(lead);
    }
  }
  o.search_widths = true;
  return o;
}

void Validate(const TuneOptions& o) {
  try {
    Validate(o.base);
  } catch (const FieldError& e) {
    throw FieldError("tune.base." + e.path(), e.expected(), e.got());
  } catch (const std::invalid_argument& e) {
    throw std::invalid_argument(std::string("tune.base.") + e.what());
  }
  ValidateList(o.grid.stiffness, "grid.stiffness", "N/m");
  ValidateList(o.grid.frequency_scale, "grid.frequency_scale", "");
  ValidateList(o.grid.amplitude_scale, "grid.amplitude_scale", "");
  const int phases = CountForcePhases(o.base.program);
  std::map<std::string, std::size_t> seen;
  bool all_widths = false, some_width = false, scale = false;
  std::vector<bool> phase_set(static_cast<std::size_t>(phases), false);
  for (std::size_t i = 0; i < o.variables.size(); ++i) {
    const DecisionVariable& v = o.variables[i];
    const std::string f = "variables[" + std::to_string(i) + "]";
    const std::string unit(UnitOf(v.parameter));
    if (!std::isfinite(v.lower) || !std::isfinite(v.upper))
      Fail(f + ".lower", "bounds must be finite");
    if (v.lower > v.upper) {
      Fail(f + ".lower", "must be <= upper (got " + Num(v.lower) + " > " + Num(v.upper) + ") for " +
                             VariableName(v));
    }
    if (IsGain(v.parameter) && !(v.lower > 0.0)) {
      Fail(f + ".lower",
           "a gain must be > 0 " + unit + " (got " + Num(v.lower) + ") for " + VariableName(v));
    }
    if (!IsGain(v.parameter) && v.lower < 0.0) {
      Fail(f + ".lower",
           "must be >= 0 " + unit + " (got " + Num(v.lower) + ") for " + VariableName(v));
    }
    if (v.log_scale && !(v.lower > 0.0)) Fail(f + ".log_scale", "needs lower > 0");
    if (v.initial && (!std::isfinite(*v.initial) || *v.initial < v.lower || *v.initial > v.upper)) {
      Fail(f + ".initial", "must lie in [lower, upper] (got " + Num(*v.initial) + ")");
    }
    if ((v.parameter == TunedParameter::kPositionValveLead ||
         v.parameter == TunedParameter::kForceValveLead) &&
        v.upper > 2.0) {
      Fail(f + ".upper", "valve_lead must be <= 2 (got " + Num(v.upper) + ")");
    }
    if (v.parameter == TunedParameter::kDeadZoneWidth) {
      if (v.phase < -1 || v.phase >= phases) {
        Fail(f + ".phase", "must be -1 or a force phase in [0, " + std::to_string(phases) +
                               ") (got " + std::to_string(v.phase) + ")");
      }
      if (v.phase < 0) {
        if (all_widths || some_width) Fail(f + ".phase", "width variables overlap");
        all_widths = true;
      } else {
        if (all_widths || phase_set[static_cast<std::size_t>(v.phase)]) {
          Fail(f + ".phase", "width variables overlap");
        }
        phase_set[static_cast<std::size_t>(v.phase)] = true;
        some_width = true;
      }
    } else {
      if (seen.count(VariableName(v))) Fail(f + ".parameter", "duplicate " + VariableName(v));
      seen[VariableName(v)] = i;
    }
    if (v.parameter == TunedParameter::kAnalyticScale) scale = true;
  }
  if (some_width && std::find(phase_set.begin(), phase_set.end(), false) != phase_set.end()) {
    Fail("variables",
         "per-phase width variables must cover every force phase (" + std::to_string(phases) + ")");
  }
  if (scale && (all_widths || some_width)) {
    Fail("variables", "width variables and analytic_scale exclude each other");
  }
  if (o.search_widths && (scale || all_widths || some_width)) {
    Fail("search_widths", "excludes width and analytic_scale variables");
  }
  ValidateNonNegative(o.weights.dead_zone, "weights.dead_zone", "s/s");
  ValidateNonNegative(o.weights.position_tracking, "weights.position_tracking", "s/m");
  ValidateNonNegative(o.weights.force_tracking, "weights.force_tracking", "s/N");
  if (!(o.constraints.u_margin >= 0.0 && o.constraints.u_margin < 1.0)) {
    Fail("constraints.u_margin", "must lie in [0, 1) (got " + Num(o.constraints.u_margin) + ")");
  }
  if (!(o.constraints.max_spectral_radius > 0.0 && o.constraints.max_spectral_radius <= 1.0)) {
    Fail("constraints.max_spectral_radius",
         "must lie in (0, 1] (got " + Num(o.constraints.max_spectral_radius) + ")");
  }
  ValidateNonNegative(o.constraints.tolerance, "constraints.tolerance", "");
  ValidateList(o.constraints.valve_gain_factors, "constraints.valve_gain_factors", "");
  if (!(o.constraints.model_margin_safety >= 1.0) ||
      !std::isfinite(o.constraints.model_margin_safety)) {
    Fail("constraints.model_margin_safety",
         "must be a finite number >= 1 (got " + Num(o.constraints.model_margin_safety) + ")");
  }
  const WidthSearchOptions& w = o.width_search;
  if (!(w.initial_width > 0.0) || !std::isfinite(w.initial_width)) {
    Fail("width_search.initial_width", "must be > 0 s (got " + Num(w.initial_width) + ")");
  }
  if (!(w.grid_step >= o.base.controller.Ts) || !std::isfinite(w.grid_step)) {
    Fail("width_search.grid_step", "must be >= controller.Ts (got " + Num(w.grid_step) + ")");
  }
  ValidateNonNegative(w.settle_abs, "width_search.settle_abs", "s");
  ValidateNonNegative(w.settle_rel, "width_search.settle_rel", "");
  if (w.checks < 0)
    Fail("width_search.checks", "must be >= 0 (got " + std::to_string(w.checks) + ")");
  ValidateNonNegative(w.max_width, "width_search.max_width", "s");
  const SolverOptions& s = o.solver;
  if (s.max_evaluations < 1) {
    Fail("solver.max_evaluations", "must be >= 1 (got " + std::to_string(s.max_evaluations) + ")");
  }
  ValidateNonNegative(s.max_time, "solver.max_time", "s");
  ValidateNonNegative(s.xtol_rel, "solver.xtol_rel", "");
  ValidateNonNegative(s.ftol_rel, "solver.ftol_rel", "");
  if (!(s.initial_step > 0.0 && s.initial_step <= 1.0)) {
    Fail("solver.initial_step", "must lie in (0, 1] (got " + Num(s.initial_step) + ")");
  }
  if (s.starts < 1) Fail("solver.starts", "must be >= 1 (got " + std::to_string(s.starts) + ")");
  ValidateNonNegative(o.plant_step, "plant_step", "s");
  if (o.decimation < 1)
    Fail("decimation", "must be >= 1 (got " + std::to_string(o.decimation) + ")");
  if (o.threads < 0 || o.threads > MaxThreads()) {
    Fail("threads", "must be in [0, " + std::to_string(MaxThreads()) + "] (0: all cores; at most " +
                        std::to_string(kMaxThreadsPerCore) + " per core) (got " +
                        std::to_string(o.threads) + ")");
  }
  // The grid scenarios with the tuner's plant step must be valid too (commensurate steps).
  for (Scenario sc : BuildScenarioGrid(o.base, o.grid)) {
    if (o.plant_step > 0.0) sc.simulation.plant_step = o.plant_step;
    sc.simulation.decimation = o.decimation;
    try {
      Validate(sc);
    } catch (const std::invalid_argument& e) {
      throw std::invalid_argument(std::string("tune.grid scenario: ") + e.what());
    }
  }
}

DeadZoneSearchResult FindMinimalDeadZones(const TuneOptions& options) {
  Validate(options);
  const auto t0 = Clock::now();
  TuningProblem problem(options);
  DeadZoneSearchResult r;
  try {
    r = problem.SearchMinimalWidths(problem.StartController());
  } catch (const std::exception& e) {
    r.status = TuneStatus::kEvaluationFailed;
    r.message = std::string("the width search failed: ") + e.what();
    r.simulations = problem.simulations();
  }
  r.wall_time = Seconds(t0);
  return r;
}

TuneResult EvaluatePoint(const TuneOptions& options, const std::vector<double>& x) {
  Validate(options);
  if (x.size() != options.variables.size()) {
    throw std::invalid_argument("tune.x: must have one value per variable (" +
                                std::to_string(options.variables.size()) + ", got " +
                                std::to_string(x.size()) + ")");
  }
  const auto t0 = Clock::now();
  TuningProblem problem(options);
  TuneResult r;
  r.seed = options.solver.seed;
  for (const DecisionVariable& v : options.variables) {
    r.variable_names.push_back(VariableName(v));
    r.variable_units.emplace_back(UnitOf(v.parameter));
  }
  r.nlopt_version = NloptVersion();
  r.gains_before = options.base.controller;
  r.x_initial = x;
  try {
    const Outcome o = problem.Evaluate(problem.Decode(x));
    FillResultAt(r, problem, o, x, nullptr);
    r.objective_initial = o.objective;
    r.max_violation_initial = o.max_violation;
    r.initial_feasible = o.feasible;
    r.history.push_back({0, x, o.objective, o.max_violation, o.feasible});
    r.evaluations = 1;
    r.status = o.feasible ? TuneStatus::kConverged : TuneStatus::kInfeasible;
    r.message = o.feasible ? "evaluated: every constraint holds"
                           : "evaluated: " + DescribeWorst(o, problem);
  } catch (const std::exception& e) {
    r.status = TuneStatus::kEvaluationFailed;
    r.message = std::string("evaluation failed: ") + e.what();
  }
  r.simulations = problem.simulations();
  r.wall_time = Seconds(t0);
  return r;
}

TuneResult Tune(const TuneOptions& options) {
  Validate(options);
  TuneResult r;
  Search search;
  search.t0 = Clock::now();
  const SolverOptions& so = options.solver;
  r.seed = so.seed;
  r.model_margin_safety = options.constraints.model_margin_safety;
  r.nlopt_version = NloptVersion();
  r.gains_before = options.base.controller;
  for (const DecisionVariable& v : options.variables) {
    r.variable_names.push_back(VariableName(v));
    r.variable_units.emplace_back(UnitOf(v.parameter));
  }
  TuningProblem problem(options);
  search.options = &options;
  search.problem = &problem;
  search.budget = so.max_evaluations;

  // The minimal widths at the start gains: start values of the width variables and the report.
  DeadZoneSearchResult widths;
  try {
    widths = problem.SearchMinimalWidths(problem.StartController());
  } catch (const std::exception& e) {
    r.status = TuneStatus::kEvaluationFailed;
    r.message = std::string("the width search at the start gains failed: ") + e.what();
    r.simulations = problem.simulations();
    r.wall_time = Seconds(search.t0);
    return r;
  }
  r.x_initial = InitialX(options, &widths);
  search.x_fixed = r.x_initial;
  for (std::size_t i = 0; i < options.variables.size(); ++i) {
    if (options.variables[i].lower < options.variables[i].upper) search.active.push_back(i);
  }
  const std::size_t n = search.active.size();
  std::vector<double> z0(n);
  for (std::size_t i = 0; i < n; ++i) {
    const DecisionVariable& v = options.variables[search.active[i]];
    z0[i] = std::clamp(ToNormalised(v, r.x_initial[search.active[i]]), 0.0, 1.0);
  }

  TuneStatus status = TuneStatus::kConverged;
  std::string how;
  try {
    // The initial point first: history[0] is the baseline.
    const Search::Cached& c0 = search.EvaluateZ(static_cast<unsigned>(n), z0.data());
    (void)c0;
    const EvaluationRecord& h0 = search.history.front();
    r.objective_initial = h0.objective;
    r.max_violation_initial = h0.max_violation;
    r.initial_feasible = h0.feasible;
  } catch (...) {
    search.error = std::current_exception();
  }

  if (n == 0 && !search.error) {
    r.algorithm = "none (no free variable)";
    how = "no free variable: the initial point was evaluated";
  } else if (!search.error) {
    nlopt::srand(so.seed);
    std::uint64_t rng = so.seed;  // splitmix64: the multi-start points, portable and seeded
    const auto next_uniform = [&rng] {
      std::uint64_t z = (rng += 0x9E3779B97F4A7C15ULL);
      z = (z ^ (z >> 30)) * 0xBF58476D1CE4E5B9ULL;
      z = (z ^ (z >> 27)) * 0x94D049BB133111EBULL;
      z ^= z >> 31;
      return static_cast<double>(z >> 11) * 0x1.0p-53;
    };
    for (int start = 0; start < so.starts; ++start) {
      status = TuneStatus::kConverged;  // the last start's outcome is reported
      std::vector<double> z = z0;
      if (start > 0) {
        for (double& zi : z) zi = next_uniform();
      }
      nlopt::opt opt(ToNlopt(so.algorithm), static_cast<unsigned>(n));
      r.algorithm = opt.get_algorithm_name();
      if (so.algorithm != TuneAlgorithm::kCobyla) {
        nlopt::opt local(
            so.algorithm == TuneAlgorithm::kAuglagBobyqa ? nlopt::LN_BOBYQA : nlopt::LN_SBPLX,
            static_cast<unsigned>(n));
        local.set_xtol_rel(so.xtol_rel);
        local.set_ftol_rel(so.ftol_rel);
        local.set_initial_step(so.initial_step);
        opt.set_local_optimizer(local);
        r.algorithm += " around " + std::string(local.get_algorithm_name());
      }
      search.opt = &opt;
      opt.set_lower_bounds(std::vector<double>(n, 0.0));
      opt.set_upper_bounds(std::vector<double>(n, 1.0));
      opt.set_min_objective(ObjectiveCallback, &search);
      opt.add_inequality_mconstraint(
          ConstraintCallback, &search,
          std::vector<double>(problem.constraint_count(), options.constraints.tolerance));
      opt.set_xtol_rel(so.xtol_rel);
      opt.set_ftol_rel(so.ftol_rel);
      opt.set_initial_step(so.initial_step);
      const int used = static_cast<int>(search.history.size());
      // NLopt counts its own calls (objective and constraints at one point count once for
      // COBYLA); our budget counts distinct points and stops NLopt itself.
      opt.set_maxeval(std::max(1, 4 * (so.max_evaluations - used)));
      if (so.max_time > 0.0) opt.set_maxtime(std::max(1e-3, so.max_time - Seconds(search.t0)));
      double f = 0.0;
      nlopt::result code = nlopt::FAILURE;
      std::string what;
      try {
        code = opt.optimize(z, f);
      } catch (const nlopt::roundoff_limited&) {
        code = nlopt::ROUNDOFF_LIMITED;
      } catch (const nlopt::forced_stop&) {
        code = nlopt::FORCED_STOP;
      } catch (const std::bad_alloc&) {
        code = nlopt::OUT_OF_MEMORY;
      } catch (const std::invalid_argument& e) {
        code = nlopt::INVALID_ARGS;
        what = e.what();
      } catch (const std::exception& e) {
        code = nlopt::FAILURE;
        what = e.what();
      }
      search.opt = nullptr;
      std::ostringstream m;
      m << "start " << start << ": ";
      if (search.error) {
        status = TuneStatus::kEvaluationFailed;
        break;
      }
      if (search.cancelled) {
        status = TuneStatus::kCancelled;
        m << "cancelled by the progress callback";
        how = m.str();
        break;
      }
      if (search.budget_exhausted) {
        status = TuneStatus::kMaxEvaluations;
        m << "evaluation budget (" << so.max_evaluations << ") used";
        how = m.str();
        break;
      }
      switch (code) {
        case nlopt::SUCCESS:
        case nlopt::STOPVAL_REACHED:
        case nlopt::FTOL_REACHED:
        case nlopt::XTOL_REACHED:
          m << "NLopt converged ("
            << (code == nlopt::XTOL_REACHED   ? "xtol"
                : code == nlopt::FTOL_REACHED ? "ftol"
                                              : "success")
            << ")";
          break;
        case nlopt::MAXEVAL_REACHED:
          status = TuneStatus::kMaxEvaluations;
          m << "NLopt's evaluation limit reached";
          break;
        case nlopt::MAXTIME_REACHED:
          status = TuneStatus::kMaxTime;
          m << "time limit (" << so.max_time << " s) reached";
          break;
        case nlopt::ROUNDOFF_LIMITED:
          status = TuneStatus::kRoundoffLimited;
          m << "NLopt stopped on roundoff";
          break;
        default:
          status = TuneStatus::kSolverFailed;
          m << "NLopt failed (code " << static_cast<int>(code) << (what.empty() ? "" : ": ") << what
            << ")";
          break;
      }
      how += (how.empty() ? "" : "; ") + m.str();
      if (status == TuneStatus::kMaxTime || status == TuneStatus::kSolverFailed) break;
    }
  }

  r.history = search.history;
  r.evaluations = static_cast<int>(search.history.size());
  if (search.error) {
    status = TuneStatus::kEvaluationFailed;
    try {
      std::rethrow_exception(search.error);
    } catch (const std::exception& e) {
      how = std::string("an evaluation threw: ") + e.what();
    } catch (...) {
      how = "an evaluation threw a non-standard exception";
    }
  }
  if (search.best) {
    FillResultAt(r, problem, *search.best, search.best_x, &widths);
    if (!search.best->feasible && status != TuneStatus::kEvaluationFailed &&
        status != TuneStatus::kCancelled) {
      status = TuneStatus::kInfeasible;
      how = "no evaluated point satisfies every constraint; least violated: " +
            DescribeWorst(*search.best, problem) + " [" + how + "]";
    } else if (status == TuneStatus::kRoundoffLimited) {
      how += "; the best point is feasible and usable";
    }
    // The margin over the whole search: what the best point's report cannot say.
    for (std::size_t i = 0; i < r.margins.size() && i < search.margin_best.size(); ++i) {
      MarginConstraintReport& m = r.margins[i];
      const MarginConstraintReport& b = search.margin_best[i];
      m.best_bound = b.best_bound;
      m.best_x = b.best_x;
      m.covered_anywhere = b.covered_anywhere;
      if (m.covered_anywhere) continue;
      std::ostringstream s;
      s << std::setprecision(4) << "; none of the " << r.evaluations
        << " gains evaluated in the search box has a margin covering "
        << DescribeTarget(m, r.model_margin_safety) << ": the best "
        << (m.ratio > 1.0 ? "upper" : "lower") << " bound reached is " << b.best_bound << " at";
      for (std::size_t v = 0; v < r.variable_names.size() && v < b.best_x.size(); ++v) {
        s << (v > 0 ? "," : "") << " " << r.variable_names[v] << " = " << b.best_x[v] << " "
          << r.variable_units[v];
      }
      how += s.str();
    }
  }
  r.status = status;
  r.message = how;
  r.simulations = problem.simulations();
  r.wall_time = Seconds(search.t0);
  return r;
}

std::string TuneResult::BriefReport() const {
  const TuneResult& r = *this;
  std::ostringstream s;
  s << std::setprecision(6);
  s << "tune: " << ToString(r.status) << " - " << r.message << "\n";
  s << "algorithm " << r.algorithm << ", seed " << r.seed << ", " << r.evaluations
    << " evaluations, " << r.simulations << " simulations, " << r.wall_time << " s\n";
  s << "objective " << r.objective_initial << " s -> " << r.objective_best << " s (max violation "
    << r.max_violation_initial << " -> " << r.max_violation_best << ")";
  for (std::size_t i = 0; i < r.variable_names.size() && i < r.x_best.size(); ++i) {
    s << "\n  " << r.variable_names[i] << " = " << r.x_initial[i] << " -> " << r.x_best[i] << " "
      << r.variable_units[i];
  }
  for (const DeadZoneReport& d : r.dead_zones) {
    s << "\n  scenario " << d.scenario << " phase " << d.phase << ": analytic "
      << (d.analytic_feasible ? Num(d.analytic_width) + " s" : "infeasible") << ", minimal "
      << d.minimal_width << " s, tuned " << d.tuned_width << " s, peak " << d.peak << " N";
  }
  return s.str();
}

std::optional<std::vector<double>> SuppliedWidths(const std::vector<DeadZoneReport>& zones,
                                                  int phases, ReportedWidth which) {
  if (phases < 0) throw FieldError("phases", "must be >= 0", std::to_string(phases));
  std::vector<std::optional<double>> widths(static_cast<std::size_t>(phases));
  for (std::size_t i = 0; i < zones.size(); ++i) {
    const DeadZoneReport& d = zones[i];
    if (d.phase < 0 || d.phase >= phases) {
      throw FieldError("zones[" + std::to_string(i) + "].phase",
                       "must be in [0, " + std::to_string(phases) + ") (a force phase)",
                       std::to_string(d.phase));
    }
    const double w = which == ReportedWidth::kMinimal ? d.minimal_width : d.tuned_width;
    std::optional<double>& out = widths[static_cast<std::size_t>(d.phase)];
    out = std::max(out.value_or(w), w);
  }
  std::vector<double> out;
  for (const std::optional<double>& w : widths) {
    if (!w) return std::nullopt;
    out.push_back(*w);
  }
  return out;
}

}  // namespace bumpless::optim
