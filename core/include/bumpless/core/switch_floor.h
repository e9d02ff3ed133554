// The hold-ripple floor of a position-to-force switch, and how far a switch's peak rises above
// it (issue 14, "both switching directions are measured and judged against F_tol"). Written
// once here; `compare` (PolicyRun, policy_comparison.h), verify's simulation check
// (optim/simulation_check.h), `tune` (optim/tuner.h: DeadZoneReport::entry_within) and
// commission's specification (commissioning.h, CheckSpecification) all judge S1 -> S2 by it.
//
// What F - F_expected does at S1 -> S2 (measured on data/logs/commissioning.csv and rig.csv,
// `bumpless commission`, run.csv): the position loop leaves e_F = F - F0 = 0.65 to 0.73 N
// before the switch; the force law takes it to 0.1 to 0.2 N within one control period
// (K_f Ts = 1) and the load starts from rest, |v| < 0.1 mm/s. So the switch itself is no bump:
// the peak of the window (0.2 s) is the force law's tracking of the program's sine, which
// accelerates the load from the first sample on:
//   - the continuous-time law (controllers.h) leaves e_F ~ -2.5 to -3 N per m/s^2 of load
//     acceleration (its half-sample prediction misses the hydraulic mode) and, with friction,
//     the stick events (a load that sticks within a hold loses the compression flow of its
//     velocity): 1.91 and 5.02 N on commissioning.csv (20 N of friction), 2.40 and 3.29 N on
//     rig.csv, and the same again later in each force phase (its max |F - F_d| 4.29 and 7.12 N);
//   - the sampled-data law (ForceGains::sampled_force_law) predicts the hold and centres the
//     ripple no held command removes (below). Any controller held over Ts leaves it while the
//     program accelerates the load; it is not the switch's.
//
// The ripple of a held command (issue 14, verify at k = 1e4 N/m). Within a hold the valve's
// flow is held while the piston's velocity changes, so F leaves its chord. With E = F -
// F_expected (F_expected = F_d + dF_d tau over the hold, metrics.h) and a_ref = (F_expected -
// L(y, v)) / M the acceleration the expected force gives, the load accelerates at a = a_ref +
// E / M and, the command held (dE/dt = c - Kh v - dF_d, c constant),
//   E'' = -Kh a = -w_h^2 (E - E_eq),   w_h^2 = Kh / M,   E_eq = -M a_ref,
//   Kh = beta S^2 (1/V1 + 1/V2) at the load's y (hydraulics.h VelocityPressureGain) [N/m],
// a hydraulic oscillator (k, b and the change of a_ref over one hold neglected: k / Kh < 1e-3,
// b Ts / M <= 0.17 acting on the integral of E, which the centred ripple makes ~0). So E(tau) =
// E_eq + A cos(w_h (tau - tau_0)). A steady orbit has E(0) = E(Ts) (E is continuous at the
// samples; only its slope jumps with the command), so tau_0 = Ts / 2 and over the hold
// cos(.) runs over [cos theta, 1], theta = w_h Ts / 2 < pi. max |E| is smallest when that
// range is centred on 0, E_eq + A (1 + cos theta) / 2 = 0, and is then
//   F_floor = |E_eq| (1 - cos theta) / (1 + cos theta) = M |a_ref| tan^2(w_h Ts / 4)      [N]
// (E(0) = E(Ts) = -E(Ts/2)). For w_h Ts -> 0 it is Kh |a| Ts^2 / 16, the quadratic bulge's half
// (the floor used before: 12 % low on the default bench, w_h Ts = 1.64 rad at y_sp = 50 mm,
// where the floor is 1.114 N per m/s^2; 61 % low at Ts = 2 ms). The same bound holds for holds
// not at a steady orbit: any window of the cosine of length 2 theta has a relative range
// >= (1 - cos theta) / (1 + cos theta). A hold of w_h Ts >= 2 pi has no floor here (0: the
// peak is judged as it is). Measured directly (SwitchFloorTest.
// TheFloorIsTheSmallestRippleOfAHeldCommand): held commands chosen hold by hold to minimise
// that hold's max |E| over 100 RK4 sub-steps (the nonlinear plant, a load driven at a constant
// a_ref) settle at 1.000 to 1.001 times M |a_ref| tan^2(w_h Ts / 4), 1.12 times Kh |a_ref| Ts^2 /
// 16. The sampled-data law reaches it in steady tracking (the k = 1e4 N/m, zeta = 0.5 case of
// verify, 2 Hz phase: E = +5.39 N at the samples, -5.01 N at mid-hold, a_ref = -4.66 m/s^2,
// floor 5.19 N; the old floor 4.6 N).
// So a position-to-force switch is judged by what it adds to that floor:
//   excess = peak |F - F_expected| - F_floor <= F_tol,
//   F_floor = max over the window's holds of M |a_expected| tan^2(w_h(y) Ts / 4),
//   w_h(y)^2 = Kh(y) / M,  Kh(y) = beta S^2 (1/V1(y) + 1/V2(y))  (VelocityPressureGain)
// over the switch's window, each hold's term guarded by the motion's where the load sticks
// (below: kHoldRippleFloorFormula is the rule as recorded; metrics.h records it:
// SwitchEvent::hold_ripple_floor; every consumer reads that one field). Why the maximum over
// the holds, each at the load's own position:
//   - each hold has its own floor, M |a_ref| tan^2(w_h Ts / 4) with the a_ref and the Kh of that
//     hold (both change little within one: the default 50 mm, 1 Hz motion moves a_ref by at most
//     w Ts = 0.6 % of its amplitude and y by at most A w Ts = 0.3 mm per 1 ms hold), and the window's peak is at least the
//     largest of them, whatever the law;
//   - a_expected is the derivation's a_ref itself, (F_expected - L(y, v)) / M at the state
//     (metrics.h; F_expected planned before the switch). E enters a = a_ref + E / M, not
//     a_expected: a bump the switch causes raises the peak, and the floor only through the
//     motion it causes (k dy + b dv + the model's friction over the window, second order);
//   - Kh is taken where the load is. Before (issue 14), Kh was taken at y_sp and |a| as the
//     window's lower bound max(0, |a|_max - |a - a_expected|_max): a load that moves far from
//     y_sp sees a different Kh where it accelerates most (k = 1e3 N/m, the default's 1 Hz
//     phase, +-50 mm about y_sp = 50 mm: Kh up to 9 % lower towards mid-stroke, where
//     1/V1 + 1/V2 is least), so its peak could end below that floor (2.172 N against 2.179 N,
//     `bumpless compare`; 1.973 against 1.996 N on rig.csv, `bumpless commission`). The lower
//     bound is <= max |a_expected| (|a_expected| >= |a| - |a - a_expected| at every sub-step).
//     SwitchFloorTest.TheFloorTakesKhWhereTheLoadIs fails with the y_sp floor.
// Where the load sticks or creeps: the floor the motion allows (issue 14 leftovers). The
// oscillator above freezes a_ref over the hold and lets E drive the load, a = a_ref + E / M:
// it neglects the load force's slope dL/dv = b + h'(v). Near v = 0 the friction's slope is
// F_S / v_t (5e4 N s/m at 50 N, v_t = 1 mm/s; (b + h') Ts / M = 8.7 on the default bench,
// against 0.17 for b alone), and the load, damped within a fraction of a hold (M / h' = 0.12
// ms), no longer rings: it creeps at the speed where L(y, v) balances F, a_expected moving with
// v opposite to E / M. Then M |a_expected| tan^2(w_h Ts / 4) overstates what a held command
// leaves (friction_sweep_test: peak / floor 0.991 at F_C = F_S = 50 N, k = 1e5 N/m, b = 1536 N
// s/m, 8.61 mN against 8.69 mN; a stuck load, a = 0, leaves E linear in the hold, which a held
// command keeps at 0, while F_expected - L(y, 0) != 0 gives a_expected != 0). What holds
// whatever the damping: within a hold, with the valve's flow held and dF_expected/dt constant,
//   E'' = -Kh a   (a the plant's acceleration, Kh at the hold's y),
// so the hold's second difference is fixed by the motion alone, no held command changes it
// (the command adds a linear term, which cancels):
//   E(Ts/2) - (E(0) + E(Ts)) / 2 = (Kh / 2) int_0^Ts w(s) a(s) ds,  w(s) = min(s, Ts - s),
// (Taylor with integral remainder; int w = Ts^2 / 4), and since max |E| >= half of it,
//   max_hold |E| >= F_motion = (Kh Ts^2 / 16) |a_w|,   a_w = int w a / int w   [N],
// the hat-weighted mean of the plant's acceleration over the hold (the quadratic bound with
// the measured a). On the centred orbit above it is the same number (E(0) = E(Ts) = -E(Ts/2) =
// -F_floor: half the second difference is F_floor), so it removes nothing there; where the
// load sticks (a -> 0) it goes to 0. But it reads the response: a bump E raises a (a = a_ref +
// E / M) and would raise F_motion with it, a floor chosen after seeing the response, which
// flatters. So each hold takes the smaller of the two, neither above what the reference alone
// demands nor above what the motion allows:
//   F_hold = min(M tan^2(w_h Ts / 4) max_hold |a_expected|,  (Kh Ts^2 / 16) |a_w|),
//   F_floor = max over the window's complete holds of F_hold,
// w_h and Kh at the load's position at the hold's sample (the load moves <= 0.3 mm per 1 ms
// hold on the default bench). The smaller of two floors is the conservative direction: it
// only raises the excess. A law that lags (E of the sign opposite a_ref, so the load
// accelerates less than a_ref) is charged the lower F_motion: conservative, as its lag is in
// its peak. A hold the window cuts (its end, the run's end) has no second difference and
// adds nothing. The recorder (metrics.h) keeps per hold max |a_expected|, sum w a and sum w
// over the sub-steps (uniform: the RK4 steps) and closes the hold at the next control instant:
// one sqrt and one tan per hold (HoldRippleGains), a multiply-add per sub-step.
// Measured (friction_sweep_test, FrictionSweepTest.ReinitialisedSwitchBackWithKnownFriction,
// which now asserts peak >= floor at every switch to force): with the guard the smallest peak /
// floor over the 24 cases is 1.0005; without it three cases end below their floor, 0.9996 (5 N,
// k = 1e4 N/m, b = 485.8 N s/m), 0.9953 (20 N, 1e5, 1536) and 0.9912 (50 N, 1e5, 1536: floor
// 8.689 -> 7.924 mN, peak 8.612 mN). Where the load moves the two terms nearly agree: the
// default scenario's floors 2.0870 -> 2.0669 N and 3.2423 -> 3.2331 N (peak / floor 1.051 and
// 1.021; the sampled law's ripple is not exactly the centred orbit), the sweep's k = 1e3 N/m
// frictionless 3.242 -> 3.233 N, rig.csv's 2 Hz switch 1.97279 -> 1.97074 N (`bumpless
// commission`; its peak 1.97258 N, below the floor before, is now above it). SwitchFloorTest.AStuckLoadHasNoFloor: a stuck load fed by hand
// (a = 0, a_expected = 2 m/s^2) has floor 0 (2.233 N without the guard).
//
// The floor is the undamped oscillator's with a_ref frozen over each hold (b, k, the valve's
// pressure-flow term, the friction's slope neglected) where the load moves, the motion's where
// it sticks; where the load moves it is exact to ~1e-3: the best held command, searched on the
// nonlinear plant at the largest-floor hold of steady 2 Hz tracking (k = 1e3 N/m, b = 100 N s/m;
// a diagnostic, before the motion's term) is 0.9992 of it. The sampled law (controllers.h)
// sits on it: peak / floor 1.0003 at k = 1e3 N/m (3.227 against 3.226 N, b = 100 N s/m; 2.219
// against 2.218 N at 153.6 N s/m), the other cases of friction_sweep_test 1.0002 to 1.09 (its
// smallest 1.00023). Measured before the motion's term and before the law used its nonlinear
// period without friction: rig.csv (`bumpless commission`) peak / floor 0.99989 at its 2 Hz
// switch (1.97258 N against 1.97279 N); friction_sweep_test 0.991 at F_C = F_S = 50 N, k = 1e5
// N/m, b = 1536 N s/m (8.61 mN against 8.69 mN); the default scenario 1.041 and 1.018
// (`bumpless simulate --json`, hold_ripple_floor_N).
// A switch back (S2 -> S1) has no floor: its peak is judged against F_tol as it is. Measured
// (`bumpless commission --log data/logs/commissioning.csv`, and on rig.csv): peaks 1.10 / 1.26
// N and 1.38 / 1.93 N, the largest 0.15 N (commissioning.csv) and 0.24 N (rig.csv) above its
// floor (with the y_sp floor).
//
// The jerk of a held command (issue 14, "the measured load jerk around each switch is no larger
// than during the program's own moves, at the same sampling"). The recorder's peak_jerk is the
// same sub-step difference |a(t_i) - a(t_{i-1})| / h for moves, switch-backs and switches to
// force (metrics.h). Within a hold the valve's flow is held, so (the oscillator above) F'' =
// -Kh a and the load's jerk j = da/dt changes within the hold at dj/dt = -w_h^2 a (k, b and the
// friction's slope neglected, as above); the command only sets j at the hold's start (a new
// command steps dF/dt, and so j, at every sample). So over a hold j ranges over w_h^2 |int a|
// whatever the command, and
//   max_hold |j| >= J_motion = (w_h^2 / 2) |int_hold a ds|                       [m/s^3],
// and on the centred orbit that keeps max |E| at F_floor (E symmetric about Ts / 2, so j = E' / M
// is centred too) max |j| = J_ref = 2 w_h |a_ref| tan(w_h Ts / 4) (-> w_h^2 Ts |a| / 2 for
// w_h Ts -> 0, so about proportional to Ts); per hold the smaller of the two, as for F_floor,
// the max over the window's holds (friction_sweep_test computes it; not a recorded field).
// 2 w_h tan(w_h Ts / 4) = 1425 m/s^3 per m/s^2 at y = 50 mm on the default bench (w_h Ts = 1.64
// rad). A move holds its commands too: its jerk is the same floor at the move's acceleration
// (the default program's moves: |a_d| up to 0.225 m/s^2, the 30 mm move in 1 s, 1425 x 0.225 =
// 321 m/s^3; measured 304 m/s^3, `bumpless compare --json`, move_peak_jerk_m_s3). The force program
// accelerates the load far more where the load is soft (k = 1e3 N/m: 2 m/s^2 in the 1 Hz
// phase, up to 3.7 m/s^2 in the 2 Hz phase near the load's 2.07 Hz resonance), so there the
// force phase's own tracking has 6.2 to 13.6 times the moves' jerk (F_C = F_S <= 20 N), through
// the whole phase, not at the switch: a held command cannot do better at Ts = 1 ms. Measured
// (FrictionSweepTest.ReinitialisedSwitchBackWithKnownFriction, `ctest --test-dir build/release
// -R FrictionSweep -V`, 24 cases, default program and controller):
//   - the switch's own transient, the first 20 / K_f = 20 ms after it: at most 1.67 m/s^3
//     (against the moves' 304 to 323 m/s^3): the switch itself adds no jerk;
//   - over the window (the blend and metrics_window after it), where the floor exceeds the
//     moves' jerk (k = 1e3 and 1e4 N/m, F_C = F_S <= 20 N): 0.9967 to 1.203 times the floor
//     (the excess, up to 20 %, the stick events of 20 N of friction at k = 1e3 N/m); e.g. the
//     default scenario's 4136 m/s^3 against a floor of 4147 m/s^3 (k = 1e3 N/m, b = 100 N s/m,
//     the 2 Hz switch), 2836 against 2358 m/s^3 with 20 N of friction (the 1 Hz switch);
//   - the rest of the force segment, away from any switch: up to 4924 m/s^3 (the 2 Hz
//     phase's resonance builds up), more than the window's at k = 1e3 N/m;
//   - at k >= 1e4 N/m the window's jerk exceeds the steady phase's, up to 1.47 times (k = 1e4
//     N/m, b = 100 N s/m, the 2 Hz switch: 944.8 against 644.2 m/s^3), and that much is the
//     switch's: the start blend (ForceStartBlend, C^3 in force: the demanded jerk is
//     continuous) fades the sine in over 0.75 of its periods, which adds 2 F_max w s' / T cos +
//     F_max s'' / T^2 sin to F_d'' (T the blend's length), up to about half the sine's own
//     F_max w^2, and a spring-dominated load follows it (a ~ F_d'' / k), so its hold-ripple
//     jerk (and force floor) rises with it. A longer blend removes it: `bumpless simulate` on
//     data/programs/default.toml with [plant] k = "10 N/mm", b = "100 N s/m", [switching]
//     policy = "reinitialised" and force_start_periods = 0.75 / 1.5 / 3 gives the 2 Hz switch
//     944.8 / 699.1 / 644.5 m/s^3 (peak |F - F_expected| 0.742 / 0.551 / 0.508 N), the 1 Hz
//     switch 329.5 / 290.0 / 266.8 m/s^3. The default stays 0.75 (its goldens and cycle
//     counts); a bench that wants the switch's jerk at the steady phase's sets a longer blend.
// So the friction sweep asserts, per switch to force: its own transient's jerk within the
// moves'; its window's jerk within the moves' where kJerkShare = 1.25 times the floor is
// (12 of the 24 cases: k = 1e5 N/m, and 50 N of friction, where the load sticks), and
// everywhere within the larger of the moves' and kJerkShare times the floor; where the floor
// exceeds the moves', not below 0.99 times it (the floor explains the jerk).
//
// Units: forces [N], Ts [s], y [m].
#pragma once

#include <optional>
#include <string_view>

#include "bumpless/core/simulator.h"

namespace bumpless {

/// The hold-ripple floor of a switch to force as SwitchEvent::hold_ripple_floor records it (see
/// the header), in words: every help text, report criterion, table caption and Python docstring
/// that names the floor reads this one, so none can drift from the recorder's rule.
inline constexpr std::string_view kHoldRippleFloorFormula =
    "max over the window's complete holds of min(M tan^2(w_h Ts / 4) max |a_expected|, "
    "(Kh Ts^2 / 16) |a_w|)";

/// The symbols of kHoldRippleFloorFormula, for texts with room to define them.
inline constexpr std::string_view kHoldRippleFloorSymbols =
    "a_expected the expected acceleration, a_w a hold's hat-weighted mean of the plant's "
    "acceleration, w_h^2 = Kh / M with Kh at the load's position";

/// The two gains of a hold's floor (see the header) [kg]: F_hold = min(tangent max |a_expected|,
/// quadratic |a_w|).
struct HoldRippleGains {
  double tangent = 0.0;    // M tan^2(w_h Ts / 4): the frozen-a_ref oscillator's [kg]
  double quadratic = 0.0;  // Kh Ts^2 / 16 = M (w_h Ts / 4)^2: the motion's, on a_w [kg]
};

/// Both gains at load position y [m] of the plant `plant` under a controller of period Ts [s],
/// w_h(y) = sqrt(Kh(y) / M), Kh(y) = VelocityPressureGain(plant, y) S; both 0 when w_h Ts >= 2 pi
/// (no floor a held command is known to reach).
HoldRippleGains HoldRippleGainsAt(const PlantParams& plant, double Ts, double y);

/// M tan^2(w_h(y) Ts / 4) [kg]: HoldRippleGainsAt(plant, Ts, y).tangent, the hold-ripple floor
/// per unit of expected acceleration where the load moves freely (see the header).
double HoldRippleGain(const PlantParams& plant, double Ts, double y);

/// The position-to-force switch of a run that rises most above its floor.
struct ToForceExcess {
  int count = 0;        // S1 -> S2 switches of the run (0: none, the fields below are 0)
  int index = -1;       // SwitchEvent::index of the switch with the largest excess
  double peak = 0.0;    // its peak |F - F_expected| [N]
  double floor = 0.0;   // its F_floor [N]
  double excess = 0.0;  // peak - floor [N], the largest over the run's S1 -> S2 switches
};

/// The largest excess peak - SwitchEvent::hold_ripple_floor over the S1 -> S2 switches of run
/// `r`, or nothing when the run did not complete or a window is incomplete (unknown, never a
/// value: WorstSwitch).
std::optional<ToForceExcess> WorstToForceExcess(const SimulationResult& r);

}  // namespace bumpless
