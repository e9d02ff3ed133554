// Honest switching metrics (issue 14): maxima over every plant sub-step, both directions,
// unknown (not a number) when the run did not see a switch's window.
#include "bumpless/core/metrics.h"

#include <algorithm>
#include <cmath>
#include <cstdio>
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
#include "run_with_truth.h"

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

// A run stepped by hand: its result and the plant's true state at each control instant.
using testing::RunWithTruth;
using testing::SimulateRecordingTruth;

// max |error(x, t)| of the control periods whose logged mode passes `take`: at their control
// instants (samples) and at n RK4 sub-steps of each period re-integrated from the true state
// with the logged (held) command (fine); the run's last instant starts no period.
struct ReintegratedMax {
  double fine = 0.0;     // [unit of error]
  double samples = 0.0;  // [unit of error]
  int periods = 0;
};
template <class Take, class Error>
ReintegratedMax MaxOverReintegratedPeriods(const Scenario& s, const SimulationResult& r,
                                           const std::vector<State>& truth, int n, Take take,
                                           Error error) {
  const TimeSeries& ts = r.series;  // every control instant (decimation 1)
  const auto& t = ts.column("t");
  EXPECT_EQ(truth.size(), t.size());
  const double h = s.controller.Ts / n;
  ReintegratedMax m;
  for (std::size_t i = 0; i + 1 < t.size() && i < truth.size(); ++i) {
    if (!take(ts.column("mode")[i])) continue;
    ++m.periods;
    State x = truth[i];
    m.samples = std::max(m.samples, std::abs(error(x, t[i])));
    const double u = ts.column("u")[i];
    const auto rhs = [&](const State& z) { return PlantDerivative(s.plant, z, u); };
    for (int j = 0; j < n; ++j) {
      m.fine = std::max(m.fine, std::abs(error(x, t[i] + j * h)));
      x = Rk4Step(rhs, x, h);
    }
  }
  return m;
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

// The position phase's max |y - y_d| is the rig's (metrics.h): over every plant sub-step, y_d
// the position reference at the sub-step's own time. Recomputed independently: the run stepped
// by hand for the plant's true state at each control instant, each period re-integrated from it
// with the logged (held) command at a quarter of the simulator's RK4 step, y_d written out here
// from the program's 7th-order move (trajectory.h), not read from the run. A fast move (50 mm in
// 0.1 s, |a_d| up to 29 m/s^2) on the default bench, no force phase: the recomputed max
// (6.86241 mm) agrees with the recorder's to 2e-10 m and lies 1.6 um (2.4e-4 of it) above the
// control instants' max, which is all the recorder took before.
TEST(MetricsTest, TheTrackingMaxIsOverEveryPlantSubStep) {
  Scenario s = DefaultScenario();
  const double t_move = 0.05, T = 0.1, y1 = 0.05;  // [s], [s], [m]
  s.program.y_start = 0.0;
  s.program.segments = {HoldSegment{t_move}, MoveSegment{y1, T}, HoldSegment{0.1}};
  const RunWithTruth run = SimulateRecordingTruth(s);
  const SimulationResult& r = run.result;
  const std::vector<State>& truth = run.truth;  // the plant's state at each control instant
  ASSERT_TRUE(r.ok()) << r.message;
  ASSERT_EQ(r.phases.size(), 1u);
  ASSERT_EQ(r.phases[0].mode, Mode::kPosition);
  const auto y_d = [&](double t) {  // the move, from rest at 0 to rest at y1 [m]
    const double tau = std::clamp((t - t_move) / T, 0.0, 1.0);
    return y1 * tau * tau * tau * tau * (35.0 + tau * (-84.0 + tau * (70.0 - 20.0 * tau)));
  };
  const int n = 4 * static_cast<int>(std::lround(s.controller.Ts / s.simulation.plant_step));
  const ReintegratedMax m = MaxOverReintegratedPeriods(
      s, r, truth, n, [](double) { return true; },
      [&](const State& x, double t) { return x[kY] - y_d(t); });
  const double fine = m.fine, samples = m.samples;  // [m]
  const double recorded = r.phases[0].max_error;
  EXPECT_NEAR(recorded, fine, 1e-7 * fine);
  EXPECT_GT(recorded - samples, 1e-4 * samples)
      << "recorded " << recorded << " m, control instants " << samples << " m";
}

// The force phase's max |F - F_d| is the rig's too (metrics.h): over every plant sub-step, F_d
// the force reference at the sub-step's own time. Recomputed independently: the run stepped by
// hand for the plant's true state at each control instant of the force phase (the dead zone
// included), each period re-integrated from it with the logged (held) command by the
// simulator's RK4 step, F = HydraulicForce(plant, x) (the controllers' model is the plant here)
// and F_d written out here from the program, F0 + A sin(2 pi f (t - t0)) in the segment and F0
// after it (no envelope, no start blend), not read from the run. A fast sine (50 N at 10 Hz)
// on the default bench moves F_d by up to 2 pi f A Ts = 3.1 N within a period: the
// recomputed max agrees with the recorder's to rounding and lies above the control instants'
// max, which is all the recorder took before (figures printed).
TEST(MetricsTest, TheForceTrackingMaxIsOverEveryPlantSubStep) {
  Scenario s = DefaultScenario();
  const double t0 = 0.1, A = 50.0, f = 10.0, n_periods = 3.0;  // [s], [N], [Hz], [-]
  s.program.y_start = 0.0;
  s.program.segments = {HoldSegment{t0}, ForceSineSegment{A, f, n_periods, 0.0}, HoldSegment{0.3}};
  s.switching.force_start_periods = 0.0;  // the program's sine from the switch on
  const RunWithTruth run = SimulateRecordingTruth(s);
  const SimulationResult& r = run.result;
  const std::vector<State>& truth = run.truth;  // the plant's state at each control instant
  ASSERT_TRUE(r.ok()) << r.message;
  ASSERT_EQ(r.phases.size(), 3u);
  const PhaseMetrics& phase = r.phases[1];
  ASSERT_EQ(phase.mode, Mode::kForce);
  ASSERT_NEAR(phase.t_begin, t0, 1e-9) << "the force phase starts with its segment";
  const double F0 = LoadForce(s.plant, s.program.y_start, 0.0);  // [N]
  const auto F_d = [&](double t) {  // the program's force reference [N]
    const double tau = t - t0;
    if (tau < 0.0 || tau >= n_periods / f) return F0;
    return F0 + A * std::sin(2.0 * std::numbers::pi * f * tau);
  };
  const int n = static_cast<int>(std::lround(s.controller.Ts / s.simulation.plant_step));
  const ReintegratedMax m = MaxOverReintegratedPeriods(
      s, r, truth, n, [](double mode) { return mode == static_cast<double>(Mode::kForce); },
      [&](const State& x, double t) { return HydraulicForce(s.plant, x) - F_d(t); });
  const double fine = m.fine, samples = m.samples;  // [N]
  const int periods = m.periods;
  ASSERT_GT(periods, static_cast<int>(n_periods / f / s.controller.Ts) - 2);
  std::printf(
      "force phase max |F - F_d|: recorded %.6g N, sub-steps %.6g N, control instants "
      "%.6g N over %d periods\n",
      phase.max_error, fine, samples, periods);
  EXPECT_NEAR(phase.max_error, fine, 1e-9 * fine);
  EXPECT_GT(phase.max_error - samples, 1e-3 * samples)
      << "recorded " << phase.max_error << " N, control instants " << samples << " N";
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

// The hold-ripple gain (switch_floor.h): M tan^2(w_h(y) Ts / 4), w_h(y)^2 = Kh(y) / M, Kh =
// beta S^2 (1/V1 + 1/V2) written out here from the chambers' volumes at y. 1.114 N per m/s^2 at
// y = 50 mm on the default bench (the figure its header quotes), 1.12 times Kh Ts^2 / 16, its
// limit for w_h Ts -> 0; lower towards mid-stroke, where Kh is least.
TEST(SwitchFloorTest, TheGainIsTheHoldRipplePerUnitAccelerationAtThePosition) {
  const PlantParams p = DefaultScenario().plant;
  const double Ts = 1e-3;
  const auto Kh_at = [&p](double y) {
    const double V1 = p.V0 + p.S * y, V2 = p.V0 - p.S * y;
    return p.beta * p.S * p.S * (1.0 / V1 + 1.0 / V2);  // [N/m]
  };
  for (const double y : {0.0, 0.05, 0.1}) {
    const double x = 0.25 * std::sqrt(Kh_at(y) / p.M) * Ts;  // w_h Ts / 4 [rad]
    EXPECT_NEAR(HoldRippleGain(p, Ts, y), p.M * std::tan(x) * std::tan(x), 1e-12) << y;
  }
  const double y = 0.05, Kh = Kh_at(y);
  EXPECT_NEAR(HoldRippleGain(p, Ts, y), 1.114, 0.005);
  EXPECT_NEAR(HoldRippleGain(p, Ts, y) / (Kh * Ts * Ts / 16.0), 1.12, 0.01);
  EXPECT_LT(HoldRippleGain(p, Ts, 0.0), HoldRippleGain(p, Ts, y));
  // A short period: the quadratic bulge's half, a quarter of it at half the period.
  EXPECT_NEAR(HoldRippleGain(p, 1e-5, y), Kh * 1e-10 / 16.0, 1e-4 * Kh * 1e-10);
  EXPECT_NEAR(HoldRippleGain(p, 0.5e-5, y), HoldRippleGain(p, 1e-5, y) / 4.0,
              1e-4 * HoldRippleGain(p, 1e-5, y));
  // A hold of half the hydraulic period or more has no floor.
  EXPECT_EQ(HoldRippleGain(p, 4.0 * std::numbers::pi / std::sqrt(Kh / p.M), y), 0.0);
}

// The recorder's floor (metrics.h, switch_floor.h): per complete hold, the smaller of M tan^2(w_h
// Ts / 4) max |a_expected| and (Kh Ts^2 / 16) |a_w| (a_w the hat-weighted mean of the plant's a),
// w_h and Kh at the load's position at the hold's sample; the window's max over its holds. Fed
// by hand, 100 sub-steps a hold, E = F - F_expected on the centred orbit of switch_floor.h, E(s)
// = E_eq + A cos(w_h (s - Ts / 2)), E_eq = -M a_ref, A = -2 E_eq / (1 + cos(w_h Ts / 2)), and
// the load's a = a_ref + E / M: there both terms are the floor, M |a_ref| tan^2(w_h Ts / 4).
// Hold 1 at y = 50 mm (a_ref = 2 m/s^2), hold 2 at mid-stroke (2.05 m/s^2, where the gain is
// least) with a bump of 30 N at one sub-step that raises a (a bump raises the peak, not the
// floor), hold 3 cut by the run's end (adds nothing, though its a_expected is 10 m/s^2); a
// switch back has none.
TEST(SwitchFloorTest, TheRecorderTakesEachHoldsFloorAtItsPosition) {
  const PlantParams p = DefaultScenario().plant;
  const double Ts = 1e-3;
  constexpr int n = 100;
  const double h = Ts / n;
  MetricsRecorder rec(p, p, Ts, 1.0, 4);
  const auto state = [&p](double y, double v, double F) {
    State x;
    const double mean = 0.5 * (p.pP + p.pT);
    x << y, v, mean + 0.5 * F / p.S, mean - 0.5 * F / p.S;
    return x;
  };
  // E on the centred orbit at y [N].
  const auto orbit = [&p, Ts](double y, double a_ref, double s) {
    const double w = std::sqrt(VelocityPressureGain(p, y) * p.S / p.M);  // w_h [rad/s]
    const double E_eq = -p.M * a_ref;
    const double A = -2.0 * E_eq / (1.0 + std::cos(0.5 * w * Ts));
    return E_eq + A * std::cos(w * (s - 0.5 * Ts));
  };
  SupervisorOutput out;
  out.mode = Mode::kForce;
  out.switched = true;
  double peak = 0.0;
  const auto run_hold = [&](int k, double y, double a_ref, int bump_at, int sub_steps) {
    out.force = {LoadForce(p, y, 0.0) + p.M * a_ref, 0.0};  // a_expected = a_ref at (y, 0)
    for (int i = 0; i < sub_steps; ++i) {
      const double E = orbit(y, a_ref, i * h) + (i == bump_at ? 30.0 : 0.0);
      const State x = state(y, 0.0, out.force.F + E);
      const double a = a_ref + E / p.M, t = k * Ts + i * h;
      peak = std::max(peak, std::abs(E));
      if (i == 0) {
        rec.Record(t, x, a, out, 0.0, 0);
        out.switched = false;
      } else {
        rec.RecordSubStep(t, x, a, out.force.F);
      }
    }
  };
  run_hold(0, 0.05, 2.0, -1, n);
  run_hold(1, 0.0, 2.05, 60, n);
  run_hold(2, 0.05, 10.0, -1, n / 2);
  rec.Close(2.5 * Ts, true);
  ASSERT_EQ(rec.switches().size(), 1u);
  const SwitchEvent& e = rec.switches()[0];
  const double hold1 = 2.0 * HoldRippleGain(p, Ts, 0.05), hold2 = 2.05 * HoldRippleGain(p, Ts, 0.0);
  ASSERT_GT(hold1, hold2);  // the gain at mid-stroke is the least
  // Hold 1's floor, to the hat mean's sub-step sum (O(h^2)).
  EXPECT_NEAR(e.hold_ripple_floor, hold1, 1e-3 * hold1);
  EXPECT_NEAR(e.peak_force_deviation, peak, 1e-6);
  EXPECT_GT(e.peak_force_deviation, 30.0);
  // Not the gain at y_sp for hold 2's larger |a_expected|, and not hold 3's cut hold.
  EXPECT_LT(e.hold_ripple_floor, 0.99 * 2.05 * HoldRippleGain(p, Ts, 0.05));
  out.mode = Mode::kPosition;
  out.switched = true;
  out.position = {0.0, 0.0, 0.0, 0.0};
  MetricsRecorder back(p, p, Ts, 1.0, 4);
  back.Record(0.0, state(0.0, 0.0, LoadForce(p, 0.0, 0.0)), 0.0, out, 0.1, 0);
  back.Record(Ts, state(0.0, 0.0, LoadForce(p, 0.0, 0.0)), 0.0, out, 0.1, 0);
  ASSERT_EQ(back.switches().size(), 2u);
  EXPECT_EQ(back.switches()[0].hold_ripple_floor, 0.0);
}

// Where the load sticks (switch_floor.h, "the floor the motion allows"): a stuck load, a = 0,
// leaves E linear in each hold, which a held command keeps at 0, so no ripple is left, while
// F_expected - L(y, 0) = M 2 m/s^2 gives a_expected = 2 m/s^2. The floor is 0; without the guard
// (M tan^2(w_h Ts / 4) max |a_expected| alone) it was 2.23 N, above the peak (0: E = 0).
TEST(SwitchFloorTest, AStuckLoadHasNoFloor) {
  const PlantParams p = DefaultScenario().plant;
  const double Ts = 1e-3, y = 0.05, a_expected = 2.0;
  constexpr int n = 100;
  MetricsRecorder rec(p, p, Ts, 1.0, 4);
  SupervisorOutput out;
  out.mode = Mode::kForce;
  out.switched = true;
  out.force = {LoadForce(p, y, 0.0) + p.M * a_expected, 0.0};
  const double mean = 0.5 * (p.pP + p.pT), dp = out.force.F / p.S;
  State x;
  x << y, 0.0, mean + 0.5 * dp, mean - 0.5 * dp;  // F = F_expected, at rest
  for (int k = 0; k < 5; ++k) {
    rec.Record(k * Ts, x, 0.0, out, 0.0, 0);
    out.switched = false;
    for (int i = 1; i < n; ++i) rec.RecordSubStep(k * Ts + i * Ts / n, x, 0.0, out.force.F);
  }
  rec.Close(5 * Ts, true);
  ASSERT_EQ(rec.switches().size(), 1u);
  const SwitchEvent& e = rec.switches()[0];
  EXPECT_LT(e.peak_force_deviation, 1e-9);  // F = F_expected, to the pressures' rounding
  EXPECT_EQ(e.hold_ripple_floor, 0.0);
  // What the frozen-a_ref floor alone would have said.
  EXPECT_GT(a_expected * HoldRippleGain(p, Ts, y), 2.0);
}

// The floor takes Kh where the load is (switch_floor.h). Recomputed here from the run's logged
// control instants (y, v, F_d; the default scenario logs every sample): at each instant of a
// switch-to-force window, a_expected = (F_d - L(y, v)) / M. With Kh at the load's y the
// recorded floor is the max of |a_expected| HoldRippleGain(y) (to the sub-steps between
// instants) and lies below the peak; with Kh at y_sp (the floor before) it lies above the peak
// of the 1 Hz phase, whose load moves 50 mm from y_sp = 50 mm towards mid-stroke, where Kh is
// up to 9 % lower (2.179 N against 2.172 N with the y_sp floor, `bumpless compare`).
TEST(SwitchFloorTest, TheFloorTakesKhWhereTheLoadIs) {
  const Scenario s = DefaultScenario();
  const SimulationResult r = Simulate(s);
  ASSERT_TRUE(r.ok()) << r.message;
  const std::vector<double> y_sp = ForcePhasePositions(s.program);
  const TimeSeries& ts = r.series;
  const auto &t = ts.column("t"), &y = ts.column("y"), &v = ts.column("v"), &F_d = ts.column("F_d");
  const double Ts = s.controller.Ts;
  const PlantParams& model = s.model.value_or(s.plant);
  int switches = 0, above = 0;
  for (const SwitchEvent& e : r.switches) {
    if (e.to != Mode::kForce) continue;
    ++switches;
    ASSERT_TRUE(e.window_complete);
    double at_y = 0.0, at_y_sp = 0.0;
    for (std::size_t i = 0; i < t.size(); ++i) {
      if (t[i] < e.t - 1e-12 || t[i] > e.window_end) continue;
      const double a_expected = std::abs(F_d[i] - LoadForce(model, y[i], v[i])) / model.M;
      at_y = std::max(at_y, a_expected * HoldRippleGain(s.plant, Ts, y[i]));
      at_y_sp = std::max(
          at_y_sp,
          a_expected * HoldRippleGain(s.plant, Ts, y_sp.at(static_cast<std::size_t>(e.phase))));
    }
    EXPECT_GT(at_y, 0.0);
    // The instants are among the sub-steps; between them the floor moves by less than 0.5 %.
    // Each hold takes the smaller of that and the motion's floor (switch_floor.h), which the
    // law's ripple, not quite the centred orbit, puts up to 0.9 % lower here (2.0669 against
    // 2.0861 N, 3.2331 against 3.2410 N).
    EXPECT_GE(e.hold_ripple_floor, 0.985 * at_y) << e.index;
    EXPECT_LE(e.hold_ripple_floor, 1.005 * at_y) << e.index;
    EXPECT_LE(e.hold_ripple_floor, e.peak_force_deviation) << e.index;
    if (at_y_sp > e.peak_force_deviation) ++above;
    std::printf("switch %d: peak %.4f N, floor %.4f N (at y_sp: %.4f N)\n", e.index,
                e.peak_force_deviation, e.hold_ripple_floor, at_y_sp);
  }
  EXPECT_EQ(switches, 2);
  EXPECT_GE(above, 1) << "the y_sp floor would lie above a peak";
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
      const double floor = a_ref * HoldRippleGain(p, Ts, x[kY]);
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
// the switches to force (SwitchEvent::hold_ripple_floor, at the load's position), and the
// verdict flips exactly where F_tol crosses the larger of the switch-back peak and that excess.
TEST(PolicyComparisonTest, TheExcessIsTheRunsLargestPeakAboveItsFloor) {
  const Scenario s = DefaultScenario();
  for (const PolicyRun& r : ComparePolicies(s)) {
    ASSERT_EQ(r.status, SimulationStatus::kCompleted) << r.name;
    ASSERT_TRUE(r.switch_to_force_excess && r.switch_to_force_floor && r.switch_back) << r.name;
    double excess = -1e300, floor = 0.0, peak = 0.0;
    int count = 0, index = -1;
    for (const SwitchEvent& e : r.switches) {
      if (e.to != Mode::kForce) continue;
      ++count;
      const double f = e.hold_ripple_floor;
      EXPECT_GT(f, 0.0) << r.name << ": the sine accelerates the load";
      // Kh at the load's position (switch_floor.h): no peak below its floor.
      EXPECT_LE(f, e.peak_force_deviation) << r.name;
      if (e.peak_force_deviation - f > excess) {
        excess = e.peak_force_deviation - f;
        floor = f;
        peak = e.peak_force_deviation;
        index = e.index;
      }
    }
    ASSERT_EQ(count, 2) << r.name;
    EXPECT_DOUBLE_EQ(*r.switch_to_force_excess, excess) << r.name;
    EXPECT_DOUBLE_EQ(*r.switch_to_force_floor, floor) << r.name;
    // The same switch's index and own peak (compare's "to-F #" and "to-F dF" columns).
    ASSERT_TRUE(r.switch_to_force_excess_index && r.switch_to_force_excess_peak) << r.name;
    EXPECT_EQ(*r.switch_to_force_excess_index, index) << r.name;
    EXPECT_EQ(*r.switch_to_force_excess_peak, peak) << r.name;
    EXPECT_LE(peak, r.switch_to_force->force_deviation) << r.name;
    EXPECT_LT(excess, r.switch_to_force->force_deviation) << r.name;
    const double worst = std::max(r.switch_back->force_deviation, excess);
    EXPECT_TRUE(r.residual_rests) << r.name << ": frictionless";
    EXPECT_TRUE(r.WithinTolerance(worst * (1.0 + 1e-12))) << r.name;
    EXPECT_FALSE(r.WithinTolerance(worst * (1.0 - 1e-9))) << r.name;
  }
}

}  // namespace
}  // namespace bumpless
