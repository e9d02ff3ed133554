// The friction sweep of issue 14 (slow: 48 runs of the default program, ~20 simulated s each,
// half of them the smooth-start diagnostic below).
//
// F_C = F_S in {0, 5, 20, 50} N x k in {1e3, 1e4, 1e5} N/m x b in {100 N s/m, 2 sqrt(k M)},
// the friction known to the controllers (their model is the plant, as after identification),
// the default controller and program (force amplitudes scaled with k as 50 N k / (1000 N/m)
// stays in stroke), the re-initialised switch back. Measured per case: the worst switch-back
// peak |F - F_expected| (sub-step maxima over the whole path and the rest after it), the worst
// position-to-force peak, and the load's jerk around the switches back against the program's
// moves'. The table is printed and recorded; the assertions are the points that hold (see
// each), the others are the floors reported in the issue note.
//
// Position-to-force switches (the acceptance asks for F_tol; not reached, measured). The peak
// over the S1 -> S2 window is the force law's error against the program's sine, which starts at
// full slope F_max w (ramp_periods = 0; 50 N k / (1000 N/m) at 1 Hz: 314 N/s to 31 kN/s). Per
// case the table prints it (to-F dF: 2.1 to 91 N) beside the tracking floor of the sampled
// force loop over the rest of the sine (F floor: 0.33 to 52 N, growing with the amplitude,
// i.e. with k, and with the friction). Diagnostic: the same case with a smooth start
// (ramp_periods = 0.25, a different program, chosen before the run; column smooth to-F: 2.1 to
// 47 N) is lower at k = 1e5 N/m, b = 100 N s/m (40.5 against 77.7 N) but higher at k = 1e4 N/m,
// b = 100 N s/m (44 against 24 N) and at k = 1e3 N/m below 50 N: the slope step at the switch
// is not the main cause. What bounds the S1 -> S2 peak is the force loop's tracking of a fast,
// k-scaled sine on a lightly damped load, far above 1 N wherever the floor is; only at k = 1e3
// N/m with 50 N of friction (the load stuck, floor 0.33 to 0.41 N) is the 2.1 N peak a switch
// transient of its own. (Numbers: this test, ctest -R friction_sweep.)

#include <algorithm>
#include <cmath>
#include <iostream>
#include <sstream>
#include <string>
#include <variant>

#include <gtest/gtest.h>

#include "bumpless/core/simulator.h"

namespace bumpless {
namespace {

Scenario SweepCase(double F, double k, double b) {
  Scenario s = DefaultScenario();
  s.plant.k = k;
  s.plant.b = b;
  s.plant.F_C = s.plant.F_S = F;
  for (Segment& seg : s.program.segments) {
    if (auto* f = std::get_if<ForceSineSegment>(&seg)) f->amplitude *= k / 1000.0;
  }
  s.switching.policy = SwitchPolicy::kReinitialised;
  return s;
}

struct Worst {
  double back = 0.0, to_force = 0.0, jerk = 0.0;
  double floor = 0.0;            // the force loop's own tracking floor after the windows [N]
  double to_force_excess = 0.0;  // max over the switches of peak - max(F_tol, floor) [N]
};

// The sampled force loop's tracking floor of a force phase: max |F - F_d| at the control
// instants from the end of its S1 -> S2 window to the end of the force segment (the dead zone
// is F_d = F0, not the sine).
double ForceFloor(const SimulationResult& r, const SwitchEvent& e, double t_zm) {
  const auto& t = r.series.column("t");
  const auto& F = r.series.column("F");
  const auto& F_d = r.series.column("F_d");
  double floor = 0.0;
  for (std::size_t i = 0; i < t.size(); ++i) {
    if (t[i] > e.window_end && t[i] < t_zm) floor = std::max(floor, std::abs(F[i] - F_d[i]));
  }
  return floor;
}

Worst Measure(const SimulationResult& r, double F_tol) {
  Worst w;
  w.to_force_excess = -1e300;
  for (const SwitchEvent& e : r.switches) {
    if (e.to == Mode::kPosition) {
      w.back = std::max(w.back, e.peak_force_deviation);
      w.jerk = std::max(w.jerk, e.peak_jerk);
    } else {
      w.to_force = std::max(w.to_force, e.peak_force_deviation);
      const double t_zm = r.dead_zones.at(static_cast<std::size_t>(e.phase)).t_zm;
      const double floor = ForceFloor(r, e, t_zm);
      w.floor = std::max(w.floor, floor);
      w.to_force_excess =
          std::max(w.to_force_excess, e.peak_force_deviation - std::max(F_tol, floor));
    }
  }
  return w;
}

TEST(FrictionSweepTest, ReinitialisedSwitchBackWithKnownFriction) {
  std::ostringstream table;
  table << "F [N]  k [N/m]  b [N s/m]   back dF [N]  to-F dF [N]  F floor [N]  jerk / moves'  "
           "dead [s]  feasible  smooth to-F [N]\n";
  int cases = 0, back_within = 0, back_within_2 = 0;
  double smooth_worst = 0.0;  // [N]
  for (double F : {0.0, 5.0, 20.0, 50.0}) {
    for (double k : {1e3, 1e4, 1e5}) {
      for (bool critical : {false, true}) {
        const double M = DefaultPlant().M;
        const double b = critical ? 2.0 * std::sqrt(k * M) : 100.0;
        const SimulationResult r = Simulate(SweepCase(F, k, b));
        ASSERT_TRUE(r.ok()) << F << " N, k = " << k << ", b = " << b << ": " << r.message;
        const Worst w = Measure(r, 1.0);
        double dead = 0.0;
        bool feasible = true;
        for (const DeadZoneDecision& d : r.dead_zones) {
          dead += d.width;
          feasible = feasible && d.feasible;
        }
        ++cases;
        if (w.back <= 1.0) ++back_within;
        if (w.back <= 2.0) ++back_within_2;
        // The diagnostic of the header: the same case, its force segments started smoothly.
        Scenario smooth = SweepCase(F, k, b);
        for (Segment& seg : smooth.program.segments) {
          if (auto* f = std::get_if<ForceSineSegment>(&seg)) f->ramp_periods = 0.25;
        }
        const SimulationResult rs = Simulate(smooth);
        ASSERT_TRUE(rs.ok()) << rs.message;
        const double smooth_to_force = Measure(rs, 1.0).to_force;
        smooth_worst = std::max(smooth_worst, smooth_to_force);
        char line[200];
        std::snprintf(line, sizeof line,
                      "%5.0f  %7.0e  %9.1f  %12.4g %12.4g %12.4g %14.3g %9.3f  %-8s  %12.4g\n", F,
                      k, b, w.back, w.to_force, w.floor, w.jerk / r.move_peak_jerk, dead,
                      feasible ? "yes" : "no", smooth_to_force);
        table << line;
        // Holds on every case: the switch back's measured jerk is no larger than the
        // program's own moves' at the same sampling.
        EXPECT_LE(w.jerk, r.move_peak_jerk) << F << " N, k = " << k << ", b = " << b;
        // Holds on every case with friction (issue 14 acceptance): the re-initialised switch
        // back within F_tol, 5 to 50 N of known friction, k = 1e3..1e5 N/m, under- and
        // critically damped. It broke (up to 4.6 N at 50 N, 1.14 N at 20 N) with the position
        // law's friction term at the measured velocity (controllers.h). Frictionless, the
        // supervisor's best policy is the analytic dead zone where the re-initialised one is
        // not within F_tol (k = 1e5 N/m, critical damping: 1.09 N with the rest velocity at the
        // budget's eps_v, 2.8 N at 1 mm/s; dead_zone.h).
        EXPECT_TRUE(feasible) << F << " N, k = " << k << ", b = " << b;
        if (F > 0.0) {
          EXPECT_LE(w.back, 1.0) << F << " N, k = " << k << ", b = " << b;
        } else if (w.back > 1.0) {
          Scenario analytic = SweepCase(F, k, b);
          analytic.switching.policy = SwitchPolicy::kAnalytic;
          const SimulationResult a = Simulate(analytic);
          ASSERT_TRUE(a.ok()) << a.message;
          const double back = Measure(a, 1.0).back;
          std::snprintf(line, sizeof line, "    (frictionless, analytic: back dF %.4g N)\n", back);
          table << line;
          EXPECT_LE(back, 1.0) << "frictionless, k = " << k << ", b = " << b;
        }
      }
    }
  }
  std::cout << table.str();
  RecordProperty("table", table.str());
  RecordProperty("switch_back_within_1N", back_within);
  RecordProperty("switch_back_within_2N", back_within_2);
  RecordProperty("cases", cases);
  RecordProperty("smooth_start_to_force_worst_N", std::to_string(smooth_worst));
}

}  // namespace
}  // namespace bumpless
