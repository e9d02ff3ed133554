// The MPI transport of `bumpless robustness` (robustness_mpi.h): the few MPI calls the ranks
// make, in a module of their own, bumpless_mpi_transport.so (apps/CMakeLists.txt), which alone
// links Open MPI. The program loads it (bumpless/io/runtime_library.h) only when mpirun launched
// it: linked into the program, libmpi and its 10 libraries cost every command their start-up
// (issue 15). A C interface, so that the program resolves each function by name; every function
// returns MPI_SUCCESS (0) or MPI's error code.
#pragma once

#include <cstdint>

extern "C" {

/// Initialises MPI unless it is initialised already (*initialised = 1 when this call did it),
/// then sets this process's rank and the number of ranks of MPI_COMM_WORLD.
int bumpless_mpi_begin(int* rank, int* size, int* initialised);
/// MPI_Finalize.
int bumpless_mpi_end();
/// *total = the sum of `mine` over the ranks, on every rank.
int bumpless_mpi_sum(std::uint64_t mine, std::uint64_t* total);
/// *largest = the largest `mine` of the ranks, on every rank.
int bumpless_mpi_max(int mine, int* largest);
/// Rank 0 receives each rank's `mine` in all[rank] (all: one int per rank, on rank 0 only).
int bumpless_mpi_gather_count(int mine, int* all);
/// Rank 0 receives each rank's `bytes` bytes at all + offsets[rank] (counts, offsets and all are
/// read on rank 0 only).
int bumpless_mpi_gather_bytes(const unsigned char* mine, int bytes, unsigned char* all,
                              const int* counts, const int* offsets);
}
