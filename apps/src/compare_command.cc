// `bumpless compare [FILE] [--json PATH] [--tuned-widths W1,W2,...] [--threads N]`: the scenario
// once per switching policy (the policies in parallel), one row per policy with the same
// switching metrics.
#include <cmath>
#include <memory>
#include <optional>
#include <stdexcept>
#include <string>
#include <vector>

#include <CLI/CLI.hpp>
#include <fmt/format.h>
#include <nlohmann/json.hpp>

#include "bumpless/app/result_json.h"
#include "bumpless/app/atomic_file.h"
#include "bumpless/app/command.h"
#include "bumpless/app/run_summary.h"
#include "bumpless/io/config.h"
#include "bumpless/core/policy_comparison.h"
#include "bumpless/core/thread_pool.h"
#include "bumpless/core/validation.h"

namespace bumpless::app {
namespace {

constexpr const char* kCompareFooter = R"(
Policies: naive (switch back at t_ZM, no dead zone), hysteresis (relay on |y - y_sp| with the
[switching.hysteresis] bands), fixed ([switching] fixed_width), analytic-paper (T_res from the
paper's continuous residual model M, b), analytic (T_res from the sampled residual model
M_eff, b_eff), reinitialised (a dead zone until the load has nearly come to rest, then the
position loop re-initialised from the measured state and a 7th-order path to y_sp within the
program's jerk; its window covers the whole path), and tuned when --tuned-widths is given.
Before the table, the friction analysis of every force phase: the friction the load feels in
the sampled force loop, and whether the residual motion comes to rest; where it does not (a
limit cycle or creep), no policy claims to be within F_tol and the exit status is 1 (no
bumpless switch can be claimed; identify the friction). Before that, the model's check
against the force loop's margin (bumpless/core/model_margin.h): the plant/model ratios of b, k
and M against the ranges over which every force cycle is predicted stable and unsaturated;
outside them no policy claims to be within F_tol and the exit status is 1. Columns: the worst force peak
|F - F_expected| [N] of the switches back to position; the switch to force that rises most
above its hold-ripple floor (the ripple no command held over Ts removes while the program
accelerates the load)
)";
constexpr const char* kCompareFooterAfterFloor =
    R"(its index among the run's switches (to-F #), its peak
|F - F_expected| [N], its floor [N] and its excess, peak - floor [N] (the JSON also has the
run's largest switch-to-force peak, switch_to_force); the switch-backs' worst velocity [m/s], acceleration jump [m/s^2] and jerk
[m/s^3]; all maxima over every plant sub-step of the metrics window; the total dead-zone time
[s] and the cycle time of the program [s]. Both directions are judged against F_tol: every
switch back by its peak, every switch to force by its excess over its floor. A run that did
not complete shows n/a (null in the JSON).
)";

struct CompareFlags {
  std::string file;
  std::string json;
  std::vector<double> tuned_widths;
  int threads = 0;  // policies run at once; 0: all cores
};

// The flags that set PolicyComparisonOptions' fields, by field path.
constexpr FlagOfField kCompareFlags[] = {{"compare.threads", "--threads"},
                                         {"compare.tuned_widths", "--tuned-widths"}};

int RunCompare(const CompareFlags& flags, std::ostream& out, std::ostream& err) {
  return RunReportingErrors(err, [&] {
    const io::ScenarioFile file = LoadCheckedScenario(flags.file);
    if (!flags.json.empty())
      CheckOutputs(std::vector<std::filesystem::path>{flags.json}, file.inputs);

    PolicyComparisonOptions options;
    if (!flags.tuned_widths.empty()) options.tuned_widths = flags.tuned_widths;
    options.threads = flags.threads;
    std::vector<PolicyRun> runs;
    ModelMarginCheck margin;  // before the runs (ComparePolicies)
    try {
      runs = ComparePolicies(file.scenario, options, &margin);
    } catch (const FieldError& e) {  // the flags by their names
      RethrowAtFlag(e, kCompareFlags);
      throw;
    }

    const double F_tol = file.scenario.switching.F_tol;
    out << fmt::format("scenario   {}\nF_tol      {} N\n", file.name, F_tol);
    out << FormatModelMargin(margin);
    const std::vector<PhaseFriction> friction = AnalysePhaseFriction(file.scenario);
    std::vector<int> no_rest;  // force phases whose residual motion does not come to rest
    for (const PhaseFriction& f : friction) {
      out << fmt::format("friction   phase {} (y_sp = {:.4g} m): {}\n", f.phase, f.y_sp,
                         f.analysis.message);
      if (!ComesToRest(f.analysis.rest)) no_rest.push_back(f.phase);
    }
    out << "\n";
    out << fmt::format(
        "{:<15} {:>11} {:>6} {:>11} {:>11} {:>11} {:>10} {:>11} {:>11} {:>9} {:>9}  {}\n", "policy",
        "back dF [N]", "to-F #", "to-F dF [N]", "floor [N]", "excess [N]", "|v| [m/s]",
        "da [m/s^2]", "jerk [m/s3]", "dead [s]", "cycle [s]", "verdict");
    bool all_ok = true;
    for (const PolicyRun& r : runs) {
      std::string verdict;
      if (r.status != SimulationStatus::kCompleted) {
        verdict = "run failed: " + r.message;
        all_ok = false;
      } else {
        verdict = r.WithinTolerance(F_tol) ? "within F_tol" : "exceeds F_tol";
        if (!r.residual_rests) {
          verdict =
              "no bumpless claim: the residual motion does not come to rest as the model "
              "predicts";
        } else if (!r.model_within_margin) {
          verdict =
              "no bumpless claim: the model is outside the force loop's model-error margin "
              "(model above)";
        } else if (r.switch_back && r.switch_to_force_excess) {
          if (r.switch_back->force_deviation > F_tol) verdict += " (switch back)";
          if (*r.switch_to_force_excess > F_tol) verdict += " (switch to force, above its floor)";
        }
        if (r.all_feasible && !*r.all_feasible) verdict += " (a dead zone was infeasible: capped)";
      }
      const auto cell = [](const std::optional<SwitchPeaks>& p, double SwitchPeaks::*field) {
        return p ? fmt::format("{:.4g}", (*p).*field) : std::string("n/a");
      };
      const auto number = [](const std::optional<double>& x) {
        return x ? fmt::format("{:.4g}", *x) : std::string("n/a");
      };
      const std::string index = r.switch_to_force_excess_index
                                    ? fmt::format("{}", *r.switch_to_force_excess_index)
                                    : std::string("n/a");
      out << fmt::format(
          "{:<15} {:>11} {:>6} {:>11} {:>11} {:>11} {:>10} {:>11} {:>11} {:>9.4f} {:>9.4f}  {}\n",
          r.name, cell(r.switch_back, &SwitchPeaks::force_deviation), index,
          number(r.switch_to_force_excess_peak), number(r.switch_to_force_floor),
          number(r.switch_to_force_excess), cell(r.switch_back, &SwitchPeaks::velocity),
          cell(r.switch_back, &SwitchPeaks::acceleration_jump),
          cell(r.switch_back, &SwitchPeaks::jerk), r.dead_zone, r.cycle_time, verdict);
    }

    if (!flags.json.empty()) {
      nlohmann::ordered_json j;
      j["scenario"] = file.name;
      j["F_tol_N"] = file.scenario.switching.F_tol;
      j["model_margin"] = ToJson(margin);
      j["residual_friction"] = nlohmann::ordered_json::array();
      for (const PhaseFriction& f : friction) {
        nlohmann::ordered_json a;
        a["phase"] = f.phase;
        a["y_sp_m"] = f.y_sp;
        a["rest"] = std::string(ToString(f.analysis.rest));
        a["comes_to_rest"] = ComesToRest(f.analysis.rest);
        a["loop_reaction"] = JsonNumber(f.analysis.c);
        a["felt_coulomb_N"] = JsonNumber(f.analysis.felt_coulomb);
        a["felt_static_N"] = JsonNumber(f.analysis.felt_static);
        a["band_m"] = JsonNumber(f.analysis.band);
        a["cycle_position_m"] = JsonNumber(f.analysis.cycle_position);
        a["cycle_velocity_m_s"] = JsonNumber(f.analysis.cycle_velocity);
        a["cycle_force_N"] = JsonNumber(f.analysis.cycle_force);
        a["message"] = f.analysis.message;
        j["residual_friction"].push_back(std::move(a));
      }
      j["policies"] = nlohmann::ordered_json::array();
      for (const PolicyRun& r : runs) {
        nlohmann::ordered_json p;
        p["policy"] = r.name;
        p["status"] = std::string(ToString(r.status));
        const std::optional<double> worst = r.peak_force_deviation();
        p["peak_force_deviation_N"] = worst ? JsonNumber(*worst) : nullptr;
        p["switch_back"] = ToJson(r.switch_back);  // null when not completed
        p["switch_to_force"] = ToJson(r.switch_to_force);
        // The switch to force that rises most above its hold-ripple floor (switch_floor.h): its
        // index, its own peak, its floor and its excess.
        const auto json = [](const std::optional<double>& x) {
          return x ? JsonNumber(*x) : nlohmann::ordered_json(nullptr);
        };
        p["to_force_switch"] = r.switch_to_force_excess_index
                                   ? nlohmann::ordered_json(*r.switch_to_force_excess_index)
                                   : nlohmann::ordered_json(nullptr);
        p["to_force_switch_peak_N"] = json(r.switch_to_force_excess_peak);
        p["to_force_floor_N"] = json(r.switch_to_force_floor);
        p["to_force_excess_N"] = json(r.switch_to_force_excess);
        p["dead_zone_s"] = JsonNumber(r.dead_zone);
        p["cycle_time_s"] = JsonNumber(r.cycle_time);
        p["move_peak_jerk_m_s3"] = r.status == SimulationStatus::kCompleted
                                       ? JsonNumber(r.move_peak_jerk)
                                       : nlohmann::ordered_json(nullptr);
        p["all_dead_zones_feasible"] =
            r.all_feasible ? nlohmann::ordered_json(*r.all_feasible) : nullptr;
        p["residual_rests"] = r.residual_rests;
        p["model_within_margin"] = r.model_within_margin;
        p["within_F_tol"] = r.WithinTolerance(F_tol);
        j["policies"].push_back(std::move(p));
      }
      WriteFileAtomically(flags.json, j.dump(2) + "\n", file.inputs);
      out << fmt::format("\njson       {}\n", flags.json);
    }
    if (!margin.inside) return Fail(err, "compare: " + margin.message, kExitFailure);
    if (!no_rest.empty()) {  // no bumpless switch can be claimed there (friction above)
      return Fail(err,
                  fmt::format("compare: the residual motion of force phase {} does not come to "
                              "rest (friction above): no bumpless switch can be claimed; "
                              "identify the friction so that the model carries it",
                              fmt::join(no_rest, ", ")),
                  kExitFailure);
    }
    return all_ok ? kExitOk : kExitFailure;
  });
}

}  // namespace

void AddCompareCommand(CLI::App& app, CommandList& commands) {
  auto flags = std::make_shared<CompareFlags>();
  CLI::App* compare = app.add_subcommand(
      "compare", "Run the scenario once per switching policy and compare the switching peaks");
  compare
      ->add_option("FILE", flags->file,
                   "Scenario file (TOML). Default: the built-in default scenario")
      ->type_name("PATH");
  compare
      ->add_option("--json", flags->json,
                   "Also write {\"policies\": [{\"policy\", \"peak_force_deviation_N\", "
                   "\"switch_back\", \"switch_to_force\", \"to_force_switch\", "
                   "\"to_force_switch_peak_N\", \"to_force_floor_N\", "
                   "\"to_force_excess_N\", \"dead_zone_s\", "
                   "\"cycle_time_s\", ...}, ...]} (null peaks for a run that failed)")
      ->option_text("PATH");
  compare
      ->add_option("--tuned-widths", flags->tuned_widths,
                   "Dead-zone widths [s], one per force phase (e.g. from `bumpless tune`), "
                   "run as the policy \"tuned\"")
      ->delimiter(',')
      ->option_text("W1,W2,...");
  AddThreadsOption(*compare, flags->threads, "Policies simulated at once");
  compare->footer(std::string(kCompareFooter) + HoldRippleFloorHelp() + kCompareFooterAfterFloor +
                  kExitStatusHelp);
  commands.push_back({compare, [flags](std::ostream& out, std::ostream& err) {
                        return RunCompare(*flags, out, err);
                      }});
}

}  // namespace bumpless::app
