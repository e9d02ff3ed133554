// Honest switching metrics (issue 14): maxima over every plant sub-step, both directions,
// unknown (not a number) when the run did not see a switch's window.
#include "bumpless/core/metrics.h"

#include <algorithm>
#include <cmath>
#include <memory>
#include <numbers>
#include <stop_token>
#include <vector>

#include <gtest/gtest.h>

#include "bumpless/core/hydraulics.h"
#include "bumpless/core/integrator.h"
#include "bumpless/core/policy_comparison.h"
#include "bumpless/core/simulator.h"
#include "bumpless/core/switch_floor.h"

namespace bumpless {
namespace {

// An independent recomputation of a switch-back's force peak: every control period of the
// window is re-integrated from the logged state with the logged (held) command by the same RK4
// sub-steps, and |F - F_d| is taken at each sub-step. After the switch back the reference is the
// held position y_sp (F_expected constant), so the expected force needs no interpolation.
struct Recomputed {
  double sub_step_peak = 0.0;  // [N]
  double sample_peak = 0.0;    // the same at the control instants only [N]
};

Recomputed RecomputeSwitchBackPeak(const Scenario& s, const SimulationResult& r,
                                   const SwitchEvent& e) {
  const TimeSeries& ts = r.series;
  const auto& t = ts.column("t");
  const int n = static_cast<int>(std::lround(s.controller.Ts / s.simulation.plant_step));
  const double h = s.controller.Ts / n;
  Recomputed out;
  for (std::size_t i = 0; i + 1 < t.size(); ++i) {
    if (t[i] < e.t - 1e-12 || t[i] > e.window_end) continue;
    State x(ts.column("y")[i], ts.column("v")[i], ts.column("p1")[i], ts.column("p2")[i]);
    const double u = ts.column("u")[i];
    const double F_d = ts.column("F_d")[i];
    const auto rhs = [&](const State& z) { return PlantDerivative(s.plant, z, u); };
    out.sample_peak = std::max(out.sample_peak, std::abs(HydraulicForce(s.plant, x) - F_d));
    for (int j = 0; j < n; ++j) {
      if (t[i] + j * h > e.window_end) break;
      out.sub_step_peak = std::max(out.sub_step_peak, std::abs(HydraulicForce(s.plant, x) - F_d));
      x = Rk4Step(rhs, x, h);
    }
  }
  return out;
}

TEST(MetricsTest, SwitchPeaksAreMaximaOverEveryPlantSubStep) {
  Scenario s = DefaultScenario();
  s.switching.policy = SwitchPolicy::kNaive;
  const SimulationResult r = Simulate(s);
  ASSERT_TRUE(r.ok()) << r.message;
  int backs = 0;
  for (const SwitchEvent& e : r.switches) {
    EXPECT_TRUE(e.window_complete);
    if (e.to != Mode::kPosition) continue;
    ++backs;
    const Recomputed ref = RecomputeSwitchBackPeak(s, r, e);
    // Same arithmetic on the same states: equal to rounding of the logged pressures.
    EXPECT_NEAR(e.peak_force_deviation, ref.sub_step_peak, 1e-6 * ref.sub_step_peak)
        << "switch at t = " << e.t;
    // The rig feels more than the control instants show (150 N against 106 N here).
    EXPECT_GT(e.peak_force_deviation, ref.sample_peak * 1.2) << "switch at t = " << e.t;
  }
  EXPECT_EQ(backs, 2);
}

TEST(MetricsTest, NaiveIsStillBadWithTheSubStepMetric) {
  Scenario s = DefaultScenario();  // k = 1e3 N/m
  s.switching.policy = SwitchPolicy::kNaive;
  const SimulationResult r = Simulate(s);
  ASSERT_TRUE(r.ok()) << r.message;
  const std::optional<SwitchPeaks> back = WorstSwitch(r.switches, Mode::kPosition);
  ASSERT_TRUE(back);
  EXPECT_GE(back->force_deviation, 50.0);
  EXPECT_GT(back->jerk, 0.0);
  EXPECT_GT(back->acceleration, 0.0);
}

TEST(MetricsTest, BothDirectionsAreMeasured) {
  const SimulationResult r = Simulate(DefaultScenario());
  ASSERT_TRUE(r.ok()) << r.message;
  const std::optional<SwitchPeaks> to_force = WorstSwitch(r.switches, Mode::kForce);
  const std::optional<SwitchPeaks> back = WorstSwitch(r.switches, Mode::kPosition);
  ASSERT_TRUE(to_force && back);
  EXPECT_EQ(to_force->count, 2);
  EXPECT_EQ(back->count, 2);
  EXPECT_LE(back->force_deviation, DefaultScenario().switching.F_tol);
  // The program's moves were measured too, at the same sub-step sampling.
  EXPECT_GT(r.move_peak_jerk, 0.0);
}

// The S1 -> S2 window of the default program's plain sine measures the force loop tracking the
// start of the sine. Between two control instants the valve command is held while the mass
// accelerates: F(t_k + s) - F(t_k) - (mean rate) s = Kh a (Ts s - s^2) / 2, whatever the law,
// so the sub-step deviation has the floor Kh |a| Ts^2 / 8 (2.0 N per m/s^2 at y_sp = 50 mm on
// the default bench). This is why no switching policy brings that direction under F_tol = 1 N
// at 1 kHz for the plain sine (issue 14); at Ts = 0.25 ms the same switch reads 0.2 N. Pinned to
// the configuration this is about: the continuous-time force law and the plain sine (the
// defaults since issue 14, the sampled-data law and the bumpless force start, centre the ripple
// at half that floor, bumpless/core/switch_floor.h, friction_sweep_test).
TEST(MetricsTest, TheForceEntryPeakHasTheZeroOrderHoldFloor) {
  Scenario s = DefaultScenario();
  s.controller.force.sampled_force_law = false;
  s.switching.force_start_periods = 0.0;
  s.simulation.t_end = 2.35;
  const SimulationResult r = Simulate(s);
  ASSERT_TRUE(r.ok()) << r.message;
  ASSERT_GE(r.switches.size(), 1u);
  const SwitchEvent& e = r.switches[0];
  ASSERT_EQ(e.to, Mode::kForce);
  const double y_sp = 0.05;
  const double Kh = VelocityPressureGain(s.plant, y_sp) * s.plant.S;  // [N/m]
  const double Ts = s.controller.Ts;
  double a_max = 0.0;
  const auto& t = r.series.column("t");
  const auto& a = r.series.column("a");
  for (std::size_t i = 0; i < t.size(); ++i) {
    if (t[i] >= e.t && t[i] <= e.window_end) a_max = std::max(a_max, std::abs(a[i]));
  }
  const double floor = Kh * a_max * Ts * Ts / 8.0;
  EXPECT_GT(floor, s.switching.F_tol);
  EXPECT_GE(e.peak_force_deviation, floor);
  // Four times faster sampling: the floor drops 16-fold and the entry is within F_tol.
  Scenario fast = s;
  fast.controller.Ts = 0.25e-3;
  const SimulationResult f = Simulate(fast);
  ASSERT_TRUE(f.ok()) << f.message;
  EXPECT_LE(f.switches[0].peak_force_deviation, s.switching.F_tol);
}

TEST(MetricsTest, ARunThatLeavesTheStrokeHasNoPeaks) {
  Scenario s = DefaultScenario();
  // 400 N on a 1000 N/m spring asks for 0.4 m: the piston hits the end of stroke in the phase.
  s.program.segments = {HoldSegment{0.1}, ForceSineSegment{400.0, 1.0, 1.0, 0.0}, HoldSegment{0.5}};
  s.switching.force_start_periods = 0.0;  // the window is metrics_window alone (no blend in it)
  const SimulationResult r = Simulate(s);
  ASSERT_EQ(r.status, SimulationStatus::kLeftPhysicalDomain);
  ASSERT_EQ(r.switches.size(), 1u);
  // The S1 -> S2 window (0.2 s) closed before the event; the unseen rest is not claimed.
  EXPECT_TRUE(r.switches[0].window_complete);
  Scenario early = s;
  early.switching.metrics_window = 5.0;  // the event falls inside the window
  const SimulationResult cut = Simulate(early);
  ASSERT_EQ(cut.switches.size(), 1u);
  EXPECT_FALSE(cut.switches[0].window_complete);
  EXPECT_FALSE(WorstSwitch(cut.switches, Mode::kForce));

  const std::vector<PolicyRun> runs = ComparePolicies(s);
  for (const PolicyRun& p : runs) {
    EXPECT_NE(p.status, SimulationStatus::kCompleted) << p.name;
    EXPECT_FALSE(p.switch_back) << p.name;
    EXPECT_FALSE(p.switch_to_force) << p.name;
    EXPECT_FALSE(p.peak_force_deviation()) << p.name;
    EXPECT_FALSE(p.all_feasible) << p.name;
    EXPECT_FALSE(p.WithinTolerance(1e9)) << p.name;
  }
}

TEST(PolicyComparisonTest, AStopRequestCancelsEveryRunAndClaimsNoPeak) {
  // On the heap: GCC 12 under -fsanitize=address reads a local stop_source's constructor
  // (_M_state(*this)) as a use of it uninitialised (-Wmaybe-uninitialized).
  const auto source = std::make_unique<std::stop_source>();
  source->request_stop();
  PolicyComparisonOptions options;
  options.threads = 2;
  options.stop = source->get_token();
  const std::vector<PolicyRun> runs = ComparePolicies(DefaultScenario(), options);
  ASSERT_EQ(runs.size(), 6u);
  for (const PolicyRun& p : runs) {
    EXPECT_EQ(p.status, SimulationStatus::kCancelled) << p.name;
    EXPECT_FALSE(p.peak_force_deviation()) << p.name;
    EXPECT_FALSE(p.all_feasible) << p.name;
    EXPECT_FALSE(p.WithinTolerance(1e9)) << p.name;
  }
}

// The hold-ripple floor of a switch to force (switch_floor.h): M |a| tan^2(w_h Ts / 4), w_h^2 =
// Kh / M, Kh = beta S^2 (1/V1 + 1/V2) written out here from the chambers' volumes, |a| the
// expected acceleration's lower bound; none for a switch back. 1.114 N per m/s^2 at y_sp = 50 mm
// on the default bench (the figure its header quotes), 1.12 times Kh |a| Ts^2 / 16, its limit
// for w_h Ts -> 0.
TEST(SwitchFloorTest, TheFloorIsTheHoldRippleAtTheHeldPosition) {
  const PlantParams p = DefaultScenario().plant;
  const double Ts = 1e-3, y_sp = 0.05;
  const double V1 = p.V0 + p.S * y_sp, V2 = p.V0 - p.S * y_sp;
  const double Kh = p.beta * p.S * p.S * (1.0 / V1 + 1.0 / V2);  // [N/m]
  const double x = 0.25 * std::sqrt(Kh / p.M) * Ts;              // w_h Ts / 4 [rad]
  SwitchEvent e;
  e.to = Mode::kForce;
  e.peak_acceleration = 2.0;
  e.acceleration_jump = 0.5;
  EXPECT_NEAR(HoldRippleFloor(p, Ts, y_sp, e), p.M * 1.5 * std::tan(x) * std::tan(x), 1e-12);
  EXPECT_NEAR(HoldRippleFloor(p, Ts, y_sp, e) / 1.5, 1.114, 0.005);
  EXPECT_NEAR(HoldRippleFloor(p, Ts, y_sp, e) / (Kh * 1.5 * Ts * Ts / 16.0), 1.12, 0.01);
  // An acceleration the switch itself causes raises the peak, not the floor.
  e.acceleration_jump = 2.5;
  EXPECT_EQ(HoldRippleFloor(p, Ts, y_sp, e), 0.0);
  // A short period: the quadratic bulge's half, a quarter of it at half the period.
  e.acceleration_jump = 0.5;
  EXPECT_NEAR(HoldRippleFloor(p, 1e-5, y_sp, e), Kh * 1.5 * 1e-10 / 16.0, 1e-4 * Kh * 1.5e-10);
  EXPECT_NEAR(HoldRippleFloor(p, 0.5e-5, y_sp, e), HoldRippleFloor(p, 1e-5, y_sp, e) / 4.0,
              1e-4 * HoldRippleFloor(p, 1e-5, y_sp, e));
  // A hold of half the hydraulic period or more has no floor.
  EXPECT_EQ(HoldRippleFloor(p, 4.0 * std::numbers::pi / std::sqrt(Kh / p.M), y_sp, e), 0.0);
  e.to = Mode::kPosition;
  EXPECT_EQ(HoldRippleFloor(p, Ts, y_sp, e), 0.0);
}

// The floor against a direct measurement of the ripple of held commands (switch_floor.h): the
// default bench's load driven at a constant a_ref (F_expected = L(y0, 0) + M a_ref held, the
// load passing y0 = 50 mm half way), each hold's command chosen, from the state at its sample,
// to minimise that hold's max |F - F_expected| over 100 RK4 sub-steps of the nonlinear plant
// (golden section on u: max |affine| is convex). The holds settle at the floor: over the second
// half, max |E| / floor is 1.000 to 1.001 at Ts = 1 ms (Kh |a| Ts^2 / 16 is 12 % low) and 0.988
// to 1.000 at 2 ms (61 % low), the floor at the hold's own y.
TEST(SwitchFloorTest, TheFloorIsTheSmallestRippleOfAHeldCommand) {
  for (const double Ts : {1e-3, 2e-3}) {
    PlantParams p = DefaultScenario().plant;
    p.k = 1e-3;  // [N/m]: a free load, so that a_ref stays constant
    p.b = 0.0;
    const double a_ref = 4.0, y0 = 0.05;  // [m/s^2], [m]
    const int holds = static_cast<int>(std::lround(0.2 / Ts)), n = 100;
    const double F_exp = LoadForce(p, y0, 0.0) + p.M * a_ref;  // [N]
    State x{};
    x[kY] = y0;
    x[kV] = -0.5 * a_ref * holds * Ts;
    const double dp = F_exp / p.S;
    x[kP1] = 0.5 * (p.pP + p.pT + dp);
    x[kP2] = 0.5 * (p.pP + p.pT - dp);
    const auto hold = [&](double u, State* end) {
      const auto f = [&](const State& z) { return PlantDerivative<double, 4>(p, z, u); };
      State z = x;
      double m = 0.0;
      for (int i = 0; i < n; ++i) {
        z = Rk4Step(f, z, Ts / n);
        m = std::max(m, std::abs(HydraulicForce(p, z) - F_exp));
      }
      if (end) *end = z;
      return m;
    };
    double lo_share = 1e300, hi_share = 0.0, hi_quadratic = 0.0;
    for (int k = 0; k < holds; ++k) {
      double lo = -p.u_max, hi = p.u_max;
      for (int it = 0; it < 80; ++it) {
        const double u1 = lo + 0.382 * (hi - lo), u2 = lo + 0.618 * (hi - lo);
        if (hold(u1, nullptr) < hold(u2, nullptr)) {
          hi = u2;
        } else {
          lo = u1;
        }
      }
      SwitchEvent e;
      e.to = Mode::kForce;
      e.peak_acceleration = a_ref;
      const double floor = HoldRippleFloor(p, Ts, x[kY], e);
      const double Kh = VelocityPressureGain(p, x[kY]) * p.S;
      State end;
      const double ripple = hold(0.5 * (lo + hi), &end);
      if (2 * k >= holds) {
        lo_share = std::min(lo_share, ripple / floor);
        hi_share = std::max(hi_share, ripple / floor);
        hi_quadratic = std::max(hi_quadratic, ripple / (Kh * a_ref * Ts * Ts / 16.0));
      }
      x = end;
    }
    EXPECT_GT(lo_share, 0.98) << "Ts " << Ts;
    EXPECT_LT(hi_share, 1.005) << "Ts " << Ts;
    // The quadratic bulge alone (the floor before): too low.
    EXPECT_GT(hi_quadratic, 1.1) << "Ts " << Ts;
  }
}

// PolicyRun::WithinTolerance judges a switch back by its peak and a switch to force by its
// excess over its floor: a to-force peak 1.5 F_tol above its floor fails, one just under F_tol
// above it passes, whatever the peak itself; a switch back has no floor.
TEST(PolicyRunTest, ASwitchToForceIsJudgedByItsExcessOverItsFloor) {
  const double F_tol = 1.0;
  PolicyRun r;
  r.status = SimulationStatus::kCompleted;
  r.switch_back = SwitchPeaks{2, 0.5, 0.0, 0.0, 0.0, 0.0};
  r.switch_to_force = SwitchPeaks{2, 3.4, 0.0, 0.0, 0.0, 0.0};
  r.switch_to_force_floor = 2.5;
  r.switch_to_force_excess = 3.4 - 2.5;
  EXPECT_TRUE(r.WithinTolerance(F_tol));
  r.switch_to_force->force_deviation = 2.5 + 0.999 * F_tol;
  r.switch_to_force_excess = 0.999 * F_tol;
  EXPECT_TRUE(r.WithinTolerance(F_tol));
  r.switch_to_force->force_deviation = 2.5 + 1.5 * F_tol;
  r.switch_to_force_excess = 1.5 * F_tol;
  EXPECT_FALSE(r.WithinTolerance(F_tol));
  // The switch back: its peak as it is.
  r.switch_to_force_excess = 0.5;
  r.switch_back->force_deviation = 1.001 * F_tol;
  EXPECT_FALSE(r.WithinTolerance(F_tol));
  r.switch_back->force_deviation = 0.999 * F_tol;
  EXPECT_TRUE(r.WithinTolerance(F_tol));
  // Unknown excess (an incomplete window): no claim.
  r.switch_to_force_excess.reset();
  EXPECT_FALSE(r.WithinTolerance(F_tol));
}

// ComparePolicies fills the excess from the run's own switches: the largest peak - floor over
// the switches to force, each at its phase's y_sp (recomputed here from the program), and the
// verdict flips exactly where F_tol crosses the larger of the switch-back peak and that excess.
TEST(PolicyComparisonTest, TheExcessIsTheRunsLargestPeakAboveItsFloor) {
  const Scenario s = DefaultScenario();
  const std::vector<double> y_sp = ForcePhasePositions(s.program);
  for (const PolicyRun& r : ComparePolicies(s)) {
    ASSERT_EQ(r.status, SimulationStatus::kCompleted) << r.name;
    ASSERT_TRUE(r.switch_to_force_excess && r.switch_to_force_floor && r.switch_back) << r.name;
    double excess = -1e300, floor = 0.0;
    int count = 0;
    for (const SwitchEvent& e : r.switches) {
      if (e.to != Mode::kForce) continue;
      ++count;
      const double f =
          HoldRippleFloor(s.plant, s.controller.Ts, y_sp.at(static_cast<std::size_t>(e.phase)), e);
      EXPECT_GT(f, 0.0) << r.name << ": the sine accelerates the load";
      // The floor takes Kh at y_sp; the 1 Hz phase moves the load +-50 mm about it, where Kh is
      // up to 9 % lower (switch_floor.h): its peak is 0.3 % below its floor (2.172 N, 2.179 N).
      EXPECT_LT(0.99 * f, e.peak_force_deviation) << r.name;
      if (e.peak_force_deviation - f > excess) {
        excess = e.peak_force_deviation - f;
        floor = f;
      }
    }
    ASSERT_EQ(count, 2) << r.name;
    EXPECT_DOUBLE_EQ(*r.switch_to_force_excess, excess) << r.name;
    EXPECT_DOUBLE_EQ(*r.switch_to_force_floor, floor) << r.name;
    EXPECT_LT(excess, r.switch_to_force->force_deviation) << r.name;
    const double worst = std::max(r.switch_back->force_deviation, excess);
    EXPECT_TRUE(r.residual_rests) << r.name << ": frictionless";
    EXPECT_TRUE(r.WithinTolerance(worst * (1.0 + 1e-12))) << r.name;
    EXPECT_FALSE(r.WithinTolerance(worst * (1.0 - 1e-9))) << r.name;
  }
}

}  // namespace
}  // namespace bumpless
