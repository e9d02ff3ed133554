#include "bumpless/io/log_reader.h"
#include "bumpless/app/commission.h"

#include <stdexcept>
#include <string>
#include <string_view>
#include <utility>

#include <fmt/format.h>

#include "bumpless/app/sha256.h"
#include "bumpless/core/validation.h"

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
  const id::ShootingOptions shooting =
      commissioning::ShootingOptionsFor(in.bench.scenario, in.bench.commission);
  for (std::size_t i = 0; i < in.bench.inputs.size(); ++i) {
    const std::filesystem::path& f = in.bench.inputs[i];
    in.files.push_back({i == 0 ? "bench" : "bench include", f, Sha256OfFile(f)});
  }

  io::LogReadOptions log_options;
  log_options.max_bytes = options.max_log_bytes;
  log_options.max_bytes_name = "--max-log-mib";
  in.log = io::ReadTextLog(options.log.string(), log_options);
  if (!in.log.has_pressures() && !in.log.has_force()) {
    throw id::LogError(in.log.source +
                       ": missing required column 'F' (or both 'p1' and 'p2') for identification");
  }
  id::RequireSamples(
      in.log, commissioning::RequiredSamples(shooting),
      fmt::format("multiple shooting with {} free parameters", shooting.free.size()));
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
  o.seed = options.seed;
  o.tune_gains = options.tune_gains;
  o.threads = options.threads;
  return o;
}

CommissionRecord RunCommissioningOn(const CommissionOptions& options, CommissionInputs inputs,
                                    const commissioning::Verifier& verifier,
                                    const commissioning::CommissionProgress& progress) {
  CommissionRecord record{options, std::move(inputs), {}};
  record.run = commissioning::RunCommissioning(CommissioningOptionsFor(options, record.inputs),
                                               record.inputs.log, verifier, progress);
  return record;
}

}  // namespace bumpless::app
