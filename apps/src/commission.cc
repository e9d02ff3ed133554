#include "bumpless/app/commission.h"

#include <filesystem>
#include <stdexcept>
#include <string>
#include <system_error>
#include <string_view>
#include <utility>
#include <vector>

#include <fmt/format.h>

#include "bumpless/app/atomic_file.h"
#include "bumpless/app/commission_report.h"
#include "bumpless/app/sha256.h"
#include "bumpless/core/validation.h"
#include "bumpless/io/log_mapping.h"

namespace bumpless::app {
namespace {

namespace id = identification;

constexpr const char* kDefaultBenchName = "built-in default bench";

}  // namespace

CommissionInputs LoadCommissionInputs(const CommissionOptions& options) {
  CommissionInputs in;
  if (options.file) {
    in.bench = io::ReadScenarioFile(*options.file);
  } else {
    in.bench.scenario = DefaultScenario();
    in.bench.name = kDefaultBenchName;
  }
  io::CheckScenario(in.bench, [](const Scenario& s) { Validate(s); });
  // [commission]: the library's checks (free names, duplicates, F_S >= F_C of the start
  // values), at the key that set the field ("commission.free[1]: what").
  io::CheckScenario(in.bench, [&](const Scenario& s) {
    commissioning::Validate(in.bench.commission, s, "commission");
  });
  for (std::size_t i = 0; i < in.bench.inputs.size(); ++i) {
    const std::filesystem::path& f = in.bench.inputs[i];
    in.files.push_back({i == 0 ? "bench" : "bench include", f, Sha256OfFile(f)});
  }

  in.log = io::ReadMappedLog(options.log.string(), options.log_mapping);
  // Step 1's own log checks (channels, samples), before the job: a log it cannot use exits 2.
  id::RequireLog(in.log, commissioning::PlanStepOne(in.bench.scenario, in.bench.commission));
  in.files.push_back({"log", options.log, Sha256OfFile(options.log)});
  return in;
}

std::vector<std::filesystem::path> CommissionInputs::paths() const {
  std::vector<std::filesystem::path> out;
  for (const InputFile& f : files) out.push_back(f.path);
  return out;
}

commissioning::CommissioningOptions CommissioningOptionsFor(const CommissionOptions& options,
                                                            const CommissionInputs& inputs) {
  commissioning::CommissioningOptions o;
  o.bench = inputs.bench.scenario;
  o.settings = inputs.bench.commission;
  if (options.robust_target) o.settings.robust_target = *options.robust_target;
  if (options.robust_samples) o.settings.robust_samples = *options.robust_samples;
  o.seed = options.seed;
  o.tune_gains = options.tune_gains;
  o.threads = options.threads;
  return o;
}

CommissionRecord RunCommissioningOn(const CommissionOptions& options, CommissionInputs inputs,
                                    const commissioning::Verifier& verifier,
                                    const commissioning::CommissionProgress& progress,
                                    std::stop_token stop) {
  CommissionRecord record{options, std::move(inputs), {}};
  commissioning::CommissioningOptions o = CommissioningOptionsFor(options, record.inputs);
  o.stop = std::move(stop);
  record.run = commissioning::RunCommissioning(o, record.inputs.log, verifier, progress);
  return record;
}

std::array<std::filesystem::path, 3> ReportFiles(const std::filesystem::path& dir) {
  return {dir / kReportHtmlName, dir / kReportJsonName, dir / kRunCsvName};
}

void PrepareReportDirectory(const std::filesystem::path& dir,
                            std::span<const std::filesystem::path> inputs,
                            std::string_view option) {
  if (dir.empty()) throw std::invalid_argument(fmt::format("{}: an empty directory name", option));
  std::error_code ec;
  if (std::filesystem::exists(dir, ec) && !std::filesystem::is_directory(dir, ec)) {
    throw std::invalid_argument(fmt::format("{}: {}: not a directory", dir.string(), option));
  }
  // Created now, so that the targets are checked for writability in it before the job.
  std::filesystem::create_directories(dir, ec);
  if (ec) {
    throw std::invalid_argument(
        fmt::format("{}: {}: cannot create the directory: {}", dir.string(), option, ec.message()));
  }
  const std::array<std::filesystem::path, 3> targets = ReportFiles(dir);
  CheckOutputs(targets, inputs);
}

void WriteCommissionReport(const CommissionRecord& record, const std::string& command) {
  const std::array<std::filesystem::path, 3> targets = ReportFiles(record.options.out_dir);
  std::vector<OutputFile> files;
  try {
    const ReportData data = BuildReportData(record, command);
    files.push_back({targets[0], RenderReportHtml(data, record)});
    files.push_back({targets[1], RenderReportJson(data)});
    files.push_back({targets[2], FormatRunCsv(record.run)});
  } catch (const std::exception& e) {
    throw ReportError(std::string("cannot build the report: ") + e.what());
  }
  WriteFilesAtomically(files, record.inputs.paths());
}

std::filesystem::path FindDefaultCommissioningLog(std::vector<std::filesystem::path>* tried) {
  namespace fs = std::filesystem;
  std::vector<fs::path> places{fs::path(kDefaultCommissioningLog)};
  std::error_code ec;
  const fs::path exe = fs::read_symlink("/proc/self/exe", ec);
  if (!ec && exe.has_parent_path()) {
    places.push_back(exe.parent_path() / ".." / BUMPLESS_INSTALL_DATADIR / "bumpless" / "logs" /
                     fs::path(kDefaultCommissioningLog).filename());
  }
  places.push_back(fs::path(BUMPLESS_SOURCE_DIR) / kDefaultCommissioningLog);
  if (tried != nullptr) *tried = places;
  for (const fs::path& p : places) {
    if (fs::is_regular_file(p, ec)) return p.lexically_normal();
  }
  return {};
}

}  // namespace bumpless::app
