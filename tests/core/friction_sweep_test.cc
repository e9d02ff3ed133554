// The friction sweep of issue 14 (slow: 48 runs of the default program, ~20 simulated s each,
// half of them the abrupt-start comparison below; 31 s on a loaded 2-core machine).
//
// F_C = F_S in {0, 5, 20, 50} N x k in {1e3, 1e4, 1e5} N/m x b in {100 N s/m, 2 sqrt(k M)},
// the friction known to the controllers (their model is the plant, as after identification),
// the default controller and program (force amplitudes scaled with k as 50 N k / (1000 N/m)
// stays in stroke), the re-initialised switch back and the bumpless start of the force phases
// (force_start_periods = 0.75). Measured per case: the worst switch-back peak |F - F_expected|
// (sub-step maxima over the whole path and the rest after it), the worst position-to-force
// peak, and the load's jerk around the switches back against the program's moves'. The table
// is printed and recorded; the assertions are the points that hold (see each).
//
// Position-to-force switches. Abrupt start (the program's sine from the switch on, column
// "to-F abrupt", 0.2 s window): 2.1 to 91 N, from two mechanisms.
//   - The held offset: at the switch F differs from the sine's F0 by what holds the load
//     (stiction, the position error in the friction band): 1.77 and 2.10 N at k = 1e3 N/m and
//     50 N, where the load stays stuck through the phase. The force loop removes it within one
//     period, and the metric sees it whole.
//   - The slope step: the sine starts at full slope A w (314 N/s to 31 kN/s), which rings the
//     lightly damped load at k = 1e4, 1e5 N/m (6.5 and 21 Hz); the sampled force loop's error
//     follows the load's acceleration (below), 77.7 N at k = 1e5 N/m, b = 100 N s/m.
// The bumpless start (supervisor.h, trajectory.h ForceStartBlend) plans at the switch, from the
// measured F and dF only, a reference that starts there and fades the program's sine in over
// 0.75 of its periods; the window covers the whole blend and metrics_window after it. Column
// "to-F blended": 0.21 to 37 N (0.21, 0.24 N at k = 1e3 N/m, 50 N: within F_tol; k = 1e5 N/m:
// 10 to 29 N). The cost (column "dev."): during the blend the reference departs from the
// program's by up to 0.9 A (the first 0.75 period of the sine is faded in).
//
// What is left is the force loop's own tracking floor (column "F floor": max |F - F_d| over the
// second half of each force segment, the program's sine unchanged there): 0.23 to 30 N, growing
// with the amplitude (with k) and the friction. It is 1 N only where the load is held (k = 1e3
// N/m, 50 N). Its mechanism, measured on the default bench (k = 1e3 N/m, 50 N at 1 Hz,
// frictionless): e_F = -2.5 to -3 N per m/s^2 of load acceleration, proportional to 1 / K_f
// (K_f = 500 1/s doubles it; without the velocity prediction -10 to -12 N s^2/m). Within a
// held period the prediction's Kh (v + a Ts/2 - v(t)) makes the force ripple by Kh a Ts^2 / 8
// (2.7 N at 1.35 m/s^2), the ripple accelerates the mass, and the period's compression integral
// misses about Kh^2 a Ts^4 / (24 M): the hydraulic mode (260 Hz, Ts w_h = 1.6 rad) is not slow
// against the 1 kHz hold, so the half-sample prediction leaves an added mass of about 2.5 kg.
// A switch within 1 N on these sines needs a better force law (an exact ZOH feed-forward of the
// hydraulic mode), not a better switch. So the target of the acceptance (F_tol, else <= 2 N)
// holds only for the held cases; elsewhere the test asserts that the switch stays within twice
// the floor (measured worst 1.78x: 37.2 against 20.9 N at k = 1e4 N/m, b = 100 N s/m, 50 N, the
// 2 Hz phase). (Numbers: this test, ctest -R friction_sweep -V.)

#include <algorithm>
#include <cmath>
#include <iostream>
#include <sstream>
#include <string>
#include <variant>

#include <gtest/gtest.h>

#include "bumpless/core/simulator.h"
#include "bumpless/core/trajectory.h"

namespace bumpless {
namespace {

// The bumpless start of the force phases (supervisor.h, SwitchingOptions::force_start_periods),
// in periods of the segment's sine [1].
constexpr double kStartPeriods = 0.75;
// The to-force peak at the control instants against the tracking floor [1] (see the header).
constexpr double kFloorShare = 2.0;

Scenario SweepCase(double F, double k, double b, double start_periods = kStartPeriods) {
  Scenario s = DefaultScenario();
  s.plant.k = k;
  s.plant.b = b;
  s.plant.F_C = s.plant.F_S = F;
  for (Segment& seg : s.program.segments) {
    if (auto* f = std::get_if<ForceSineSegment>(&seg)) f->amplitude *= k / 1000.0;
  }
  s.switching.policy = SwitchPolicy::kReinitialised;
  s.switching.force_start_periods = start_periods;
  return s;
}

struct Worst {
  double back = 0.0, to_force = 0.0, jerk = 0.0;  // sub-step maxima [N], [N], [m/s^3]
  double to_force_instants = 0.0;                 // the to-force peak at the control instants [N]
  double floor = 0.0;      // the force loop's own tracking floor of the program's sine [N]
  double deviation = 0.0;  // max |F_d - the program's F_d| (the blend's cost) [N]
};

// Per S1 -> S2 switch, from the logged control instants: the peak |F - F_d| over the switch's
// window; the tracking floor, max |F - F_d| over the second half of the force segment (the
// switch's transient has decayed there, the program's sine runs unchanged); and the deviation
// of the reference from the program's own sine (ForceSine from the switch, F0 = L(y_sp, 0)).
Worst Measure(const Scenario& s, const SimulationResult& r) {
  Worst w;
  const auto& t = r.series.column("t");
  const auto& F = r.series.column("F");
  const auto& F_d = r.series.column("F_d");
  std::vector<const ForceSineSegment*> sines;
  for (const Segment& seg : s.program.segments) {
    if (const auto* f = std::get_if<ForceSineSegment>(&seg)) sines.push_back(f);
  }
  for (const SwitchEvent& e : r.switches) {
    if (e.to == Mode::kPosition) {
      w.back = std::max(w.back, e.peak_force_deviation);
      w.jerk = std::max(w.jerk, e.peak_jerk);
      continue;
    }
    w.to_force = std::max(w.to_force, e.peak_force_deviation);
    const ForceSineSegment& f = *sines.at(static_cast<std::size_t>(e.phase));
    const double y_sp = r.dead_zones.at(static_cast<std::size_t>(e.phase)).y_sp;
    const ForceSine program{
        e.t, LoadForce(s.plant, y_sp, 0.0), f.amplitude, f.frequency, f.periods, f.ramp_periods};
    const double t_zm = e.t + program.duration();
    for (std::size_t i = 0; i < t.size(); ++i) {
      const double error = std::abs(F[i] - F_d[i]);
      if (t[i] >= e.t && t[i] <= e.window_end) {
        w.to_force_instants = std::max(w.to_force_instants, error);
      }
      if (t[i] >= e.t + 0.5 * program.duration() && t[i] < t_zm) w.floor = std::max(w.floor, error);
      if (t[i] >= e.t && t[i] < t_zm) {
        w.deviation = std::max(w.deviation, std::abs(F_d[i] - program.Evaluate(t[i]).F));
      }
    }
  }
  return w;
}

TEST(FrictionSweepTest, ReinitialisedSwitchBackWithKnownFriction) {
  std::ostringstream table;
  table << "F [N]  k [N/m]  b [N s/m]  back dF [N]  to-F abrupt [N]  to-F blended [N]  "
           "(instants) [N]  F floor [N]  dev. [N]  jerk / moves'  dead [s]  feasible\n";
  int cases = 0, back_within = 0, back_within_2 = 0, to_force_within = 0, below_floor = 0;
  for (double F : {0.0, 5.0, 20.0, 50.0}) {
    for (double k : {1e3, 1e4, 1e5}) {
      for (bool critical : {false, true}) {
        const double M = DefaultPlant().M;
        const double b = critical ? 2.0 * std::sqrt(k * M) : 100.0;
        const Scenario scenario = SweepCase(F, k, b);
        const SimulationResult r = Simulate(scenario);
        ASSERT_TRUE(r.ok()) << F << " N, k = " << k << ", b = " << b << ": " << r.message;
        const Worst w = Measure(scenario, r);
        double dead = 0.0;
        bool feasible = true;
        for (const DeadZoneDecision& d : r.dead_zones) {
          dead += d.width;
          feasible = feasible && d.feasible;
        }
        ++cases;
        if (w.back <= 1.0) ++back_within;
        if (w.back <= 2.0) ++back_within_2;
        if (w.to_force <= 1.0) ++to_force_within;
        // Before: the same case with the program's sine from the switch on (abrupt start).
        const Scenario abrupt_case = SweepCase(F, k, b, 0.0);
        const SimulationResult abrupt = Simulate(abrupt_case);
        ASSERT_TRUE(abrupt.ok()) << abrupt.message;
        const Worst a = Measure(abrupt_case, abrupt);
        char line[240];
        std::snprintf(line, sizeof line,
                      "%5.0f  %7.0e  %9.1f  %11.4g  %15.4g  %16.4g  %14.4g  %11.4g  %8.4g  %13.3g  "
                      "%8.3f  %s\n",
                      F, k, b, w.back, a.to_force, w.to_force, w.to_force_instants, w.floor,
                      w.deviation, w.jerk / r.move_peak_jerk, dead, feasible ? "yes" : "no");
        table << line;
        const std::string where =
            std::to_string(F) + " N, k = " + std::to_string(k) + ", b = " + std::to_string(b);
        // Holds on every case: the switch back's measured jerk is no larger than the
        // program's own moves' at the same sampling.
        EXPECT_LE(w.jerk, r.move_peak_jerk) << where;
        // Holds on every case with friction (issue 14 acceptance): the re-initialised switch
        // back within F_tol, 5 to 50 N of known friction, k = 1e3..1e5 N/m, under- and
        // critically damped. It broke (up to 4.6 N at 50 N, 1.14 N at 20 N) with the position
        // law's friction term at the measured velocity (controllers.h). Frictionless, the
        // supervisor's best policy is the analytic dead zone where the re-initialised one is
        // not within F_tol (k = 1e5 N/m, critical damping: 1.09 N with the rest velocity at the
        // budget's eps_v, 2.8 N at 1 mm/s; dead_zone.h).
        EXPECT_TRUE(feasible) << where;
        if (F > 0.0) {
          EXPECT_LE(w.back, 1.0) << where;
        } else if (w.back > 1.0) {
          Scenario analytic = SweepCase(F, k, b);
          analytic.switching.policy = SwitchPolicy::kAnalytic;
          const SimulationResult an = Simulate(analytic);
          ASSERT_TRUE(an.ok()) << an.message;
          const double back = Measure(analytic, an).back;
          std::snprintf(line, sizeof line, "    (frictionless, analytic: back dF %.4g N)\n", back);
          table << line;
          EXPECT_LE(back, 1.0) << "frictionless, k = " << k << ", b = " << b;
        }
        // Position to force (see the header). Where the force loop's own tracking of the
        // program's sine is within F_tol (the load held by its friction), the blended switch is
        // within F_tol, sub-step maxima over the blend and the window after it.
        if (w.floor <= 1.0) {
          ++below_floor;
          EXPECT_LE(w.to_force, 1.0) << where;
        }
        // Everywhere: the blended switch (sub-step maxima) within twice the loop's own
        // tracking floor of the program's sine (see the header; not the acceptance's target).
        EXPECT_LE(w.to_force, std::max(1.0, kFloorShare * w.floor)) << where;
      }
    }
  }
  std::cout << table.str();
  // The within-F_tol assertion above is not vacuous: the held cases (50 N, k = 1e3 N/m).
  EXPECT_GE(below_floor, 2);
  RecordProperty("table", table.str());
  RecordProperty("switch_back_within_1N", back_within);
  RecordProperty("switch_back_within_2N", back_within_2);
  RecordProperty("to_force_within_1N", to_force_within);
  RecordProperty("cases", cases);
}

}  // namespace
}  // namespace bumpless
