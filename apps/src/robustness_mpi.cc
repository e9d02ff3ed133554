// DistributedRun over MPI (robustness_mpi.h).
//
// The calls go to the profiling entry points PMPI_* of the MPI standard, which every MPI
// library exports: the sequential MUMPS that Ipopt links (libdmumps_seq) exports stubs of
// MPI_Init, MPI_Comm_rank and MPI_Finalize, which come before libmpi in the program's lookup
// order and made a 2-rank run call the stub MPI_Init and the real MPI_Comm_size ("called before
// MPI_INIT"). No PMPI_ stub exists in it.
#include "robustness_mpi.h"

#include <mpi.h>

#include <cstdint>
#include <cstdlib>
#include <cstring>
#include <exception>
#include <stdexcept>
#include <utility>

namespace bumpless::app {
namespace {

bool LaunchedByMpirun() {
  return std::getenv("OMPI_COMM_WORLD_SIZE") != nullptr || std::getenv("PMI_SIZE") != nullptr ||
         std::getenv("PMIX_RANK") != nullptr;
}

// A sample as 8-byte words: index, seed, status, control delay, the parameters, the peaks.
void Pack(const optim::RobustnessSample& s, std::vector<unsigned char>& out) {
  const auto word = [&out](const void* p) {
    const auto* b = static_cast<const unsigned char*>(p);
    out.insert(out.end(), b, b + 8);
  };
  const std::uint64_t index = s.index, status = static_cast<std::uint64_t>(s.status),
                      delay = static_cast<std::uint64_t>(s.control_delay);
  word(&index);
  word(&s.seed);
  word(&status);
  word(&delay);
  for (const double& x : s.parameters) word(&x);
  for (const double& x : s.peaks) word(&x);
}

optim::RobustnessSample Unpack(const unsigned char* p, std::size_t parameters, std::size_t peaks) {
  const auto word = [&p](void* to) {
    std::memcpy(to, p, 8);
    p += 8;
  };
  optim::RobustnessSample s;
  std::uint64_t index = 0, status = 0, delay = 0;
  word(&index);
  word(&s.seed);
  word(&status);
  word(&delay);
  s.index = static_cast<std::size_t>(index);
  s.status = static_cast<SimulationStatus>(status);
  s.control_delay = static_cast<int>(delay);
  s.parameters.resize(parameters);
  for (double& x : s.parameters) word(&x);
  s.peaks.resize(peaks);
  for (double& x : s.peaks) word(&x);
  return s;
}

}  // namespace

DistributedRun DistributedRun::Begin() {
  DistributedRun run;
  int already = 0;
  PMPI_Initialized(&already);
  if (!already && LaunchedByMpirun()) {
    PMPI_Init(nullptr, nullptr);
    run.initialised_ = true;
  }
  if (run.initialised_ || already) {
    PMPI_Comm_rank(MPI_COMM_WORLD, &run.rank_);
    PMPI_Comm_size(MPI_COMM_WORLD, &run.size_);
  }
  return run;
}

DistributedRun::~DistributedRun() {
  if (initialised_) PMPI_Finalize();
}

std::vector<optim::RobustWidth> DistributedRun::RobustDeadZone(
    const optim::RobustnessOptions& o, optim::RobustDeadZoneOptions r) const {
  if (size_ == 1) return optim::RobustDeadZone(o, r);
  const optim::SampleSlice slice = optim::SliceOfSamples(o.samples, rank_, size_);
  r.begin = slice.begin;
  r.end = slice.end;
  r.sum = [](std::size_t mine) {
    const auto local = static_cast<std::uint64_t>(mine);
    std::uint64_t total = 0;
    PMPI_Allreduce(&local, &total, 1, MPI_UINT64_T, MPI_SUM, MPI_COMM_WORLD);
    return static_cast<std::size_t>(total);
  };
  return optim::RobustDeadZone(o, r);
}

std::optional<std::vector<optim::RobustnessSample>> DistributedRun::RunSamples(
    const optim::RobustnessOptions& o) const {
  if (size_ == 1) return optim::RunRobustnessSamples(o, 0, o.samples);
  const optim::SampleSlice slice = optim::SliceOfSamples(o.samples, rank_, size_);
  std::vector<unsigned char> mine;
  std::exception_ptr error;
  try {
    for (const optim::RobustnessSample& s :
         optim::RunRobustnessSamples(o, slice.begin, slice.end)) {
      Pack(s, mine);
    }
  } catch (...) {
    error = std::current_exception();
  }
  int failed = error ? 1 : 0, any_failed = 0;
  PMPI_Allreduce(&failed, &any_failed, 1, MPI_INT, MPI_MAX, MPI_COMM_WORLD);
  if (error) std::rethrow_exception(error);
  if (any_failed) throw std::runtime_error("robustness: another MPI rank failed");

  const int bytes = static_cast<int>(mine.size());
  std::vector<int> counts(static_cast<std::size_t>(size_)), offsets(counts.size());
  PMPI_Gather(&bytes, 1, MPI_INT, counts.data(), 1, MPI_INT, 0, MPI_COMM_WORLD);
  std::vector<unsigned char> all;
  if (root()) {
    std::size_t total = 0;
    for (std::size_t r = 0; r < counts.size(); ++r) {
      offsets[r] = static_cast<int>(total);
      total += static_cast<std::size_t>(counts[r]);
    }
    all.resize(total);
  }
  PMPI_Gatherv(mine.data(), bytes, MPI_BYTE, all.data(), counts.data(), offsets.data(), MPI_BYTE, 0,
               MPI_COMM_WORLD);
  if (!root()) return std::nullopt;
  const std::size_t parameters = optim::SampledParameterNames(o).size();
  const std::size_t peaks = optim::StudiedSwitches(o.scenario).size();
  const std::size_t record = 8 * (4 + parameters + peaks);
  std::vector<optim::RobustnessSample> samples;
  samples.reserve(o.samples);
  for (std::size_t at = 0; at + record <= all.size(); at += record) {
    samples.push_back(Unpack(all.data() + at, parameters, peaks));
  }
  return samples;
}

}  // namespace bumpless::app
