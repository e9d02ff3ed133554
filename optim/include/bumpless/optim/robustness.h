// Robustness to parameter uncertainty: the probability of a bump (issue 18).
//
// A Monte Carlo study of one scenario. Sample i draws the plant (the true rig) from the
// declared uncertainty, while the controllers keep the scenario's model of it (the nominal or
// identified bench: Scenario::model, or the scenario's plant when it has none), runs the
// program with the scenario's policy and dead zone (scenario.switching), and measures the peak
// |F - F_expected| of every switch (metrics.h: maxima over the plant sub-steps of the window).
//
// Sampling, per sample i (0-based), from its own generator std::mt19937_64 seeded with
// SampleSeed(seed, i), so that a sample does not depend on which worker or rank runs it:
//   box:      each ParameterRange, in order, uniform on [lo, hi];
//   gaussian: then x = mean + S L z, covariance = S R S with S = diag(sd) and R the
//             correlation, L L^T = R (LDLT, a semi-definite R allowed: a parameter tied to
//             another by a correlation of 1 moves with it), z standard normal; a draw that
//             leaves the plant's valid domain (Validate(PlantParams)) is redrawn, up to
//             kMaxGaussianRedraws times: a truncated normal. A parameter may appear in one of
//             the two only;
//   noise:    the scenario's sensor noise (simulation.noise), its seed the generator's next
//             output;
//   delay:    with delay_probability = q > 0, the generator's next output u (53 bits on [0, 1))
//             gives the sample the one-sample control delay (simulation.control_delay = 1)
//             when u < q, none otherwise (over the scenario's control_delay); q = 0 draws
//             nothing, so the samples of a study without it are unchanged.
//
// Per switch s (in program order: each force phase's switch to force, then its switch back),
// with n samples and x_s the samples whose peak exceeds F_tol (switching.F_tol) or is unknown
// (a run that left the physical domain or diverged before the switch's window ended: counted
// as a bump, never as a pass):
//   p_s = x_s / n, with a two-sided interval at `confidence`:
//     Wilson          (x + z^2/2)/(n + z^2) -+ z/(n + z^2) sqrt(x (n - x)/n + z^2/4),
//                     z = Phi^-1(1 - (1 - confidence)/2);
//     Clopper-Pearson p_lo: P(X >= x | p_lo) = (1 - confidence)/2, p_hi: P(X <= x | p_hi) =
//                     (1 - confidence)/2 (binomial tails; exact, conservative).
//   margin F_tol - peak [N] over the samples with a known peak: min, quantiles, mean.
// The worst cases are the samples of the smallest margin over their switches (unknown peaks
// first), with their parameters and seeds: SampleScenario(options, i) reruns one.
//
// The static force step (switch backs). The force hold of phase p ends at F0 = L_model(y_sp,
// 0), the model's force at the phase's position (program.h), and after the switch back the
// load rests at y_sp, where the rig pushes L(y_sp, 0) (plant.h, friction at rest aside): the
// specimen sees the step s_p = |L(y_sp, 0) - L_model(y_sp, 0)| = |(M - M_m) g + (k - k_m) y_sp
// + F_offset - F_offset_m| whatever the dead zone, and the metric (F_expected = the model's
// force at the reference) reads it too. It is a real force change at the switch, so it counts
// as what it is, a peak; SwitchRobustness::static_exceedances counts the samples whose s_p >
// F_tol alone, the bumps no dead-zone width can remove (a load-model error, e.g. in k), and a
// robust width not found says so.
//
// The robust dead zone (RobustDeadZone): per force phase p in order, the shortest width w_p
// (on the control-period grid) such that the upper end of the interval of P(peak of the
// switch back of p > F_tol) is <= target, with the earlier phases at their robust widths (an
// earlier phase whose robust width was not found at RobustDeadZoneOptions::fallback[q], the
// width the caller uses for it instead, or at the scenario's policy when it gives none) and
// the later ones at the scenario's policy. Found by bisection on the same samples: it assumes
// that fewer samples exceed F_tol at a longer width (the residual motion decays); the test
// checks the width on a fresh sample set.
//
// Deterministic: the result depends on the options only, not on `threads` (ThreadPool, results
// in index order). Never prints: `progress` is called with the samples done so far, under a
// lock, from any worker thread.
//
// Cancellation: a stop request (RobustnessOptions::stop) ends the runs at their next check
// (a simulation every kStopCheckPeriods control periods, a sample not started at once): their
// samples have status kCancelled, the result says cancelled, and RobustDeadZone returns the
// phases not searched yet as not found, cancelled.
#pragma once

#include <cstddef>
#include <cstdint>
#include <functional>
#include <limits>
#include <optional>
#include <stop_token>
#include <string>
#include <string_view>
#include <vector>

#include <Eigen/Core>

#include "bumpless/core/simulator.h"

namespace bumpless::optim {

/// A box side: one plant parameter drawn uniformly from [lo, hi].
struct ParameterRange {
  std::string name;  // a PlantParams field (ForEachField key): "k", "b", "valve_bandwidth"
  double lo = 0.0;   // [unit of the field]
  double hi = 0.0;   // [unit of the field], >= lo
};

/// Plant parameters drawn from a normal distribution: an identified bench's estimates and
/// their covariance (identification's ParameterEstimate value, std_error squared on the
/// diagonal when no correlation is known).
struct ParameterGaussian {
  std::vector<std::string> names;  // PlantParams fields
  Eigen::VectorXd mean;            // [units of the fields]
  Eigen::MatrixXd covariance;      // symmetric positive semi-definite [unit_i unit_j]
};

/// One plant parameter drawn from its own normal distribution (an estimate and its standard
/// error).
struct NormalParameter {
  std::string name;   // PlantParams field
  double mean = 0.0;  // [unit of the field]
  double sd = 0.0;    // standard deviation [unit of the field], finite, >= 0
};

/// The multivariate normal of an identified bench: names `names`, means `plant`'s values of
/// those fields, covariance `covariance` [unit_i unit_j] (io's CovarianceOf of its
/// [uncertainty] table).
/// @throws FieldError "names[i]" (not a plant field), "covariance" (not n x n).
ParameterGaussian GaussianAround(const PlantParams& plant, const std::vector<std::string>& names,
                                 const Eigen::MatrixXd& covariance);

/// The rig's normal distribution of a study: `joint` (an identified bench's, when given) first,
/// then the independent `normal` parameters, the covariance block-diagonal; nullopt when they
/// name no parameter at all.
/// @throws FieldError "normal[i].sd" (a standard deviation not finite and >= 0).
std::optional<ParameterGaussian> CombineGaussians(const std::optional<ParameterGaussian>& joint,
                                                  const std::vector<NormalParameter>& normal);

inline constexpr int kMaxGaussianRedraws = 1000;

enum class IntervalMethod { kWilson, kClopperPearson };
std::string_view ToString(IntervalMethod m);

struct RobustnessOptions {
  Scenario scenario;  // program, controllers, model, switching (policy, dead zone, F_tol), noise
  std::vector<ParameterRange> box;
  std::optional<ParameterGaussian> gaussian;
  std::size_t samples = 1000;  // n >= 1
  std::uint64_t seed = 1;      // echoed
  int threads = 1;             // 0: all cores; at most MaxThreads(); results do not depend on it
  double confidence = 0.95;    // of the intervals, in ]0, 1[
  IntervalMethod interval = IntervalMethod::kWilson;
  std::size_t worst_cases = 5;  // how many worst samples the result lists
  /// P(a sample runs with the one-sample control delay), in [0, 1]; 0: every sample keeps the
  /// scenario's simulation.control_delay (see the header) [1].
  double delay_probability = 0.0;
  /// A stop request ends the study (see the header).
  std::stop_token stop{};
  /// Called with (samples done, samples in all) after each sample, under a lock.
  std::function<void(std::size_t, std::size_t)> progress;
};

/// @throws FieldError naming the field: "robustness.box[i].lo" (lo > hi, not finite, or a
/// value the plant rejects, e.g. a bandwidth <= 0), "robustness.gaussian.covariance",
/// "robustness.samples", "robustness.threads", "robustness.confidence",
/// "robustness.delay_probability" (outside [0, 1]), and the scenario's own
/// fields (Validate(Scenario)).
void Validate(const RobustnessOptions& o);

/// The seed of sample `index` of a study seeded `seed` (SplitMix64 of both).
std::uint64_t SampleSeed(std::uint64_t seed, std::size_t index);

/// Names of the sampled parameters: the box's, then the gaussian's.
std::vector<std::string> SampledParameterNames(const RobustnessOptions& o);

/// The scenario sample `index` runs: the plant drawn, the model the scenario's, the noise
/// seeded. `parameters`, if given, receives the drawn values (SampledParameterNames order).
Scenario SampleScenario(const RobustnessOptions& o, std::size_t index,
                        std::vector<double>* parameters = nullptr);

/// The static force step of force phase `phase` in a sample's scenario: |L(y_sp, 0) -
/// L_model(y_sp, 0)| [N] (see the header), the model the scenario's (its plant without one).
double StaticForceStep(const Scenario& sample, int phase);

/// The switches the study measures, in program order.
struct SwitchId {
  int phase = 0;  // force phase, 0-based
  Mode to = Mode::kForce;
  std::string name;  // "phase 0 to force", "phase 0 switch back"
};
std::vector<SwitchId> StudiedSwitches(const Scenario& s);

/// Peak |F - F_expected| of switch `id` in a run [N] (the largest if it happened more than
/// once); NaN when unknown (no such switch, or its window incomplete).
double SwitchPeak(const std::vector<SwitchEvent>& switches, const SwitchId& id);

/// What the study judges against F_tol for switch `id` of run `r`, by the rule compare, tune,
/// verify and commission apply (bumpless/core/switch_floor.h): a switch back by its peak (floor
/// 0), a switch to force by its peak above its hold-ripple floor (SwitchEvent::hold_ripple_floor,
/// recorded at the load's position, metrics.h). Of the occurrences, the one with the
/// largest peak - floor; both NaN when unknown (as SwitchPeak).
struct JudgedSwitch {
  double peak = 0.0;   // peak |F - F_expected| [N]
  double floor = 0.0;  // the hold-ripple floor it is judged above [N]; 0 for a switch back
  double excess() const { return peak - floor; }  // judged against F_tol [N]
};
JudgedSwitch JudgeSwitch(const SimulationResult& r, const SwitchId& id);

/// One sample's run.
struct RobustnessSample {
  std::size_t index = 0;
  std::uint64_t seed = 0;          // SampleSeed(seed, index)
  std::vector<double> parameters;  // SampledParameterNames order [units of the fields]
  int control_delay = 0;           // control periods the sample ran with (0 or 1)
  SimulationStatus status = SimulationStatus::kCompleted;
  std::vector<double> peaks;  // per studied switch [N]; NaN: unknown
  // Per studied switch, the hold-ripple floor its peak is judged above (JudgeSwitch; 0 for a
  // switch back) [N]; NaN: unknown. The study counts peaks[i] - floors[i] > F_tol.
  std::vector<double> floors;
};

/// The samples [begin, end) that part `part` of `parts` runs when a study of `samples` is split
/// over processes (the MPI ranks of `bumpless robustness`): [part n / parts, (part + 1) n /
/// parts), so the parts cover 0 ... n - 1 once, in order, and differ in size by at most one.
/// For RunRobustnessSamples and RobustDeadZoneOptions::begin, end. @throws
/// std::invalid_argument unless 0 <= part < parts.
struct SampleSlice {
  std::size_t begin = 0;
  std::size_t end = 0;
};
SampleSlice SliceOfSamples(std::size_t samples, int part, int parts);

/// Samples [begin, end) of the study (end <= o.samples), in index order, on o.threads threads.
/// The pieces an MPI rank runs; SummariseRobustness joins them.
std::vector<RobustnessSample> RunRobustnessSamples(const RobustnessOptions& o, std::size_t begin,
                                                   std::size_t end);

/// Margin F_tol - peak over the samples with a known peak [N].
struct MarginDistribution {
  std::size_t known = 0;  // samples with a known peak
  double min = 0.0, q01 = 0.0, q05 = 0.0, q50 = 0.0, q95 = 0.0, max = 0.0, mean = 0.0;  // [N]
};

struct Interval {
  double lo = 0.0, hi = 1.0;  // [1]
};

/// The two-sided interval of a binomial proportion x / n at `confidence`.
/// @throws FieldError on x > n, n = 0 or confidence outside ]0, 1[.
Interval BinomialInterval(std::size_t x, std::size_t n, double confidence, IntervalMethod method);

struct SwitchRobustness {
  SwitchId id;
  std::size_t samples = 0;
  std::size_t exceedances = 0;  // peak > F_tol or unknown
  std::size_t unknown = 0;      // of which unknown
  /// Switch backs: samples whose static force step s_p (see the header) alone is > F_tol [-].
  std::size_t static_exceedances = 0;
  double static_step_max = 0.0;  // largest s_p over the samples [N]; 0 for a switch to force
  double probability = 0.0;      // exceedances / samples [1]
  Interval interval;             // [1]
  MarginDistribution margin;
};

struct WorstCase {
  std::size_t index = 0;
  std::uint64_t seed = 0;
  std::vector<double> parameters;  // SampledParameterNames order
  int control_delay = 0;           // control periods (0 or 1)
  SimulationStatus status = SimulationStatus::kCompleted;
  int worst_switch = 0;  // index into the studied switches
  double peak = 0.0;     // its peak [N]; NaN: unknown
  double floor = 0.0;    // its hold-ripple floor (JudgeSwitch; 0 for a switch back) [N]
  double margin = 0.0;   // F_tol - (peak - floor) [N]; -inf: unknown
};

struct RobustnessResult {
  std::uint64_t seed = 0;  // echoed
  std::size_t samples = 0;
  double F_tol = 0.0;  // [N]
  double confidence = 0.95;
  IntervalMethod interval = IntervalMethod::kWilson;
  std::vector<std::string> parameter_names;
  std::vector<std::string> parameter_units;
  std::vector<SwitchRobustness> switches;
  std::vector<WorstCase> worst;
  std::size_t failed_runs = 0;         // samples whose run did not complete
  double delay_probability = 0.0;      // echoed [1]
  std::size_t delayed = 0;             // samples that ran with the one-sample delay
  bool cancelled = false;              // a stop request ended runs early (kCancelled samples)
  std::vector<RobustnessSample> runs;  // every sample, in index order
};

/// The study from its samples (all of them, in index order: RunRobustnessSamples(o, 0, n)).
RobustnessResult SummariseRobustness(const RobustnessOptions& o,
                                     std::vector<RobustnessSample> runs);

/// RunRobustnessSamples(o, 0, o.samples), summarised. @throws FieldError (Validate).
RobustnessResult StudyRobustness(const RobustnessOptions& o);

/// The largest exceedance count x <= n whose interval's upper end is <= target; nullopt when
/// even x = 0 is above it (too few samples for the target).
std::optional<std::size_t> AllowedExceedances(std::size_t n, double target, double confidence,
                                              IntervalMethod method);

struct RobustWidth {
  int phase = 0;
  bool found = false;           // false: even max_width exceeds the target, or too few samples
  double width = 0.0;           // [s]
  std::size_t exceedances = 0;  // of the switch back at that width
  Interval interval;            // [1]
  int evaluations = 0;          // sample sets run
  bool cancelled = false;       // a stop request ended the search (found is false)
  std::string message;
};

struct RobustDeadZoneOptions {
  double target = 0.01;    // P(peak > F_tol) allowed, in ]0, 1[
  double max_width = 0.0;  // upper end of the search [s]; 0: switching.max_dead_zone
  /// Per force phase, the width the caller uses where the robust one is not found (tune's
  /// minimal or tuned width, commission's analytic one), for the later phases' searches [s];
  /// NaN or missing: the scenario's policy decides that phase.
  std::vector<double> fallback;
  /// Split over processes (MPI ranks): this process runs samples [begin, end) of every sample
  /// set (end = kAllSamples: to the last one), and `sum` adds a count over the
  /// processes (every process calls it at the same points, the same number of times: an
  /// all-reduce); empty: this process is alone. Every process then follows the same bisection
  /// and returns the one-process result.
  static constexpr std::size_t kAllSamples = std::numeric_limits<std::size_t>::max();
  std::size_t begin = 0;
  std::size_t end = kAllSamples;
  std::function<std::size_t(std::size_t)> sum;
};

/// @throws FieldError "robust_dead_zone.target" (outside ]0, 1[), "robust_dead_zone.max_width",
/// "robust_dead_zone.end" (the slice [begin, end) not within the samples).
void Validate(const RobustDeadZoneOptions& r);

struct DeadZoneReport;  // tuner.h

/// The nominal widths a robust one is shown next to: per force phase, the analytic and the
/// minimal width of grid scenario 0's first dead-zone report of that phase (tuner.h); NaN where
/// there is none, or the analytic width is infeasible, or no minimal width was found [s].
struct NominalWidths {
  std::vector<double> analytic;  // [s]
  std::vector<double> minimal;   // [s]
};
NominalWidths NominalWidthsOf(const std::vector<DeadZoneReport>& zones, int phases);

/// The widths a bench is written with after a robust dead-zone search (tune --out-bench): per
/// force phase, the robust width where it was found, else `fallback`'s (the tuned or minimal
/// width the later phases' searches assumed, RobustDeadZoneOptions::fallback) [s].
/// @throws FieldError "fallback" (fewer widths than robust phases).
std::vector<double> UsedWidths(const std::vector<RobustWidth>& robust,
                               const std::vector<double>& fallback);

/// The robust dead zone (see the header), one per force phase.
/// @throws FieldError: "robust_dead_zone.target", "robust_dead_zone.max_width", and Validate's.
std::vector<RobustWidth> RobustDeadZone(const RobustnessOptions& o, const RobustDeadZoneOptions& r);

}  // namespace bumpless::optim
