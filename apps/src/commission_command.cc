// `bumpless commission [FILE] [--log LOG] [log mapping flags] [--out DIR] [--seed N] [--quiet]
// [--tune-gains] [--timestamp TEXT] [--threads N]`; the log mapping flags (--skip, --no-header,
// --delimiter, --map, --mat-var, --mat-matrix, --dt, --max-log-mib) are identify's (log_flags.h).
// Identify, tune, verify, simulate, compare, report (commission.h).
#include <unistd.h>

#include <array>
#include <cstdint>
#include <exception>
#include <filesystem>
#include <memory>
#include <optional>
#include <string>
#include <system_error>
#include <vector>

#include <CLI/CLI.hpp>
#include <fmt/format.h>

#include "bumpless/app/atomic_file.h"
#include "bumpless/app/command.h"
#include "bumpless/app/commission.h"
#include "bumpless/app/commission_report.h"
#include "bumpless/app/log_flags.h"
#include "bumpless/core/thread_pool.h"
#include "bumpless/io/config.h"

namespace bumpless::app {
namespace {

using namespace commissioning;  // steps, progress events, the run

constexpr const char* kCommissionDescription =
    "Commission the rig from a recorded run: identify the load, tune the dead zones, verify "
    "the bounds, simulate the program, write a report";

constexpr const char* kCommissionFooter = R"(
Steps: identify (multiple shooting on the log; [commission] free, default k, b, F_C, ra, F_S
tied to F_C; the bench supplies the rest), tune (minimal dead zones for the identified load;
with --tune-gains also c1, c2, c3, K_f), verify (until the Ipopt verifier lands: a simulation
check of the switch-back peaks against F_tol at k_hat x verify_stiffness_factors), simulate
(the program with analytic switching, sampled residual model, on the identified plant),
compare (every switching policy). A failed step stops the job; the report says which.
With --robust-target P ([commission] robust_target, robust_samples, robust_confidence), step
2 also draws --robust-samples rigs from the identified estimates' covariance (seeded with
--seed, sample i from (seed, i)), runs them under the policy steps 3 to 5 verify (analytic, or
re-initialised where the friction needs it) and reports, in the report's robustness section,
P(peak > F_tol) per switch with its Wilson interval, the worst cases with their parameters, and
the robust dead zone per force phase (the shortest width whose interval's upper end is <= P)
next to the analytic and minimal widths. Where a robust width is found, verify, simulate and
compare use it (policy supplied; a phase without one keeps the policy's width on the
identified load, and the report says which and why). Ctrl-C stops the study.
The servo-valve is the bench's [plant] valve; with spool dynamics, valve_bandwidth (and
valve_damping) may be free in [commission] free. The summary line "valve" and the report say
which valve constants were identified from the log and which were assumed from the bench.

Outputs, in DIR (created if missing), written only once all three are ready:
  report.html  self-contained report (specification summary, bench, identification, tuning,
               verification, simulated program, policy comparison, provenance)
  report.json  every number of the report
  run.csv      the simulated program's time series
Specification ([commission] table of FILE): every switch-back peak <= switching.F_tol,
every position-to-force peak <= switching.F_tol above its hold-ripple floor
)";
constexpr const char* kCommissionFooterAfterFloor =
    R"((what a command held over Ts leaves while the program's sine accelerates the load; the
pipeline runs the bench's force law: [controller] sampled_force_law, true by default, false
kept and noted in the identify step),
max |y - y_d| over the position phases <= position_max_error (default 0.5 mm), RMS of F - F_d
of every force phase <= force_rms_error (default 5 N), no bound falsified by the verification.
Exit status 0 means every step ran and the specification is met; 1 that a step failed or the
specification is not met (the report is written in both cases).
)";

constexpr const char* kCommissionLogsHelp = R"(
Logs (--log). A CSV / text log whose header row names the columns "name [unit]" (t, u, y and
p1, p2 or F, in the units `bumpless identify --help` lists) is read as is, e.g. the CSV that
`bumpless simulate` writes. Other logs take the flags of `bumpless identify`, with the same
meaning:
)";

struct CommissionFlags {
  std::string file;
  std::string log = kDefaultCommissioningLog;
  CLI::Option* log_option = nullptr;
  std::string out = kDefaultCommissioningDir;
  std::uint64_t seed = 1;
  LogFlags log_flags;  // the log's mapping, as `bumpless identify` takes it
  bool quiet = false;
  bool tune_gains = false;
  std::string timestamp;
  CLI::Option* timestamp_option = nullptr;
  int threads = 2;
  std::optional<double> robust_target;
  std::optional<std::size_t> robust_samples;
};

/// The command line the report records: every option with its value, defaults included, but
/// --threads, which changes no result (reruns on other thread counts give identical bytes).
std::string CommandLine(const CommissionOptions& o, const LogFlags& log_flags) {
  std::string line = "bumpless commission";
  if (o.file) line += " " + o.file->string();
  line += " --log " + o.log.string() + LogFlagsCommandLine(log_flags) + " --out " +
          o.out_dir.string() + fmt::format(" --seed {}", o.seed);
  if (o.tune_gains) line += " --tune-gains";
  if (o.robust_target) line += fmt::format(" --robust-target {}", *o.robust_target);
  if (o.robust_samples) line += fmt::format(" --robust-samples {}", *o.robust_samples);
  if (o.quiet) line += " --quiet";
  if (o.timestamp) line += " --timestamp '" + *o.timestamp + "'";
  return line;
}

int RunCommission(const CommissionOptions& options, const LogFlags& log_flags, std::ostream& out,
                  std::ostream& err) {
  // 1. Inputs: nothing runs and nothing is written unless both are good.
  CommissionInputs inputs;
  try {
    inputs = LoadCommissionInputs(options);
  } catch (const io::ConfigError& e) {
    return Fail(err, e.what(), kExitBadInput);
  } catch (const identification::LogError& e) {
    return Fail(err, e.what(), kExitBadInput);
  } catch (const std::exception& e) {
    return Fail(err, std::string("commission: ") + e.what(), kExitBadInput);
  }

  // 2. The output directory and files, before any work.
  try {
    PrepareReportDirectory(options.out_dir, inputs.paths(), "--out");
  } catch (const OutputError& e) {
    return Fail(err, e.what(), ExitStatusOf(e));
  } catch (const std::invalid_argument& e) {
    return Fail(err, e.what(), kExitBadInput);
  }

  // 3. The pipeline, with progress on a terminal.
  const bool show_progress = !options.quiet && ::isatty(2) == 1;
  CommissionProgress progress;
  if (show_progress) {
    progress = [&err](const ProgressEvent& e) {
      const int index = static_cast<int>(e.step) + 1;
      if (!e.finished) {
        err << fmt::format("[{}/{}] {} ... (typically {:.0f} s)\n", index, kCommissionStepCount,
                           ToString(e.step), e.estimate);
      } else {
        err << fmt::format("[{}/{}] {} {} in {:.1f} s\n", index, kCommissionStepCount,
                           ToString(e.step), ToString(e.state), e.elapsed);
      }
      err.flush();
    };
  }
  const CommissionRecord record =
      RunCommissioningOn(options, std::move(inputs), commissioning::DefaultVerifier(), progress);
  const commissioning::CommissionRun& run = record.run;

  // 4. The report, in memory, then all three files.
  try {
    WriteCommissionReport(record, CommandLine(options, log_flags));
  } catch (const ReportError& e) {
    return Fail(err, std::string("commission: ") + e.what(), kExitFailure);
  } catch (const OutputError& e) {
    return Fail(err, e.what(), ExitStatusOf(e));
  }

  const bool passed = run.ok();
  out << fmt::format("verdict    {}\n", passed ? "PASS" : "FAIL");
  for (const StepOutcome& s : run.steps) {
    out << fmt::format("{:<10} {}{}{}\n", ToString(s.step), ToString(s.state),
                       s.message.empty() ? "" : ": ", s.message);
  }
  out << fmt::format("valve      {}\n", run.valve.Describe());
  out << fmt::format("report     {}\n", ReportFiles(options.out_dir)[0].string());
  if (const auto failed = run.failed_step()) {
    for (const StepOutcome& s : run.steps) {
      if (s.step == *failed) {
        return Fail(err,
                    fmt::format("commission: step \"{}\" failed: {}", ToString(s.step), s.message),
                    kExitFailure);
      }
    }
  }
  if (!passed) {
    return Fail(err, fmt::format("commission: {} (the report's summary)", run.message()),
                kExitFailure);
  }
  return kExitOk;
}

}  // namespace

void AddCommissionCommand(CLI::App& app, CommandList& commands) {
  auto flags = std::make_shared<CommissionFlags>();
  CLI::App* commission = app.add_subcommand("commission", kCommissionDescription);
  commission
      ->add_option("FILE", flags->file,
                   "Bench/scenario file (TOML) with an optional [commission] table. "
                   "Default: the built-in default bench and program")
      ->type_name("PATH");
  flags->log_option =
      commission
          ->add_option("--log", flags->log,
                       std::string("Recorded run: CSV / text log with 't [s]', 'u [V]', 'y [m]' "
                                   "and 'p1 [Pa]', 'p2 [Pa]' or 'F [N]', a raw export with --map, "
                                   "or a MAT file (below). Default: ") +
                           kDefaultCommissioningLog +
                           " (here, else the installed copy, else the source tree's)")
          ->option_text("LOG");
  commission
      ->add_option("--out", flags->out,
                   std::string("Output directory (created if missing). Default: ") +
                       kDefaultCommissioningDir + "/")
      ->option_text("DIR");
  AddLogFlags(*commission, flags->log_flags);
  AddSeedOption(*commission, flags->seed,
                "Seed of the tuner (NLopt, multi-start), in [0, 2^64). Default: 1");
  commission->add_flag("--quiet", flags->quiet, "No progress display on stderr");
  commission->add_flag("--tune-gains", flags->tune_gains,
                       "Tune c1, c2, c3, K_f jointly with the dead zones (slower)");
  commission
      ->add_option("--robust-target", flags->robust_target,
                   "Also study the robustness (issue 18): draw the rig from the identified "
                   "estimates' covariance and find the robust dead zone, P(switch-back peak > "
                   "F_tol) <= P per force phase, in ]0, 1[ (0: none; over [commission] "
                   "robust_target)")
      ->check(CLI::Range(0.0, 1.0))
      ->option_text("P");
  commission
      ->add_option("--robust-samples", flags->robust_samples,
                   "Rigs drawn for the robustness study (default 200; over [commission] "
                   "robust_samples)")
      ->check(CLI::PositiveNumber)
      ->option_text("N");
  flags->timestamp_option =
      commission
          ->add_option("--timestamp", flags->timestamp,
                       "Text printed as the report's timestamp (none by default: reruns give "
                       "identical bytes)")
          ->option_text("TEXT");
  commission
      ->add_option("--threads", flags->threads,
                   "Threads of the tuner, the verifier's simulation checks and compare "
                   "(default 2; at most " +
                       std::to_string(kMaxThreadsPerCore) +
                       " per core; results do not depend on it)")
      ->check(CLI::Range(1, MaxThreads()))
      ->option_text("N");
  commission->footer(std::string(kCommissionFooter) + HoldRippleFloorHelp() +
                     kCommissionFooterAfterFloor + kCommissionLogsHelp + kLogFlagsHelp +
                     kExitStatusHelp);
  commands.push_back({commission, [flags](std::ostream& out, std::ostream& err) {
                        CommissionOptions o;
                        if (!flags->file.empty()) o.file = flags->file;
                        o.log = flags->log;
                        if (flags->log_option->count() == 0) {
                          std::vector<std::filesystem::path> tried;
                          o.log = FindDefaultCommissioningLog(&tried);
                          if (o.log.empty()) {
                            std::string places;
                            for (const auto& p : tried) {
                              places += (places.empty() ? "" : ", ") + p.string();
                            }
                            return Fail(err,
                                        fmt::format("{}: the default commissioning log is not "
                                                    "found (looked at {}); give --log LOG",
                                                    kDefaultCommissioningLog, places),
                                        kExitBadInput);
                          }
                        }
                        try {
                          o.log_mapping = LogMappingOf(flags->log_flags);
                        } catch (const io::ConfigError& e) {
                          return Fail(err, e.what(), kExitBadInput);
                        }
                        o.out_dir = flags->out;
                        o.seed = flags->seed;
                        o.quiet = flags->quiet;
                        o.tune_gains = flags->tune_gains;
                        o.threads = flags->threads;
                        o.robust_target = flags->robust_target;
                        o.robust_samples = flags->robust_samples;
                        if (flags->timestamp_option->count() > 0) o.timestamp = flags->timestamp;
                        return RunCommission(o, flags->log_flags, out, err);
                      }});
}

}  // namespace bumpless::app
