// The friction sweep of issue 14 (slow: 24 runs of the default program, ~20 simulated s each).
//
// F_C = F_S in {0, 5, 20, 50} N x k in {1e3, 1e4, 1e5} N/m x b in {100 N s/m, 2 sqrt(k M)},
// the friction known to the controllers (their model is the plant, as after identification),
// the default controller and program (force amplitudes scaled with k as 50 N k / (1000 N/m)
// stays in stroke), the re-initialised switch back. Measured per case: the worst switch-back
// peak |F - F_expected| (sub-step maxima over the whole path and the rest after it), the worst
// position-to-force peak, and the load's jerk around the switches back against the program's
// moves'. The table is printed and recorded; the assertions are the points that hold (see
// each), the others are the floors reported in the issue note. The position-to-force column is
// the force law's tracking error of the (k-scaled) sine over the window, not a transient of
// the switch (it grows with the amplitude, not with the friction).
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
};

Worst Measure(const SimulationResult& r) {
  Worst w;
  for (const SwitchEvent& e : r.switches) {
    if (e.to == Mode::kPosition) {
      w.back = std::max(w.back, e.peak_force_deviation);
      w.jerk = std::max(w.jerk, e.peak_jerk);
    } else {
      w.to_force = std::max(w.to_force, e.peak_force_deviation);
    }
  }
  return w;
}

TEST(FrictionSweepTest, ReinitialisedSwitchBackWithKnownFriction) {
  std::ostringstream table;
  table << "F [N]  k [N/m]  b [N s/m]   back dF [N]  to-F dF [N]  jerk / moves'  dead [s]  "
           "feasible\n";
  int cases = 0, back_within = 0, back_within_2 = 0;
  for (double F : {0.0, 5.0, 20.0, 50.0}) {
    for (double k : {1e3, 1e4, 1e5}) {
      for (bool critical : {false, true}) {
        const double M = DefaultPlant().M;
        const double b = critical ? 2.0 * std::sqrt(k * M) : 100.0;
        const SimulationResult r = Simulate(SweepCase(F, k, b));
        ASSERT_TRUE(r.ok()) << F << " N, k = " << k << ", b = " << b << ": " << r.message;
        const Worst w = Measure(r);
        double dead = 0.0;
        bool feasible = true;
        for (const DeadZoneDecision& d : r.dead_zones) {
          dead += d.width;
          feasible = feasible && d.feasible;
        }
        ++cases;
        if (w.back <= 1.0) ++back_within;
        if (w.back <= 2.0) ++back_within_2;
        char line[160];
        std::snprintf(line, sizeof line, "%5.0f  %7.0e  %9.1f  %12.4g %12.4g %14.3g %9.3f  %s\n", F,
                      k, b, w.back, w.to_force, w.jerk / r.move_peak_jerk, dead,
                      feasible ? "yes" : "no");
        table << line;
        // Holds on every case: the switch back's measured jerk is no larger than the
        // program's own moves' at the same sampling.
        EXPECT_LE(w.jerk, r.move_peak_jerk) << F << " N, k = " << k << ", b = " << b;
        // Holds with up to 5 N of known friction on the softer springs (k <= 1e4 N/m): the
        // re-initialised switch back within F_tol. Not yet (measured floors, the issue note):
        // 20 N ~1.0-1.14 N, 50 N ~4.6 N, and k = 1e5 N/m at critical damping 2.8-18 N (there
        // F - F_expected is k times the position law's tracking error along the path).
        if (F <= 5.0 && k <= 1e4) {
          EXPECT_LE(w.back, 1.0) << F << " N, k = " << k << ", b = " << b;
        }
      }
    }
  }
  std::cout << table.str();
  RecordProperty("table", table.str());
  RecordProperty("switch_back_within_1N", back_within);
  RecordProperty("switch_back_within_2N", back_within_2);
  RecordProperty("cases", cases);
}

}  // namespace
}  // namespace bumpless
