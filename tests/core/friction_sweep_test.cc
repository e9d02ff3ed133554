// The friction sweep of issue 14 (slow: 72 runs of the default program, ~20 simulated s each:
// the tested configuration, the continuous-time force law before it, and the k-scaled program).
//
// F_C = F_S in {0, 5, 20, 50} N x k in {1e3, 1e4, 1e5} N/m x b in {100 N s/m, 2 sqrt(k M)},
// the friction known to the controllers (their model is the plant, as after identification),
// the default controller (its sampled-data force law, controllers.h), the default program, the
// re-initialised switch back and the default bumpless start of the force phases
// (force_start_periods = kDefaultForceStartPeriods = 0.75, supervisor.h), no override. Measured per case: the worst switch-back peak |F - F_expected| (sub-step maxima over
// the whole path and the rest after it), the worst position-to-force peak (sub-step maxima over
// the blend and the window after it), and the load's jerk around the switches back against the
// program's moves', and around the switches to force against the moves' and the held command's
// jerk floor (below). The table is printed and recorded; the assertions are the points that hold.
//
// The program. The acceptance's "amplitudes scaled with k as 50 N k / (1000 N/m) if needed to
// stay in stroke": they are not needed, the default program's amplitudes move the load by 10x
// (k = 1e4 N/m) and 100x (1e5 N/m) less than at k = 1e3 N/m, so the sweep runs the default
// program as it is. The k-scaled program (the same motion at every k) is run beside it and
// tabulated (column "k-scaled to-F"): its position-to-force peaks are the floor below at its
// accelerations (5 m/s^2 at every k in the 2 Hz phase, more where it rings).
//
// The k-scaled program's excess above its floor (issue 14, "k = 1e5 sits 1.55 N above its
// floor"; column "ks excess"). Measured on its worst switch (k = 1e5 N/m, frictionless, b =
// 100 N s/m, the 2 Hz phase, 0.21-0.23 s after the switch, inside the 0.375 s blend), against
// the recorder's floor (the sub-step maximum of M |a_expected| tan^2(w_h(y) Ts / 4) at the load's
// position, SwitchEvent::hold_ripple_floor, metrics.h), two parts:
//   - the floor's own looseness before the recorder took it at every sub-step: the window's lower
//     bound |a|_max - |a - a_expected|_max subtracted q peak, q = tan^2(w_h(y_sp) Ts / 4) = 0.189
//     (1.28 N at 6.78 N); the recorder's floor removed it (switch_floor.h);
//   - the frozen valve gain of the law's linear prediction: the k-scaled force changes by k v Ts
//     ~ 40 N within one hold (100 times k = 1e3 N/m's), so the metering edges' sqrt(pressure
//     drop) changes within it. With the supply pressure 10 times higher (the same change a 10
//     times smaller share of the drop) 0.415 N were left of 1.087 N. The law now solves its
//     equation on the model's nonlinear period for every model (controllers.h; before, only with
//     friction in the model). Measured (this test, before -> after, both with the floor's
//     motion term of switch_floor.h): the k-scaled worst excess 1.334 -> 0.455 N (b = 1536 N
//     s/m: 1.334 -> 0.443 N; b = 100 N s/m: 1.24 -> 0.455 N, peak 6.777 -> 6.022 N, floor 5.533
//     -> 5.567 N), the rest mostly the reference's curvature F_d'' Ts^2 / 2 (0.255 N there),
//     which the law's first-order extension does not know; the worst to-F excess of the sweep
//     0.105 -> 0.016 N; the k = 1e3 N/m peaks 3.300 / 2.248 -> 3.227 / 2.219 N, on their floors
//     3.233 / 2.222 -> 3.226 / 2.218 N (ratio 1.0003 / 1.0003); the smallest to-F peak / floor
//     1.0005 -> 1.0002; Ts = 0.5 ms 0.793 -> 0.773 N; the friction cases nearly unchanged (they
//     took that path already).
// So the k-scaled switches to force are asserted within F_tol above their floor, the rule the
// toolkit applies to every switch to force.
//
// Position-to-force switches. The bumpless start of the force phases (supervisor.h,
// trajectory.h ForceStartBlend, the default force_start_periods = 0.75) plans at the switch, from the
// measured F and dF only, a reference that starts there and fades the program's sine in; the
// window covers the whole blend and metrics_window after it. With the continuous-time force law
// (column "to-F cont.") what was left was the law's own tracking of the sine, e_F = -2.5 to
// -3 N per m/s^2 of load acceleration (the half-sample prediction misses the hydraulic mode,
// w_h Ts = 1.6 to 2.1 rad) and, with friction, the stick events (a load that sticks within a hold
// loses the compression flow of its velocity, Kh v Ts / 2: 20 to 60 N at 50 N of friction).
// The sampled-data force law (controllers.h, ForceGains::sampled_force_law; column "to-F") predicts
// the hold exactly (ZOH of the linearised period, the model's nonlinear period with friction) and
// centres the ripple that no held command removes: within a hold F leaves its chord while the
// load accelerates at a (the piston's velocity changes while the valve's flow is held, and the
// hydraulic mode, w_h Ts = 1.6 rad, rings within the hold). What is left is that ripple, column
// "ripple" = the switch's hold-ripple floor (SwitchEvent::hold_ripple_floor, switch_floor.h: per
// hold the held command's exact minimum M |a_expected| tan^2(w_h Ts / 4) at the load's position,
// or the motion's (Kh Ts^2 / 16) |a_w| where that is smaller, as where the load sticks; the max
// over the window's holds): a held command cannot track the sine better between samples. Every
// case is also held to the rule compare, tune, verify and commission apply: the switch's peak at
// most F_tol above that floor (switch_floor.h WorstToForceExcess; measured: at most 0.016 N, at
// k = 1e3 N/m, 20 N, b = 100 N s/m; 0.105 N
// before the law's nonlinear period was used without friction (k = 1e3 N/m, frictionless, b =
// 100 N s/m), 0.085 N before the motion's term, 0.031 N with the floor at y_sp, 0.366 N with the
// quadratic floor Kh |a| Ts^2 / 16 before, 12 % low). The peak is within F_tol except at k = 1e3 N/m
// (the 2 Hz phase sits at the load's 2.07 Hz resonance, |a| up to 3.7 m/s^2: 3.23 N
// frictionless) and one case at k = 1e4 N/m (5 N, b = 100 N s/m: 1.07 N). So the test asserts
// F_tol where the ripple floor allows it, and everywhere at most kRippleShare times the ripple
// floor. Measured
// (ctest -R FrictionSweep -V): see the table.
//
// The load's jerk around the switches (issue 14, "no larger than during the program's own moves,
// at the same sampling"): the recorder's peak_jerk, the sub-step difference of a for moves,
// switch-backs and switches to force alike (metrics.h). Every switch back is within the moves'
// (column "back jerk / moves'": at most 0.167). A switch to force is not where the force program
// accelerates the load more than the moves do (column "to-F jerk / moves'": 6.2 to 13.6 at k =
// 1e3 N/m): each held command steps dF/dt, and within a hold the jerk runs at -w_h^2 a, so the
// held command leaves a jerk floor proportional to |a| (switch_floor.h, "The jerk of a held
// command"; computed here per hold, SplitToForceJerk). It is the force phase's own tracking:
// the switch's own 20 ms carry at most 1.67 m/s^3; the window's jerk is 0.9967 to 1.203 times
// its floor where the floor exceeds the moves' (column "to-F jerk / floor"); the rest of the
// force segment, away from the switch, reaches up to 16.8 times the moves' (column "steady /
// moves'"). What the switch adds is the start blend's acceleration at k >= 1e4 N/m (window /
// steady up to 1.47; switch_floor.h). Where in the window the k = 1e3 N/m peaks occur
// (after the blend: the steady ripple, not the switch) and the control period that brings them
// within F_tol (Ts = 0.5 ms): FrictionSweepTest.AtHalfAMillisecondTheK1e3CasesAreWithinFTol.

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <iostream>
#include <optional>
#include <sstream>
#include <string>
#include <utility>
#include <vector>
#include <variant>

#include <gtest/gtest.h>

#include "bumpless/core/hydraulics.h"
#include "bumpless/core/integrator.h"
#include "bumpless/core/simulator.h"
#include "bumpless/core/switch_floor.h"
#include "bumpless/core/trajectory.h"
#include "run_with_truth.h"

namespace bumpless {
namespace {

// The position-to-force peak against the hold's ripple floor M |a| tan^2(w_h Ts / 4) [1] (see
// the header; measured 1.0005 to 1.09 with the motion's term where the load sticks, 0.991 to
// 1.07 before it, 0.93 to 1.10 with the floor at y_sp, 1.24 at most with the quadratic floor
// before).
constexpr double kRippleShare = 1.15;

// The switch to force's jerk against the held command's jerk floor (see the header): at most
// kJerkShare times it (measured up to 1.20 where the floor exceeds the moves' jerk, the stick
// events of 20 N of friction at k = 1e3 N/m), and not below kJerkFloorShare times it (measured
// 0.9967 at the lowest: the floor neglects b, k, the valve's pressure-flow term and the change
// of a_expected within a hold, as the force floor does).
constexpr double kJerkShare = 1.25;
constexpr double kJerkFloorShare = 0.99;

struct Variant {
  bool sampled_law = true;  // ForceGains::sampled_force_law
  bool k_scaled = false;    // force amplitudes times k / (1000 N/m)
  double Ts = 0.0;          // control period [s]; 0: the default controller's
};

Scenario SweepCase(double F, double k, double b, Variant variant = {}) {
  Scenario s = DefaultScenario();
  s.plant.k = k;
  s.plant.b = b;
  s.plant.F_C = s.plant.F_S = F;
  if (variant.k_scaled) {
    for (Segment& seg : s.program.segments) {
      if (auto* f = std::get_if<ForceSineSegment>(&seg)) f->amplitude *= k / 1000.0;
    }
  }
  // The default controller (the sampled-data force law) and the default bumpless start of the
  // force phases; only the "before" column turns the law off.
  if (!variant.sampled_law) s.controller.force.sampled_force_law = false;
  if (variant.Ts > 0.0) s.controller.Ts = variant.Ts;
  s.switching.policy = SwitchPolicy::kReinitialised;
  return s;
}

struct Worst {
  double back = 0.0, to_force = 0.0, jerk = 0.0;  // sub-step maxima [N], [N], [m/s^3]
  // The largest to-force peak's share of its switch's ripple floor (hold_ripple_floor), and that
  // floor [1], [N] (see the header).
  double ripple_share = 0.0, ripple = 0.0;
  bool within_floor = true;  // every to-force peak <= max(F_tol, kRippleShare x its floor)
  bool floor_allows = true;  // every to-force switch's ripple floor <= F_tol / kRippleShare
  // The smallest to-force peak / floor (floor > 0) [1]: the floor is a lower bound of the peak.
  double lowest_share = 1e300;
};

Worst Measure(const Scenario& s, const SimulationResult& r) {
  Worst w;
  const double F_tol = s.switching.F_tol;
  for (const SwitchEvent& e : r.switches) {
    if (e.to == Mode::kPosition) {
      w.back = std::max(w.back, e.peak_force_deviation);
      w.jerk = std::max(w.jerk, e.peak_jerk);
      continue;
    }
    // The floor of switch_floor.h, recorded at the load's position (metrics.h).
    const double ripple = e.hold_ripple_floor;
    w.within_floor =
        w.within_floor && e.peak_force_deviation <= std::max(F_tol, kRippleShare * ripple);
    w.floor_allows = w.floor_allows && kRippleShare * ripple <= F_tol;
    if (ripple > 0.0) w.lowest_share = std::min(w.lowest_share, e.peak_force_deviation / ripple);
    if (e.peak_force_deviation > w.to_force) {
      w.to_force = e.peak_force_deviation;
      w.ripple = ripple;
      w.ripple_share = ripple > 0.0 ? e.peak_force_deviation / ripple : 0.0;
    }
  }
  return w;
}

// The load's jerk around the switches to force, recomputed independently of the recorder: the
// run stepped by hand for the plant's true state at each control instant, each period
// re-integrated from it with the logged (held) command at the simulator's RK4 step, the
// acceleration the state's (the velocity component of PlantDerivative, as the recorder takes
// it) and the jerk its difference over consecutive sub-steps (metrics.h). Per switch to force:
struct ToForceJerk {
  double own = 0.0;     // max |jerk| over its own transient, [t_s, t_s + kOwnTransient / K_f]
  double window = 0.0;  // over its window (= SwitchEvent::peak_jerk) [m/s^3]
  double steady = 0.0;  // over the rest of its force segment, ]window_end, t_ZM] [m/s^3]
  double floor = 0.0;   // the held command's jerk floor, max over the window's holds [m/s^3]
};

// The switch's own transient: 20 time constants 1 / K_f of the force loop (K_f Ts = 1 at the
// default 1 ms: the sampled law is deadbeat, e^-20 of the switch's e_F is left), fixed from the
// loop's dynamics, not from the response.
constexpr double kOwnTransient = 20.0;

std::vector<ToForceJerk> SplitToForceJerk(const Scenario& s, const testing::RunWithTruth& run) {
  const SimulationResult& r = run.result;
  const TimeSeries& ts = r.series;  // every control instant (decimation 1)
  const auto& t = ts.column("t");
  const auto& u = ts.column("u");
  const auto& F_d = ts.column("F_d");
  const double Ts = s.controller.Ts;
  const int n = static_cast<int>(std::lround(Ts / s.simulation.plant_step));
  const double h = Ts / n;
  const PlantParams model = s.model.value_or(s.plant);
  const double own = kOwnTransient / s.controller.force.K_f;
  std::vector<ToForceJerk> out(r.switches.size());
  double a_previous = std::nan("");
  for (std::size_t i = 0; i + 1 < t.size() && i < run.truth.size(); ++i) {
    State x = run.truth[i];
    const auto rhs = [&](const State& z) { return PlantDerivative(s.plant, z, u[i]); };
    // This hold's jerk floor (see the header): the frozen-a_ref oscillator's and the motion's.
    const HoldRippleGains g = HoldRippleGainsAt(s.plant, Ts, x[kY]);
    const double a_expected = (F_d[i] - LoadForce(model, x[kY], x[kV])) / model.M;  // [m/s^2]
    double integral_a = 0.0;                                                        // [m/s]
    for (int j = 0; j < n; ++j) {
      const double tj = t[i] + j * h;
      const double a = PlantDerivative(s.plant, x, u[i])[kV];
      const double jerk = std::isnan(a_previous) ? 0.0 : std::abs(a - a_previous) / h;
      a_previous = a;
      integral_a += a * h;
      for (std::size_t m = 0; m < r.switches.size(); ++m) {
        const SwitchEvent& e = r.switches[m];
        if (e.to != Mode::kForce) continue;
        double t_zm = e.window_end;
        for (const DeadZoneDecision& d : r.dead_zones)
          if (d.phase == e.phase) t_zm = d.t_zm;
        ToForceJerk& k = out[m];
        if (tj >= e.t - 1e-12 && tj <= e.window_end) {
          k.window = std::max(k.window, jerk);
          if (tj <= e.t + own) k.own = std::max(k.own, jerk);
        } else if (tj > e.window_end && tj <= t_zm) {
          k.steady = std::max(k.steady, jerk);
        }
      }
      x = Rk4Step(rhs, x, h);
    }
    // Per unit of acceleration, 2 w_h tan(w_h Ts / 4) = 8 sqrt(quadratic tangent) / (M Ts) and
    // w_h^2 / 2 = 8 quadratic / (M Ts^2) (HoldRippleGains, switch_floor.h).
    const double reference =
        8.0 * std::sqrt(g.quadratic * g.tangent) / (s.plant.M * Ts) * std::abs(a_expected);
    const double motion = 8.0 * g.quadratic / (s.plant.M * Ts * Ts) * std::abs(integral_a);
    for (std::size_t m = 0; m < r.switches.size(); ++m) {
      const SwitchEvent& e = r.switches[m];
      if (e.to == Mode::kForce && t[i] >= e.t - 1e-12 && t[i + 1] <= e.window_end + 1e-12)
        out[m].floor = std::max(out[m].floor, std::min(reference, motion));
    }
  }
  return out;
}

TEST(FrictionSweepTest, ReinitialisedSwitchBackWithKnownFriction) {
  // The sweep runs the defaults a test-bench engineer gets (the header): the sampled-data force
  // law and the bumpless start of the force phases.
  ASSERT_TRUE(DefaultScenario().controller.force.sampled_force_law);
  ASSERT_EQ(DefaultScenario().switching.force_start_periods, kDefaultForceStartPeriods);
  ASSERT_GT(kDefaultForceStartPeriods, 0.0);
  std::ostringstream table;
  table << "F [N]  k [N/m]  b [N s/m]  back dF [N]  to-F cont. [N]  to-F [N]  ripple [N]  "
           "to-F / ripple  k-scaled to-F [N]  (ripple) [N]  ks excess [N]  back jerk / moves'  "
           "to-F jerk / moves'  to-F jerk / floor  steady / moves'  dead [s]  feasible\n";
  double worst_excess = 0.0;      // the largest to-force peak above its floor [N]
  double worst_ks_beyond = -1e9;  // k-scaled: the largest excess (the header) [N]
  double lowest_share = 1e300;    // the smallest to-force peak / floor [1]
  // The jerk of the switches to force (the header): the largest own-transient jerk [m/s^3], the
  // range of window jerk / jerk floor where the floor exceeds the moves' [1], the largest
  // window jerk / steady jerk [1], and the cases where the floor allows the moves' jerk.
  double worst_own_jerk = 0.0, lowest_jerk_share = 1e300, highest_jerk_share = 0.0;
  double worst_window_over_steady = 0.0;
  int jerk_floor_allows = 0, jerk_within_moves = 0;
  int cases = 0, back_within = 0, to_force_within = 0, to_force_within_2 = 0, floor_allows = 0;
  for (double F : {0.0, 5.0, 20.0, 50.0}) {
    for (double k : {1e3, 1e4, 1e5}) {
      for (bool critical : {false, true}) {
        const double M = DefaultPlant().M;
        const double b = critical ? 2.0 * std::sqrt(k * M) : 100.0;
        const Scenario scenario = SweepCase(F, k, b);
        const testing::RunWithTruth run = testing::SimulateRecordingTruth(scenario);
        const SimulationResult& r = run.result;
        ASSERT_TRUE(r.ok()) << F << " N, k = " << k << ", b = " << b << ": " << r.message;
        const Worst w = Measure(scenario, r);
        const std::vector<ToForceJerk> jerks = SplitToForceJerk(scenario, run);
        // The rule compare, tune, verify and commission judge a switch to force by
        // (switch_floor.h): its peak above its hold-ripple floor.
        const std::optional<ToForceExcess> excess = WorstToForceExcess(r);
        ASSERT_TRUE(excess.has_value()) << F << " N, k = " << k << ", b = " << b;
        worst_excess = std::max(worst_excess, excess->excess);
        double dead = 0.0;
        bool feasible = true;
        for (const DeadZoneDecision& d : r.dead_zones) {
          dead += d.width;
          feasible = feasible && d.feasible;
        }
        ++cases;
        if (w.back <= 1.0) ++back_within;
        if (w.to_force <= 1.0) ++to_force_within;
        if (w.to_force <= 2.0) ++to_force_within_2;
        // Before: the continuous-time force law (ForceGains::sampled_force_law = false).
        const Scenario continuous_case = SweepCase(F, k, b, {.sampled_law = false});
        const SimulationResult continuous = Simulate(continuous_case);
        ASSERT_TRUE(continuous.ok()) << continuous.message;
        const Worst c = Measure(continuous_case, continuous);
        // Beside: the k-scaled program (see the header; tabulated, not asserted).
        const Scenario scaled_case = SweepCase(F, k, b, {.k_scaled = true});
        const SimulationResult scaled = Simulate(scaled_case);
        ASSERT_TRUE(scaled.ok()) << scaled.message;
        const Worst ks = Measure(scaled_case, scaled);
        // Its switches to force within F_tol above their floor (the header).
        double ks_beyond = -1e9;  // the largest excess [N]
        for (const SwitchEvent& e : scaled.switches) {
          if (e.to != Mode::kForce) continue;
          const double beyond = e.peak_force_deviation - e.hold_ripple_floor;
          ks_beyond = std::max(ks_beyond, beyond);
          worst_ks_beyond = std::max(worst_ks_beyond, beyond);
          EXPECT_LE(beyond, scaled_case.switching.F_tol)
              << "k-scaled, " << F << " N, k = " << k << ", b = " << b << ": peak "
              << e.peak_force_deviation << " N, floor " << e.hold_ripple_floor << " N";
        }
        const std::string where =
            std::to_string(F) + " N, k = " + std::to_string(k) + ", b = " + std::to_string(b);
        // The switches to force's jerk (the header), at the same sampling as the moves' (the
        // recorder's sub-step differences), against the held command's jerk floor.
        const double moves = r.move_peak_jerk;  // [m/s^3]
        ASSERT_GT(moves, 0.0) << where;
        double to_force_jerk = 0.0, to_force_floor = 0.0, steady = 0.0;  // [m/s^3]
        bool case_floor_allows = true, case_within_moves = true;
        for (std::size_t m = 0; m < r.switches.size(); ++m) {
          const SwitchEvent& e = r.switches[m];
          if (e.to != Mode::kForce) continue;
          const ToForceJerk& j = jerks[m];
          const std::string at = where + ", switch " + std::to_string(m);
          // The recomputation is the recorder's jerk.
          EXPECT_NEAR(j.window, e.peak_jerk, 1e-6 * e.peak_jerk) << at;
          // The switch itself adds no jerk: over its own transient the load's jerk is no
          // larger than the moves'.
          EXPECT_LE(j.own, moves) << at;
          worst_own_jerk = std::max(worst_own_jerk, j.own);
          // Over the window: no larger than the moves' where the held command's floor allows
          // it, and everywhere at most kJerkShare times that floor.
          EXPECT_LE(e.peak_jerk, std::max(moves, kJerkShare * j.floor))
              << at << ": " << e.peak_jerk << " m/s^3, floor " << j.floor << " m/s^3, moves' "
              << moves << " m/s^3";
          if (kJerkShare * j.floor <= moves) {
            EXPECT_LE(e.peak_jerk, moves) << at;
          } else {
            case_floor_allows = false;
            // The floor explains it: the window's jerk is not below it (the header).
            EXPECT_GE(e.peak_jerk, kJerkFloorShare * j.floor) << at;
            lowest_jerk_share = std::min(lowest_jerk_share, e.peak_jerk / j.floor);
            highest_jerk_share = std::max(highest_jerk_share, e.peak_jerk / j.floor);
          }
          case_within_moves = case_within_moves && e.peak_jerk <= moves;
          if (j.steady > 0.0)
            worst_window_over_steady = std::max(worst_window_over_steady, e.peak_jerk / j.steady);
          if (e.peak_jerk > to_force_jerk) {
            to_force_jerk = e.peak_jerk;
            to_force_floor = j.floor;
          }
          steady = std::max(steady, j.steady);
        }
        if (case_floor_allows) ++jerk_floor_allows;
        if (case_within_moves) ++jerk_within_moves;
        char line[400];
        std::snprintf(line, sizeof line,
                      "%5.0f  %7.0e  %9.1f  %11.4g  %14.4g  %8.4g  %10.4g  %13.3g  %17.4g  %12.4g  "
                      "%13.3g  %18.3g  %18.3g  %17.3g  %15.3g  %8.3f  %s\n",
                      F, k, b, w.back, c.to_force, w.to_force, w.ripple, w.ripple_share,
                      ks.to_force, ks.ripple, ks_beyond, w.jerk / moves, to_force_jerk / moves,
                      to_force_floor > 0.0 ? to_force_jerk / to_force_floor : 0.0, steady / moves,
                      dead, feasible ? "yes" : "no");
        table << line;
        // Holds on every case: the switch back's measured jerk is no larger than the
        // program's own moves' at the same sampling.
        EXPECT_LE(w.jerk, r.move_peak_jerk) << where;
        // Holds on every case (issue 14 acceptance): the re-initialised switch back within
        // F_tol, 0 to 50 N of known friction, k = 1e3..1e5 N/m, under- and critically damped,
        // sub-step maxima over the whole path and its rest. Frictionless, where it is not, the
        // supervisor's best policy is the analytic dead zone (dead_zone.h).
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
        // Position to force (see the header): within F_tol where the hold's ripple floor allows
        // it, and everywhere within kRippleShare times that floor, sub-step maxima over the
        // blend and the window after it.
        if (w.floor_allows) {
          ++floor_allows;
          EXPECT_LE(w.to_force, 1.0) << where;
        }
        EXPECT_TRUE(w.within_floor) << where << ": " << w.to_force << " N, ripple " << w.ripple;
        // No to-force peak below its floor (switch_floor.h: where the load sticks the floor is
        // the motion's; with the frozen-a_ref floor alone the 50 N, k = 1e5 N/m, b = 1536 N s/m
        // case had peak / floor 0.991, 8.61 mN against 8.69 mN).
        EXPECT_GE(w.lowest_share, 1.0) << where;
        lowest_share = std::min(lowest_share, w.lowest_share);
        // Every case (issue 14 acceptance, as the toolkit judges it): the switch to force adds
        // at most F_tol to its floor.
        EXPECT_LE(excess->excess, scenario.switching.F_tol)
            << where << ": peak " << excess->peak << " N, floor " << excess->floor << " N";
        // The sampled law is never worse than the continuous one where that one exceeds F_tol.
        EXPECT_LE(w.to_force, std::max(1.0, c.to_force)) << where;
      }
    }
  }
  table << "worst to-F peak above its floor: " << worst_excess
        << " N; k-scaled, above its floor: " << worst_ks_beyond
        << " N; smallest to-F peak / floor: " << lowest_share << "\n";
  table << "to-F jerk: own transient at most " << worst_own_jerk
        << " m/s^3; window / jerk floor in [" << lowest_jerk_share << ", " << highest_jerk_share
        << "] where the floor exceeds the "
        << "moves'; window / steady at most " << worst_window_over_steady << "; "
        << jerk_within_moves << " of " << cases << " cases within the moves' jerk, "
        << jerk_floor_allows << " where the floor allows it\n";
  std::cout << table.str();
  // The within-F_tol assertion above is not vacuous (measured: 17 of 24 cases within F_tol,
  // 20 within 2 N; the continuous law: 10 and 15).
  EXPECT_GE(floor_allows, 12);
  EXPECT_GE(to_force_within, 17);
  // The jerk assertion "no larger than the moves'" is not vacuous (the header).
  EXPECT_GE(jerk_floor_allows, 12);
  RecordProperty("table", table.str());
  RecordProperty("switch_back_within_1N", back_within);
  RecordProperty("to_force_within_1N", to_force_within);
  RecordProperty("to_force_within_2N", to_force_within_2);
  RecordProperty("cases", cases);
  RecordProperty("worst_to_force_excess_N", std::to_string(worst_excess));
}

// Where inside its window each position-to-force peak occurs, and what the switch itself does.
struct ToForceTiming {
  double peak = 0.0;   // the window's peak |F - F_expected| (sub-step maxima) [N]
  double after = 0.0;  // end of the control period in which it was reached, after t_s [s]
  double blend = 0.0;  // the blend's length (settle_until - t_s) [s]
  // The peak over the switch's own transient, [t_s, t_s + kOwnTransient / K_f] [N].
  double switch_own = 0.0;
};

// Runs `s` one control period at a time and returns the result with, per S1 -> S2 switch, when
// its window's peak was reached (SwitchEvent::peak_force_deviation as it accumulates) and the
// peak over the switch's own transient.
std::pair<SimulationResult, std::vector<ToForceTiming>> SimulateTimed(const Scenario& s) {
  Simulation sim(s);
  std::vector<ToForceTiming> timing;
  const double own = kOwnTransient / s.controller.force.K_f;
  while (sim.Step()) {
    const std::vector<SwitchEvent>& switches = sim.switches();
    if (timing.size() < switches.size()) timing.resize(switches.size());
    for (std::size_t i = 0; i < switches.size(); ++i) {
      const SwitchEvent& e = switches[i];
      if (e.to != Mode::kForce) continue;
      if (e.peak_force_deviation > timing[i].peak) {
        timing[i].peak = e.peak_force_deviation;
        timing[i].after = sim.time() - e.t;
      }
      if (sim.time() - e.t <= own + 1e-9) timing[i].switch_own = e.peak_force_deviation;
    }
  }
  SimulationResult r = std::move(sim).Finish();
  for (std::size_t i = 0; i < timing.size() && i < r.switches.size(); ++i) {
    timing[i].blend = r.switches[i].window_end - r.switches[i].t - s.switching.metrics_window;
  }
  return {std::move(r), std::move(timing)};
}

// The rig recipe of the k = 1e3 N/m cases (README, "Dry friction"): the default program, the
// default controller and bench, the control period halved, Ts = 0.5 ms (nothing else changes:
// the plant's RK4 step 10 us still divides it, the dead zones and the sampled force law are
// computed for the period they run at; K_f stays 1000 1/s, K_f Ts = 0.5: with K_f = 2000 1/s,
// deadbeat again, the worst peak was 0.785 N instead of 0.793 N with the law's linear
// prediction, measured, not needed).
//
// Why the period (issue 14, the last stop's "left"): at Ts = 1 ms the position-to-force peaks
// at k = 1e3 N/m are 3.23 / 2.84 / 2.22 / 2.03 N (F = 0 / 5 N, b = 100 / 153.6 N s/m, the 2 Hz
// phase; 3.30 / 2.84 / 2.25 / 2.03 N with the law's linear prediction, the frictionless
// figures below measured with it). Measured here (SimulateTimed): the switch's own transient, the first 20 / K_f = 20 ms,
// peaks at <= 0.0002 N; each window's peak is reached 0.45-0.51 s after the switch, after the
// 0.375 s blend, in the 0.2 s of metrics_window where the program's full 2 Hz sine is tracked.
// There M |a_expected| tan^2(w_h(y) Ts / 4) at the load's position and time (the hold-ripple
// floor of switch_floor.h, evaluated at that instant from the logged a, F, F_d and y) is 3.232 /
// 2.829 / 2.223 / 2.017 N: the peak is the steady force-tracking ripple of the held command
// (at most 0.07 N above its local floor), not the switch. It is not a short window either: run
// over the whole force phase (metrics_window = 5 s, a diagnostic, not the metric) the same
// ripple reaches 3.93 / 3.51 / 2.50 / 2.32 N as the 2 Hz sine, near the load's 2.07 Hz
// resonance, builds up. The window is fixed before the run (the blend the supervisor plans at
// the switch, 0.75 periods of the program's sine, plus metrics_window = 0.2 s; it is not
// derived from the force loop's settling, 1 / K_f = 1 ms, which it exceeds 575 times). The
// floor scales with tan^2(w_h Ts / 4) ~ Ts^2: at 0.5 ms it is 4.2 times lower.
TEST(FrictionSweepTest, AtHalfAMillisecondTheK1e3CasesAreWithinFTol) {
  const double M = DefaultPlant().M;
  const double k = 1e3;
  double worst_back = 0.0, worst_to_force = 0.0, worst_own = 0.0;
  std::ostringstream table;
  table << "Ts [ms]  F [N]  b [N s/m]  back dF [N]  to-F [N]  at [s]  blend [s]  own [N]\n";
  for (double Ts : {1e-3, 5e-4}) {
    for (double F : {0.0, 5.0, 20.0, 50.0}) {
      for (double b : {100.0, 2.0 * std::sqrt(k * M)}) {
        const Scenario scenario = SweepCase(F, k, b, {.Ts = Ts});
        const auto [r, timing] = SimulateTimed(scenario);
        const std::string where = "Ts = " + std::to_string(Ts) + " s, " + std::to_string(F) +
                                  " N, b = " + std::to_string(b);
        ASSERT_TRUE(r.ok()) << where << ": " << r.message;
        const Worst w = Measure(scenario, r);
        ToForceTiming worst;
        for (std::size_t i = 0; i < timing.size(); ++i) {
          if (r.switches[i].to != Mode::kForce) continue;
          ASSERT_TRUE(r.switches[i].window_complete) << where;
          // The timing's peak is the metric's (the same accumulation).
          EXPECT_EQ(timing[i].peak, r.switches[i].peak_force_deviation) << where;
          // The switch itself is no bump: its own transient is far below F_tol, at both periods.
          EXPECT_LE(timing[i].switch_own, 0.01) << where;
          worst_own = std::max(worst_own, timing[i].switch_own);
          if (timing[i].peak > worst.peak) worst = timing[i];
        }
        bool feasible = true;
        for (const DeadZoneDecision& d : r.dead_zones) feasible = feasible && d.feasible;
        EXPECT_TRUE(feasible) << where;
        EXPECT_LE(w.jerk, r.move_peak_jerk) << where;
        char line[160];
        std::snprintf(line, sizeof line,
                      "%7.1f  %5.0f  %9.1f  %11.4g  %8.4g  %6.3f  %9.3f  %7.2g\n", Ts * 1e3, F, b,
                      w.back, w.to_force, worst.after, worst.blend, worst.switch_own);
        table << line;
        if (Ts < 1e-3) {
          // The recipe (README): every switch back and every switch to force within F_tol.
          EXPECT_LE(w.back, scenario.switching.F_tol) << where;
          EXPECT_LE(w.to_force, scenario.switching.F_tol) << where;
          worst_back = std::max(worst_back, w.back);
          worst_to_force = std::max(worst_to_force, w.to_force);
        } else if (w.to_force > scenario.switching.F_tol) {
          // At 1 ms the peaks above F_tol are reached after the blend, in the steady tracking of
          // the program's sine (the header), not at the switch.
          EXPECT_GT(worst.after, worst.blend) << where;
        }
      }
    }
  }
  table << "Ts = 0.5 ms: worst switch back " << worst_back << " N, worst switch to force "
        << worst_to_force << " N; worst own transient " << worst_own << " N\n";
  std::cout << table.str();
  // Not vacuous: the 0.5 ms switches to force are not all near zero (measured 0.773 N).
  EXPECT_GT(worst_to_force, 0.5);
  RecordProperty("table", table.str());
}

// The k-scaled program at Ts = 0.5 ms (issue 14 leftovers, "a 1.104 N peak in the window's last
// control period against a 0.626 N floor"): k = 1e5 N/m, frictionless, the 1 Hz phase (its
// force amplitude 5 kN, the load +-50 mm about y_sp = 50 mm), b = 100 and 2 sqrt(k M) N s/m.
// With the law's linear prediction of the hold (the valve's gain frozen at the sample, used alone
// without friction in the model before the nonlinear period was used for every model) the peak
// was reached in the window's last control period because it was still growing there with the
// load's speed (stepping the run, Simulation::Step): 0.958 N at 0.904 s after the switch (|v|
// 0.258 m/s) -> 1.104 N at 0.9505 s (0.299 m/s; the window ends at 0.95 s: the 0.75 s blend and
// metrics_window = 0.2 s), with metrics_window = 0.3 s 1.177 N at 1.05 s: at |v| = 0.3 m/s the
// k-scaled force changes by k v Ts = 15 N within one hold, so the metering edges' sqrt(pressure
// drop) and the chambers' volumes change within it, which the linear period does not see. Not
// the program's next segment, not the blend, not a reference discontinuity, not the metric's
// boundary. The same runs with F_C = F_S = 1 mN (the law then took the model's nonlinear period)
// peaked at 0.694 / 0.684 N at 0.42 / 0.43 s, where |a| is largest.
// The law now solves its equation on the model's nonlinear period for every model
// (controllers.h), so the frictionless runs are the 1 mN ones: measured (this test) peaks
// 0.6940 / 0.6838 N at 0.4195 / 0.4320 s (|v| 0.103 / 0.098 m/s), 0.076 / 0.077 N above their
// floors 0.6176 / 0.6070 N, and a window 0.1 s longer sees no larger peak; with F_C = F_S = 1 mN
// 0.6939 / 0.6838 N at the same instants.
struct GrowingPeak {
  double peak = 0.0;    // the first switch to force's window peak [N]
  double floor = 0.0;   // its hold_ripple_floor [N]
  double at = 0.0;      // when it was reached, after the switch [s]
  double speed = 0.0;   // |v| at that instant [m/s]
  double window = 0.0;  // window_end - t_s [s]
};

GrowingPeak FirstToForcePeak(const Scenario& s) {
  Simulation sim(s);
  GrowingPeak g;
  while (sim.Step()) {
    const std::vector<SwitchEvent>& switches = sim.switches();
    if (switches.empty() || switches[0].to != Mode::kForce) continue;
    if (switches[0].peak_force_deviation > g.peak) {
      g.peak = switches[0].peak_force_deviation;
      g.at = sim.time() - switches[0].t;
      g.speed = std::abs(sim.state()[kV]);
    }
  }
  const SimulationResult r = std::move(sim).Finish();
  EXPECT_TRUE(r.ok()) << r.message;
  if (!r.switches.empty()) {
    EXPECT_TRUE(r.switches[0].window_complete);
    EXPECT_EQ(r.switches[0].peak_force_deviation, g.peak);
    g.floor = r.switches[0].hold_ripple_floor;
    g.window = r.switches[0].window_end - r.switches[0].t;
  }
  return g;
}

TEST(FrictionSweepTest, AtHalfAMillisecondTheKScaledPeakIsWhereTheAccelerationIsLargest) {
  const double M = DefaultPlant().M, k = 1e5, Ts = 5e-4;
  for (const double b : {100.0, 2.0 * std::sqrt(k * M)}) {
    const Scenario base = SweepCase(0.0, k, b, {.k_scaled = true, .Ts = Ts});
    Scenario longer = base;
    longer.switching.metrics_window = base.switching.metrics_window + 0.1;  // [s]
    const Scenario friction = SweepCase(1e-3, k, b, {.k_scaled = true, .Ts = Ts});
    const GrowingPeak g = FirstToForcePeak(base), l = FirstToForcePeak(longer),
                      n = FirstToForcePeak(friction);
    std::printf(
        "b = %.1f N s/m: peak %.4f N at %.4f s (|v| %.3f m/s, window %.3f s), floor %.4f "
        "N; window +0.1 s: %.4f N at %.4f s; F_C = F_S = 1 mN: %.4f N at %.4f s, floor "
        "%.4f N\n",
        b, g.peak, g.at, g.speed, g.window, g.floor, l.peak, l.at, n.peak, n.at, n.floor);
    const std::string where = "b = " + std::to_string(b);
    ASSERT_GT(g.floor, 0.5) << where;  // not vacuous: the 1 Hz phase's ripple floor
    // The peak is where |a| is largest, in the window's first half, near its floor ...
    EXPECT_LT(g.at, 0.5 * g.window) << where;
    EXPECT_LT(g.peak - g.floor, 0.1) << where;
    // ... not still growing at the window's end: a longer window sees no larger peak.
    EXPECT_EQ(l.peak, g.peak) << where;
    // The frictionless law is the one with friction in the model (the same nonlinear period).
    EXPECT_NEAR(n.peak, g.peak, 1e-3) << where;
  }
}

}  // namespace
}  // namespace bumpless
