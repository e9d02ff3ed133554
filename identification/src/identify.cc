#include "bumpless/identification/identify.h"

#include <algorithm>
#include <cmath>
#include <string>
#include <string_view>
#include <utility>
#include <vector>

#include <fmt/format.h>

#include "bumpless/core/plant_fields.h"
#include "bumpless/core/validation.h"
#include "bumpless/identification/free_parameters.h"
#include "sampled_force.h"

namespace bumpless::identification {
namespace {

/// `hint` with each "{}" replaced by `name` (the hint is text, not a format string: braces of
/// its own stay as they are).
std::string Hint(std::string hint, std::string_view name) {
  for (std::size_t at = hint.find("{}"); at != std::string::npos; at = hint.find("{}", at)) {
    hint.replace(at, 2, name);
    at += name.size();
  }
  return hint;
}

std::string Number(double x) {
  return fmt::format("{:.6g}", x);
}

bool Contains(const std::vector<std::string>& v, std::string_view s) {
  return std::find(v.begin(), v.end(), s) != v.end();
}

std::string Join(const std::vector<std::string_view>& names) {
  std::string out;
  for (std::string_view n : names) out += (out.empty() ? "" : ", ") + std::string(n);
  return out;
}

/// The estimator settings: each used by its method only, each in its range (the checks of
/// Validate(ShootingOptions) and Validate(EquationErrorOptions), on this request's names).
void ValidateSettings(const IdentifyOptions& o, const IdentifyOptionNames& names) {
  const auto at_least = [](const std::optional<int>& x, int minimum, const std::string& path) {
    if (x && *x < minimum) {
      throw FieldError(path, fmt::format("must be an integer >= {}", minimum), std::to_string(*x));
    }
  };
  at_least(o.segment_samples, 2, names.segment_samples);
  at_least(o.max_iterations, 1, names.max_iterations);
  at_least(o.half_window, 2, names.half_window);
  const auto only = [&](bool given, IdentifyMethod user, const std::string& path) {
    if (given && o.method != user) {
      throw FieldError(path,
                       fmt::format("used by {} only", Hint(names.method_hint, ToString(user))));
    }
  };
  only(o.zoh_force, IdentifyMethod::kEquationError, names.zoh_force);
  only(o.instrument_lag != 0, IdentifyMethod::kEquationError, names.instrument_lag);
  only(o.reference_instrument, IdentifyMethod::kEquationError, names.reference_instrument);
  only(o.past_instruments.has_value(), IdentifyMethod::kEquationError, names.past_instruments);
  only(o.filter_check.has_value(), IdentifyMethod::kEquationError, names.filter_check);
  only(!o.sampling_check, IdentifyMethod::kEquationError, names.sampling_check);
  if (o.filter_check && (*o.filter_check < 0 || *o.filter_check == 1 || *o.filter_check > 10)) {
    throw FieldError(names.filter_check, "must be 0 (no check) or 2 ... 10",
                     std::to_string(*o.filter_check));
  }
  only(o.half_window.has_value(), IdentifyMethod::kEquationError, names.half_window);
  only(o.segment_samples.has_value(), IdentifyMethod::kShooting, names.segment_samples);
  only(o.sigma_y.has_value(), IdentifyMethod::kShooting, names.sigma_y);
  only(o.sigma_p.has_value(), IdentifyMethod::kShooting, names.sigma_p);
  const auto positive = [](const std::optional<double>& x, std::string_view unit,
                           const std::string& path) {
    if (x && !(std::isfinite(*x) && *x > 0.0)) {
      throw FieldError(path, fmt::format("must be > 0 {}", unit), Number(*x));
    }
  };
  positive(o.sigma_y, "m", names.sigma_y);
  positive(o.sigma_p, "Pa", names.sigma_p);
  positive(o.sigma_F, "N", names.sigma_F);
}

[[noreturn]] void FailUnknown(const std::string& path) {
  throw FieldError(path, fmt::format("unknown parameter (expected one of {})", PlantFieldList()));
}

/// The settings both methods' options have.
template <typename Options>
void SetShared(Options& out, const IdentifyPlan& plan, const IdentifyOptions& o) {
  out.initial = plan.plant;
  out.free = plan.free;
  out.bounds = o.bounds;
  if (o.windows) out.uncertainty.windows = *o.windows;
  out.static_equals_coulomb = plan.tied;
  out.loss = o.loss;
  out.sigma_F = o.sigma_F.value_or(out.sigma_F);
  out.max_iterations = o.max_iterations.value_or(out.max_iterations);
  out.stop = o.stop;
}

}  // namespace

std::string_view ToString(IdentifyMethod m) {
  return m == IdentifyMethod::kShooting ? "shooting" : "equation-error";
}

const std::vector<std::string_view>& EstimableParameters(IdentifyMethod m) {
  return m == IdentifyMethod::kShooting ? ShootingParameters() : EquationErrorParameters();
}

std::vector<std::string> DefaultFreeParameters(IdentifyMethod m) {
  return m == IdentifyMethod::kShooting ? DefaultShootingFree() : DefaultEquationErrorFree();
}

void Validate(const IdentifyOptions& o, const IdentifyOptionNames& names) {
  ValidateSettings(o, names);
  const std::vector<std::string> free = o.free.empty() ? DefaultFreeParameters(o.method) : o.free;
  const auto& allowed = EstimableParameters(o.method);
  for (std::size_t i = 0; i < free.size(); ++i) {
    const std::string path = fmt::format("{}[{}]", names.free, i);
    if (FindPlantField(free[i]) == nullptr) FailUnknown(path);
    if (std::find(allowed.begin(), allowed.end(), free[i]) == allowed.end()) {
      throw FieldError(path, fmt::format("cannot be estimated by the {} method (allowed: {})",
                                         ToString(o.method), Join(allowed)));
    }
    if (std::find(free.begin(), free.begin() + static_cast<long>(i), free[i]) !=
        free.begin() + static_cast<long>(i)) {
      throw FieldError(path, "listed twice");
    }
  }
  for (const auto& [name, value] : o.start) {
    const std::string path = fmt::format("{}.{}", names.start, name);
    if (FindPlantField(name) == nullptr) FailUnknown(path);
    if (!Contains(free, name)) throw FieldError(path, "is not free: only free parameters start");
    if (!std::isfinite(value)) throw FieldError(path, "must be a finite number", Number(value));
  }
  for (const auto& [name, value] : o.fixed) {
    const std::string path = fmt::format("{}.{}", names.fixed, name);
    if (FindPlantField(name) == nullptr) FailUnknown(path);
    if (Contains(free, name)) {
      throw FieldError(path,
                       fmt::format("is also free ({}): a parameter is free or fixed", names.free));
    }
    if (!std::isfinite(value)) throw FieldError(path, "must be a finite number", Number(value));
  }
  PlantParams start = o.bench;
  for (const auto& [name, value] : o.start) *PlantFieldOf(start, name) = value;
  for (const auto& [name, b] : o.bounds) {
    const std::string path = fmt::format("{}.{}", names.bounds, name);
    if (FindPlantField(name) == nullptr) FailUnknown(path);
    if (!Contains(free, name)) {
      throw FieldError(
          path, fmt::format("is not free ({}): only free parameters have bounds", names.free));
    }
    const std::string_view unit = PlantFieldUnit(name);
    if (!std::isfinite(b.lower) || !std::isfinite(b.upper)) {
      throw FieldError(path, "must be finite numbers",
                       fmt::format("[{}, {}] {}", Number(b.lower), Number(b.upper), unit));
    }
    if (!(b.lower < b.upper)) {
      throw FieldError(path, "the lower bound must be below the upper one",
                       fmt::format("{} >= {} {}", Number(b.lower), Number(b.upper), unit));
    }
    if (b.lower < 0.0 && !MayBeNegative(name)) {
      throw FieldError(
          path, fmt::format("the lower bound must be >= 0 {} ({} cannot be negative)", unit, name),
          fmt::format("{} {}", Number(b.lower), unit));
    }
    const double x = *PlantFieldOf(start, name);
    if (x < b.lower || x > b.upper) {
      throw FieldError(path, fmt::format("the start value {} {} is outside [{}, {}] (give one "
                                         "inside with {})",
                                         Number(x), unit, Number(b.lower), Number(b.upper),
                                         Hint(names.start_hint, name)));
    }
  }
  if (o.windows && (*o.windows < 0 || *o.windows == 1 || *o.windows > 100)) {
    throw FieldError(names.windows, "must be 0 (no check) or 2 ... 100",
                     std::to_string(*o.windows));
  }
  if (o.instrument_lag < 0) {
    throw FieldError(names.instrument_lag, "must be an integer >= 0",
                     std::to_string(o.instrument_lag));
  }
  if (o.reference_instrument && o.instrument_lag > 0) {
    throw FieldError(names.reference_instrument,
                     fmt::format("give one instrument: the reference y_d or the lagged "
                                 "regressors ({}), not both",
                                 names.instrument_lag));
  }
  if (o.past_instruments) {
    if (*o.past_instruments < 1 || *o.past_instruments > 64) {
      throw FieldError(names.past_instruments, "must be an integer 1 ... 64 (lags per channel)",
                       std::to_string(*o.past_instruments));
    }
    if (o.reference_instrument || o.instrument_lag > 0) {
      throw FieldError(
          names.past_instruments,
          fmt::format("give one instrument: the past samples or {} ({}), not both",
                      o.reference_instrument ? "the reference y_d" : "the lagged regressors",
                      o.reference_instrument ? names.reference_instrument : names.instrument_lag));
    }
  }
  if (o.reference_instrument || o.instrument_lag > 0 || o.past_instruments) {
    const std::string& path = o.reference_instrument ? names.reference_instrument
                              : o.instrument_lag > 0 ? names.instrument_lag
                                                     : names.past_instruments;
    if (Contains(free, "v_s")) {
      throw FieldError(path, fmt::format("instrumental variables need a model linear in the free "
                                         "parameters: v_s cannot be free ({})",
                                         names.free));
    }
    if (o.loss != RobustLoss::kNone) {
      throw FieldError(path, "instrumental variables take no robust loss (the loss must be none)");
    }
  }
  if (o.instrument_lag > 0) {
    const int m = o.half_window.value_or(DifferentiatorOptions{}.half_window);
    const int minimum = o.zoh_force ? 4 * m + 6 : 2 * m + 3;
    if (o.instrument_lag < minimum) {
      throw FieldError(
          names.instrument_lag,
          fmt::format("must be at least {} samples ({}, half window m = {}): a shorter lag is "
                      "inside the filter windows, so its instruments are not independent of "
                      "the equation error",
                      minimum, o.zoh_force ? "4 m + 6 with " + names.zoh_force : "2 m + 3", m),
          std::to_string(o.instrument_lag));
    }
  }
}

IdentifyPlan PlanIdentification(const IdentifyOptions& o, const IdentifyOptionNames& names) {
  Validate(o, names);
  IdentifyPlan plan;
  plan.method = o.method;
  plan.names = names;
  plan.free = o.free.empty() ? DefaultFreeParameters(o.method) : o.free;
  plan.plant = o.bench;
  for (const auto& [name, value] : o.fixed) plan.fixed.push_back(name);
  for (const auto& [name, value] : o.start) *PlantFieldOf(plan.plant, name) = value;
  for (const auto& [name, value] : o.fixed) *PlantFieldOf(plan.plant, name) = value;
  plan.tied = TiesStaticToCoulomb(plan.free, o.fixed.count("F_S") > 0);
  if (plan.tied) plan.plant.F_S = plan.plant.F_C;
  if (o.method == IdentifyMethod::kShooting) {
    ShootingOptions& s = plan.shooting;
    SetShared(s, plan, o);
    s.sigma_y = o.sigma_y.value_or(s.sigma_y);
    s.sigma_p = o.sigma_p.value_or(s.sigma_p);
    if (o.segment_samples) s.segment_samples = static_cast<std::size_t>(*o.segment_samples);
    s.discontinuities.detect = o.discontinuity_check;
  } else {
    EquationErrorOptions& e = plan.equation_error;
    SetShared(e, plan, o);
    e.differentiator.half_window = o.half_window.value_or(e.differentiator.half_window);
    e.zoh_force = o.zoh_force;
    e.instrument_lag = o.instrument_lag;
    e.past_instruments = o.past_instruments.value_or(0);
    plan.reference_instrument = o.reference_instrument;
    if (o.filter_check) e.filter_check_factor = *o.filter_check;
    e.sampling_check = o.sampling_check;
    e.discontinuities.detect = o.discontinuity_check;
  }
  return plan;
}

Identification RunIdentification(const Log& log, const IdentifyPlan& plan) {
  Identification out;
  out.plan = plan;
  RequireLog(log, plan);
  if (plan.method == IdentifyMethod::kShooting) {
    out.result = EstimateByShooting(log, plan.shooting);
  } else if (plan.reference_instrument) {
    EquationErrorOptions o = plan.equation_error;
    o.reference = log.y_d;
    out.result = EstimateMechanical(log, o);
  } else {
    out.result = EstimateMechanical(log, plan.equation_error);
  }
  PlantParams copy = plan.plant;
  ForEachField(copy, [&](const char* name, double& value, const char* unit) {
    if (Contains(plan.free, name)) return;
    FixedParameter f{name, unit, value, ValueSource::kBench};
    if (Contains(plan.fixed, name)) f.source = ValueSource::kFixed;
    if (plan.tied && std::string_view(name) == "F_S") {
      f.source = ValueSource::kTied;
      f.value = out.result.plant.F_S;
    }
    out.fixed.push_back(std::move(f));
  });
  return out;
}

Identification Identify(const Log& log, const IdentifyOptions& o,
                        const IdentifyOptionNames& names) {
  return RunIdentification(log, PlanIdentification(o, names));
}

std::string Identification::Distrust() const {
  if (result.trusted()) return {};
  if (result.status != IdentificationStatus::kConverged) {
    return fmt::format("{}: {}", ToString(result.status), result.message);
  }
  return result.adequacy.verdict;
}

void RequireLog(const Log& log, const IdentifyPlan& plan) {
  if (plan.method == IdentifyMethod::kShooting) {
    RequireShootingLog(log, plan.shooting);
    return;
  }
  if (plan.reference_instrument && !log.has_reference()) {
    throw LogError(fmt::format(
        "{}: missing required column 'y_d' (needed by {}: the reference position, the command "
        "the controller tracked, e.g. a column 'y_d [mm]')",
        log.source, plan.names.reference_instrument));
  }
  // The ZOH force average's channels, named after the caller's option (the CLI's --zoh).
  const EquationErrorOptions& e = plan.equation_error;
  if (e.zoh_force && !internal::CanAverageForce(log, e.initial)) {
    std::vector<std::string> missing;
    if (!log.has_u()) missing.push_back("'u'");
    if (log.p1.empty()) missing.push_back("'p1'");
    if (log.p2.empty()) missing.push_back("'p2'");
    std::string why = "the bench's valve is not static";
    if (!missing.empty()) {
      why = fmt::format("missing required column{} ", missing.size() > 1 ? "s" : "");
      for (std::size_t i = 0; i < missing.size(); ++i) why += (i > 0 ? ", " : "") + missing[i];
    }
    throw LogError(fmt::format(
        "{}: the zero-order-hold force average ({}) needs the channels u, p1 and p2 and a static "
        "valve ({})",
        log.source, plan.names.zoh_force, why));
  }
  RequireEquationErrorLog(log, e);
}

ParameterUncertainty BenchUncertainty(const IdentificationResult& result, bool tied) {
  ParameterUncertainty u;
  for (const ParameterEstimate& p : result.parameters) {
    if (!p.free) break;
    u.names.push_back(p.name);
    u.std_error.push_back(p.has_robust() ? p.robust_std_error : p.std_error);
  }
  const auto n = static_cast<Eigen::Index>(u.names.size());
  if (n == 0 || result.correlation.rows() != n) return {};
  u.correlation = result.correlation;
  const auto coulomb = std::find(u.names.begin(), u.names.end(), "F_C");
  if (tied && coulomb != u.names.end()) {
    // F_S = F_C moves with F_C: its row is F_C's, their correlation 1.
    const auto c = static_cast<Eigen::Index>(coulomb - u.names.begin());
    u.std_error.push_back(u.std_error[static_cast<std::size_t>(c)]);
    u.names.push_back("F_S");
    u.correlation.conservativeResize(n + 1, n + 1);
    u.correlation.row(n).head(n) = u.correlation.row(c).head(n);
    u.correlation.col(n).head(n) = u.correlation.col(c).head(n);
    u.correlation(n, n) = 1.0;
  }
  return u;
}

}  // namespace bumpless::identification
