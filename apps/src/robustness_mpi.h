// The samples of `bumpless robustness` over MPI ranks (issue 18, deliver 3). Built with
// BUMPLESS_MPI (CMake found MPI), the MPI calls are in the module bumpless_mpi_transport.so
// (mpi_transport.h), loaded only under mpirun (issue 15: no other command maps Open MPI). Under
// mpirun (OMPI_COMM_WORLD_SIZE, PMI_SIZE or PMIX_RANK set) rank r of
// N runs the samples optim::SliceOfSamples(n, r, N) = [r n / N, (r + 1) n / N) on its own
// threads (the split is the library's; this file is the transport), and rank 0 gathers them in
// index order (each sample seeded from (seed, index): the same samples as a threaded run, byte
// for byte). Without MPI, or outside mpirun, one rank runs them all.
#pragma once

#include <optional>
#include <utility>
#include <vector>

#include "bumpless/optim/robustness.h"

namespace bumpless::app {

class DistributedRun {
 public:
  /// Initialises MPI when built with it and launched by mpirun; finalised by the destructor.
  /// @throws std::runtime_error when the transport module cannot be loaded (under mpirun).
  static DistributedRun Begin();
  ~DistributedRun();
  /// The moved-from object no longer finalises MPI (one definition for both builds).
  DistributedRun(DistributedRun&& other) noexcept
      : rank_(other.rank_),
        size_(other.size_),
        initialised_(std::exchange(other.initialised_, false)) {}
  DistributedRun(const DistributedRun&) = delete;
  DistributedRun& operator=(const DistributedRun&) = delete;
  DistributedRun& operator=(DistributedRun&&) = delete;

  int rank() const { return rank_; }
  int size() const { return size_; }
  bool root() const { return rank_ == 0; }

  /// Every sample of the study on rank 0 (in index order); nullopt on the other ranks. A rank
  /// that throws makes every rank throw (rank 0 its message when it is its own).
  std::optional<std::vector<optim::RobustnessSample>> RunSamples(
      const optim::RobustnessOptions& o) const;

  /// optim::RobustDeadZone with each sample set split over the ranks as RunSamples splits the
  /// study (the exceedance counts summed over the ranks): every rank calls it and gets the
  /// one-rank result.
  std::vector<optim::RobustWidth> RobustDeadZone(const optim::RobustnessOptions& o,
                                                 optim::RobustDeadZoneOptions r) const;

 private:
  DistributedRun() = default;
  int rank_ = 0;
  int size_ = 1;
  bool initialised_ = false;  // this object called MPI_Init
};

}  // namespace bumpless::app
