// One identification request, as `bumpless identify` and Python's `identify` make it: the method,
// the bench, which parameters are free (with start values) or fixed, their bounds, the window
// check and the estimator settings -> Identify -> Identification (the estimate, what was fixed
// and from where, the verdict and the bench it may become). The CLI parses flags and units,
// reads the files and prints; the decisions are here (issues 12 and 16).
//
//   free      the method's default set (free_parameters.h) unless given; each must be a field the
//             method can estimate (ShootingParameters(), EquationErrorParameters()), once
//   start     start values of free parameters, replacing the bench's [unit of the field]
//   fixed     values of parameters that are not free, replacing the bench's [unit]
//   tie       F_S = F_C when F_C is free and F_S neither free nor fixed (TiesStaticToCoulomb)
//   bounds    of free parameters only, lower < upper, the start value inside; the others
//             DefaultBounds (estimation.h)
//   bench     written only for a trusted estimate (IdentificationResult::trusted()), or when
//             asked for regardless (WritesBench(true)); its uncertainty is the free parameters'
//             robust standard errors and correlation, a tied F_S moving with F_C
//
// Invalid input throws FieldError (core/validation.h). The paths use IdentifyOptionNames, so that
// each caller's errors name its own spelling of the option: "free[1]: cannot be estimated by the
// shooting method (allowed: ...)" from a library call, "--free[1]" from the CLI (which maps the
// path back to the flag's item).
#pragma once

#include <cstddef>
#include <map>
#include <optional>
#include <stop_token>
#include <string>
#include <string_view>
#include <vector>

#include <Eigen/Core>

#include "bumpless/core/params.h"
#include "bumpless/identification/estimation.h"

namespace bumpless::identification {

enum class IdentifyMethod { kShooting, kEquationError };

/// "shooting" / "equation-error".
std::string_view ToString(IdentifyMethod m);

/// The parameters `m` can free (ShootingParameters() or EquationErrorParameters()).
const std::vector<std::string_view>& EstimableParameters(IdentifyMethod m);

/// The default free parameters of `m` (DefaultShootingFree() or DefaultEquationErrorFree()).
std::vector<std::string> DefaultFreeParameters(IdentifyMethod m);

struct IdentifyOptions {
  IdentifyMethod method = IdentifyMethod::kShooting;
  PlantParams bench = DefaultPlant();    // fixed values and the free parameters' start values
  std::vector<std::string> free;         // empty: DefaultFreeParameters(method)
  std::map<std::string, double> start;   // start values of free parameters [unit of the field]
  std::map<std::string, double> fixed;   // values of parameters that are not free [unit]
  std::map<std::string, Bounds> bounds;  // of free parameters [unit]; others DefaultBounds
  std::optional<int> windows;            // of the window check (0: none); default 4
  RobustLoss loss = RobustLoss::kNone;
  // Estimator settings; absent: the method's default (estimation.h).
  std::optional<double> sigma_y;       // shooting [m]
  std::optional<double> sigma_p;       // shooting [Pa]
  std::optional<double> sigma_F;       // [N]
  std::optional<int> segment_samples;  // shooting, >= 2 [samples]
  std::optional<int> max_iterations;   // >= 1 [-]
  std::optional<int> half_window;      // equation error, Savitzky-Golay m >= 2 [samples]
  bool zoh_force = false;              // equation error (EquationErrorOptions)
  int instrument_lag = 0;              // equation error [samples]
  /// Equation error: instrumental variables with the log's reference position y_d (its y_d
  /// column, Log::y_d) as instrument (EquationErrorOptions::reference, estimation.h): the
  /// estimate for a closed-loop log with noisy sensors. Needs a y_d column (RequireLog); not
  /// with instrument_lag, a free v_s or a robust loss.
  bool reference_instrument = false;
  /// Equation error: instrumental variables with the log's own raw samples before each
  /// equation's filter windows, this many lags K of y, u, p1, p2 (or F), as instruments
  /// (EquationErrorOptions::past_instruments, estimation.h, "Past-sample instruments"); absent:
  /// none. 1 ... 64; not with instrument_lag or reference_instrument, a free v_s or a robust loss.
  std::optional<int> past_instruments;
  std::optional<int> filter_check;  // equation error, its factor (0: none); default 4 [-]
  bool sampling_check = true;       // equation error, the force-sampling check (estimation.h)
  bool discontinuity_check = true;  // find the log's joints (log.h, "Discontinuities"); false:
                                    // the log is taken as one continuous record
  std::stop_token stop;  // a stop request ends the estimation (the methods' options' `stop`)
};

/// The names the errors give the options (paths "<free>[i]", "<start>.NAME", "<fixed>.NAME",
/// "<bounds>.NAME", and the setting's name for the others). One table a caller fills with its own
/// spelling, e.g. the CLI's flags.
struct IdentifyOptionNames {
  std::string free = "free";
  std::string start = "start";
  std::string fixed = "fixed";
  std::string bounds = "bounds";
  std::string windows = "windows";
  std::string sigma_y = "sigma_y";
  std::string sigma_p = "sigma_p";
  std::string sigma_F = "sigma_F";
  std::string segment_samples = "segment_samples";
  std::string max_iterations = "max_iterations";
  std::string half_window = "half_window";
  std::string zoh_force = "zoh_force";
  std::string instrument_lag = "instrument_lag";
  std::string reference_instrument = "reference_instrument";
  std::string past_instruments = "past_instruments";
  std::string filter_check = "filter_check";
  std::string sampling_check = "sampling_check";
  /// How to give parameter NAME a start value, "{}" standing for NAME.
  std::string start_hint = "start['{}']";
  /// How to choose method NAME ("shooting", "equation-error"), "{}" standing for NAME: the
  /// errors of a setting the other method uses say "used by <method_hint> only".
  std::string method_hint = "the {} method";
};

/// @throws FieldError (paths above) for a setting the other method uses (sigma_y, sigma_p,
/// segment_samples: shooting; half_window, zoh_force, instrument_lag, reference_instrument,
/// past_instruments: equation error); two instruments (of reference_instrument, instrument_lag >
/// 0 and past_instruments; on the later one's path, naming the other), or any with a free v_s or
/// a robust loss (instrumental variables need a model linear in the free parameters and take no
/// loss; on the instrument's path); past_instruments not 1 ... 64; a
/// segment_samples < 2, max_iterations < 1, half_window < 2, or a sigma not finite and > 0; an
/// unknown, not estimable or twice-listed free parameter; a start value of a parameter that is
/// not free; a fixed value of an unknown or free parameter; bounds of an unknown or not free parameter, not finite, lower >= upper, or
/// the start value outside; windows not 0 or 2 ... 100; an instrument lag < 0, inside the
/// filter windows (< 2 m + 3, 4 m + 6 with zoh_force); a filter_check factor not 0 or
/// 2 ... 10, or with the shooting method; the sampling check turned off with the shooting method.
void Validate(const IdentifyOptions& o, const IdentifyOptionNames& names = {});

/// Where a parameter that is not free got its value.
enum class ValueSource { kBench, kFixed, kTied };

struct FixedParameter {
  std::string name;
  std::string unit;
  double value = 0.0;  // [unit]
  ValueSource source = ValueSource::kBench;
};

/// A validated request, resolved: the free list, the start plant, the tie and the method's
/// options.
struct IdentifyPlan {
  IdentifyMethod method = IdentifyMethod::kShooting;
  std::vector<std::string> free;
  std::vector<std::string> fixed;  // the parameters given a fixed value (IdentifyOptions::fixed)
  PlantParams plant;         // the bench with the start and fixed values (F_S = F_C when tied)
  bool tied = false;         // F_S = F_C imposed
  ShootingOptions shooting;  // method kShooting
  /// Method kEquationError. With reference_instrument its `reference` is empty here: the
  /// log's y_d, which RunIdentification puts there.
  EquationErrorOptions equation_error;
  bool reference_instrument = false;  // the log's y_d is the instrument (IdentifyOptions)
  IdentifyOptionNames names;          // the request's names, for the log checks' messages
};

/// @throws FieldError as Validate.
IdentifyPlan PlanIdentification(const IdentifyOptions& o, const IdentifyOptionNames& names = {});

/// The free parameters' standard errors and correlation, for a bench's [uncertainty].
struct ParameterUncertainty {
  std::vector<std::string> names;  // free parameters, then F_S when tied
  std::vector<double> std_error;   // robust where computed, else classical [unit]
  Eigen::MatrixXd correlation;     // [1]; empty: no covariance
};

/// The free parameters' uncertainty of `result`, F_S moving with F_C (its row F_C's,
/// correlation 1) when `tied`; empty names when there is no covariance of the free parameters.
ParameterUncertainty BenchUncertainty(const IdentificationResult& result, bool tied);

struct Identification {
  IdentifyPlan plan;
  IdentificationResult result;
  std::vector<FixedParameter> fixed;  // every parameter not free, ForEachField order (a tied
                                      // F_S at the estimate's value)

  /// Whether the bench may be written: a trusted estimate, or any when `force`.
  bool WritesBench(bool force) const { return force || result.trusted(); }
  /// Why the estimate is not trusted: "<status>: <message>" when it did not converge, else the
  /// adequacy verdict; empty when trusted.
  std::string Distrust() const;
  /// The bench's uncertainty; empty names when there is no covariance of the free parameters.
  ParameterUncertainty BenchUncertainty() const {
    return identification::BenchUncertainty(result, plan.tied);
  }
};

/// The log checks the plan's method makes before it solves (RequireShootingLog or
/// RequireEquationErrorLog, and a y_d column for the reference instrument: "<file>: missing
/// required column 'y_d' (needed by <names.reference_instrument>: ...)", and for zoh_force the
/// channels u, p1, p2 named after <names.zoh_force>), for a caller that checks its inputs before
/// a longer job. @throws LogError naming what is missing.
void RequireLog(const Log& log, const IdentifyPlan& plan);

/// Runs the plan on `log` (RequireLog first). @throws LogError (log lacks a channel or samples),
/// std::invalid_argument (options the plan did not cover).
Identification RunIdentification(const Log& log, const IdentifyPlan& plan);

/// PlanIdentification then RunIdentification.
Identification Identify(const Log& log, const IdentifyOptions& o,
                        const IdentifyOptionNames& names = {});

}  // namespace bumpless::identification
