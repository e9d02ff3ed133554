// How much model error the force loop tolerates: the range of plant/model ratios of one load
// parameter (b, k or M) over which the sampled force loop stays stable and unsaturated along the
// program's force cycles (issue 14, the point left by the session that made the sampled-data force
// law the default).
//
// The mechanism, measured on issue 14's repro: tests/apps/data/robustness_short.toml (one 2 Hz
// force phase of 50 N at y_sp = 50 mm) with [switching] policy = "supplied", supplied_widths =
// ["2 s"], [model] k = 1000 N/m, b = 100 N s/m, M = 5.9 kg, [plant] k = 997.83, M = 5.9127,
// b = 100 r (`bumpless simulate` on it; tests/core/model_margin_test.cc's Repro(r) is the same
// scenario, and its printout gives the figures of the margin):
//   - Not the loop at rest. The sampled loop at rest at y_sp (AnalyseSampledForceLoop with plant
//     and model) has spectral radius 0.99555 at r = 1.85 and 0.99621 at r = 1.98 under the
//     sampled-data law: it does not cross 1 there. Its mechanical pair keeps b_eff > 0 to
//     r ~ 2.74 (sampled law) and r ~ 3.9 (continuous law).
//   - The loop turns a damping error into a force error along the motion. With the model's b the
//     law's prediction of the compression flow over a hold misses Kh (b - b_model) v Ts / M per
//     period; the loop leaves e_F ~ c (b - b_model) v and the load feels
//        b_eff = b - c (b - b_model),
//     c = 1.58 (sampled law) or 1.35 (continuous law, half-sample prediction) at y_sp = 50 mm
//     (from b_eff at r = 2: 42.4 and 65.0 N s/m): the same reversal as issue 14's friction
//     (friction.h).
//   - The program drives the load at 2 Hz, beside its 2.07 Hz resonance, so a lower b_eff raises
//     the stroke excursion: y_max 0.0895 m at r = 1, 0.103 at 1.5, 0.119 at 1.85, 0.126 at 1.95
//     (sampled law, its nonlinear hold prediction; continuous: 0.091, 0.102, 0.115, 0.122 at
//     1.95). The valve saturates (|u| = u_max = 10 V) from r between 1.75 and 1.775 under the
//     sampled law (peak |u| 8.52 V at 1.6, 9.76 V at 1.75) and between 1.85 and 1.9 under the
//     continuous law (9.75 V at 1.85, 15 samples): the force error is then no longer small.
//   - The cycle reaches the stroke's end, where the loop is unstable even with an exact model: near
//     the end a chamber is small, Kh = beta S^2 (1/V1 + 1/V2) large, and the hydraulic mode
//     reaches the Nyquist frequency at 1 kHz (spectral radius at rest at y = 0.15 m: 1.13 sampled
//     law, 1.03 continuous law, at r = 1; at r = 1.98 the sampled loop at rest is unstable above
//     y = 0.147 m). The sampled law's cycle completes to r = 2.21 (y_max 0.152 m at 2.2; the linear
//     hold prediction's was lost at issue 14's repro 1.9766); from 2.215 it enters it and the run
//     leaves the physical domain (t = 2.03 to 2.10 s), not monotonically in r: 14 of 68 ratios on a
//     0.005 grid over [2.215, 2.55] complete, saturated at the stroke's end (y_max 0.155 m), every
//     r on a 0.001 grid over [2.470, 2.527] is lost. The continuous law's excursion stays out.
// So the at-rest spectral radius alone would claim a margin to r ~ 2.7 where the loop is lost at
// 2.2, and the loop's force tracking is gone well before (saturation): the margin must follow
// the force cycle, and its first limit is the valve.
//
// The prediction (PredictForceCycle), linear and sampled, per force cycle (y_sp, F_max, f):
//   1. the loop at rest at y_sp, Phi = Ad + Bd K (sampled_model.h), must be stable (here and in
//      step 3 SampledLoopModel::stable, every Re s < 0: a slow pole z = 1 - 1e-18 has |z| = 1 in
//      double, its s keeps the digits; the radii are reported, not compared with 1);
//   2. its steady response to the reference F_d = F0 + F_max e^{i w t}, dF_d = i w (F_d - F0):
//      the law's reference gain g = du/dF_d + i w du/d(dF_d) (the laws are linear in F_d, dF_d;
//      taken by a difference of 1 N and 1 N/s on the num >= 0 branch), then with z = e^{i w Ts}
//         X = (z I - Phi)^-1 Bd g F_max,   u = K X + g F_max,
//      on the reduced (y, v, F[, valve]) block (the sum mode does not drive y, v, F or u:
//      sampled_model.h); the predicted excursion is |X_y|, the peak command |u| + |u_op|, the
//      force error amplitude |X_F - F_max|;
//   3. the band [y_sp - |X_y|, y_sp + |X_y|] must lie inside the stroke, and the loop at rest at
//      every one of `band_points` points of it must be stable (frozen operating point: the
//      stroke-end instability above);
//   4. the peak command must stay below command_headroom u_max: a saturated valve ends the linear
//      picture, and with it any claim about the force error. The steady linear command at y_sp
//      reads low as the excursion grows into the stroke's stiffer part (and by the force start's
//      transient): 8.2 against 9.75 V simulated at r = 1.85 (continuous law), up to 19 % low, so
//      the default headroom is 0.8. The sampled law's nonlinear hold prediction keeps its cycle
//      nearer: 5.72 V predicted against 5.68 V at r = 1, 8.70 against 8.52 V at r = 1.6.
// The margin (ForceLoopModelMargin) scans the ratio r geometrically from 1 up to max_ratio and
// down to 1 / max_ratio (64 steps each way), then bisects between the last ratio that passes and
// the first that fails to the relative `tolerance`: the interval is the connected one around
// r = 1. Predicted on the repro above (tests/core/model_margin_test.cc): b / b_model in [0.1,
// 1.498] under the sampled law and [0.1, 1.804] under the continuous law, both ended by the
// valve (command headroom 0.8); at the upper end the simulation completes unsaturated (peak |u|
// 7.84 and 9.35 V) and the valve saturates within 20 % (sampled: from 1.17 to 1.185 x 1.498) and
// 15 % above it (continuous): inside, safe; the sampled law's margin conservative by up to 18.5 %.
//
// Validity: linear about the rest point at y_sp; the moving operating point enters only through
// the frozen-point check of the band. The peak command is the steady cycle's; the start of a force
// phase (ForceStartBlend) adds a transient it does not bound. Units SI: y [m], F [N], f [Hz], u [V].
#pragma once

#include <limits>
#include <optional>
#include <string>
#include <string_view>
#include <vector>

#include "bumpless/core/controllers.h"
#include "bumpless/core/params.h"
#include "bumpless/core/program.h"

namespace bumpless {

struct Scenario;  // simulator.h

/// One force phase's cycle: a sine of amplitude F_max about F0 = L(y_sp, 0).
struct ForceCycle {
  double y_sp = 0.0;       // static position of the phase [m]
  double amplitude = 0.0;  // F_max [N], >= 0 (0: at rest only)
  double frequency = 1.0;  // [Hz], > 0
};

/// The force cycles of a program's force phases, in order (ForcePhasePositions, the segments'
/// amplitude and frequency).
std::vector<ForceCycle> ProgramForceCycles(const Program& program);

/// Why a predicted cycle fails (kNone: it passes).
enum class CycleLimit {
  kNone,
  kUnstableAtRest,  // the loop at rest at y_sp is unstable
  kLeavesStroke,    // the predicted excursion leaves the stroke
  kUnstableInBand,  // the loop at rest is unstable at a position the cycle visits
  kValveSaturates,  // the predicted peak command reaches u_max
};
/// "none", "unstable at rest", "leaves the stroke", "unstable in the band", "valve saturates".
std::string_view ToString(CycleLimit limit);

/// The linear sampled prediction of one force cycle (see the header).
struct CyclePrediction {
  CycleLimit limit = CycleLimit::kNone;
  double rest_radius = 0.0;     // spectral radius of the loop at rest at y_sp [1]
  double excursion = 0.0;       // predicted |y - y_sp| amplitude [m]
  double band_radius = 0.0;     // max spectral radius at rest over the band [1]
  double worst_position = 0.0;  // where in the band band_radius is reached [m]
  double peak_command = 0.0;    // predicted peak |u| [V]
  double force_error = 0.0;     // predicted force-error amplitude [N]
  bool passes() const { return limit == CycleLimit::kNone; }
};

/// Options of the prediction and the margin.
struct ModelMarginOptions {
  std::vector<ForceCycle> cycles;  // at least one (ProgramForceCycles)
  int band_points = 21;            // frozen-point checks over each cycle's band, >= 2 [1]
  double command_headroom = 0.8;   // the predicted peak command must stay below this share
                                   // of u_max, (0, 1] [1] (see the header, step 4)
  std::string parameter = "b";     // the plant parameter scaled against the model: "b", "k", "M"
  double max_ratio = 10.0;         // the scan's range [1 / max_ratio, max_ratio], > 1 [1]
  double tolerance = 1e-3;         // relative width of the bisection's last bracket, (0, 0.1] [1]
  /// How far each side's scan goes (ForceLoopModelMargin) [1]: the scan above 1 stops, passing,
  /// at its first ratio >= upper_reach (>= 1), the one below at its first ratio <= lower_reach
  /// (in [0, 1]); that bound is then reported open, like the scan's end. The scan ratios and
  /// the bisections are the whole scan's, so a bound short of the reach is the whole scan's,
  /// and MarginCovers(margin, r, r) for r in [lower_reach, upper_reach] agrees with the whole
  /// scan's. Defaults: the whole scan. For a caller that asks only whether the margin reaches a
  /// ratio (the tuner's margin constraint, optim/tuner.h): 1 on the side it does not need
  /// costs one prediction there.
  double upper_reach = std::numeric_limits<double>::infinity();
  double lower_reach = 0.0;
};

/// Throws FieldError naming the field ("margin.cycles[0].frequency: must be ...").
void Validate(const ModelMarginOptions& o, const PlantParams& model,
              std::string_view prefix = "margin");

/// The prediction for every cycle of `options` (band_points used; parameter, max_ratio and
/// tolerance are not), plant against model.
/// @throws FieldError naming the field on invalid plant, model, controller or options.
std::vector<CyclePrediction> PredictForceCycles(const PlantParams& plant, const PlantParams& model,
                                                const ControllerOptions& controller,
                                                const ModelMarginOptions& options);

/// The range of plant/model ratios of options.parameter over which every cycle passes.
struct ModelMargin {
  std::string parameter;        // "b", "k" or "M"
  bool nominal_passes = false;  // the model itself (r = 1) passes; if not, lower = upper = 1
  double lower = 1.0;           // smallest ratio that passes [1]
  double upper = 1.0;           // largest ratio that passes [1]
  bool lower_open = false;      // the scan reached 1 / max_ratio passing: the bound is the scan's
  bool upper_open = false;      // the scan reached max_ratio passing
  CycleLimit lower_limit = CycleLimit::kNone;  // what ends the interval below
  CycleLimit upper_limit = CycleLimit::kNone;  // what ends it above
  std::vector<CyclePrediction> nominal;        // the prediction at r = 1, per cycle
  int evaluations = 0;                         // predictions made (ratios) [1]
  std::string message;  // "b / b_model in [0.41, 1.62] (above: valve saturates)"
};

/// Scans and bisects the ratio (see the header): plant = model with `parameter` scaled by r.
/// @throws FieldError naming the field on invalid model, controller or options
///   ("margin.parameter", "model.b: must be > 0 for a ratio margin", ...).
ModelMargin ForceLoopModelMargin(const PlantParams& model, const ControllerOptions& controller,
                                 const ModelMarginOptions& options);

/// Whether the interval [lo, hi] of a parameter's plant/model ratio lies inside the margin.
bool MarginCovers(const ModelMargin& margin, double lo, double hi);

/// A scenario's model judged against the force loop's margin (CheckModelMargin): what compare,
/// simulate and tune report before their runs. One load parameter's part.
struct ParameterMarginCheck {
  std::string parameter;  // "b", "k" or "M"
  double plant = 0.0;     // the plant's value [N s/m, N/m or kg]
  double model = 0.0;     // the controllers' model's value [same unit]
  double ratio = 1.0;     // plant / model [1]
  bool exact = true;      // plant == model: no margin computed (nothing to judge)
  /// ForceLoopModelMargin about the model for this parameter; only where it is not exact.
  std::optional<ModelMargin> margin;
  bool inside = true;   // exact, or MarginCovers(*margin, ratio, ratio)
  std::string message;  // "b: plant / model 1.977 outside the margin [0.1, 1.498] (...)"
};

/// The whole check. Cost: one prediction of every force cycle (1 + band_points sampled-loop
/// analyses each) for the actual plant, plus one margin (a scan of up to 128 ratios and two
/// bisections, each ratio one prediction) per parameter whose plant and model values differ:
/// nothing more for an exact model.
struct ModelMarginCheck {
  bool force_cycles = false;  // the program has a force phase (else there is nothing to judge)
  bool exact = true;          // plant == model in b, k and M
  std::vector<ParameterMarginCheck> parameters;  // b, k, M (empty without force cycles)
  /// PredictForceCycles with the actual plant against the model (all parameters at once; for
  /// an exact model the model itself), per cycle; empty without force cycles.
  std::vector<CyclePrediction> actual;
  bool actual_passes = true;  // every cycle of `actual` passes
  /// Plant fields other than b, k, M that differ from the model's (ForEachField names): the
  /// margins do not scan them; `actual` includes them.
  std::vector<std::string> other_differences;
  /// Every parameter inside its margin and, unless exact, the actual plant's cycles pass: only
  /// then may a run's switch be called bumpless on the model's predictions. (An exact model
  /// has no model error to judge: a failing `actual` is then a note in the message.)
  bool inside = true;
  /// "model exact ([model] = [plant] in b, k, M): ..." or "outside the force loop's model-error
  /// margin: b plant / model 1.977 ...".
  std::string message;
};

/// Checks s.model (s.plant where absent) against the force loop's margin along s.program's
/// force cycles with s.controller (ModelMarginOptions' defaults otherwise).
/// @throws FieldError naming the field on invalid plant, model, controller or program.
ModelMarginCheck CheckModelMargin(const Scenario& s);

}  // namespace bumpless
