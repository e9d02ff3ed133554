#include "bumpless/app/verify_command.h"

#include <cmath>
#include <exception>
#include <functional>
#include <iterator>
#include <memory>
#include <string>
#include <vector>

#include <CLI/CLI.hpp>
#include <fmt/format.h>
#include <nlohmann/json.hpp>

#include "bumpless/app/result_json.h"
#include "bumpless/app/atomic_file.h"
#include "bumpless/app/command.h"
#include "bumpless/io/config.h"
#include "bumpless/app/default_boxes.h"
#include "bumpless/io/verification_boxes.h"
#include "bumpless/optim/bounds_under_test.h"
#include "bumpless/optim/simulation_check.h"
#include "bumpless/optim/solvers.h"
#include "bumpless/optim/verifier.h"
#include "bumpless/optim/verifier_friction.h"

namespace bumpless::app {
namespace {

using io::ReadVerificationBoxes;
using io::ReadVerificationBoxesString;
using io::VerificationCase;
using io::VerificationSet;
using nlohmann::ordered_json;

constexpr const char* kDefaultScenarioName = "built-in default scenario";

template <typename... Args>
void Line(fmt::memory_buffer& out, fmt::format_string<Args...> format, Args&&... args) {
  fmt::format_to(std::back_inserter(out), format, std::forward<Args>(args)...);
  out.push_back('\n');
}

std::string_view UnitOf(ResidualComponent c) {
  return c == ResidualComponent::kPosition ? "m" : "m/s";
}
/// The unit of a component's margin as JSON keys spell it ("margin_m", "margin_m_per_s").
std::string KeyUnitOf(ResidualComponent c) {
  return c == ResidualComponent::kPosition ? "m" : "m_per_s";
}
std::string_view NameOf(ResidualComponent c) {
  return c == ResidualComponent::kPosition ? "position" : "velocity";
}

using NamedBound = optim::NamedConvergenceBound;
using optim::NamedFrictionBound;

struct ResidualRow {
  const VerificationCase* c = nullptr;
  const NamedBound* bound = nullptr;
  optim::ConvergenceVerification result;
};

std::string MarginText(const optim::ConvergenceVerification& r) {
  if (r.starts_vacuous == r.starts_total) return "- (no finite T_res claimed)";
  return fmt::format("{:+.3e} {} ({}{})", r.resimulated_margin, UnitOf(r.worst.component),
                     NameOf(r.worst.component), r.tight() ? ", tight" : "");
}

std::string WorstText(const optim::ConvergenceVerification& r) {
  if (r.starts_vacuous == r.starts_total) return "-";
  const optim::ResidualPoint& p = r.worst;
  return fmt::format(
      "k={:.4g} N/m M={:.4g} kg b={:.4g} N s/m y0={:.3e} m v0={:.3e} m/s eps_F={:.3g} N "
      "T={:.4g} s tau={:.4g} s",
      p.load.k, p.load.M, p.load.b, p.x0.y0, p.x0.v0, p.tolerances.eps_F, p.T_bound, p.tau);
}

// The JSON keys the T_res and the friction rows share, in the order both write them.
template <typename Named>
void BoundJson(ordered_json& j, const Named& bound) {
  j["bound"] = bound.name;
  j["corrected"] = bound.corrected;
}
template <typename Verification>
void VerdictJson(ordered_json& j, const Verification& r) {
  j["verdict"] = std::string(optim::ToString(r.verdict));
  j["message"] = r.message;
  // The worst component's margin, the unit in the key (margin_m or margin_m_per_s).
  j["margin_" + KeyUnitOf(r.worst.component)] = JsonNumber(r.resimulated_margin);
}
template <typename Verification>
void ComponentMarginsJson(ordered_json& j, const Verification& r) {
  j["margin_y_m"] = JsonNumber(r.margin_y);
  j["margin_v_m_per_s"] = JsonNumber(r.margin_v);
}
template <typename Point>
void WorstHeadJson(ordered_json& w, const Point& p) {
  w["component"] = std::string(NameOf(p.component));
  w["sign"] = p.sign;
}

ordered_json ResidualJson(const ResidualRow& row) {
  const optim::ConvergenceVerification& r = row.result;
  ordered_json j;
  j["box"] = row.c->box.name;
  j["model"] = std::string(ToString(row.c->model));
  if (const std::optional<optim::Range>& f = row.c->valve_bandwidth) {
    j["valve_bandwidth_Hz"] = ordered_json::array({f->lo, f->hi});
  }
  j["y_sp_m"] = row.c->y_sp;
  j["y_sp_from"] = row.c->y_sp_declared ? "box" : "first force phase";
  BoundJson(j, *row.bound);
  VerdictJson(j, r);
  j["margin_ipopt_" + KeyUnitOf(r.worst.component)] = JsonNumber(r.margin);
  j["margin_envelope_" + KeyUnitOf(r.worst.component)] = JsonNumber(r.envelope_margin);
  ComponentMarginsJson(j, r);
  j["starts_converged"] = r.starts_converged;
  j["starts_total"] = r.starts_total;
  j["starts_vacuous"] = r.starts_vacuous;
  j["status"] = std::string(optim::ToString(r.status));
  j["status_message"] = r.status_message;
  const optim::ResidualPoint& p = r.worst;
  ordered_json w;
  WorstHeadJson(w, p);
  w["k_N_per_m"] = p.load.k;
  w["M_kg"] = p.load.M;
  w["b_N_s_per_m"] = p.load.b;
  w["y0_m"] = p.x0.y0;
  w["v0_m_per_s"] = p.x0.v0;
  w["eps_F_N"] = p.tolerances.eps_F;
  w["eps_y_m"] = p.tolerances.eps_y;
  w["eps_v_m_per_s"] = p.tolerances.eps_v;
  w["T_bound_s"] = JsonNumber(p.T_bound);
  w["tau_s"] = JsonNumber(p.tau);
  ordered_json e = ordered_json::array();
  for (double x : p.e_F.value) e.push_back(x);
  w["e_F_N"] = std::move(e);
  j["worst"] = std::move(w);
  return j;
}

struct FrictionRow {
  const io::FrictionCase* c = nullptr;
  const NamedFrictionBound* bound = nullptr;
  optim::FrictionVerification result;
};

std::string FrictionMarginText(const optim::FrictionVerification& r) {
  return fmt::format("{:+.3e} {} ({})", r.resimulated_margin, UnitOf(r.worst.component),
                     NameOf(r.worst.component));
}

std::string FrictionWorstText(const optim::FrictionVerification& r) {
  const optim::FrictionPoint& p = r.worst;
  return fmt::format(
      "k={:.4g} N/m M={:.4g} kg b={:.4g} N s/m F_C={:.4g} N F_S={:.4g} N y0={:.3e} m "
      "v0={:.3e} m/s T={:.4g} s tau={:.4g} s",
      p.k, p.M, p.b, p.F_C, p.F_S, p.y0, p.v0, p.T_bound, p.tau);
}

ordered_json FrictionJson(const FrictionRow& row) {
  const optim::FrictionVerification& r = row.result;
  const optim::FrictionBox& box = row.c->box;
  ordered_json j;
  j["box"] = box.name;
  BoundJson(j, *row.bound);
  j["F_C_N"] = ordered_json::array({box.F_C.lo, box.F_C.hi});
  j["F_S_minus_F_C_N"] = ordered_json::array({box.static_excess.lo, box.static_excess.hi});
  VerdictJson(j, r);
  ComponentMarginsJson(j, r);
  j["solves_converged"] = r.solves_converged;
  j["solves_polished"] = r.solves_polished;  // of them, by the derivative-free polish
  j["solves"] = r.solves;
  j["starts_total"] = r.starts_total;
  j["seed"] = r.options.seed;
  const optim::FrictionPoint& p = r.worst;
  ordered_json w;
  WorstHeadJson(w, p);
  w.update(ordered_json{{"k_N_per_m", p.k},
                        {"M_kg", p.M},
                        {"b_N_s_per_m", p.b},
                        {"F_C_N", p.F_C},
                        {"F_S_N", p.F_S},
                        {"y0_m", p.y0},
                        {"v0_m_per_s", p.v0},
                        {"T_bound_s", JsonNumber(p.T_bound)},
                        {"tau_s", JsonNumber(p.tau)}});
  j["worst"] = std::move(w);
  return j;
}

constexpr const char* kVerifyDescription =
    "Try to break the analytic bounds (T_res, peak gains) with Ipopt on declared boxes, and "
    "check the analytic dead zone against the nonlinear closed loop";

constexpr const char* kVerifyFooter = R"(
The bench (plant, controllers, F_tol, eps_F) comes from the scenario FILE (as for simulate) or
the built-in default. Boxes (--box, TOML; data/README.md "Verification box files") declare
ranges of k, M, b or zeta, y0, v0, eps_F and the tolerances; M and b default to the residual
model's (sampled or paper). Verdicts: holds (every start converged, margin >= 0), falsified (a
violation confirmed by re-simulation; the margin is the re-simulated one), inconclusive (a
start did not converge). Exit 0 only when every corrected bound holds.
Friction boxes ([[friction_box]]: k, zeta, F_C, F_S - F_C, y0, v0, ...) verify the time-to-rest
bound of the friction analysis (friction.h) the same way; with --mutations also a third of it.
The simulation check's rows: the worst switch-back peak [N], judged against F_tol as it is; then
the switch to force that rises most above its hold-ripple floor
)";
constexpr const char* kVerifyFooterAfterFloor =
    R"(its index among the run's switches (#), its peak, its floor and its excess peak - floor [N],
judged against F_tol (as compare and commission judge it; sub-step maxima of the metrics
window). The JSON also has the largest switch-to-force peak of the run (peak_to_force_N).
)";

struct VerifyFlags {
  std::string file;
  std::string box;
  std::string json;
  int starts = 8;
  std::uint64_t seed = 1;
  int max_iterations = 400;
  bool mutations = false;
  bool no_simulation = false;
};

}  // namespace

// The flags that set the verification's options (verifier.h), by field path.
constexpr FlagOfField kVerifyFlags[] = {{"verify.options.starts", "--starts"},
                                        {"verify.options.max_iterations", "--max-iterations"}};

int RunVerify(const VerifyArgs& args, std::ostream& out, std::ostream& err) {
  try {
    optim::VerificationSetOptions options;
    options.options.starts = args.starts;
    options.options.seed = args.seed;
    options.options.max_iterations = args.max_iterations;
    options.mutations = args.mutations;
    try {
      optim::Validate(options);
    } catch (const FieldError& e) {
      RethrowAtFlag(e, kVerifyFlags);
      throw;
    }
    // 1. Scenario and boxes.
    io::ScenarioFile file;
    if (args.file) {
      file = io::ReadScenarioFile(*args.file);
      io::CheckScenario(file, [](const Scenario& s) { Validate(s); });
    } else {
      file.scenario = DefaultScenario();
      file.name = kDefaultScenarioName;
    }
    const VerificationSet set = args.box
                                    ? ReadVerificationBoxes(*args.box, file.scenario)
                                    : ReadVerificationBoxesString(DefaultVerificationBoxesToml(),
                                                                  kDefaultBoxesName, file.scenario);
    std::vector<std::filesystem::path> inputs = file.inputs;
    inputs.insert(inputs.end(), set.inputs.begin(), set.inputs.end());
    if (args.json) CheckOutputs(std::vector<std::filesystem::path>{*args.json}, inputs);

    // 2. The set (bounds_under_test.h: the bounds, each distinct solve once per box).
    for (const VerificationCase& c : set.residual) options.residual.push_back(c.box);
    for (const io::FrictionCase& c : set.friction) options.friction.push_back({c.box, c.options});
    options.peak_gains = set.peak_gains;
    if (args.simulation && set.simulation) {
      optim::SimulationCheckOptions so;
      so.scenario = file.scenario;
      so.k = set.simulation->k;
      so.zeta = set.simulation->zeta;
      so.models = set.simulation->models;
      options.simulation = std::move(so);
    }
    optim::VerificationSetResult verified = optim::VerifySet(options);
    const std::vector<NamedBound>& bounds = verified.bounds;
    std::vector<ResidualRow> rows;
    for (size_t i = 0; i < verified.residual.size(); ++i) {
      rows.push_back({&set.residual[i % set.residual.size()], &bounds[i / set.residual.size()],
                      std::move(verified.residual[i])});
    }
    const std::vector<NamedFrictionBound>& friction_bounds = verified.friction_bounds;
    std::vector<FrictionRow> friction_rows;
    for (size_t i = 0; i < verified.friction.size(); ++i) {
      friction_rows.push_back({&set.friction[i % set.friction.size()],
                               &friction_bounds[i / set.friction.size()],
                               std::move(verified.friction[i])});
    }
    const std::optional<optim::PeakGainVerification>& kappa = verified.peak_gains;
    const std::vector<optim::SimulationCheckRow>& sim = verified.simulation;

    // 3. Exit status: the corrected bounds only (VerificationSetResult::ok()).
    const bool all_hold = verified.ok();
    const int status = all_hold ? kExitOk : kExitFailure;
    const optim::VerifierOptions& solver = options.options;

    // 4. Report.
    fmt::memory_buffer text;
    Line(text, "scenario   {}", file.name);
    Line(text, "boxes      {}", set.name);
    Line(text, "solver     {} (mumps), {} starts, seed {}, max {} iterations",
         optim::IpoptVersion(), solver.starts, solver.seed, solver.max_iterations);
    for (const NamedBound& b : bounds) {
      Line(text, "");
      Line(text, "T_res bound: {}", b.name);
      Line(text, "{:<18} {:<8} {:<13} {:<34} {:>7}  {}", "box", "model", "verdict", "margin",
           "starts", "worst case");
      for (const ResidualRow& r : rows) {
        if (r.bound != &b) continue;
        Line(text, "{:<18} {:<8} {:<13} {:<34} {:>7}  {}", r.c->box.name, ToString(r.c->model),
             optim::ToString(r.result.verdict), MarginText(r.result),
             fmt::format("{}/{}", r.result.starts_converged, r.result.starts_total),
             WorstText(r.result));
      }
    }
    if (!set.friction.empty()) {
      for (const NamedFrictionBound& b : friction_bounds) {
        Line(text, "");
        Line(text, "friction bound: {}", b.name);
        Line(text, "{:<18} {:<15} {:<13} {:<30} {:>7}  {}", "friction box", "F_C [N]", "verdict",
             "margin", "solves", "worst case");
        for (const FrictionRow& r : friction_rows) {
          if (r.bound != &b) continue;
          const optim::FrictionBox& box = r.c->box;
          Line(text, "{:<18} {:<15} {:<13} {:<30} {:>7}  {}", box.name,
               fmt::format("{:g}..{:g}", box.F_C.lo, box.F_C.hi), optim::ToString(r.result.verdict),
               FrictionMarginText(r.result),
               fmt::format("{}/{}", r.result.solves_converged, r.result.solves),
               FrictionWorstText(r.result));
        }
      }
    }
    if (kappa) {
      const optim::PeakGainPoint& p = kappa->worst;
      Line(text, "");
      Line(text, "peak gains kappa (ComputePeakGains)");
      Line(text, "{:<18} {:<13} {:<26} {:>7}  {}", "box", "verdict", "margin", "starts",
           "worst case");
      Line(text,
           "{:<18} {:<13} {:<26} {:>7}  k={:.4g} N/m t={:.4g} s y={:.3e} m v={:.3e} m/s "
           "e_F={:.3g} N output={:.4g} N bound={:.4g} N",
           set.peak_gains->name, optim::ToString(kappa->verdict),
           fmt::format("{:+.3e} N ({:+.1f} %)", kappa->resimulated_margin,
                       100.0 * kappa->relative_margin),
           fmt::format("{}/{}", kappa->starts_converged, kappa->starts_total), p.k, p.t, p.y, p.v,
           p.e_F, p.output, p.bound);
    }
    if (!sim.empty()) {
      Line(text, "");
      Line(text,
           "simulation check (nonlinear closed loop, analytic dead zone): every switch back by "
           "its peak, every switch to force by its peak above its hold-ripple floor, against "
           "F_tol; to-F #, peak, floor and excess: the switch to force with the largest excess");
      Line(text, "{:>9} {:>5} {:>11} {:<8} {:<18} {:>10} {:>6} {:>10} {:>10} {:>10} {:>9}  {}",
           "k [N/m]", "zeta", "b [N s/m]", "model", "dead zones [s]", "back [N]", "to-F #",
           "to-F [N]", "floor [N]", "excess [N]", "F_tol [N]", "result");
      for (const optim::SimulationCheckRow& r : sim) {
        std::string widths;
        for (double w : r.widths) widths += fmt::format("{}{:.3f}", widths.empty() ? "" : " ", w);
        const std::string result = r.status != SimulationStatus::kCompleted
                                       ? "simulation: " + r.message
                                   : r.within() ? "within"
                                                : "exceeds F_tol";
        const auto peak = [&r](double x) {
          return r.measured ? fmt::format("{:.4f}", x) : std::string("n/a");
        };
        const std::string index =
            r.measured && r.excess_switch >= 0 ? fmt::format("{}", r.excess_switch) : "n/a";
        Line(text,
             "{:>9.4g} {:>5.2f} {:>11.4g} {:<8} {:<18} {:>10} {:>6} {:>10} {:>10} {:>10} {:>9.3g} "
             " {}",
             r.k, r.zeta, r.b, ToString(r.model), widths, peak(r.peak), index,
             peak(r.excess_switch_peak), peak(r.floor_to_force), peak(r.excess_to_force), r.F_tol,
             result);
      }
    }
    Line(text, "");
    Line(text, "result     {}", verified.message);

    if (args.json) {
      ordered_json doc;
      doc["scenario"] = file.name;
      doc["boxes"] = set.name;
      doc["solver"] = optim::IpoptVersion();
      doc["starts"] = solver.starts;
      doc["seed"] = solver.seed;
      doc["max_iterations"] = solver.max_iterations;
      ordered_json tres = ordered_json::array();
      for (const ResidualRow& r : rows) tres.push_back(ResidualJson(r));
      doc["t_res"] = std::move(tres);
      ordered_json friction = ordered_json::array();
      for (const FrictionRow& r : friction_rows) friction.push_back(FrictionJson(r));
      doc["friction"] = std::move(friction);
      if (kappa) {
        ordered_json k;
        k["verdict"] = std::string(optim::ToString(kappa->verdict));
        k["message"] = kappa->message;
        k["margin_N"] = JsonNumber(kappa->resimulated_margin);
        k["relative_margin"] = JsonNumber(kappa->relative_margin);
        k["margin_ipopt_N"] = JsonNumber(kappa->margin);
        k["starts_converged"] = kappa->starts_converged;
        k["starts_total"] = kappa->starts_total;
        k["status"] = std::string(optim::ToString(kappa->status));
        k["status_message"] = kappa->status_message;
        const optim::PeakGainPoint& p = kappa->worst;
        k["worst"] = {{"k_N_per_m", p.k},
                      {"t_s", p.t},
                      {"y_m", p.y},
                      {"v_m_per_s", p.v},
                      {"e_F_N", p.e_F},
                      {"output_N", p.output},
                      {"bound_N", p.bound},
                      {"kappa_y_N_per_m", p.kappa.kappa_y},
                      {"kappa_v_N_s_per_m", p.kappa.kappa_v},
                      {"kappa_F", p.kappa.kappa_F}};
        doc["peak_gains"] = std::move(k);
      }
      ordered_json s = ordered_json::array();
      for (const optim::SimulationCheckRow& r : sim) {
        ordered_json j;
        j["k_N_per_m"] = r.k;
        j["zeta"] = r.zeta;
        j["b_N_s_per_m"] = r.b;
        j["model"] = std::string(ToString(r.model));
        j["status"] = std::string(ToString(r.status));
        ordered_json w = ordered_json::array();
        for (double x : r.widths) w.push_back(JsonNumber(x));
        j["dead_zones_s"] = std::move(w);
        j["peak_N"] = r.measured ? JsonNumber(r.peak) : ordered_json(nullptr);
        j["peak_to_force_N"] = r.measured ? JsonNumber(r.peak_to_force) : ordered_json(nullptr);
        // The switch to force that rises most above its hold-ripple floor (core/switch_floor.h):
        // its index, peak, floor and excess.
        j["to_force_switch"] = r.measured && r.excess_switch >= 0 ? ordered_json(r.excess_switch)
                                                                  : ordered_json(nullptr);
        j["to_force_switch_peak_N"] =
            r.measured ? JsonNumber(r.excess_switch_peak) : ordered_json(nullptr);
        j["floor_to_force_N"] = r.measured ? JsonNumber(r.floor_to_force) : ordered_json(nullptr);
        j["excess_to_force_N"] = r.measured ? JsonNumber(r.excess_to_force) : ordered_json(nullptr);
        j["F_tol_N"] = r.F_tol;
        j["within"] = r.within();
        s.push_back(std::move(j));
      }
      doc["simulation_check"] = std::move(s);
      doc["all_corrected_bounds_hold"] = all_hold;
      try {
        WriteFileAtomically(*args.json, doc.dump(2) + "\n", inputs);
      } catch (const OutputError& e) {
        out << fmt::to_string(text);
        return Fail(err, e.what(), ExitStatusOf(e));
      }
    }
    out << fmt::to_string(text);
    return status;
  } catch (const io::ConfigError& e) {
    return Fail(err, e.what(), kExitBadInput);
  } catch (const OutputError& e) {
    return Fail(err, e.what(), ExitStatusOf(e));
  } catch (const std::invalid_argument& e) {
    return Fail(err, std::string("verify: ") + e.what(), kExitBadInput);
  } catch (const std::exception& e) {
    return Fail(err, std::string("verify: ") + e.what(), kExitFailure);
  }
}

void AddVerifyCommand(CLI::App& app, CommandList& commands) {
  auto flags = std::make_shared<VerifyFlags>();
  CLI::App* verify = app.add_subcommand("verify", kVerifyDescription);
  verify
      ->add_option("FILE", flags->file,
                   "Scenario file (TOML) giving the bench. Default: the built-in default "
                   "scenario")
      ->type_name("PATH");
  verify
      ->add_option("--box", flags->box,
                   "Verification boxes (TOML). Default: the built-in copy of "
                   "data/verification/boxes.toml")
      ->option_text("PATH");
  verify
      ->add_option("--starts", flags->starts,
                   "Multi-start initial points per verification (default 8)")
      ->option_text("N");
  AddSeedOption(*verify, flags->seed, "Seed of the initial points, in [0, 2^64) (default 1)");
  verify
      ->add_option("--max-iterations", flags->max_iterations,
                   "Ipopt iteration limit per sub-problem (default 400)")
      ->option_text("N");
  verify->add_flag("--mutations", flags->mutations,
                   "Also verify deliberately wrong bounds (the paper's printed case-1 formula, "
                   "the closed form / 1.5); expected: falsified; not part of the exit status");
  verify->add_flag("--no-simulation", flags->no_simulation, "Skip the simulation check");
  verify
      ->add_option("--json", flags->json,
                   "Also write every result with all coordinates as JSON (SI units)")
      ->option_text("PATH");
  verify->footer(std::string(kVerifyFooter) + HoldRippleFloorHelp() + kVerifyFooterAfterFloor +
                 kExitStatusHelp);
  commands.push_back({verify, [flags](std::ostream& out, std::ostream& err) {
                        VerifyArgs args;
                        if (!flags->file.empty()) args.file = flags->file;
                        if (!flags->box.empty()) args.box = flags->box;
                        if (!flags->json.empty()) args.json = flags->json;
                        args.starts = flags->starts;
                        args.seed = flags->seed;
                        args.max_iterations = flags->max_iterations;
                        args.mutations = flags->mutations;
                        args.simulation = !flags->no_simulation;
                        return RunVerify(args, out, err);
                      }});
}

}  // namespace bumpless::app
