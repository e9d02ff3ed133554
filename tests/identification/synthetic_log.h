// Test helpers: synthetic logs.
//
// SimulatedLog(): a log from core's closed-loop simulator (Simulate), the way `bumpless simulate`
// makes one. CommissioningScenario() is the scenario of the shipped log
// data/logs/commissioning.{toml,csv} (the acceptance bench of issue 4 under nominal-model
// controllers: position moves of 0.1 ... 0.6 s and two force sines, 1 um / 0.1 bar sensor noise
// fed back); tests/apps/identify_cli_test.cc checks that Simulate of this C++ scenario writes the
// shipped CSV byte for byte, so the two cannot drift apart. RigLoopScenario() is the long
// closed loop of the rig (data/logs/rig.toml) built on it.
//
// MakeSyntheticLog(): the stand-in closed loop written before Simulate existed, kept where a test
// needs what the program language cannot express: a position reference that is a sum of sines
// (0.3 ... 11 Hz), which the equation-error tests use to excite the mass (Program has hold, move
// and force-sine segments only).
//
// Each log period Ts = 1 ms: log (t, u, y + n_y, p1 + n_p, p2 + n_p, y_d) of the true state, where u
// is computed by PositionController (model = the true plant, fed the true state) and held over
// the period with Ts / h RK4 steps of h = 10 us. With control_per_sample = c > 1 the controller
// runs c times per log period (period Ts / c) and the log keeps the first command of each
// period (used only by the equation-error test, which does not read u). Noise is Gaussian,
// seeded (std::mt19937_64).
//
// Reference: a sum of sines y_d(t) = w(t) sum_k A_k sin(omega_k t + phi_k) (0.3 to 11 Hz, up
// to 30 mm), faded in by the septic smoothstep w(t) over the first second, so that y_d is C^3
// and starts at rest at 0. Derivatives are analytic.
#pragma once

#include <cmath>
#include <cstdint>
#include <initializer_list>
#include <numbers>
#include <string>
#include <random>
#include <stdexcept>
#include <vector>

#include "bumpless/core/controllers.h"
#include "bumpless/core/integrator.h"
#include "bumpless/core/params.h"
#include "bumpless/core/plant.h"
#include "bumpless/core/program.h"
#include "bumpless/core/simulator.h"
#include "bumpless/identification/log.h"

namespace bumpless::identification::testing {

struct Sine {
  double amplitude;  // [m]
  double frequency;  // [Hz]
  double phase;      // [rad]
};

struct SyntheticOptions {
  PlantParams plant;
  double duration = 20.0;  // [s]
  double Ts = 1e-3;        // [s]
  int substeps = 100;      // RK4 steps per period (h = 10 us) [-]
  double sigma_y = 1e-6;   // [m]
  double sigma_p = 1e4;    // [Pa]
  std::uint64_t seed = 1;
  std::vector<Sine> reference = {{0.030, 0.31, 0.0},
                                 {0.015, 0.97, 1.0},
                                 {0.006, 2.3, 2.0},
                                 {0.002, 5.3, 0.5},
                                 {0.0007, 11.0, 1.3}};
  bool log_force = false;      // also log F = S dP (noise-free from the noisy pressures)
  int control_per_sample = 1;  // controller updates per log period [-]
};

/// The bench of the acceptance tests: default bench with k = 2500 N/m, b = 140 N s/m,
/// F_C = F_S = 20 N and ra 10 % below the default.
inline PlantParams AcceptanceBench() {
  PlantParams p = DefaultPlant();
  p.k = 2500.0;
  p.b = 140.0;
  p.F_C = 20.0;
  p.F_S = 20.0;
  p.ra = 0.9 * p.ra;
  return p;
}

/// y_d and its first three derivatives at t.
inline PositionReference ReferenceAt(const std::vector<Sine>& sines, double t) {
  // Amplitude window s(t): 0 -> 1 over [0, T1] with the septic smoothstep (C^3).
  const double T1 = 1.0;
  double w = 1.0, w1 = 0.0, w2 = 0.0, w3 = 0.0;
  if (t < T1) {
    const double x = t / T1;
    const double x2 = x * x, x3 = x2 * x, x4 = x3 * x;
    w = x4 * (35 - 84 * x + 70 * x2 - 20 * x3);
    w1 = (140 * x3 - 420 * x4 + 420 * x4 * x - 140 * x4 * x2) / T1;
    w2 = (420 * x2 - 1680 * x3 + 2100 * x4 - 840 * x4 * x) / (T1 * T1);
    w3 = (840 * x - 5040 * x2 + 8400 * x3 - 4200 * x4) / (T1 * T1 * T1);
  }
  double s0 = 0, s1 = 0, s2 = 0, s3 = 0;
  for (const Sine& s : sines) {
    const double om = 2.0 * std::numbers::pi * s.frequency;
    const double a = om * t + s.phase;
    s0 += s.amplitude * std::sin(a);
    s1 += s.amplitude * om * std::cos(a);
    s2 += -s.amplitude * om * om * std::sin(a);
    s3 += -s.amplitude * om * om * om * std::cos(a);
  }
  PositionReference r;
  r.y = w * s0;
  r.v = w1 * s0 + w * s1;
  r.a = w2 * s0 + 2 * w1 * s1 + w * s2;
  r.j = w3 * s0 + 3 * w2 * s1 + 3 * w1 * s2 + w * s3;
  return r;
}

inline Log MakeSyntheticLog(const SyntheticOptions& o) {
  ControllerOptions co;
  co.Ts = o.Ts / o.control_per_sample;
  const PositionController controller(o.plant, co);
  std::mt19937_64 rng(o.seed);
  std::normal_distribution<double> noise(0.0, 1.0);
  State x = EquilibriumState(o.plant, 0.0);
  const auto n = static_cast<std::size_t>(std::llround(o.duration / o.Ts));
  Log log;
  log.source = "synthetic";
  const double h = o.Ts / o.substeps;
  for (std::size_t i = 0; i < n; ++i) {
    const double t = static_cast<double>(i) * o.Ts;
    log.t.push_back(t);
    log.y.push_back(x[kY] + o.sigma_y * noise(rng));
    log.y_d.push_back(ReferenceAt(o.reference, t).y);
    log.p1.push_back(x[kP1] + o.sigma_p * noise(rng));
    log.p2.push_back(x[kP2] + o.sigma_p * noise(rng));
    if (o.log_force) log.F.push_back(o.plant.S * (log.p1.back() - log.p2.back()));
    for (int c = 0; c < o.control_per_sample; ++c) {
      const double tc = t + c * co.Ts;
      const double u = controller.Compute(x, ReferenceAt(o.reference, tc)).u;
      if (c == 0) log.u.push_back(u);
      auto f = [&](const State& s) { return PlantDerivative(o.plant, s, u); };
      for (int k = 0; k < o.substeps / o.control_per_sample; ++k) x = Rk4Step(f, x, h);
    }
  }
  ValidateLog(log, 1e-6, 10);
  return log;
}

/// The scenario of data/logs/commissioning.toml (see the top of this file).
/// Appends one move per target [m], each lasting `duration` [s].
inline void AppendMoves(std::vector<Segment>& segments, std::initializer_list<double> targets,
                        double duration) {
  for (const double target : targets) segments.push_back(MoveSegment{target, duration});
}

inline Scenario CommissioningScenario() {
  Scenario s;
  s.plant = DefaultPlant();
  s.plant.k = 2500.0;
  s.plant.b = 140.0;
  s.plant.F_C = 20.0;
  s.plant.F_S = 20.0;
  s.plant.ra = 0.9 * kDefaultValveGain;
  s.model = DefaultPlant();
  s.program.y_start = 0.0;
  s.program.segments = {
      HoldSegment{0.2},         MoveSegment{0.030, 0.6},  MoveSegment{-0.025, 0.5},
      HoldSegment{0.1},         MoveSegment{0.010, 0.3},  MoveSegment{-0.005, 0.2},
      MoveSegment{0.008, 0.15}, MoveSegment{-0.004, 0.1}, MoveSegment{0.020, 0.4},
      HoldSegment{0.1},
  };
  // about 1.5 Hz back and forth
  AppendMoves(s.program.segments, {0.015, -0.010, 0.012, -0.008, 0.010, 0.0}, 0.33);
  s.program.segments.push_back(HoldSegment{0.2});
  s.program.segments.push_back(MoveSegment{-0.015, 0.3});
  s.program.segments.push_back(MoveSegment{0.005, 0.12});
  s.program.segments.push_back(MoveSegment{-0.010, 0.2});
  s.program.segments.push_back(MoveSegment{0.0, 0.4});
  s.program.segments.push_back(HoldSegment{0.1});
  // about 4 Hz, decaying
  AppendMoves(s.program.segments,
              {0.004, -0.004, 0.004, -0.004, 0.003, -0.003, 0.003, -0.003, 0.002, -0.002, 0.0},
              0.125);
  s.program.segments.push_back(HoldSegment{0.2});
  s.program.segments.push_back(MoveSegment{0.0, 0.3});
  s.program.segments.push_back(HoldSegment{0.2});

  s.simulation.noise.sigma_y = 1e-6;
  s.simulation.noise.sigma_p = 1e4;
  s.simulation.noise.feed_back = true;
  s.simulation.noise.seed = 4;
  return s;
}

/// The commissioning scenario with another noise seed and/or a shorter run (t_end > 0 [s]).
inline Scenario CommissioningScenario(std::uint64_t seed, double t_end = 0.0) {
  Scenario s = CommissioningScenario();
  s.simulation.noise.seed = seed;
  s.simulation.t_end = t_end;
  return s;
}

/// The long closed loop of tests/identification/closed_loop_test.cc and
/// tests/apps/reference_iv_cli_test.cc: the rig of data/logs/rig.toml (the commissioning
/// scenario without dry friction: k = 2500 N/m, b = 140 N s/m, M = 5.9 kg, ra 10 % below the
/// controllers' nominal model), its program repeated `repeats` times (15: 120.4 s at 1 kHz),
/// the 1 um / 0.1 bar sensor noise of seed `seed` fed back to the controllers.
inline Scenario RigLoopScenario(std::uint64_t seed, int repeats = 15) {
  Scenario s = CommissioningScenario(seed);
  s.plant.F_C = s.plant.F_S = 0.0;  // data/logs/rig.toml: no dry friction
  const std::vector<Segment> once = s.program.segments;
  for (int r = 1; r < repeats; ++r) {
    s.program.segments.insert(s.program.segments.end(), once.begin(), once.end());
  }
  return s;
}

/// The logged channels (t, u, y, p1, p2, the reference y_d, and F = S (p1 - p2) of the noisy
/// pressures when `with_force`) of a completed run `r`, as a validated log named `source`.
/// @throws std::runtime_error if the run did not complete.
inline Log LogOf(const SimulationResult& r, const std::string& source = "simulated",
                 bool with_force = false) {
  if (!r.ok()) throw std::runtime_error("SimulatedLog: " + r.message);
  Log log;
  log.source = source;
  log.t = r.series.column("t");
  log.u = r.series.column("u");
  log.y = r.series.column("y");
  log.p1 = r.series.column("p1");
  log.p2 = r.series.column("p2");
  if (with_force) log.F = r.series.column("F");
  log.y_d = r.series.column("y_d");
  ValidateLog(log, 1e-6, 10);
  return log;
}

/// LogOf the simulation of `scenario`. @throws std::runtime_error if it did not complete.
inline Log SimulatedLog(const Scenario& scenario, bool with_force = false) {
  return LogOf(Simulate(scenario), "simulated", with_force);
}

}  // namespace bumpless::identification::testing
