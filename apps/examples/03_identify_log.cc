// 03_identify_log: estimate the load stiffness k, damping b, Coulomb friction F_C and the
// valve/interface gain ra of a rig from a recorded run, with 95 % confidence intervals, by
// multiple shooting (the model simulated from the logged valve command u over short segments,
// fitted to the logged position and pressures: what `bumpless identify` does by default). The
// log is a CSV file whose header names every column with its unit ("y [m]", "p1 [bar]", ...:
// data/README.md).
//
// Run: ./03_identify_log path/to/log.csv      (e.g. data/logs/rig.csv of the repository)
#include <cstdio>
#include <exception>
#include <string>

#include "bumpless/core/params.h"
#include "bumpless/identification/identify.h"
#include "bumpless/io/log_reader.h"

namespace id = bumpless::identification;

int main(int argc, char** argv) {
  if (argc != 2) {
    std::fprintf(stderr, "usage: %s LOG.csv\n", argv[0]);
    return 2;
  }
  try {
    // The reader converts every column to SI and checks time, sampling and finiteness; a bad
    // file is an id::LogError naming the file and line.
    const id::Log log = bumpless::io::ReadTextLog(argv[1]);

    // The request `bumpless identify` makes by default: multiple shooting on the default bench,
    // k, b, F_C, ra free (id::DefaultShootingFree()). Static friction is not excited enough to
    // be told apart from Coulomb friction by a commissioning log, so the plan ties F_S = F_C
    // (unless F_S is free or fixed); bounds, the window check and the verdict as the CLI's.
    id::IdentifyOptions options;
    options.method = id::IdentifyMethod::kShooting;
    options.bench = bumpless::DefaultPlant();  // the bench (S, M, V0, ...) and start values
    const id::Identification identification = id::Identify(log, options);
    const id::IdentificationResult& result = identification.result;

    std::printf("%s: %zu samples, dt = %g s\n%s", log.source.c_str(), log.size(), log.dt,
                result.BriefReport().c_str());
    // Trust only a converged estimate with every parameter identified and inside its bounds.
    if (result.status != id::IdentificationStatus::kConverged) return 1;
    for (const id::ParameterEstimate& p : result.parameters) {
      if (p.free && (p.at_bound || !p.identifiable)) return 1;
    }
    return 0;
  } catch (const std::exception& e) {
    std::fprintf(stderr, "%s\n", e.what());
    return 2;
  }
}
