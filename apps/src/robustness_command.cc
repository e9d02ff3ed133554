// `bumpless robustness [FILE] --vary NAME=LO:HI ... [--normal NAME=MEAN:SD ...] [--bench FILE]
// [--samples N]
// [--seed N] [--threads N] [--confidence C] [--interval wilson|clopper-pearson] [--worst N]
// [--target P] [--json PATH] [--quiet]`: the probability of a bump under parameter uncertainty
// (issue 18; optim/robustness.h). Thin: flags to RobustnessOptions, the study, the table.
// Built with MPI (BUMPLESS_MPI), `mpirun -n N bumpless robustness ...` splits the samples over
// the ranks and rank 0 writes the outputs (robustness_mpi.h).
#include <unistd.h>

#include <cmath>
#include <filesystem>
#include <memory>
#include <optional>
#include <stdexcept>
#include <string>
#include <string_view>
#include <tuple>
#include <vector>

#include <CLI/CLI.hpp>
#include <fmt/format.h>
#include <nlohmann/json.hpp>

#include "bumpless/app/result_json.h"
#include "bumpless/app/atomic_file.h"
#include "bumpless/app/command.h"
#include "bumpless/app/robustness_command.h"
#include "bumpless/core/params.h"
#include "bumpless/core/plant_fields.h"
#include "bumpless/core/switch_floor.h"
#include "bumpless/core/thread_pool.h"
#include "bumpless/core/units.h"
#include "bumpless/core/validation.h"
#include "bumpless/io/config.h"
#include "bumpless/optim/robustness.h"
#include "robustness_mpi.h"

namespace bumpless::app {
namespace {

constexpr const char* kRobustnessFooter = R"(
Each sample draws the plant (the rig) from --vary (uniform on [LO, HI]) and --normal
(independent normal, truncated to the valid plant) and --bench (an identified bench: its
[plant] is the scenario's plant and the means, its [uncertainty] the standard errors and
correlation of a multivariate normal, truncated likewise; the keys of its [switching] table,
if it has one, e.g. policy = "reinitialised" and reinitialise = true for a load whose friction
needs the re-initialised switch back, override the scenario's), runs the scenario with its own
policy and dead zone while the controllers keep the scenario's model (the bench's plant with
--bench, unless the scenario sets a [model]), and measures the peak
|F - F_expected| [N] of every switch (maxima over the plant sub-steps of the metrics window).
Sensor noise is the scenario's [simulation.noise]. --delay-probability Q gives each sample,
drawn from its own stream, the one-sample control delay with probability Q (the worst cases
say which ran with it). Per switch: P(peak > F_tol) with its
two-sided interval at --confidence (a run that fails before the switch's window ends counts as
a bump), and the margin F_tol - peak [N] (min, 5 %, 50 %, 95 %). A switch to force is judged,
as compare, tune, verify and commission judge it, by its peak above its hold-ripple floor
)";
constexpr const char* kRobustnessFooterAfterFloor = R"(peak - floor in place of peak. Sample i is
seeded from (--seed, i): the result does not depend on --threads, nor on the MPI ranks.
--target P adds the robust dead zone: per force phase the shortest width [s] whose interval's
upper end is <= P. Exit 0 when the study ran.
)";

struct RobustnessFlags {
  std::string file;
  SamplingFlags sampling;
  std::uint64_t seed = 1;
  int threads = 0;
  std::size_t worst = 5;
  std::optional<double> target;
  std::string json;
  bool quiet = false;
};

[[noreturn]] void FailFlag(std::string_view flag, std::string_view item, std::string_view what) {
  throw std::invalid_argument(fmt::format("{} {}: {}", flag, item, what));
}

double FlagQuantity(std::string_view flag, std::string_view item, std::string_view text,
                    std::string_view unit) {
  try {
    return ParseQuantity(text, unit);
  } catch (const std::exception&) {
  }
  std::size_t used = 0;
  try {
    const double v = std::stod(std::string(text), &used);
    if (used == text.size()) return v;
  } catch (const std::exception&) {
  }
  FailFlag(flag, item, fmt::format("expected a number [{}], got \"{}\"", unit, text));
}

// "NAME=A:B" -> (name, a, b).
std::tuple<std::string, double, double> NamePair(std::string_view flag, const std::string& item) {
  const auto eq = item.find('=');
  const auto colon = item.find(':', eq == std::string::npos ? 0 : eq);
  if (eq == std::string::npos || colon == std::string::npos) {
    FailFlag(flag, item, "expected NAME=A:B, e.g. k=800:1200 or \"k=0.8 N/mm:1.2 N/mm\"");
  }
  const std::string name = item.substr(0, eq);
  const std::string unit(PlantFieldUnit(name));
  if (unit.empty()) FailFlag(flag, item, "unknown plant parameter " + name);
  return {name,
          FlagQuantity(flag, item, std::string_view(item).substr(eq + 1, colon - eq - 1), unit),
          FlagQuantity(flag, item, std::string_view(item).substr(colon + 1), unit)};
}

}  // namespace

void RethrowSamplingError(const FieldError& e, const SamplingFlags& flags) {
  const std::string& path = e.path();
  if (path.starts_with("robustness.box[")) {
    const std::size_t i = std::stoul(path.substr(15));
    if (i < flags.vary.size()) {
      throw std::invalid_argument(fmt::format("--vary {}: {}: {}", flags.vary[i],
                                              path.substr(path.find(']') + 2), e.detail()));
    }
  }
  if (path.starts_with("robustness.gaussian") || path == "robustness.parameters") {
    const std::string flag = flags.bench.empty()    ? "--normal"
                             : flags.normal.empty() ? "--bench " + flags.bench
                                                    : "--bench " + flags.bench + " or --normal";
    throw std::invalid_argument(fmt::format("{}: {}: {}", flag, path, e.detail()));
  }
  for (const auto& [field, flag] :
       {std::pair<std::string_view, std::string_view>{"robustness.samples", "--samples"},
        {"robustness.confidence", "--confidence"},
        {"robustness.delay_probability", "--delay-probability"},
        {"simulation.control_delay", "--control-delay"}}) {
    if (path == field) throw std::invalid_argument(fmt::format("{}: {}", flag, e.detail()));
  }
}

namespace {

// A library FieldError as the flag that set the field.
[[noreturn]] void RethrowAsFlag(const FieldError& e, const RobustnessFlags& flags) {
  RethrowSamplingError(e, flags.sampling);
  for (const auto& [field, flag] :
       {std::pair<std::string_view, std::string_view>{"robustness.threads", "--threads"},
        {"robust_dead_zone.target", "--target"}}) {
    if (e.path() == field) throw std::invalid_argument(fmt::format("{}: {}", flag, e.detail()));
  }
  throw e;
}

}  // namespace

SamplingBench ReadSamplingBench(const std::string& path,
                                const SwitchingOptions& scenario_switching) {
  Scenario base = DefaultScenario();
  base.switching = scenario_switching;
  io::ScenarioFile file = io::ReadScenarioFile(path, base);
  io::CheckScenario(file, [](const Scenario& s) { Validate(s.plant, "plant"); });
  if (!file.uncertainty) {
    throw std::invalid_argument(fmt::format(
        "--bench {}: has no [uncertainty] table (the standard errors and correlation that "
        "`bumpless identify --out-bench` writes)",
        path));
  }
  std::vector<std::string> keys;
  for (const auto& entry : file.sources) {
    const std::string& key = entry.first;
    if (key.starts_with("switching.")) keys.push_back(key.substr(std::string("switching.").size()));
  }
  return {file.scenario.plant, std::move(*file.uncertainty), std::move(file.inputs),
          file.scenario.switching, std::move(keys)};
}

optim::RobustnessOptions SamplingOptionsOf(const SamplingFlags& flags, const Scenario& scenario,
                                           const std::optional<SamplingBench>& bench) {
  optim::RobustnessOptions o;
  o.scenario = scenario;
  for (const std::string& item : flags.vary) {
    const auto [name, lo, hi] = NamePair("--vary", item);
    o.box.push_back({name, lo, hi});
  }
  // The bench's multivariate normal first, then the independent --normal ones.
  std::optional<optim::ParameterGaussian> joint;
  if (bench) {
    o.scenario.plant = bench->plant;
    o.scenario.switching = bench->switching;
    joint = optim::GaussianAround(bench->plant, bench->uncertainty.names,
                                  io::CovarianceOf(bench->uncertainty));
  }
  std::vector<optim::NormalParameter> normal;
  for (const std::string& item : flags.normal) {
    const auto [name, mean, sd] = NamePair("--normal", item);
    normal.push_back({name, mean, sd});
  }
  try {
    o.gaussian = optim::CombineGaussians(joint, normal);
  } catch (const FieldError& e) {  // "normal[i].sd": the i-th --normal
    for (std::size_t i = 0; i < flags.normal.size(); ++i) {
      if (e.path() == fmt::format("normal[{}].sd", i))
        FailFlag("--normal", flags.normal[i], e.detail());
    }
    throw;
  }
  if (flags.control_delay) o.scenario.simulation.control_delay = *flags.control_delay;
  if (flags.delay_probability) {
    if (flags.control_delay) {
      throw std::invalid_argument(
          "--delay-probability: draws each sample's control delay; give it or --control-delay, "
          "not both");
    }
    o.delay_probability = *flags.delay_probability;
  }
  o.samples = flags.samples;
  o.confidence = flags.confidence;
  if (flags.interval == "wilson") {
    o.interval = optim::IntervalMethod::kWilson;
  } else if (flags.interval == "clopper-pearson") {
    o.interval = optim::IntervalMethod::kClopperPearson;
  } else {
    throw std::invalid_argument("--interval: must be wilson or clopper-pearson (got " +
                                flags.interval + ")");
  }
  return o;
}

nlohmann::ordered_json RobustWidthJson(const optim::RobustWidth& w) {
  return {{"phase", w.phase},
          {"found", w.found},
          {"width_s", w.width},
          {"exceedances", w.exceedances},
          {"interval", {w.interval.lo, w.interval.hi}},
          {"sample_sets", w.evaluations},
          {"message", w.message}};
}

void AddSamplingOptions(CLI::App& cmd, SamplingFlags& flags) {
  cmd.add_option("--vary", flags.vary,
                 "A plant parameter drawn uniformly on [LO, HI] (SI or \"<number> <unit>\"); "
                 "repeatable")
      ->option_text("NAME=LO:HI");
  cmd.add_option("--normal", flags.normal,
                 "A plant parameter drawn from a normal distribution (an identified estimate "
                 "and its standard error); repeatable")
      ->option_text("NAME=MEAN:SD");
  cmd.add_option("--bench", flags.bench,
                 "An identified bench (TOML, `bumpless identify --out-bench`): its [plant] "
                 "replaces the scenario's, and the rig is drawn from the multivariate normal of "
                 "its [uncertainty] (standard errors, correlation)")
      ->type_name("PATH");
  cmd.add_option("--control-delay", flags.control_delay,
                 "0 or 1: every sample applies the command computed at sample k at k + 1 (1), "
                 "overriding simulation.control_delay")
      ->option_text("N");
  cmd.add_option("--delay-probability", flags.delay_probability,
                 "Q in [0, 1]: each sample draws, from its own (seed, index) stream, whether it "
                 "runs with the one-sample control delay (probability Q), overriding "
                 "simulation.control_delay")
      ->option_text("Q");
  cmd.add_option("--samples", flags.samples,
                 fmt::format("Number of samples (default {})", flags.samples))
      ->option_text("N");
  cmd.add_option("--confidence", flags.confidence, "Confidence of the intervals (default 0.95)")
      ->option_text("C");
  cmd.add_option("--interval", flags.interval,
                 "wilson (default) or clopper-pearson (exact, conservative)")
      ->option_text("METHOD");
}

namespace {

std::string Pct(double p) {
  return fmt::format("{:.3g} %", 100.0 * p);
}

int RunRobustness(const RobustnessFlags& flags, std::ostream& out, std::ostream& err) {
  // Under mpirun: MPI initialised, or the transport module missing (its message, exit 1).
  std::optional<DistributedRun> started;
  try {
    started.emplace(DistributedRun::Begin());
  } catch (const std::runtime_error& e) {
    err << "bumpless: " << e.what() << "\n";
    return kExitFailure;
  }
  const DistributedRun& mpi = *started;
  return RunReportingErrors(err, [&] {
    const io::ScenarioFile file = LoadCheckedScenario(flags.file);
    std::optional<SamplingBench> bench;
    if (!flags.sampling.bench.empty())
      bench = ReadSamplingBench(flags.sampling.bench, file.scenario.switching);
    std::vector<std::filesystem::path> inputs = file.inputs;
    if (bench) inputs.insert(inputs.end(), bench->inputs.begin(), bench->inputs.end());
    if (!flags.json.empty() && mpi.root())
      CheckOutputs(std::vector<std::filesystem::path>{flags.json}, inputs);
    optim::RobustnessOptions o = SamplingOptionsOf(flags.sampling, file.scenario, bench);
    o.seed = flags.seed;
    o.threads = flags.threads;
    o.worst_cases = flags.worst;
    if (flags.sampling.vary.empty() && flags.sampling.normal.empty() && !bench) {
      throw std::invalid_argument(
          "--vary, --normal or --bench: give at least one sampled parameter");
    }
    try {
      optim::Validate(o);
      if (flags.target) {
        optim::RobustDeadZoneOptions search;
        search.target = *flags.target;
        optim::Validate(search);
      }
    } catch (const FieldError& e) {
      RethrowAsFlag(e, flags);
    }
    if (mpi.root() && !flags.quiet && ::isatty(2) == 1) {
      o.progress = [&err, step = std::max<std::size_t>(1, o.samples / mpi.size() / 100)](
                       std::size_t done, std::size_t total) {
        if (done % step == 0 || done == total) {
          err << fmt::format("\rrobustness: {}/{} samples", done, total) << std::flush;
          if (done == total) err << '\n';
        }
      };
    }
    std::optional<std::vector<optim::RobustnessSample>> runs = mpi.RunSamples(o);
    // The robust width search on every rank, its sample sets split as the study's.
    std::vector<optim::RobustWidth> robust;
    if (flags.target) {
      o.progress = nullptr;
      optim::RobustDeadZoneOptions search;
      search.target = *flags.target;
      robust = mpi.RobustDeadZone(o, search);
    }
    if (!mpi.root()) return kExitOk;
    const optim::RobustnessResult r = optim::SummariseRobustness(o, std::move(*runs));

    const std::vector<std::string>& names = r.parameter_names;
    out << fmt::format("scenario   {}\nsamples    {} (seed {}, {} rank(s))\nF_tol      {} N\n",
                       file.name, r.samples, r.seed, mpi.size(), r.F_tol);
    for (const optim::ParameterRange& b : o.box) {
      out << fmt::format("sampled    {} [{}] uniform on [{:.6g}, {:.6g}]\n", b.name,
                         PlantFieldUnit(b.name), b.lo, b.hi);
    }
    if (o.gaussian) {
      for (std::size_t j = 0; j < o.gaussian->names.size(); ++j) {
        const auto jj = static_cast<Eigen::Index>(j);
        out << fmt::format("sampled    {} [{}] normal, mean {:.6g}, sd {:.6g} (truncated){}\n",
                           o.gaussian->names[j], PlantFieldUnit(o.gaussian->names[j]),
                           o.gaussian->mean[jj], std::sqrt(o.gaussian->covariance(jj, jj)),
                           bench && j < bench->uncertainty.names.size()
                               ? ", correlated: --bench " + flags.sampling.bench
                               : std::string());
      }
    }
    if (o.delay_probability > 0.0) {
      out << fmt::format(
          "delay      one control period from computing a command to applying it with "
          "probability {:g}, drawn per sample: {} of {} samples delayed\n",
          o.delay_probability, r.delayed, r.samples);
    } else {
      out << fmt::format(
          "delay      {} control period(s) from computing a command to applying it\n",
          o.scenario.simulation.control_delay);
    }
    if (bench && !bench->switching_keys.empty()) {
      out << fmt::format(
          "switching  policy {}, re-initialised switch back {} (--bench {} sets {})\n",
          ToString(o.scenario.switching.policy), o.scenario.switching.reinitialise ? "on" : "off",
          flags.sampling.bench, fmt::join(bench->switching_keys, ", "));
    }
    out << fmt::format("failed     {} run(s) did not complete\n\n", r.failed_runs);
    const std::string ci =
        fmt::format("{:g} % {} interval", 100.0 * r.confidence, optim::ToString(r.interval));
    out << fmt::format("{:<22} {:>9} {:>10} {:>26} {:>8} {:>10} {:>10} {:>10}\n", "switch",
                       "exceed", "P", ci, "unknown", "min [N]", "5 % [N]", "50 % [N]");
    for (const optim::SwitchRobustness& s : r.switches) {
      out << fmt::format("{:<22} {:>9} {:>10} {:>26} {:>8} {:>10.4g} {:>10.4g} {:>10.4g}\n",
                         s.id.name, s.exceedances, Pct(s.probability),
                         fmt::format("[{}, {}]", Pct(s.interval.lo), Pct(s.interval.hi)), s.unknown,
                         s.margin.min, s.margin.q05, s.margin.q50);
    }
    out << "(margin F_tol - (peak - floor) over the samples with a known peak; the floor is a "
           "switch to force's hold ripple "
        << kHoldRippleFloorFormula << ", 0 for a switch back)\n";
    for (const optim::SwitchRobustness& s : r.switches) {
      if (s.static_exceedances == 0) continue;
      out << fmt::format(
          "{}: {} of {} rigs have a static force step |L(y_sp, 0) - L_model(y_sp, 0)| > F_tol "
          "(up to {:.4g} N): the specimen sees it at the switch back whatever the dead zone\n",
          s.id.name, s.static_exceedances, s.samples, s.static_step_max);
    }
    out << "\nworst cases\n";
    for (const optim::WorstCase& w : r.worst) {
      std::string params;
      for (std::size_t j = 0; j < names.size(); ++j) {
        params += fmt::format(" {}={:.6g}", names[j], w.parameters[j]);
      }
      if (o.delay_probability > 0.0) params += fmt::format(" delay={}", w.control_delay);
      out << fmt::format(
          "  sample {:<6} seed {:<20} {:<22} peak {:>9.4g} N  floor {:>9.4g} N  margin {:>9.4g} "
          "N{}\n",
          w.index, w.seed, r.switches[w.worst_switch].id.name, w.peak, w.floor, w.margin, params);
    }
    if (flags.target) {
      out << fmt::format("\nrobust dead zone (P(switch-back peak > F_tol) <= {}, {})\n",
                         Pct(*flags.target), ci);
      for (const optim::RobustWidth& w : robust) {
        out << fmt::format(
            "  phase {}  {}  width {:.4f} s, {} exceedances, interval [{}, {}], "
            "{} sample sets\n",
            w.phase, w.found ? "found" : "NOT FOUND", w.width, w.exceedances, Pct(w.interval.lo),
            Pct(w.interval.hi), w.evaluations);
        if (!w.found) out << "    " << w.message << '\n';
      }
    }

    if (!flags.json.empty()) {
      nlohmann::ordered_json j;
      j["scenario"] = file.name;
      j["seed"] = r.seed;
      j["samples"] = r.samples;
      j["F_tol_N"] = r.F_tol;
      j["confidence"] = r.confidence;
      j["interval"] = std::string(optim::ToString(r.interval));
      j["parameters"] = nlohmann::ordered_json::array();
      for (const optim::ParameterRange& b : o.box) {
        j["parameters"].push_back({{"name", b.name},
                                   {"unit", std::string(PlantFieldUnit(b.name))},
                                   {"distribution", "uniform"},
                                   {"lo", b.lo},
                                   {"hi", b.hi}});
      }
      if (o.gaussian) {
        for (std::size_t k = 0; k < o.gaussian->names.size(); ++k) {
          const auto kk = static_cast<Eigen::Index>(k);
          j["parameters"].push_back({{"name", o.gaussian->names[k]},
                                     {"unit", std::string(PlantFieldUnit(o.gaussian->names[k]))},
                                     {"distribution", "normal"},
                                     {"mean", o.gaussian->mean[kk]},
                                     {"sd", std::sqrt(o.gaussian->covariance(kk, kk))}});
        }
      }
      if (bench) {
        nlohmann::ordered_json rows = nlohmann::ordered_json::array();
        const Eigen::MatrixXd& corr = bench->uncertainty.correlation;
        for (Eigen::Index row_i = 0; row_i < corr.rows(); ++row_i) {
          nlohmann::ordered_json row = nlohmann::ordered_json::array();
          for (Eigen::Index col = 0; col < corr.cols(); ++col) row.push_back(corr(row_i, col));
          rows.push_back(std::move(row));
        }
        j["bench"] = {{"file", flags.sampling.bench},
                      {"names", bench->uncertainty.names},
                      {"correlation", std::move(rows)}};
      }
      j["control_delay"] = o.scenario.simulation.control_delay;
      j["delay_probability"] = o.delay_probability;
      j["delayed_samples"] = r.delayed;
      j["switching"] = {{"policy", std::string(ToString(o.scenario.switching.policy))},
                        {"reinitialise", o.scenario.switching.reinitialise}};
      j["failed_runs"] = r.failed_runs;
      j["switches"] = nlohmann::ordered_json::array();
      for (const optim::SwitchRobustness& s : r.switches) {
        nlohmann::ordered_json a;
        a["switch"] = s.id.name;
        a["phase"] = s.id.phase;
        a["to"] = std::string(ToString(s.id.to));
        a["exceedances"] = s.exceedances;
        a["unknown"] = s.unknown;
        a["static_exceedances"] = s.static_exceedances;
        a["static_step_max_N"] = s.static_step_max;
        a["probability"] = s.probability;
        a["interval"] = {s.interval.lo, s.interval.hi};
        a["margin_N"] = {{"known", s.margin.known},         {"min", JsonNumber(s.margin.min)},
                         {"q01", JsonNumber(s.margin.q01)}, {"q05", JsonNumber(s.margin.q05)},
                         {"q50", JsonNumber(s.margin.q50)}, {"q95", JsonNumber(s.margin.q95)},
                         {"max", JsonNumber(s.margin.max)}, {"mean", JsonNumber(s.margin.mean)}};
        j["switches"].push_back(std::move(a));
      }
      j["worst_cases"] = nlohmann::ordered_json::array();
      for (const optim::WorstCase& w : r.worst) {
        nlohmann::ordered_json a;
        a["sample"] = w.index;
        a["seed"] = w.seed;
        a["status"] = std::string(ToString(w.status));
        a["switch"] = r.switches[w.worst_switch].id.name;
        a["peak_N"] = JsonNumber(w.peak);
        a["floor_N"] = JsonNumber(w.floor);
        a["margin_N"] = JsonNumber(w.margin);
        a["control_delay"] = w.control_delay;
        nlohmann::ordered_json p;
        for (std::size_t k = 0; k < names.size(); ++k) p[names[k]] = w.parameters[k];
        a["parameters"] = std::move(p);
        j["worst_cases"].push_back(std::move(a));
      }
      if (flags.target) {
        j["robust_dead_zone"] = {{"target", *flags.target},
                                 {"phases", nlohmann::ordered_json::array()}};
        for (const optim::RobustWidth& w : robust) {
          j["robust_dead_zone"]["phases"].push_back(RobustWidthJson(w));
        }
      }
      WriteFileAtomically(flags.json, j.dump(2) + "\n", inputs);
      out << fmt::format("\njson       {}\n", flags.json);
    }
    return kExitOk;
  });
}

}  // namespace

void AddRobustnessCommand(CLI::App& app, CommandList& commands) {
  auto flags = std::make_shared<RobustnessFlags>();
  CLI::App* cmd = app.add_subcommand(
      "robustness",
      "The probability of a bump per switch under parameter uncertainty (Monte Carlo)");
  cmd->add_option("FILE", flags->file,
                  "Scenario file (TOML). Default: the built-in default scenario")
      ->type_name("PATH");
  AddSamplingOptions(*cmd, flags->sampling);
  AddSeedOption(*cmd, flags->seed, "Seed of the study (default 1); sample i from (seed, i)");
  AddThreadsOption(*cmd, flags->threads, "Samples simulated at once");
  cmd->add_option("--worst", flags->worst, "Worst cases listed (default 5)")->option_text("N");
  cmd->add_option("--target", flags->target,
                  "Also find the robust dead zone: P(switch-back peak > F_tol) <= P, in ]0, 1[")
      ->option_text("P");
  cmd->add_option("--json", flags->json,
                  "Also write {\"switches\": [{\"switch\", \"probability\", \"interval\", "
                  "\"margin_N\", ...}], \"worst_cases\": [...], ...}")
      ->option_text("PATH");
  cmd->add_flag("--quiet", flags->quiet, "No progress display on stderr");
  cmd->footer(std::string(kRobustnessFooter) + HoldRippleFloorHelp() + kRobustnessFooterAfterFloor +
              kExitStatusHelp);
  commands.push_back({cmd, [flags](std::ostream& out, std::ostream& err) {
                        return RunRobustness(*flags, out, err);
                      }});
}

}  // namespace bumpless::app
