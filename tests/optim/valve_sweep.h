// The valve sweep of issue 17, shared by the acceptance test (tests/optim/valve_sweep_test.cc,
// label slow) and the benchmark executable that prints the table (tests/benchmarks/
// valve_sweep_benchmark.cc): for one valve and load stiffness, the sampled-loop
// analysis with the valve known to the laws and the analysis, the default program simulated
// with the valve-aware analytic dead zone, and, for a configuration the analysis calls unstable,
// the simulation check of the unstable loop and a tuned gain set.
#pragma once

#include <algorithm>
#include <cmath>
#include <numbers>
#include <sstream>
#include <string>
#include <vector>

#include "bumpless/core/sampled_model.h"
#include "bumpless/core/simulator.h"
#include "bumpless/optim/tuner.h"

namespace bumpless::optim {

struct ValveCase {
  ValveModel valve = ValveModel::kStatic;
  double bandwidth = 0.0;  // [Hz]
  double k = 1000.0;       // [N/m]
};

inline std::string Name(const ValveCase& c) {
  std::ostringstream s;
  if (c.valve == ValveModel::kStatic) {
    s << "static";
  } else {
    s << (c.valve == ValveModel::kFirstOrder ? "1st " : "2nd ") << c.bandwidth << " Hz";
  }
  s << ", k = " << c.k << " N/m";
  return s.str();
}

/// The default scenario with the case's plant; the controllers' model is the plant (the valve
/// known), or the plant with a static valve (`known` false: the baseline).
inline Scenario ValveScenario(const ValveCase& c, bool known = true) {
  Scenario s = DefaultScenario();
  s.plant.k = c.k;
  s.plant.valve = c.valve;
  if (c.valve != ValveModel::kStatic) s.plant.valve_bandwidth = c.bandwidth;
  s.plant.valve_damping = 0.7;
  if (!known) {
    PlantParams model = s.plant;
    model.valve = ValveModel::kStatic;
    s.model = model;
  }
  return s;
}

/// The analysis of every sampled loop at every force phase's static position.
struct LoopVerdict {
  bool stable = true;            // every loop stable, and the force loop leaves M_eff, b_eff > 0
  double spectral_radius = 0.0;  // max over the loops and phases [1]
  SampledLoop worst_loop = SampledLoop::kForce;
  double worst_y_sp = 0.0;          // [m]
  double unstable_frequency = 0.0;  // |Im s| / 2 pi of the first pole with |z| >= 1 [Hz]
  std::string what;                 // the unstable pole, when unstable
};

inline LoopVerdict AnalyseLoops(const Scenario& s) {
  LoopVerdict v;
  const PlantParams model = s.model.value_or(s.plant);
  for (double y_sp : ForcePhasePositions(s.program)) {
    for (SampledLoop loop : {SampledLoop::kForce, SampledLoop::kPosition}) {
      const SampledLoopModel m = AnalyseSampledLoop(s.plant, model, s.controller, y_sp, loop);
      bool ok = m.stable;
      if (loop == SampledLoop::kForce && ok) {
        const SampledResidualModel r = AnalyseSampledForceLoop(s.plant, model, s.controller, y_sp);
        ok = r.mechanical_pair && r.load.M > 0.0 && r.load.b > 0.0;
      }
      if (m.spectral_radius > v.spectral_radius || (!ok && v.stable)) {
        v.spectral_radius = std::max(v.spectral_radius, m.spectral_radius);
        v.worst_loop = loop;
        v.worst_y_sp = y_sp;
      }
      if (!ok && v.stable) {
        v.stable = false;
        std::ostringstream what;
        for (int i = 0; i < m.poles_z.size(); ++i) {
          if (std::abs(m.poles_z[i]) >= 1.0) {
            v.unstable_frequency = std::abs(m.poles_s[i].imag()) / (2 * std::numbers::pi);
            what << ToString(loop) << " loop at y_sp = " << y_sp
                 << " m: |z| = " << std::abs(m.poles_z[i]) << ", " << v.unstable_frequency << " Hz";
            break;
          }
        }
        v.what = what.str();
      }
    }
  }
  return v;
}

/// What one simulated run did: the worst switch peak (both directions, over the metrics
/// window) and the force tracking RMS of the force phases.
struct RunSummary {
  bool completed = false;
  std::string message;
  int switches = 0;                  // switch events (both directions)
  bool all_windows_complete = true;  // every switch's metrics window was seen to its end
  double max_peak = 0.0;             // max over every switch of peak |F - F_expected| [N]
  double max_peak_back = 0.0;        // the same over the switches back S2 -> S1 [N]
  double force_rms = 0.0;            // max over the force phases of RMS(F - F_d) [N]
  bool dead_zones_feasible = true;   // every analytic width was finite (a dead zone the residual
                                     // watch withdrew, below, had one)
  int claims_withdrawn = 0;          // dead zones whose residual motion left the model's envelope
                                     // (supervisor.h): no bumpless claim for that phase
  double dead_zone_time = 0.0;       // [s]
};

inline RunSummary Summarise(const SimulationResult& r) {
  RunSummary out;
  out.completed = r.ok();
  out.message = r.message;
  out.switches = static_cast<int>(r.switches.size());
  for (const SwitchEvent& e : r.switches) {
    out.all_windows_complete = out.all_windows_complete && e.window_complete;
    out.max_peak = std::max(out.max_peak, e.peak_force_deviation);
    if (e.to == Mode::kPosition)
      out.max_peak_back = std::max(out.max_peak_back, e.peak_force_deviation);
  }
  for (const PhaseMetrics& p : r.phases) {
    if (p.mode == Mode::kForce) out.force_rms = std::max(out.force_rms, p.rms_error);
  }
  for (const DeadZoneDecision& d : r.dead_zones) {
    out.dead_zones_feasible = out.dead_zones_feasible && (d.feasible || !d.residual_as_predicted);
    out.claims_withdrawn += d.residual_as_predicted ? 0 : 1;
    out.dead_zone_time += d.width;
  }
  return out;
}

/// Tuning of an unstable configuration: K_f (0.1x..1x, log) and the force law's valve lead in
/// [0, 1] (the position law keeps its whole lead), with the scenario's own valve-aware analytic
/// dead zones, under the peak, valve, domain and stability constraints of the tuner.
inline TuneOptions ValveTuneOptions(const Scenario& base, int evaluations) {
  TuneOptions o;
  o.base = base;
  o.grid.stiffness = {base.plant.k};
  const auto variable = [](TunedParameter p, double lower, double upper, double initial,
                           bool log_scale) {
    DecisionVariable v;
    v.parameter = p;
    v.lower = lower;
    v.upper = upper;
    v.initial = initial;
    v.log_scale = log_scale;
    return v;
  };
  const ControllerOptions& c = base.controller;
  o.variables = {
      variable(TunedParameter::kKf, 0.1 * c.force.K_f, c.force.K_f, 0.5 * c.force.K_f, true),
      variable(TunedParameter::kForceValveLead, 0.0, 1.0, 0.5, false)};
  o.search_widths = false;  // the analytic, valve-aware dead zones of the scenario's policy
  o.solver.max_evaluations = evaluations;
  o.solver.initial_step = 0.2;
  o.solver.starts = 4;  // seeded: the stable region may be a corner (lead 0 at k = 1e5)
  o.threads = 1;
  return o;
}

}  // namespace bumpless::optim
