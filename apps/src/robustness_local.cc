// DistributedRun without MPI (robustness_mpi.h): one rank runs every sample.
#include <utility>

#include "robustness_mpi.h"

namespace bumpless::app {

DistributedRun DistributedRun::Begin() {
  return DistributedRun();
}

DistributedRun::~DistributedRun() = default;

std::optional<std::vector<optim::RobustnessSample>> DistributedRun::RunSamples(
    const optim::RobustnessOptions& o) const {
  return optim::RunRobustnessSamples(o, 0, o.samples);
}

std::vector<optim::RobustWidth> DistributedRun::RobustDeadZone(
    const optim::RobustnessOptions& o, optim::RobustDeadZoneOptions r) const {
  return optim::RobustDeadZone(o, r);
}

}  // namespace bumpless::app
