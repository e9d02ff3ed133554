#include "bumpless/optim/robustness.h"

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <limits>
#include <mutex>
#include <random>
#include <stdexcept>
#include <string>
#include <utility>

#include <Eigen/Cholesky>

#include "bumpless/core/metrics.h"
#include "bumpless/core/params.h"
#include "bumpless/core/plant.h"
#include "bumpless/core/plant_fields.h"
#include "bumpless/core/program.h"
#include "bumpless/core/switch_floor.h"
#include "bumpless/core/thread_pool.h"
#include "bumpless/core/validation.h"
#include "bumpless/optim/tuner.h"

namespace bumpless::optim {
namespace {

constexpr double kNaN = std::numeric_limits<double>::quiet_NaN();
constexpr std::size_t kMaxSamples = 100000000;  // 1e8 samples: a bound on the work, not a limit
                                                // of the method

std::uint64_t SplitMix64(std::uint64_t x) {
  x += 0x9e3779b97f4a7c15ULL;
  x = (x ^ (x >> 30)) * 0xbf58476d1ce4e5b9ULL;
  x = (x ^ (x >> 27)) * 0x94d049bb133111ebULL;
  return x ^ (x >> 31);
}

// The PlantParams field `name`, or nullptr.
double* FieldOf(PlantParams& p, std::string_view name) {
  double* found = nullptr;
  ForEachField(p, [&](std::string_view n, double& field, std::string_view) {
    if (n == name) found = &field;
  });
  return found;
}

std::string Indexed(std::string_view prefix, std::size_t i) {
  return std::string(prefix) + "[" + std::to_string(i) + "]";
}

// The scenario with the controllers' model pinned to the nominal plant.
Scenario WithNominalModel(const Scenario& s) {
  Scenario out = s;
  if (!out.model) out.model = out.plant;
  return out;
}

// Standard normal CDF and its inverse (bisection: 200 halvings of [-40, 40] reach the double's
// resolution).
double NormalCdf(double z) {
  return 0.5 * std::erfc(-z / std::sqrt(2.0));
}
double NormalQuantile(double p) {
  double lo = -40.0, hi = 40.0;
  for (int i = 0; i < 200; ++i) {
    const double mid = 0.5 * (lo + hi);
    (NormalCdf(mid) < p ? lo : hi) = mid;
  }
  return 0.5 * (lo + hi);
}

// P(X <= x) for X ~ Binomial(n, p), summed in log space.
double BinomialCdf(std::size_t x, std::size_t n, double p) {
  if (p <= 0.0) return 1.0;
  if (p >= 1.0) return x >= n ? 1.0 : 0.0;
  const double nd = static_cast<double>(n);
  const double log_odds = std::log(p) - std::log1p(-p);
  double log_term = nd * std::log1p(-p);  // log P(X = 0)
  double sum = std::exp(log_term);
  for (std::size_t k = 0; k < x; ++k) {  // log P(X = k + 1) from log P(X = k)
    const double kd = static_cast<double>(k);
    log_term += std::log((nd - kd) / (kd + 1.0)) + log_odds;
    sum += std::exp(log_term);
  }
  return std::min(sum, 1.0);
}

// The p in [0, 1] where the decreasing function f(p) crosses `level` (bisection).
template <typename F>
double SolveDecreasing(F f, double level) {
  double lo = 0.0, hi = 1.0;
  for (int i = 0; i < 60; ++i) {  // 2^-60: below the double's resolution near 1
    const double mid = 0.5 * (lo + hi);
    (f(mid) > level ? lo : hi) = mid;
  }
  return 0.5 * (lo + hi);
}

double Quantile(const std::vector<double>& sorted, double q) {  // nearest rank
  const double n = static_cast<double>(sorted.size());
  const std::size_t rank = static_cast<std::size_t>(std::max(1.0, std::ceil(q * n)));
  return sorted[std::min(rank, sorted.size()) - 1];
}

bool Exceeds(double peak, double F_tol) {
  return !(peak <= F_tol);
}  // NaN: unknown, a bump

// What sample `run` is judged by at studied switch `s` [N]: its peak above its floor
// (JudgeSwitch; the floor is 0 for a switch back); NaN when unknown.
double Judged(const RobustnessSample& run, std::size_t s) {
  return run.peaks.at(s) - run.floors.at(s);
}

void ValidateRange(const Scenario& base, const ParameterRange& r, std::size_t i) {
  const std::string prefix = Indexed("robustness.box", i);
  PlantParams probe = base.plant;
  if (FieldOf(probe, r.name) == nullptr) {
    throw FieldError(prefix + ".name", "must be a plant parameter (plant.h ForEachField)", r.name);
  }
  if (!std::isfinite(r.lo))
    throw FieldError(prefix + ".lo", "must be finite", FieldValueText(r.lo));
  if (!std::isfinite(r.hi))
    throw FieldError(prefix + ".hi", "must be finite", FieldValueText(r.hi));
  if (r.lo > r.hi) {
    throw FieldError(prefix + ".lo", "must be <= hi (" + FieldValueText(r.hi) + ")",
                     FieldValueText(r.lo));
  }
  // Both ends must make a valid scenario (the plant's checks are per field and interval-shaped,
  // so the ends cover the box).
  for (const auto& [end, value] : {std::pair<const char*, double>{"lo", r.lo}, {"hi", r.hi}}) {
    Scenario s = WithNominalModel(base);
    *FieldOf(s.plant, r.name) = value;
    try {
      Validate(s);
    } catch (const FieldError& e) {
      const std::string path = prefix + "." + end;
      if (e.path() == "plant." + r.name) throw FieldError(path, e.expected(), e.got());
      throw FieldError(path, "makes " + e.path() + " invalid: " + e.detail(),
                       FieldValueText(value));
    }
  }
  if ((r.name == "valve_bandwidth" || r.name == "valve_damping") &&
      base.plant.valve == ValveModel::kStatic) {
    throw FieldError(prefix + ".name",
                     "needs a plant valve with spool dynamics (plant.valve = first_order or "
                     "second_order): the static valve has no " +
                         r.name,
                     r.name);
  }
}

// The correlation R of a covariance c = S R S (S = diag(sd)); a parameter of variance 0 gets
// a unit row and column of R (it does not move).
Eigen::MatrixXd CorrelationOf(const Eigen::MatrixXd& c, Eigen::VectorXd* sd_out) {
  const Eigen::VectorXd sd = c.diagonal().cwiseMax(0.0).cwiseSqrt();
  const Eigen::Index n = c.rows();
  Eigen::MatrixXd r = Eigen::MatrixXd::Identity(n, n);
  for (Eigen::Index i = 0; i < n; ++i) {
    for (Eigen::Index j = 0; j < n; ++j) {
      if (i != j && sd[i] > 0.0 && sd[j] > 0.0) r(i, j) = c(i, j) / (sd[i] * sd[j]);
    }
  }
  if (sd_out) *sd_out = sd;
  return r;
}

void ValidateGaussian(const Scenario& base, const ParameterGaussian& g) {
  const std::string prefix = "robustness.gaussian";
  const Eigen::Index n = static_cast<Eigen::Index>(g.names.size());
  if (g.mean.size() != n) {
    throw FieldError(prefix + ".mean", "must have one value per name (" + std::to_string(n) + ")",
                     std::to_string(g.mean.size()));
  }
  if (g.covariance.rows() != n || g.covariance.cols() != n) {
    throw FieldError(
        prefix + ".covariance", "must be " + std::to_string(n) + " x " + std::to_string(n),
        std::to_string(g.covariance.rows()) + " x " + std::to_string(g.covariance.cols()));
  }
  Scenario s = WithNominalModel(base);
  for (Eigen::Index j = 0; j < n; ++j) {
    double* field = FieldOf(s.plant, g.names[j]);
    if (field == nullptr) {
      throw FieldError(Indexed(prefix + ".names", j), "must be a plant parameter", g.names[j]);
    }
    if (!std::isfinite(g.mean[j])) {
      throw FieldError(Indexed(prefix + ".mean", j), "must be finite", FieldValueText(g.mean[j]));
    }
    *field = g.mean[j];
  }
  try {
    Validate(s);
  } catch (const FieldError& e) {
    throw FieldError(prefix + ".mean", "makes " + e.path() + " invalid: " + e.detail());
  }
  if (!g.covariance.allFinite() || !g.covariance.isApprox(g.covariance.transpose(), 1e-12)) {
    throw FieldError(prefix + ".covariance", "must be finite and symmetric");
  }
  if ((g.covariance.diagonal().array() < 0.0).any()) {
    throw FieldError(prefix + ".covariance", "must have variances >= 0 on its diagonal");
  }
  for (Eigen::Index i = 0; i < n; ++i) {
    for (Eigen::Index j = 0; j < n; ++j) {
      if (i != j && g.covariance(i, i) == 0.0 && g.covariance(i, j) != 0.0) {
        throw FieldError(prefix + ".covariance",
                         "must be positive semi-definite (a variance 0 with a covariance != 0)");
      }
    }
  }
  if (n > 0) {
    // On the correlation, so that parameters of very different scales (ra ~ 1e-8, k ~ 1e3)
    // do not hide a negative direction in the rounding of the large ones.
    const Eigen::LDLT<Eigen::MatrixXd> ldlt(CorrelationOf(g.covariance, nullptr));
    if (ldlt.info() != Eigen::Success || (ldlt.vectorD().array() < -1e-9).any()) {
      throw FieldError(prefix + ".covariance", "must be positive semi-definite");
    }
  }
}

// L with L L^T = covariance: S L_R, S = diag(sd), L_R L_R^T = R the correlation (LDLT:
// P^T L D L^T P; semi-definite allowed).
Eigen::MatrixXd CovarianceFactor(const Eigen::MatrixXd& c) {
  if (c.rows() == 0) return c;
  Eigen::VectorXd sd;
  const Eigen::LDLT<Eigen::MatrixXd> ldlt(CorrelationOf(c, &sd));
  const Eigen::VectorXd d = ldlt.vectorD().cwiseMax(0.0).cwiseSqrt();
  Eigen::MatrixXd L = ldlt.matrixL();
  L = sd.asDiagonal() * (ldlt.transpositionsP().transpose() * (L * d.asDiagonal()));
  return L;
}

// Runs `job(i)` for the samples [begin, end) on o.threads threads with progress.
template <typename Result, typename Job>
std::vector<Result> MapSamples(const RobustnessOptions& o, std::size_t begin, std::size_t end,
                               const Job& job) {
  std::mutex progress_mutex;
  std::size_t done = 0;
  const std::size_t total = end - begin;
  return ParallelMap<Result>(total, o.threads, [&](std::size_t k) {
    Result r = job(begin + k);
    if (o.progress) {
      const std::lock_guard<std::mutex> lock(progress_mutex);
      o.progress(++done, total);
    }
    return r;
  });
}

}  // namespace

std::string_view ToString(IntervalMethod m) {
  switch (m) {
    case IntervalMethod::kWilson:
      return "wilson";
    case IntervalMethod::kClopperPearson:
      return "clopper-pearson";
  }
  return "unknown";
}

std::uint64_t SampleSeed(std::uint64_t seed, std::size_t index) {
  return SplitMix64(SplitMix64(seed) ^ SplitMix64(static_cast<std::uint64_t>(index) + 1));
}

void Validate(const RobustnessOptions& o) {
  Validate(WithNominalModel(o.scenario));
  if (o.samples < 1 || o.samples > kMaxSamples) {
    throw FieldError("robustness.samples", "must be in [1, " + std::to_string(kMaxSamples) + "]",
                     std::to_string(o.samples));
  }
  if (o.threads < 0 || o.threads > MaxThreads()) {
    throw FieldError("robustness.threads",
                     "must be in [0, " + std::to_string(MaxThreads()) + "] (0: all cores)",
                     std::to_string(o.threads));
  }
  if (!(o.confidence > 0.0 && o.confidence < 1.0)) {
    throw FieldError("robustness.confidence", "must be in ]0, 1[", FieldValueText(o.confidence));
  }
  if (!(o.delay_probability >= 0.0 && o.delay_probability <= 1.0)) {
    throw FieldError("robustness.delay_probability", "must be in [0, 1]",
                     FieldValueText(o.delay_probability));
  }
  if (o.interval != IntervalMethod::kWilson && o.interval != IntervalMethod::kClopperPearson) {
    throw FieldError("robustness.interval", "must be wilson or clopper-pearson");
  }
  for (std::size_t i = 0; i < o.box.size(); ++i) ValidateRange(o.scenario, o.box[i], i);
  if (o.gaussian) ValidateGaussian(o.scenario, *o.gaussian);
  const std::vector<std::string> names = SampledParameterNames(o);
  for (std::size_t i = 0; i < names.size(); ++i) {
    for (std::size_t j = 0; j < i; ++j) {
      if (names[i] == names[j]) {
        throw FieldError("robustness.parameters", "must name each parameter once", names[i]);
      }
    }
  }
}

std::vector<std::string> SampledParameterNames(const RobustnessOptions& o) {
  std::vector<std::string> names;
  for (const ParameterRange& r : o.box) names.push_back(r.name);
  if (o.gaussian) names.insert(names.end(), o.gaussian->names.begin(), o.gaussian->names.end());
  return names;
}

Scenario SampleScenario(const RobustnessOptions& o, std::size_t index,
                        std::vector<double>* parameters) {
  Scenario s = WithNominalModel(o.scenario);
  std::mt19937_64 rng(SampleSeed(o.seed, index));
  std::vector<double> drawn;
  for (const ParameterRange& r : o.box) {
    // 53 random bits on [0, 1): the same on every platform (unlike uniform_real_distribution).
    const double u = static_cast<double>(rng() >> 11) * 0x1.0p-53;
    const double x = r.lo + (r.hi - r.lo) * u;
    *FieldOf(s.plant, r.name) = std::min(x, r.hi);
    drawn.push_back(std::min(x, r.hi));
  }
  if (o.gaussian && !o.gaussian->names.empty()) {
    const ParameterGaussian& g = *o.gaussian;
    const Eigen::MatrixXd L = CovarianceFactor(g.covariance);
    std::normal_distribution<double> normal(0.0, 1.0);
    const Eigen::Index n = g.mean.size();
    Eigen::VectorXd x(n);
    bool valid = false;
    for (int attempt = 0; attempt <= kMaxGaussianRedraws && !valid; ++attempt) {
      Eigen::VectorXd z(n);
      for (Eigen::Index j = 0; j < n; ++j) z[j] = normal(rng);
      x = g.mean + L * z;
      PlantParams p = s.plant;
      for (Eigen::Index j = 0; j < n; ++j) *FieldOf(p, g.names[j]) = x[j];
      try {
        Validate(p);
        valid = true;
      } catch (const FieldError&) {
      }
    }
    if (!valid) {
      throw FieldError("robustness.gaussian", "draws leave the plant's valid domain (" +
                                                  std::to_string(kMaxGaussianRedraws) +
                                                  " redraws of sample " + std::to_string(index) +
                                                  ")");
    }
    for (Eigen::Index j = 0; j < n; ++j) {
      *FieldOf(s.plant, g.names[j]) = x[j];
      drawn.push_back(x[j]);
    }
  }
  s.simulation.noise.seed = rng();
  if (o.delay_probability > 0.0) {  // after the noise seed: q = 0 leaves the stream as it was
    const double u = static_cast<double>(rng() >> 11) * 0x1.0p-53;
    s.simulation.control_delay = u < o.delay_probability ? 1 : 0;
  }
  if (parameters) *parameters = std::move(drawn);
  return s;
}

double StaticForceStep(const Scenario& sample, int phase) {
  const std::vector<double> positions = ForcePhasePositions(sample.program);
  const double y = positions.at(static_cast<std::size_t>(phase));
  const PlantParams& model = sample.model.value_or(sample.plant);
  return std::abs(LoadForce(sample.plant, y, 0.0) - LoadForce(model, y, 0.0));
}

std::vector<SwitchId> StudiedSwitches(const Scenario& s) {
  std::vector<SwitchId> ids;
  const int phases = CountForcePhases(s.program);
  for (int p = 0; p < phases; ++p) {
    ids.push_back({p, Mode::kForce, "phase " + std::to_string(p) + " to force"});
    ids.push_back({p, Mode::kPosition, "phase " + std::to_string(p) + " switch back"});
  }
  return ids;
}

double SwitchPeak(const std::vector<SwitchEvent>& switches, const SwitchId& id) {
  bool seen = false;
  double peak = 0.0;
  for (const SwitchEvent& e : switches) {
    if (e.phase != id.phase || e.to != id.to) continue;
    if (!e.window_complete) return kNaN;
    seen = true;
    peak = std::max(peak, e.peak_force_deviation);
  }
  return seen ? peak : kNaN;
}

JudgedSwitch JudgeSwitch(const SimulationResult& r, const SwitchId& id) {
  JudgedSwitch out{kNaN, kNaN};
  for (const SwitchEvent& e : r.switches) {
    if (e.phase != id.phase || e.to != id.to) continue;
    if (!e.window_complete) return {kNaN, kNaN};
    // The rule of switch_floor.h: 0 for a switch back.
    const JudgedSwitch j{e.peak_force_deviation, e.hold_ripple_floor};
    if (std::isnan(out.peak) || j.excess() > out.excess()) out = j;
  }
  return out;
}

SampleSlice SliceOfSamples(std::size_t samples, int part, int parts) {
  if (!(parts >= 1 && part >= 0 && part < parts)) {
    throw std::invalid_argument("SliceOfSamples: part " + std::to_string(part) + " of " +
                                std::to_string(parts) + ": expected 0 <= part < parts");
  }
  // samples <= kMaxSamples (1e8) and part <= parts < 2^31: the product fits 64 bits.
  const auto first = [&](int r) {
    return static_cast<std::size_t>(static_cast<std::uint64_t>(samples) *
                                    static_cast<std::uint64_t>(r) /
                                    static_cast<std::uint64_t>(parts));
  };
  return {first(part), first(part + 1)};
}

std::vector<RobustnessSample> RunRobustnessSamples(const RobustnessOptions& o, std::size_t begin,
                                                   std::size_t end) {
  Validate(o);
  if (begin > end || end > o.samples) {
    throw FieldError("robustness.samples", "range [begin, end) must lie in [0, samples]",
                     std::to_string(begin) + ", " + std::to_string(end));
  }
  const std::vector<SwitchId> ids = StudiedSwitches(o.scenario);
  return MapSamples<RobustnessSample>(o, begin, end, [&](std::size_t i) {
    RobustnessSample sample;
    sample.index = i;
    sample.seed = SampleSeed(o.seed, i);
    const Scenario s = SampleScenario(o, i, &sample.parameters);
    sample.control_delay = s.simulation.control_delay;
    if (o.stop.stop_requested()) {  // not started: cancelled, its peaks unknown
      sample.status = SimulationStatus::kCancelled;
      sample.peaks.assign(ids.size(), kNaN);
      sample.floors.assign(ids.size(), kNaN);
      return sample;
    }
    const SimulationResult r = Simulate(s, o.stop);
    sample.status = r.status;
    for (const SwitchId& id : ids) {
      const JudgedSwitch j = JudgeSwitch(r, id);
      sample.peaks.push_back(j.peak);
      sample.floors.push_back(j.floor);
    }
    return sample;
  });
}

Interval BinomialInterval(std::size_t x, std::size_t n, double confidence, IntervalMethod method) {
  if (n == 0) throw FieldError("interval.n", "must be >= 1", "0");
  if (x > n) throw FieldError("interval.x", "must be <= n", std::to_string(x));
  if (!(confidence > 0.0 && confidence < 1.0)) {
    throw FieldError("interval.confidence", "must be in ]0, 1[", FieldValueText(confidence));
  }
  const double alpha = 1.0 - confidence;
  const double nd = static_cast<double>(n), xd = static_cast<double>(x);
  Interval out;
  if (method == IntervalMethod::kWilson) {
    const double z = NormalQuantile(1.0 - alpha / 2.0);
    const double z2 = z * z;
    const double center = (xd + z2 / 2.0) / (nd + z2);
    const double half = z / (nd + z2) * std::sqrt(xd * (nd - xd) / nd + z2 / 4.0);
    out.lo = std::max(0.0, center - half);
    out.hi = std::min(1.0, center + half);
    if (x == 0) out.lo = 0.0;
    if (x == n) out.hi = 1.0;
    return out;
  }
  // Clopper-Pearson: P(X <= x | p) decreases in p.
  out.lo = x == 0 ? 0.0
                  : SolveDecreasing([&](double p) { return BinomialCdf(x - 1, n, p); },
                                    1.0 - alpha / 2.0);
  out.hi =
      x == n ? 1.0 : SolveDecreasing([&](double p) { return BinomialCdf(x, n, p); }, alpha / 2.0);
  return out;
}

RobustnessResult SummariseRobustness(const RobustnessOptions& o,
                                     std::vector<RobustnessSample> runs) {
  Validate(o);
  if (runs.size() != o.samples) {
    throw FieldError("robustness.samples", "must equal the samples summarised",
                     std::to_string(runs.size()));
  }
  for (std::size_t i = 0; i < runs.size(); ++i) {
    if (runs[i].index != i) {
      throw FieldError(Indexed("robustness.runs", i), "must be sample " + std::to_string(i),
                       std::to_string(runs[i].index));
    }
  }
  RobustnessResult r;
  r.seed = o.seed;
  r.samples = o.samples;
  r.F_tol = o.scenario.switching.F_tol;
  r.confidence = o.confidence;
  r.interval = o.interval;
  r.delay_probability = o.delay_probability;
  r.parameter_names = SampledParameterNames(o);
  for (const std::string& name : r.parameter_names)
    r.parameter_units.emplace_back(PlantFieldUnit(name));
  const std::vector<SwitchId> ids = StudiedSwitches(o.scenario);
  for (std::size_t s = 0; s < ids.size(); ++s) {
    SwitchRobustness sw;
    sw.id = ids[s];
    sw.samples = runs.size();
    std::vector<double> margins;
    double sum = 0.0;
    for (const RobustnessSample& run : runs) {
      const double judged = Judged(run, s);
      if (Exceeds(judged, r.F_tol)) ++sw.exceedances;
      if (std::isnan(judged)) {
        ++sw.unknown;
      } else {
        margins.push_back(r.F_tol - judged);
        sum += r.F_tol - judged;
      }
    }
    sw.probability = static_cast<double>(sw.exceedances) / static_cast<double>(sw.samples);
    sw.interval = BinomialInterval(sw.exceedances, sw.samples, o.confidence, o.interval);
    if (sw.id.to == Mode::kPosition) {  // the static step, from each sample's drawn plant
      for (const RobustnessSample& run : runs) {
        const double step = StaticForceStep(SampleScenario(o, run.index), sw.id.phase);
        sw.static_step_max = std::max(sw.static_step_max, step);
        if (step > r.F_tol) ++sw.static_exceedances;
      }
    }
    std::sort(margins.begin(), margins.end());
    sw.margin.known = margins.size();
    if (!margins.empty()) {
      sw.margin.min = margins.front();
      sw.margin.max = margins.back();
      sw.margin.q01 = Quantile(margins, 0.01);
      sw.margin.q05 = Quantile(margins, 0.05);
      sw.margin.q50 = Quantile(margins, 0.50);
      sw.margin.q95 = Quantile(margins, 0.95);
      sw.margin.mean = sum / static_cast<double>(margins.size());
    } else {
      sw.margin.min = sw.margin.max = sw.margin.q01 = sw.margin.q05 = sw.margin.q50 =
          sw.margin.q95 = sw.margin.mean = kNaN;
    }
    r.switches.push_back(std::move(sw));
  }
  std::vector<WorstCase> all;
  for (const RobustnessSample& run : runs) {
    if (run.status != SimulationStatus::kCompleted) ++r.failed_runs;
    if (run.status == SimulationStatus::kCancelled) r.cancelled = true;
    r.delayed += run.control_delay > 0 ? 1 : 0;
    WorstCase w;
    w.index = run.index;
    w.seed = run.seed;
    w.parameters = run.parameters;
    w.control_delay = run.control_delay;
    w.status = run.status;
    w.margin = std::numeric_limits<double>::infinity();
    w.peak = kNaN;
    for (std::size_t s = 0; s < run.peaks.size(); ++s) {
      const double judged = Judged(run, s);
      const double m =
          std::isnan(judged) ? -std::numeric_limits<double>::infinity() : r.F_tol - judged;
      if (m < w.margin) {
        w.margin = m;
        w.peak = run.peaks[s];
        w.floor = run.floors.at(s);
        w.worst_switch = static_cast<int>(s);
      }
    }
    all.push_back(std::move(w));
  }
  std::stable_sort(all.begin(), all.end(),
                   [](const WorstCase& a, const WorstCase& b) { return a.margin < b.margin; });
  all.resize(std::min(all.size(), o.worst_cases));
  r.worst = std::move(all);
  r.runs = std::move(runs);
  return r;
}

RobustnessResult StudyRobustness(const RobustnessOptions& o) {
  return SummariseRobustness(o, RunRobustnessSamples(o, 0, o.samples));
}

std::optional<std::size_t> AllowedExceedances(std::size_t n, double target, double confidence,
                                              IntervalMethod method) {
  std::optional<std::size_t> allowed;
  for (std::size_t x = 0; x <= n; ++x) {
    if (BinomialInterval(x, n, confidence, method).hi > target) break;
    allowed = x;
  }
  return allowed;
}

void Validate(const RobustDeadZoneOptions& ro) {
  if (!(ro.target > 0.0 && ro.target < 1.0)) {
    throw FieldError("robust_dead_zone.target", "must be in ]0, 1[", FieldValueText(ro.target));
  }
  if (!(ro.max_width >= 0.0) || !std::isfinite(ro.max_width)) {
    throw FieldError("robust_dead_zone.max_width",
                     "must be a finite number >= 0 s (0: "
                     "switching.max_dead_zone)",
                     FieldValueText(ro.max_width));
  }
  for (std::size_t i = 0; i < ro.fallback.size(); ++i) {
    const double w = ro.fallback[i];
    if (!std::isnan(w) && !(w >= 0.0 && std::isfinite(w))) {
      throw FieldError(Indexed("robust_dead_zone.fallback", i),
                       "must be a finite width >= 0 s, or NaN (the scenario's policy)",
                       FieldValueText(w));
    }
  }
}

ParameterGaussian GaussianAround(const PlantParams& plant, const std::vector<std::string>& names,
                                 const Eigen::MatrixXd& covariance) {
  const auto n = static_cast<Eigen::Index>(names.size());
  if (covariance.rows() != n || covariance.cols() != n) {
    throw FieldError("covariance", "must be " + std::to_string(n) + " x " + std::to_string(n),
                     std::to_string(covariance.rows()) + " x " + std::to_string(covariance.cols()));
  }
  ParameterGaussian g;
  g.names = names;
  g.mean.resize(n);
  PlantParams copy = plant;
  for (Eigen::Index j = 0; j < n; ++j) {
    const double* field = FieldOf(copy, names[static_cast<std::size_t>(j)]);
    if (field == nullptr) {
      throw FieldError(Indexed("names", static_cast<std::size_t>(j)), "must be a plant parameter",
                       names[static_cast<std::size_t>(j)]);
    }
    g.mean[j] = *field;
  }
  g.covariance = covariance;
  return g;
}

std::optional<ParameterGaussian> CombineGaussians(const std::optional<ParameterGaussian>& joint,
                                                  const std::vector<NormalParameter>& normal) {
  const auto nb = static_cast<Eigen::Index>(joint ? joint->names.size() : 0);
  const auto n = nb + static_cast<Eigen::Index>(normal.size());
  if (n == 0) return std::nullopt;
  ParameterGaussian g;
  g.mean.resize(n);
  g.covariance = Eigen::MatrixXd::Zero(n, n);
  if (joint) {
    g.names = joint->names;
    g.mean.head(nb) = joint->mean;
    g.covariance.topLeftCorner(nb, nb) = joint->covariance;
  }
  for (Eigen::Index j = nb; j < n; ++j) {
    const std::size_t i = static_cast<std::size_t>(j - nb);
    const NormalParameter& p = normal[i];
    if (!(p.sd >= 0.0) || !std::isfinite(p.sd)) {
      throw FieldError(Indexed("normal", i) + ".sd",
                       "the standard deviation must be a finite number >= 0", FieldValueText(p.sd));
    }
    g.names.push_back(p.name);
    g.mean[j] = p.mean;
    g.covariance(j, j) = p.sd * p.sd;
  }
  return g;
}

std::vector<double> UsedWidths(const std::vector<RobustWidth>& robust,
                               const std::vector<double>& fallback) {
  if (fallback.size() < robust.size()) {
    throw FieldError("fallback",
                     "must have a width per robust phase (" + std::to_string(robust.size()) + ")",
                     std::to_string(fallback.size()));
  }
  std::vector<double> used = fallback;
  for (std::size_t p = 0; p < robust.size(); ++p) {
    if (robust[p].found) used[p] = robust[p].width;
  }
  return used;
}

NominalWidths NominalWidthsOf(const std::vector<DeadZoneReport>& zones, int phases) {
  const auto n = static_cast<std::size_t>(std::max(phases, 0));
  NominalWidths out{std::vector<double>(n, kNaN), std::vector<double>(n, kNaN)};
  std::vector<bool> seen(n, false);
  for (const DeadZoneReport& d : zones) {
    if (d.scenario != 0 || d.phase < 0 || d.phase >= phases) continue;
    const auto p = static_cast<std::size_t>(d.phase);
    if (seen[p]) continue;
    seen[p] = true;
    if (d.analytic_feasible) out.analytic[p] = d.analytic_width;
    if (d.minimal_found) out.minimal[p] = d.minimal_width;
  }
  return out;
}

std::vector<RobustWidth> RobustDeadZone(const RobustnessOptions& o,
                                        const RobustDeadZoneOptions& ro) {
  Validate(o);
  Validate(ro);
  const double Ts = o.scenario.controller.Ts;
  const double max_width = ro.max_width > 0.0 ? ro.max_width : o.scenario.switching.max_dead_zone;
  const long max_steps = static_cast<long>(std::floor(max_width / Ts + 1e-9));
  const std::optional<std::size_t> allowed =
      AllowedExceedances(o.samples, ro.target, o.confidence, o.interval);
  const std::size_t begin = ro.begin;
  const std::size_t end = ro.end == RobustDeadZoneOptions::kAllSamples ? o.samples : ro.end;
  if (end > o.samples || begin > end) {
    throw FieldError("robust_dead_zone.end",
                     "must be in [begin, samples] = [" + std::to_string(begin) + ", " +
                         std::to_string(o.samples) + "]",
                     std::to_string(ro.end));
  }
  const int phases = CountForcePhases(o.scenario.program);
  std::vector<RobustWidth> out;
  std::vector<double> widths;  // widths of the phases done [s]: robust, fallback or NaN (policy)
  const auto fallback = [&](int p) {
    const auto q = static_cast<std::size_t>(p);
    return q < ro.fallback.size() ? ro.fallback[q] : kNaN;
  };
  for (int p = 0; p < phases; ++p) {
    RobustWidth rw;
    rw.phase = p;
    const SwitchId back{p, Mode::kPosition, ""};
    // Exceedances of phase p's switch back at width steps * Ts.
    const auto exceedances = [&](long steps) {
      ++rw.evaluations;
      const std::vector<char> bumps = MapSamples<char>(o, begin, end, [&](std::size_t i) {
        if (o.stop.stop_requested()) return char{0};  // the caller sees the stop
        Simulation sim(SampleScenario(o, i));
        for (int q = 0; q < p; ++q) {
          if (std::isfinite(widths[q])) sim.SetDeadZoneWidth(q, widths[q]);
        }
        sim.SetDeadZoneWidth(p, static_cast<double>(steps) * Ts);
        double peak = kNaN;
        while (sim.Step()) {
          if (o.stop.stop_requested()) return char{0};
          peak = SwitchPeak(sim.switches(), back);
          if (!std::isnan(peak)) break;
        }
        if (std::isnan(peak)) peak = SwitchPeak(std::move(sim).Finish().switches, back);
        return static_cast<char>(Exceeds(peak, o.scenario.switching.F_tol) ? 1 : 0);
      });
      std::size_t x = 0;
      for (char b : bumps) x += static_cast<std::size_t>(b);
      return ro.sum ? ro.sum(x) : x;
    };
    const auto cancelled = [&] {
      if (!o.stop.stop_requested()) return false;
      rw.found = false;
      rw.cancelled = true;
      rw.message = "cancelled: a stop was requested";
      return true;
    };
    if (cancelled()) {
      out.push_back(rw);
      widths.push_back(fallback(p));
      continue;
    }
    if (!allowed) {
      rw.message = "too few samples: even no exceedance has an interval above the target";
      out.push_back(rw);
      widths.push_back(fallback(p));
      continue;
    }
    std::size_t x_hi = exceedances(max_steps);
    if (cancelled()) {
      out.push_back(rw);
      widths.push_back(fallback(p));
      continue;
    }
    if (x_hi > *allowed) {
      rw.width = static_cast<double>(max_steps) * Ts;
      rw.exceedances = x_hi;
      std::size_t static_steps = 0;  // over every sample: drawn, not simulated
      for (std::size_t i = 0; i < o.samples; ++i) {
        static_steps +=
            StaticForceStep(SampleScenario(o, i), p) > o.scenario.switching.F_tol ? 1 : 0;
      }
      rw.message = "the target is not met at the largest width";
      if (static_steps > 0) {
        rw.message += "; " + std::to_string(static_steps) + " of " + std::to_string(o.samples) +
                      " rigs have a static force step |L(y_sp, 0) - L_model(y_sp, 0)| > F_tol "
                      "at this switch back (a load-model error, e.g. in k, that no dead zone "
                      "removes)";
      }
      rw.interval = BinomialInterval(x_hi, o.samples, o.confidence, o.interval);
      out.push_back(rw);
      widths.push_back(fallback(p));
      continue;
    }
    long lo = 0, hi = max_steps;  // lo fails, hi passes
    const std::size_t x0 = exceedances(0);
    if (x0 <= *allowed) {
      hi = 0;
      x_hi = x0;
    }
    while (hi - lo > 1 && !o.stop.stop_requested()) {
      const long mid = lo + (hi - lo) / 2;
      const std::size_t x = exceedances(mid);
      if (x <= *allowed) {
        hi = mid;
        x_hi = x;
      } else {
        lo = mid;
      }
    }
    if (cancelled()) {
      out.push_back(rw);
      widths.push_back(fallback(p));
      continue;
    }
    rw.found = true;
    rw.width = static_cast<double>(hi) * Ts;
    rw.exceedances = x_hi;
    rw.interval = BinomialInterval(x_hi, o.samples, o.confidence, o.interval);
    rw.message =
        "shortest width on the control-period grid with the interval's upper end <= "
        "the target";
    out.push_back(rw);
    widths.push_back(rw.width);
  }
  return out;
}

}  // namespace bumpless::optim
