#pragma once
// The ABI between nfoc and its MPI module (the nfoc_mpi target, mpi_shim.cpp). The executable
// dlopens the module only when started by mpirun, so an ordinary start does not load Open MPI's
// nine shared libraries. Plain C types only: neither side sees the other's headers or MPI's.
// Every function returns an MPI error code, 0 on success.

#define NFOC_MPI_EXPORT __attribute__((visibility("default")))

extern "C" {

/// MPI_Init_thread (funneled: only the main thread calls MPI), then this rank, the ranks of
/// MPI_COMM_WORLD and the ranks of it on this machine.
NFOC_MPI_EXPORT int nfoc_mpi_init(int* rank, int* size, int* local_size);
/// Rank 0 receives every rank's @p count in @p counts (size entries; ignored on other ranks).
NFOC_MPI_EXPORT int nfoc_mpi_gather_counts(int count, int* counts);
/// Rank 0 receives every rank's @p count doubles into @p all, rank r's at @p offsets[r] (the
/// three arrays are ignored on other ranks).
NFOC_MPI_EXPORT int nfoc_mpi_gather_doubles(const double* mine, int count, double* all,
                                            const int* counts, const int* offsets);
NFOC_MPI_EXPORT int nfoc_mpi_finalize();

// The types the executable dlsyms them as.
using NfocMpiInit = int (*)(int*, int*, int*);
using NfocMpiGatherCounts = int (*)(int, int*);
using NfocMpiGatherDoubles = int (*)(const double*, int, double*, const int*, const int*);
using NfocMpiFinalize = int (*)();
}
