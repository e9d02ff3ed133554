#include "bumpless/app/identify_command.h"

#include <algorithm>
#include <charconv>
#include <cmath>
#include <exception>
#include <limits>
#include <map>
#include <memory>
#include <stdexcept>
#include <string>
#include <string_view>
#include <system_error>
#include <utility>

#include <CLI/CLI.hpp>
#include <fmt/format.h>
#include <nlohmann/json.hpp>

#include "bumpless/app/atomic_file.h"
#include "bumpless/app/build_info.h"
#include "bumpless/app/command.h"
#include "bumpless/app/log_flags.h"
#include "bumpless/app/result_json.h"
#include "bumpless/io/config.h"
#include "bumpless/core/plant_fields.h"
#include "bumpless/core/units.h"
#include "bumpless/identification/estimation.h"
#include "bumpless/identification/identify.h"
#include "bumpless/identification/log.h"
#include "bumpless/io/log_mapping.h"
#include "bumpless/io/log_reader.h"
#include "bumpless/io/setting_text.h"
#include "bumpless/identification/solver_info.h"

namespace bumpless::app {
namespace {

namespace id = bumpless::identification;

constexpr const char* kDefaultBenchName = "built-in default bench (DESIGN.md section 1)";

id::IdentifyMethod ParseMethod(std::string_view text) {
  if (text == "shooting") return id::IdentifyMethod::kShooting;
  if (text == "equation-error") return id::IdentifyMethod::kEquationError;
  io::FailSetting("--method", text, "expected equation-error or shooting");
}

id::RobustLoss ParseLoss(std::string_view text) {
  if (text == "none") return id::RobustLoss::kNone;
  if (text == "huber") return id::RobustLoss::kHuber;
  if (text == "cauchy") return id::RobustLoss::kCauchy;
  io::FailSetting("--loss", text, "expected none, huber or cauchy");
}

// ---- Output. ----

std::string Number(double x) {
  return fmt::format("{:.6g}", x);
}

struct Report {
  std::string log;
  std::size_t samples = 0;
  double dt = 0.0;
  std::string channels;
  std::string bench;
  id::IdentifyMethod method = id::IdentifyMethod::kShooting;
  std::size_t segment = 0;
  std::vector<id::FixedParameter> fixed;
  bool tied = false;
  std::string force_side;  // equation-error: how the force side is sampled
  // Equation-error: the instrument, "none" (least squares), "reference" (the log's y_d),
  // "lagged regressors" or "past samples"; its lag [samples] and where the reference came from.
  std::string instrument = "none";
  int instrument_lag = 0;           // lagged regressors: the lag; past samples: the first lag L
  int instrument_lags = 0;          // past samples: K lags per channel
  std::string instrument_channels;  // past samples: "y, u, p1, p2"
  std::string instrument_source;
};

/// "[lo, hi]", an end cut at the parameter's bound marked "(bound)".
std::string Interval(double lo, double hi, const id::ParameterEstimate& p) {
  auto end = [&](double x, double bound) {
    return x == bound ? Number(x) + " (bound)" : Number(x);
  };
  return fmt::format("[{}, {}]", end(lo, p.bounds.lower), end(hi, p.bounds.upper));
}

/// Where the table prints no interval: its cell, and the reason the JSON gives; the same words
/// but where the record's windows contradict the interval, whose intervals the table's
/// "withheld" lines give in full. Both "" where the interval is printed.
struct Withheld {
  std::string cell;
  std::string reason;
};

Withheld Because(const std::string& why) {
  return {why, why};
}

/// The window check's reason (estimation.h, "Intervals the windows contradict").
Withheld ContradictedBy(const std::string& reason, const id::ParameterEstimate& p) {
  return {p.windows_agree ? "n/a (disjoint from a window)" : "n/a (windows disagree)", reason};
}

Withheld CiWithheld(const id::ParameterEstimate& p) {
  // The optimum lies on or beyond the bound: an interval about it would say otherwise.
  if (p.at_bound) return Because("none: not identified");
  if (!p.identifiable) return Because("not identifiable");
  if (!p.ci_contradicted.empty()) return ContradictedBy(p.ci_contradicted, p);
  if (!(p.std_error > 0.0)) return Because("n/a (no covariance)");
  return {};
}

Withheld RobustCiWithheld(const id::ParameterEstimate& p) {
  if (p.at_bound) return Because("none: not identified");
  if (!p.identifiable) return Because("not identifiable");
  if (!p.robust_ci_contradicted.empty()) return ContradictedBy(p.robust_ci_contradicted, p);
  if (!p.filter_agree) return Because("filter check fails");
  if (!p.sampling_agree) return Because("sampling check fails");
  if (!p.has_robust()) return Because("n/a");
  return {};
}

/// The table's cells: "[lo, hi]", or why there is none.
std::string CovarianceCi(const id::ParameterEstimate& p) {
  const std::string why = CiWithheld(p).cell;
  return why.empty() ? Interval(p.ci_lower, p.ci_upper, p) : why;
}
std::string RobustCi(const id::ParameterEstimate& p) {
  const std::string why = RobustCiWithheld(p).cell;
  return why.empty() ? Interval(p.robust_ci_lower, p.robust_ci_upper, p) : why;
}

/// The bench file: [plant], and [uncertainty] when the estimate has a correlation
/// (Identification::BenchUncertainty).
std::string BenchText(const id::Identification& identification, std::string_view heading) {
  id::ParameterUncertainty bench = identification.BenchUncertainty();
  if (bench.names.empty()) return io::FormatBenchToml(identification.result.plant, heading);
  io::PlantUncertainty u{std::move(bench.names), std::move(bench.std_error),
                         std::move(bench.correlation)};
  return io::FormatBenchToml(identification.result.plant, u, heading);
}

/// Where a fixed value came from, in the CLI's words.
std::string_view SourceName(id::ValueSource s) {
  switch (s) {
    case id::ValueSource::kFixed:
      return "--fix";
    case id::ValueSource::kTied:
      return "tied: F_S = F_C";
    case id::ValueSource::kBench:
      break;
  }
  return "bench";
}

std::string GravityLine(const PlantParams& plant) {
  if (plant.g == 0.0) {
    return "g = 0: a horizontal axis, no weight in the load force (--fix g=9.81 for a vertical "
           "one)";
  }
  return fmt::format(
      "g = {} m/s^2 along the rod, extension {}: the load carries M g = {} N "
      "(--fix g=0 for a horizontal axis)",
      Number(plant.g), plant.g > 0.0 ? "upwards" : "downwards", Number(plant.M * plant.g));
}

std::string Whiteness(const id::ChannelFit& c) {
  if (c.lags == 0) return "not tested";
  return fmt::format(
      "{} (Ljung-Box {:.4g} {} {:.4g}, lags {}-{}, {} of {} outside +-{:.2g}; predictable "
      "{:.2g} %, systematic NRMSE {:.3g})",
      c.white ? "white" : "correlated", c.ljung_box, c.white ? "<=" : ">", c.ljung_box_limit,
      c.first_lag, c.first_lag + c.lags - 1, c.lags_outside, c.lags, c.autocorrelation_bound,
      100.0 * c.predictable_fraction, c.systematic_nrmse);
}

std::string FormatText(const Report& rep, const id::IdentificationResult& r) {
  fmt::memory_buffer out;
  auto line = [&](std::string_view s) {
    out.append(s);
    out.push_back('\n');
  };
  line(fmt::format("log          {}: {} samples, dt = {} s, channels {}", rep.log, rep.samples,
                   Number(rep.dt), rep.channels));
  std::string fixed = rep.bench;
  std::string by_flag;
  for (const id::FixedParameter& f : rep.fixed) {
    if (f.source == id::ValueSource::kFixed) {
      by_flag +=
          fmt::format("{}{} = {} {}", by_flag.empty() ? "" : ", ", f.name, Number(f.value), f.unit);
    }
  }
  if (!by_flag.empty()) fixed += "; --fix " + by_flag;
  if (rep.tied) fixed += "; F_S = F_C (tied)";
  line("fixed        " + fixed);
  line("gravity      " + GravityLine(r.plant));
  if (rep.method == id::IdentifyMethod::kShooting) {
    line(fmt::format("method       shooting (multiple shooting, {}-sample segments)", rep.segment));
  } else {
    line(fmt::format("method       equation-error (mechanical equation M a + L(y, v) = F; {})",
                     rep.force_side));
  }
  line(fmt::format("status       {}: {}", id::ToString(r.status), r.message));
  if (!r.discontinuities.empty()) {
    std::string list;
    for (const id::LogRecord& rec : r.records) {
      list += fmt::format("{}{:.6g}-{:.6g} s{}", list.empty() ? "" : ", ", rec.t_begin, rec.t_end,
                          rec.used ? "" : " (left out: too short)");
    }
    line(fmt::format("records      {} continuous records ({} joint{}): {}; {}", r.records.size(),
                     r.discontinuities.size(), r.discontinuities.size() > 1 ? "s" : "", list,
                     !r.records_split ? "not split by this method"
                     : rep.method == id::IdentifyMethod::kShooting
                         ? "estimated over them jointly, no segment across a joint"
                         : "estimated over them jointly, no filter window across a joint"));
    for (const id::Discontinuity& d : r.discontinuities) line("joint        " + d.message);
  }
  line("");
  // The name column fits the longest free name (valve_bandwidth), at least "parameter".
  std::size_t width = 9;
  for (const id::ParameterEstimate& p : r.parameters) {
    if (p.free) width = std::max(width, p.name.size());
  }
  line(fmt::format("{:<{}} | {:<18} | {:<28} | {:<28} | {}", "parameter", width, "estimate",
                   "95 % CI (covariance)", "95 % CI (robust)", "unit"));
  for (const id::ParameterEstimate& p : r.parameters) {
    if (!p.free) continue;
    const std::string value = Number(p.value) + (p.at_bound ? " (at bound)" : "");
    line(fmt::format("{:<{}} | {:<18} | {:<28} | {:<28} | {}", p.name, width, value,
                     CovarianceCi(p), RobustCi(p), p.unit));
  }
  // The windows' intervals that contradict the ones withheld.
  for (const id::ParameterEstimate& p : r.parameters) {
    if (!p.free) continue;
    const Withheld ci = CiWithheld(p), robust = RobustCiWithheld(p);
    const bool by_ci = ci.cell != ci.reason, by_robust = robust.cell != robust.reason;
    if (by_ci && by_robust && ci.reason == robust.reason) {
      line(fmt::format("withheld     {}, both intervals: {}", p.name, ci.reason));
      continue;
    }
    if (by_ci) line(fmt::format("withheld     {} covariance interval: {}", p.name, ci.reason));
    if (by_robust) line(fmt::format("withheld     {} robust interval: {}", p.name, robust.reason));
  }
  if (r.hac_bandwidth > 0 ||
      std::any_of(r.parameters.begin(), r.parameters.end(),
                  [](const id::ParameterEstimate& p) { return p.has_robust(); })) {
    line(
        fmt::format("robust       HAC sandwich over {}-sample residual blocks, Bartlett "
                    "bandwidth {} blocks, never narrower than the covariance interval; "
                    "--out-bench uses it",
                    r.hac_block, r.hac_bandwidth));
  }
  const id::WindowCheck& w = r.window_check;
  if (w.windows >= 2) {
    line(fmt::format("windows      {} disjoint windows: {}", w.windows, w.message));
    std::string head = fmt::format("  {:<16}", "t [s]");
    for (std::size_t j = 0; j < w.names.size(); ++j) head += fmt::format(" | {:<24}", w.names[j]);
    line(head);
    for (const id::WindowEstimate& e : w.estimates) {
      std::string row = fmt::format("  {:<16}", fmt::format("{:.4g}-{:.4g}", e.t_begin, e.t_end));
      for (std::size_t j = 0; j < e.value.size(); ++j) {
        row += fmt::format(" | {:<24}",
                           fmt::format("{} +- {}", Number(e.value[j]),
                                       Number(1.959963984540054 * e.robust_std_error[j])));
      }
      if (e.status != id::IdentificationStatus::kConverged)
        row += "  " + std::string(id::ToString(e.status));
      line(row);
    }
  } else if (!w.message.empty()) {
    line("windows      " + w.message);
  }
  if (!r.filter_check.message.empty()) line("filter       " + r.filter_check.message);
  if (!r.sampling_check.message.empty()) line("sampling     " + r.sampling_check.message);
  line("");
  line(fmt::format("{:<9} | {:<16} | {:<8} | {:<8} | {}", "channel", "RMS", "NRMSE", "fit %",
                   "residual whiteness"));
  for (const id::ChannelFit& c : r.channels) {
    line(fmt::format("{:<9} | {:<16} | {:<8} | {:<8} | {}", c.name, Number(c.rms) + " " + c.unit,
                     fmt::format("{:.4g}", c.nrmse), fmt::format("{:.4g}", c.fit_percent),
                     Whiteness(c)));
  }
  line("");
  line("verdict      " + r.adequacy.verdict);
  if (!r.adequacy.hint.empty()) line("likely cause " + r.adequacy.hint);
  for (const std::string& warning : r.adequacy.warnings) line("warning      " + warning);
  line("termination  " + r.termination);
  line(fmt::format("iterations   {}, {} residuals, residual variance {}, solve time {:.3g} s",
                   r.iterations, r.residuals, Number(r.residual_variance), r.solve_time));
  return fmt::to_string(out);
}

std::string FormatJson(const Report& rep, const id::IdentificationResult& r) {
  nlohmann::ordered_json doc;
  doc["log"] = rep.log;
  doc["samples"] = rep.samples;
  doc["dt"] = JsonNumber(rep.dt);
  doc["method"] = id::ToString(rep.method);
  if (rep.method == id::IdentifyMethod::kShooting) doc["segment_samples"] = rep.segment;
  if (rep.method == id::IdentifyMethod::kEquationError) {
    nlohmann::ordered_json instrument;
    instrument["kind"] = rep.instrument;
    const bool past = rep.instrument == "past samples";
    instrument["lag"] = rep.instrument == "lagged regressors" || past
                            ? nlohmann::ordered_json(rep.instrument_lag)
                            : nlohmann::ordered_json(nullptr);
    instrument["lags"] =
        past ? nlohmann::ordered_json(rep.instrument_lags) : nlohmann::ordered_json(nullptr);
    instrument["channel"] = rep.instrument == "reference" ? nlohmann::ordered_json("y_d")
                            : past ? nlohmann::ordered_json(rep.instrument_channels)
                                   : nlohmann::ordered_json(nullptr);
    instrument["source"] = rep.instrument == "reference"
                               ? nlohmann::ordered_json(rep.instrument_source)
                               : nlohmann::ordered_json(nullptr);
    doc["instrument"] = std::move(instrument);
  }
  doc["bench"] = rep.bench;
  doc["gravity"] = GravityLine(r.plant);
  doc["status"] = id::ToString(r.status);
  doc["message"] = r.message;
  nlohmann::ordered_json parameters = nlohmann::ordered_json::object();
  for (const id::ParameterEstimate& p : r.parameters) {
    if (!p.free) continue;
    nlohmann::ordered_json j;
    j["estimate"] = JsonNumber(p.value);
    // The table's intervals and their reasons: null and why where the table prints none.
    const std::string ci_withheld = CiWithheld(p).reason;
    const std::string robust_withheld = RobustCiWithheld(p).reason;
    const bool has_ci = ci_withheld.empty(), has_robust = robust_withheld.empty();
    const auto reason = [](const std::string& why) {
      return why.empty() ? nlohmann::ordered_json(nullptr) : nlohmann::ordered_json(why);
    };
    j["ci95"] =
        has_ci ? nlohmann::ordered_json::array({JsonNumber(p.ci_lower), JsonNumber(p.ci_upper)})
               : nlohmann::ordered_json(nullptr);
    j["ci95_withheld"] = reason(ci_withheld);
    j["std_error"] = has_ci ? JsonNumber(p.std_error) : nlohmann::ordered_json(nullptr);
    j["robust_ci95"] = has_robust ? nlohmann::ordered_json::array({JsonNumber(p.robust_ci_lower),
                                                                   JsonNumber(p.robust_ci_upper)})
                                  : nlohmann::ordered_json(nullptr);
    j["robust_ci95_withheld"] = reason(robust_withheld);
    j["robust_std_error"] =
        has_robust ? JsonNumber(p.robust_std_error) : nlohmann::ordered_json(nullptr);
    j["ci95_clipped"] = has_ci && p.ci_clipped;
    j["robust_ci95_clipped"] = has_robust && p.robust_ci_clipped;
    j["windows_agree"] = p.windows_agree;
    j["filter_agree"] = p.filter_agree;
    j["sampling_agree"] = p.sampling_agree;
    j["unit"] = p.unit;
    j["initial"] = JsonNumber(p.initial);
    j["bounds"] =
        nlohmann::ordered_json::array({JsonNumber(p.bounds.lower), JsonNumber(p.bounds.upper)});
    j["identifiable"] = p.identifiable;
    j["at_bound"] = p.at_bound;
    parameters[p.name] = std::move(j);
  }
  doc["parameters"] = std::move(parameters);
  nlohmann::ordered_json fixed = nlohmann::ordered_json::object();
  for (const id::FixedParameter& f : rep.fixed) {
    fixed[f.name] = {
        {"value", JsonNumber(f.value)}, {"unit", f.unit}, {"source", SourceName(f.source)}};
  }
  doc["fixed"] = std::move(fixed);
  nlohmann::ordered_json fit = nlohmann::ordered_json::object();
  for (const id::ChannelFit& c : r.channels) {
    fit[c.name] = {{"rms", JsonNumber(c.rms)},
                   {"nrmse", JsonNumber(c.nrmse)},
                   {"fit_percent", JsonNumber(c.fit_percent)},
                   {"unit", c.unit},
                   {"samples", c.samples},
                   {"white", c.white},
                   {"ljung_box", JsonNumber(c.ljung_box)},
                   {"ljung_box_limit", JsonNumber(c.ljung_box_limit)},
                   {"lags", {c.first_lag, c.first_lag + c.lags - 1}},
                   {"lags_outside", c.lags_outside},
                   {"max_autocorrelation", JsonNumber(c.max_autocorrelation)},
                   {"predictable_fraction", JsonNumber(c.predictable_fraction)},
                   {"systematic_nrmse", JsonNumber(c.systematic_nrmse)}};
  }
  doc["fit"] = std::move(fit);
  nlohmann::ordered_json windows = nlohmann::ordered_json::object();
  const id::WindowCheck& w = r.window_check;
  windows["windows"] = w.windows;
  windows["consistent"] = w.consistent;
  windows["message"] = w.message;
  nlohmann::ordered_json q = nlohmann::ordered_json::object();
  for (std::size_t j = 0; j < w.names.size() && j < w.q.size(); ++j) {
    q[w.names[j]] = {{"q", JsonNumber(w.q[j])},
                     {"q_limit", JsonNumber(w.q_limit[j])},
                     {"windows_compared", w.compared[j]}};
  }
  windows["q"] = std::move(q);
  nlohmann::ordered_json list = nlohmann::ordered_json::array();
  for (const id::WindowEstimate& e : w.estimates) {
    nlohmann::ordered_json item;
    item["t"] = {JsonNumber(e.t_begin), JsonNumber(e.t_end)};
    item["status"] = id::ToString(e.status);
    nlohmann::ordered_json values = nlohmann::ordered_json::object();
    for (std::size_t j = 0; j < e.value.size(); ++j) {
      values[w.names[j]] = {{"estimate", JsonNumber(e.value[j])},
                            {"robust_std_error", JsonNumber(e.robust_std_error[j])}};
    }
    item["parameters"] = std::move(values);
    list.push_back(std::move(item));
  }
  windows["estimates"] = std::move(list);
  doc["window_check"] = std::move(windows);
  nlohmann::ordered_json joints = nlohmann::ordered_json::array();
  for (const id::Discontinuity& d : r.discontinuities) {
    joints.push_back({{"sample", d.sample},
                      {"t", JsonNumber(d.t)},
                      {"channel", d.channel},
                      {"jump", JsonNumber(d.jump)},
                      {"z", JsonNumber(d.z)},
                      {"message", d.message}});
  }
  doc["discontinuities"] = std::move(joints);
  nlohmann::ordered_json records = nlohmann::ordered_json::array();
  for (const id::LogRecord& rec : r.records) {
    records.push_back({{"first", rec.first},
                       {"last", rec.last},
                       {"t", {JsonNumber(rec.t_begin), JsonNumber(rec.t_end)}},
                       {"used", rec.used}});
  }
  doc["records"] = std::move(records);
  doc["records_split"] = r.records_split;
  const id::FilterCheck& fc = r.filter_check;
  nlohmann::ordered_json filter = nlohmann::ordered_json::object();
  filter["half_window"] = fc.half_window;
  filter["consistent"] = fc.consistent;
  filter["message"] = fc.message;
  nlohmann::ordered_json at = nlohmann::ordered_json::object();
  for (std::size_t j = 0; j < fc.names.size() && j < fc.value.size(); ++j) {
    at[fc.names[j]] = {{"estimate", JsonNumber(fc.value[j])},
                       {"robust_std_error", JsonNumber(fc.robust_std_error[j])},
                       {"limit", JsonNumber(j < fc.limit.size() ? fc.limit[j] : 0.0)}};
  }
  filter["parameters"] = std::move(at);
  doc["filter_check"] = std::move(filter);
  const id::SamplingCheck& sc = r.sampling_check;
  nlohmann::ordered_json sampling = nlohmann::ordered_json::object();
  sampling["run"] = sc.run;
  sampling["consistent"] = sc.consistent;
  sampling["message"] = sc.message;
  nlohmann::ordered_json zoh = nlohmann::ordered_json::object();
  for (std::size_t j = 0; j < sc.names.size() && j < sc.value.size(); ++j) {
    zoh[sc.names[j]] = {{"estimate", JsonNumber(sc.value[j])},
                        {"robust_std_error", JsonNumber(sc.robust_std_error[j])},
                        {"limit", JsonNumber(j < sc.limit.size() ? sc.limit[j] : 0.0)}};
  }
  sampling["parameters"] = std::move(zoh);
  doc["sampling_check"] = std::move(sampling);
  doc["adequacy"] = {{"fits", r.adequacy.fits},
                     {"verdict", r.adequacy.verdict},
                     {"hint", r.adequacy.hint},
                     {"warnings", r.adequacy.warnings}};
  doc["hac"] = {{"block_samples", r.hac_block}, {"bandwidth_blocks", r.hac_bandwidth}};
  doc["termination"] = r.termination;
  doc["iterations"] = r.iterations;
  doc["residuals"] = r.residuals;
  doc["samples_used"] = r.samples_used;
  doc["initial_cost"] = JsonNumber(r.initial_cost);
  doc["final_cost"] = JsonNumber(r.final_cost);
  doc["residual_variance"] = JsonNumber(r.residual_variance);
  doc["version"] = std::string(ToolkitVersion());
  doc["solver"] = id::CeresVersion();
  return doc.dump(2, ' ', false, nlohmann::ordered_json::error_handler_t::replace) + "\n";
}

std::string ChannelList(const id::Log& log) {
  std::string out = log.uniform_grid ? fmt::format(
                                           "t (uniform grid, max |t_logged - t_grid| = "
                                           "{} s)",
                                           Number(log.grid_deviation))
                                     : std::string("t");
  if (log.has_u()) out += ", u";
  out += ", y";
  if (log.has_v()) out += ", v";
  if (log.has_pressures()) out += ", p1, p2";
  if (log.has_force()) out += ", F";
  if (log.has_reference()) out += ", y_d";
  return out;
}

}  // namespace

int RunIdentify(const IdentifyArgs& args, std::ostream& out, std::ostream& err) {
  try {
    id::IdentifyOptions request;
    request.method = ParseMethod(args.method);
    request.loss = ParseLoss(args.loss);
    const id::IdentifyMethod method = request.method;

    // 1. The bench: fixed values and the free parameters' start values.
    io::ScenarioFile bench;
    if (args.bench) {
      bench = io::ReadScenarioFile(*args.bench);
    } else {
      bench.name = kDefaultBenchName;
    }
    request.bench = bench.scenario.plant;
    std::vector<std::filesystem::path> inputs = {args.log};
    inputs.insert(inputs.end(), bench.inputs.begin(), bench.inputs.end());

    // 2. --free, --fix, --bound, parsed; what they may name is the library's call
    // (identify.h), whose errors name the paths below, mapped back to the flag and its item.
    const id::IdentifyOptionNames flag_names{.free = "--free",
                                             .start = "--free",
                                             .fixed = "--fix",
                                             .bounds = "--bound",
                                             .windows = "--windows",
                                             .sigma_y = "--sigma-y",
                                             .sigma_p = "--sigma-p",
                                             .sigma_F = "--sigma-F",
                                             .segment_samples = "--segment",
                                             .max_iterations = "--max-iterations",
                                             .half_window = "--half-window",
                                             .zoh_force = "--zoh",
                                             .instrument_lag = "--iv-lag",
                                             .reference_instrument = "--iv-reference",
                                             .past_instruments = "--iv-past",
                                             .filter_check = "--filter-check",
                                             .sampling_check = "--no-sampling-check",
                                             .start_hint = "--free {}=VALUE",
                                             .method_hint = "--method {}"};
    std::map<std::string, std::pair<std::string_view, std::string>> items;
    auto name_of = [](const std::string& item, std::size_t end) {
      return std::string(io::TrimBlanks(std::string_view(item).substr(0, end)));
    };
    for (const std::string& item : io::SettingItems(args.free)) {
      const auto eq = item.find('=');
      const std::string name = name_of(item, eq);
      items[fmt::format("--free[{}]", request.free.size())] = {"--free", item};
      items["--free." + name] = {"--free", item};
      request.free.push_back(name);
      // An unknown name is the library's error (free[i]): no unit to read a value in.
      if (eq != std::string::npos && FindPlantField(name) != nullptr) {
        request.start[name] = io::SettingQuantity(
            "--free", item, std::string_view(item).substr(eq + 1), PlantFieldUnit(name));
        bench.sources["plant." + name] = io::SourceLocation{"", 0, "--free " + name};
      }
    }
    for (const std::string& item : io::SettingItems(args.fix)) {
      const auto eq = item.find('=');
      if (eq == std::string::npos) {
        io::FailSetting("--fix", item, "expected NAME=VALUE, e.g. M=5.9 or \"M=5.9 kg\"");
      }
      const std::string name = name_of(item, eq);
      if (request.fixed.count(name) > 0) io::FailSetting("--fix", item, "fixed twice");
      items["--fix." + name] = {"--fix", item};
      request.fixed[name] = std::numeric_limits<double>::quiet_NaN();
      if (FindPlantField(name) == nullptr ||
          std::find(request.free.begin(), request.free.end(), name) != request.free.end()) {
        continue;  // the library's error, on fixed.NAME
      }
      request.fixed[name] = io::SettingQuantity(
          "--fix", item, std::string_view(item).substr(eq + 1), PlantFieldUnit(name));
      bench.sources["plant." + name] = io::SourceLocation{"", 0, "--fix " + name};
    }
    for (const std::string& item : io::SettingItems(args.bound)) {
      const auto eq = item.find('=');
      const auto colon = item.find(':', eq == std::string::npos ? 0 : eq);
      if (eq == std::string::npos || colon == std::string::npos) {
        io::FailSetting("--bound", item,
                        "expected NAME=LO:HI, e.g. k=1:1e6 or \"k=1 N/mm:1 kN/mm\"");
      }
      const std::string name = name_of(item, eq);
      if (request.bounds.count(name) > 0) io::FailSetting("--bound", item, "bounded twice");
      items["--bound." + name] = {"--bound", item};
      const double nan = std::numeric_limits<double>::quiet_NaN();
      request.bounds[name] = {nan, nan};
      const std::vector<std::string>& free =
          request.free.empty() ? id::DefaultFreeParameters(method) : request.free;
      if (FindPlantField(name) == nullptr ||
          std::find(free.begin(), free.end(), name) == free.end()) {
        continue;  // the library's error, on bounds.NAME
      }
      const std::string_view unit = PlantFieldUnit(name);
      request.bounds[name] = {
          io::SettingQuantity("--bound", item,
                              std::string_view(item).substr(eq + 1, colon - eq - 1), unit),
          io::SettingQuantity("--bound", item, std::string_view(item).substr(colon + 1), unit)};
    }
    request.windows = args.windows;

    // 3. Estimator settings: their ranges, and which method uses each, are the library's
    // (Validate(IdentifyOptions)), on the flag names above.
    auto sigma = [&](const std::optional<std::string>& text, std::string_view flag,
                     std::string_view si) -> std::optional<double> {
      if (!text) return std::nullopt;
      return io::SettingQuantity(flag, *text, *text, si);
    };
    request.sigma_y = sigma(args.sigma_y, "--sigma-y", "m");
    request.sigma_p = sigma(args.sigma_p, "--sigma-p", "Pa");
    request.sigma_F = sigma(args.sigma_F, "--sigma-F", "N");
    request.segment_samples = args.segment;
    request.max_iterations = args.max_iterations;
    request.half_window = args.half_window;
    request.zoh_force = args.zoh_force;
    request.instrument_lag = args.iv_lag;
    request.reference_instrument = args.iv_reference;
    request.past_instruments = args.iv_past;
    request.filter_check = args.filter_check;
    request.sampling_check = !args.no_sampling_check;
    request.discontinuity_check = !args.no_discontinuity_check;

    id::IdentifyPlan plan;
    try {
      plan = id::PlanIdentification(request, flag_names);
    } catch (const FieldError& e) {
      if (const auto it = items.find(e.path()); it != items.end()) {
        io::FailSetting(it->second.first, it->second.second, e.detail());
      }
      io::FailSetting(e.path(), e.detail());
    }
    if (method == id::IdentifyMethod::kShooting) {
      // The full model: every field must be physical (the equation-error method uses the
      // mechanical fields alone, and M = 0, g = 0 are legitimate there, e.g. a damper test).
      bench.scenario.plant = plan.plant;
      io::CheckScenario(bench, [](const Scenario& s) { Validate(s.plant, "plant"); });
    }

    // 4. The outputs, before any work.
    {
      std::vector<std::filesystem::path> outputs;
      std::vector<std::string_view> names;
      if (args.out_bench) {
        outputs.push_back(*args.out_bench);
        names.push_back("--out-bench");
      }
      if (args.json) {
        outputs.push_back(*args.json);
        names.push_back("--json");
      }
      CheckOutputs(outputs, inputs, names);
    }

    // 5. The log.
    const id::Log log = io::ReadMappedLog(args.log.string(), LogMappingOf(args.log_flags));

    // 6. The estimate.
    const id::Identification identification = id::RunIdentification(log, plan);
    const id::IdentificationResult& result = identification.result;
    Report rep;
    rep.log = args.log.string();
    rep.samples = log.size();
    rep.dt = log.dt;
    rep.channels = ChannelList(log);
    rep.bench = bench.name;
    rep.method = method;
    rep.tied = plan.tied;
    rep.fixed = identification.fixed;
    if (method == id::IdentifyMethod::kShooting) {
      rep.segment = plan.shooting.segment_samples;
    } else {
      const id::EquationErrorOptions& o = plan.equation_error;
      rep.force_side = fmt::format("force {}, filtered like y (Savitzky-Golay half window {})",
                                   o.zoh_force ? "averaged over the ZOH intervals (--zoh)"
                                               : "with the sample-average kernel (1, 4, 1) / 6",
                                   o.differentiator.half_window);
      if (o.instrument_lag > 0) {
        rep.instrument = "lagged regressors";
        rep.instrument_lag = o.instrument_lag;
        rep.force_side += fmt::format("; instrumental variables: the regressors {} samples earlier",
                                      o.instrument_lag);
      } else if (o.past_instruments > 0) {
        rep.instrument = "past samples";
        rep.instrument_lag = static_cast<int>(id::PastInstrumentLag(o));
        rep.instrument_lags = o.past_instruments;
        rep.instrument_channels = id::PastInstrumentChannels(log);
        rep.force_side += fmt::format(
            "; instrumental variables: the raw samples {} ... {} samples earlier of {} "
            "(--iv-past {}), first stage cross-fitted over 5 folds",
            rep.instrument_lag, rep.instrument_lag + o.past_instruments - 1,
            rep.instrument_channels, o.past_instruments);
      } else if (plan.reference_instrument) {
        rep.instrument = "reference";
        rep.instrument_source = log.column_label[static_cast<std::size_t>(id::Channel::kYd)];
        rep.force_side +=
            fmt::format("; instrumental variables: the reference position y_d ({}) as instrument",
                        rep.instrument_source);
      } else {
        rep.force_side += "; least squares (no instrument)";
      }
    }

    // 7. Report and outputs.
    out << FormatText(rep, result);
    const bool trusted = result.trusted();
    try {
      if (args.json) {
        WriteFileAtomically(*args.json, FormatJson(rep, result), inputs);
        out << "json         " << args.json->string() << '\n';
      }
      if (args.out_bench && identification.WritesBench(args.force_bench)) {
        std::vector<std::string> comment = {
            fmt::format("Bench identified by `bumpless identify` {} ({}), method {}, from",
                        ToolkitVersion(), id::CeresVersion(), id::ToString(method)),
            fmt::format("{} ({} samples); fixed values from {}.", rep.log, rep.samples, rep.bench)};
        if (!trusted) {
          comment.push_back(fmt::format("NOT TRUSTED (written because of --force-bench): {}: {}",
                                        id::ToString(result.status), result.adequacy.verdict));
        }
        comment.push_back("Estimates with their robust 95 % confidence intervals:");
        for (const id::ParameterEstimate& p : result.parameters) {
          if (!p.free) continue;
          comment.push_back(fmt::format("  {} = {} {} {}{}", p.name, Number(p.value), RobustCi(p),
                                        p.unit, p.at_bound ? " (at a bound)" : ""));
        }
        if (plan.tied) comment.push_back("F_S = F_C (tied: no Stribeck peak).");
        comment.push_back(
            "SI values; use it with `bumpless simulate` or include it from a "
            "scenario file.");
        std::string heading;
        for (std::size_t i = 0; i < comment.size(); ++i) heading += (i ? "\n" : "") + comment[i];
        WriteFileAtomically(*args.out_bench, BenchText(identification, heading), inputs);
        out << "bench        " << args.out_bench->string() << '\n';
      }
    } catch (const OutputError& e) {
      return Fail(err, e.what(), ExitStatusOf(e));
    }
    if (!trusted) {
      if (args.out_bench && !args.force_bench) {
        err << "bumpless: identify: " << args.out_bench->string()
            << " not written: the estimate is not usable as a bench (--force-bench writes it "
               "anyway)\n";
      }
      return Fail(err, "identify: " + identification.Distrust(), kExitFailure);
    }
    return kExitOk;
  } catch (const io::ConfigError& e) {
    return Fail(err, e.what(), kExitBadInput);
  } catch (const OutputError& e) {
    return Fail(err, e.what(), ExitStatusOf(e));
  } catch (const id::LogError& e) {
    return Fail(err, e.what(), kExitBadInput);
  } catch (const std::invalid_argument& e) {
    // Estimator options the flags above do not cover (bounds of a start value, ...).
    return Fail(err, std::string("identify: ") + e.what(), kExitBadInput);
  } catch (const std::exception& e) {
    return Fail(err, std::string("identify: ") + e.what(), kExitFailure);
  }
}

namespace {

constexpr const char* kIdentifyDescription =
    "Estimate plant parameters from a recorded run (multiple shooting or equation error); "
    "print them with 95 % confidence intervals";

constexpr const char* kIdentifyLogsHelp = R"(
Logs. A CSV / text log whose header row names the columns "name [unit]" is read as is:
  t [s|ms], u [V|mV], y [m|mm|um], v [m/s|mm/s] (optional), p1, p2 [Pa|kPa|MPa|bar], F [N|kN],
  y_d [m|mm|um] (optional: the reference position, the command the controller tracked)
(y required, t unless --dt; p1 and p2 or F for the hydraulic/force side; u for shooting; y_d
for --iv-reference; other columns are ignored), e.g. the CSV that `bumpless simulate` writes.
)";

constexpr const char* kIdentifyFooter = R"(
Parameters are the plant's field names (M, b, k, g, F_offset, F_C, F_S, v_s, v_t, S, stroke,
V0, beta, pP, pT, ra, u_max, p_reg; data/README.md). Free ones start from the bench (--bench,
default: the built-in default bench) or from --free NAME=VALUE; all others keep the bench's
values or --fix NAME=VALUE. Values are SI numbers or "<number> <unit>" (e.g. "M=5.9 kg",
"k=2.5 N/mm"). When F_C is free and F_S neither free nor fixed, F_S = F_C is imposed.
Shooting frees M, k, b, F_C, F_S, v_s, F_offset, ra, beta, V0 (needs t, u, y and p1, p2 or F);
equation-error frees M, b, k, F_offset, F_C, F_S, v_s (needs y and F or p1, p2).

Bounds: every free parameter is bounded (default: [start / 100, 100 start], from 0 for b, k,
F_C, F_S; [-1e5, 1e5] N for F_offset). --bound NAME=LO:HI,... sets them, each end an SI number or
"<number> <unit>" of the parameter's unit, e.g. --bound k=1:1e6 or --bound "k=1 N/mm:1 kN/mm"
(LO < HI, the start value inside). An estimate that ends at a bound is NOT identified: the
status says so and the exit status is 1. Both intervals are cut to the bounds (a parameter
cannot leave them): a cut end is printed as LO (bound), and flagged ci95_clipped /
robust_ci95_clipped in --json.

Equation error and sampling: the second difference of y is the acceleration averaged over two
sample intervals, the logged force a point sample. When the controller runs at the log's rate
(u held over each sample, as in `bumpless simulate` logs), --zoh averages the force the same
way from its samples and the pressure rates (needs u, p1, p2); without it M is biased (about
-20 % on a 1 kHz loop with the 250 Hz hydraulic mode). Sensor noise fed back through the loop
biases any equation-error estimate; multiple shooting is the method for noisy closed-loop logs.
--filter-check F (default 4; 0: off) repeats the estimate with the filter's half window times F
and compares each parameter: the noise fed back and the sampled-data mismatch move the
estimate with the filter window, where an open-loop log with white noise does not; a parameter
that moves gets no robust interval ("filter check fails") and the verdict is "does not fit"
(rig.csv: M 8.01 kg at m = 10, 5.43 at m = 40, truth 5.9; the time windows cannot see it).
Without --zoh, on a log with u, p1 and p2, the estimate is also repeated with --zoh's force
average (the force-sampling check): the kernel's sampled-data bias does not move with the
filter window, so a parameter that moves here gets no robust interval ("sampling check
fails") and the verdict is "does not fit". --no-sampling-check for a log of a loop faster than
the log (u changing within a logged interval), where the kernel is right and --zoh is not.
Instrumental variables remove the bias of the sensor noise fed back (not the sampled-data bias:
with u held at the log's rate, add --zoh). --iv-reference takes the log's reference position
y_d (a y_d column: the command the controller tracked, as rig controllers record it and
`bumpless simulate` writes it) through the same filter as instrument, independent of the noise;
--iv-lag N the regressors N samples earlier (beyond the filter windows): consistent, but far
less precise where the motion decorrelates within N samples (rig.csv, --iv-lag 60: M 5.65 kg,
robust interval 0.57 ... 10.7); --iv-past K the log's own raw samples just before each
equation's filter windows (K lags each of y, u, p1, p2 or F, from L = m + 2 samples back,
2 m + 3 with --zoh), which the noise inside the windows has not reached, through a first stage
fitted on the other fifths of each record (cross-fitted). It needs a short window: on 120 s of
the rig's fed-back loop (--zoh --half-window 2 --iv-past 8, 40 noise seeds) M is 0.41 % above
the truth on average, spread 1.04 %, robust interval +-2.4 % holding the truth on 39 of 40,
where --iv-reference's is +-8.8 %; on rig.csv (8 s, same flags) M 5.50 kg [4.87, 6.14], with
the default --half-window 10 M 6.28 kg [4.15, 8.41] and a window check that is inconclusive.
The report and --json ("instrument") say which was used.

Outputs: the table "parameter | estimate | 95 % CI (covariance) | 95 % CI (robust) | unit":
the covariance interval assumes white residuals; the robust one (a HAC sandwich over residual
blocks: shooting segments, or equation-error filter windows) allows for correlated residuals
and model error, is never narrower, and is the one --out-bench records. --windows K (default 4,
0 = off) re-estimates the parameters on K disjoint windows of the log and checks that they
agree within their robust intervals; where they do not, no robust interval is printed. Then
the fit per channel (RMS, NRMSE = RMS / std(measured), fit % = 100 (1 - NRMSE), residual
whiteness: Ljung-Box test of the residual's autocorrelation, the predictable share R^2 =
sum rho_l^2 of the residual and its systematic NRMSE = NRMSE sqrt(R^2)), and a verdict: "the
model fits this log", or "the model does not fit this log: ..." with its likely cause (a
channel's NRMSE and systematic NRMSE above 0.2, or NRMSE above 1; parameters not identifiable
or at a bound, windows that disagree, no convergence).
The gravity assumption is printed (g along the rod, extension upwards; --fix g=0 for a
horizontal axis); a fitted F_offset that cancels M g is warned about.
--json FILE the same as JSON; --out-bench FILE a bench TOML file ([plant], SI) with the
estimates, written only when the estimate converged, every parameter is identified and the
model fits (--force-bench writes it anyway, marked as not trusted). Outputs are written
atomically and never over the log or the bench file.

Example (the shipped synthetic commissioning log, data/README.md):
  bumpless identify data/logs/commissioning.csv --json id.json --out-bench identified.toml
)";

// The command-line values, alive until the command has run.
struct IdentifyFlags {
  std::string log;
  std::string bench;
  std::string json;
  std::string out_bench;
  IdentifyArgs args;
  int segment = 0;
  int max_iterations = 0;
  int half_window = 0;
  int filter_check = 0;
  CLI::Option* filter_check_option = nullptr;
  int iv_past = 0;
  CLI::Option* iv_past_option = nullptr;
  std::string sigma_y, sigma_p, sigma_F;
  int windows = 0;
  CLI::Option* windows_option = nullptr;
  CLI::Option* segment_option = nullptr;
  CLI::Option* max_iterations_option = nullptr;
  CLI::Option* half_window_option = nullptr;
  CLI::Option* sigma_y_option = nullptr;
  CLI::Option* sigma_p_option = nullptr;
  CLI::Option* sigma_F_option = nullptr;
};

}  // namespace

void AddIdentifyCommand(CLI::App& app, CommandList& commands) {
  auto flags = std::make_shared<IdentifyFlags>();
  IdentifyArgs& a = flags->args;
  CLI::App* identify = app.add_subcommand("identify", kIdentifyDescription);
  identify->add_option("LOG", flags->log, "Recorded run: CSV / text log, or a MAT file")
      ->required()
      ->type_name("PATH");
  identify
      ->add_option("--bench", flags->bench,
                   "Bench or scenario file (TOML, its [plant]) giving the fixed parameters "
                   "and the start values. Default: the built-in default bench "
                   "(data/bench/default.toml)")
      ->option_text("PATH");
  identify
      ->add_option("--method", a.method,
                   "equation-error (mechanics: M a + b v + k y + h(v) + F_offset = F) or "
                   "shooting (full 4-state model, multiple shooting). Default: shooting")
      ->option_text("NAME");
  identify
      ->add_option("--free", a.free,
                   "Parameters to estimate, NAME[=START],... Default: k,b,F_C,ra "
                   "(shooting); M,b,k,F_offset (equation-error)")
      ->option_text("LIST");
  identify
      ->add_option("--fix", a.fix,
                   "Fixed values overriding the bench, NAME=VALUE,... (SI number or "
                   "\"<number> <unit>\")")
      ->option_text("LIST");
  identify->add_option("--json", flags->json, "Also write the result as JSON (SI units)")
      ->option_text("PATH");
  identify
      ->add_option("--out-bench", flags->out_bench,
                   "Write the identified bench ([plant] TOML) for `bumpless simulate`")
      ->option_text("PATH");
  AddLogFlags(*identify, a.log_flags);
  flags->sigma_y_option =
      identify
          ->add_option("--sigma-y", flags->sigma_y,
                       "Shooting: position noise std [m] (default 1e-6 m); only the ratio "
                       "of the sigmas matters, the CIs are scaled by the residual variance")
          ->option_text("Q");
  flags->sigma_p_option =
      identify
          ->add_option("--sigma-p", flags->sigma_p,
                       "Shooting: pressure noise std [Pa] (default 1e4 Pa = 0.1 bar)")
          ->option_text("Q");
  flags->sigma_F_option =
      identify
          ->add_option("--sigma-F", flags->sigma_F,
                       "Force noise std [N] (default: 10 N shooting without pressures, "
                       "1 N equation-error)")
          ->option_text("Q");
  flags->segment_option =
      identify
          ->add_option("--segment", flags->segment, "Shooting: samples per segment (default 100)")
          ->option_text("N");
  flags->max_iterations_option =
      identify
          ->add_option("--max-iterations", flags->max_iterations,
                       "Solver iterations (default 50 shooting, 100 equation-error)")
          ->option_text("N");
  flags->half_window_option =
      identify
          ->add_option("--half-window", flags->half_window,
                       "Equation-error: Savitzky-Golay half window m, 2 m + 1 samples "
                       "(default 10)")
          ->option_text("N");
  identify->add_option("--loss", a.loss, "Robust loss: none (default), huber or cauchy")
      ->option_text("NAME");
  identify
      ->add_option("--bound", a.bound,
                   "Bounds of free parameters, NAME=LO:HI,... (SI numbers or \"<number> "
                   "<unit>\", e.g. k=1:1e6)")
      ->option_text("LIST");
  flags->windows_option =
      identify
          ->add_option("--windows", flags->windows,
                       "Disjoint windows of the consistency check (default 4; 0: none)")
          ->option_text("K");
  identify->add_flag("--zoh", a.zoh_force,
                     "Equation-error: the logged u is held over each sample (controller at the "
                     "log rate): average the force over the interval as the position differences "
                     "average the acceleration (no sampled-data bias in M; needs u, p1, p2)");
  flags->filter_check_option =
      identify
          ->add_option("--filter-check", flags->filter_check,
                       "Equation-error: repeat the estimate with the filter's half window times "
                       "F and check that it agrees (default 4; 0: no check)")
          ->option_text("F");
  identify->add_flag("--no-sampling-check", a.no_sampling_check,
                     "Equation-error: no force-sampling check (for a log of a loop faster than "
                     "the log, where the sample kernel is right and --zoh is not)");
  identify->add_flag("--no-discontinuity-check", a.no_discontinuity_check,
                     "No search for jumps in y, v, p1, p2 or F that the log's own dynamics cannot "
                     "make (by default such a jump is a joint between records, and both methods "
                     "estimate over the records jointly); a time gap or t going back is a joint "
                     "still");
  identify
      ->add_option("--iv-lag", a.iv_lag,
                   "Equation-error: instrumental variables, the regressors N samples earlier as "
                   "instruments (for a closed-loop log whose sensor noise is fed back; N >= 2 m + "
                   "3, 4 m + 6 with --zoh; default 0: least squares)")
      ->option_text("N");
  identify->add_flag("--iv-reference", a.iv_reference,
                     "Equation-error: instrumental variables, the log's reference position y_d "
                     "(the command the controller tracked) as instrument (for a closed-loop log "
                     "whose sensor noise is fed back; needs a y_d column)");
  flags->iv_past_option =
      identify
          ->add_option("--iv-past", flags->iv_past,
                       "Equation-error: instrumental variables, K lags of the log's raw y, u, p1, "
                       "p2 (or F) just before each equation's filter windows as instruments, the "
                       "first stage cross-fitted (for a closed-loop log whose sensor noise is fed "
                       "back; K 1 ... 64, e.g. 8, with --half-window 2 or 3; below)")
          ->option_text("K");
  identify->add_flag("--force-bench", a.force_bench,
                     "Write --out-bench even when the estimate is not trusted (marked so)");
  for (const char* name : {"--free", "--fix", "--bound"}) {
    identify->get_option(name)->delimiter(',');
  }
  identify->footer(std::string(kIdentifyLogsHelp) + kLogFlagsHelp + kIdentifyFooter +
                   kExitStatusHelp);

  commands.push_back({identify, [flags](std::ostream& out, std::ostream& err) {
                        IdentifyArgs args = flags->args;
                        args.log = flags->log;
                        if (!flags->bench.empty()) args.bench = flags->bench;
                        if (!flags->json.empty()) args.json = flags->json;
                        if (!flags->out_bench.empty()) args.out_bench = flags->out_bench;
                        if (flags->windows_option->count() > 0) args.windows = flags->windows;
                        if (flags->sigma_y_option->count() > 0) args.sigma_y = flags->sigma_y;
                        if (flags->sigma_p_option->count() > 0) args.sigma_p = flags->sigma_p;
                        if (flags->sigma_F_option->count() > 0) args.sigma_F = flags->sigma_F;
                        if (flags->segment_option->count() > 0) args.segment = flags->segment;
                        if (flags->max_iterations_option->count() > 0) {
                          args.max_iterations = flags->max_iterations;
                        }
                        if (flags->half_window_option->count() > 0) {
                          args.half_window = flags->half_window;
                        }
                        if (flags->filter_check_option->count() > 0) {
                          args.filter_check = flags->filter_check;
                        }
                        if (flags->iv_past_option->count() > 0) args.iv_past = flags->iv_past;
                        return RunIdentify(args, out, err);
                      }});
}

}  // namespace bumpless::app
