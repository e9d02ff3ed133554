// bumpless_mpi_transport.so (mpi_transport.h): the MPI calls of `bumpless robustness`.
//
// The calls go to the profiling entry points PMPI_* of the MPI standard, which every MPI
// library exports: the sequential MUMPS that Ipopt links (libdmumps_seq) exports stubs of
// MPI_Init, MPI_Comm_rank and MPI_Finalize, which the program maps before this module and its
// libmpi, so that the dynamic loader binds this module's MPI_* to them (a 2-rank run called the
// stub MPI_Init and the real MPI_Comm_size: "called before MPI_INIT"). No PMPI_ stub exists in
// it.
#include "mpi_transport.h"

#include <mpi.h>

#include <cstdint>

extern "C" {

int bumpless_mpi_begin(int* rank, int* size, int* initialised) {
  int already = 0;
  *initialised = 0;
  if (const int e = PMPI_Initialized(&already); e != MPI_SUCCESS) return e;
  if (!already) {
    if (const int e = PMPI_Init(nullptr, nullptr); e != MPI_SUCCESS) return e;
    *initialised = 1;
  }
  if (const int e = PMPI_Comm_rank(MPI_COMM_WORLD, rank); e != MPI_SUCCESS) return e;
  return PMPI_Comm_size(MPI_COMM_WORLD, size);
}

int bumpless_mpi_end() {
  return PMPI_Finalize();
}

int bumpless_mpi_sum(std::uint64_t mine, std::uint64_t* total) {
  return PMPI_Allreduce(&mine, total, 1, MPI_UINT64_T, MPI_SUM, MPI_COMM_WORLD);
}

int bumpless_mpi_max(int mine, int* largest) {
  return PMPI_Allreduce(&mine, largest, 1, MPI_INT, MPI_MAX, MPI_COMM_WORLD);
}

int bumpless_mpi_gather_count(int mine, int* all) {
  return PMPI_Gather(&mine, 1, MPI_INT, all, 1, MPI_INT, 0, MPI_COMM_WORLD);
}

int bumpless_mpi_gather_bytes(const unsigned char* mine, int bytes, unsigned char* all,
                              const int* counts, const int* offsets) {
  return PMPI_Gatherv(mine, bytes, MPI_BYTE, all, counts, offsets, MPI_BYTE, 0, MPI_COMM_WORLD);
}
}
