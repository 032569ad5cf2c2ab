// nfoc's MPI module: the few MPI calls ProcessGroup needs, behind the plain ABI of mpi_shim.h.
// Built only with MPI, and loaded by nfoc only under mpirun.
#include "mpi_shim.h"

#include <mpi.h>

int nfoc_mpi_init(int* rank, int* size, int* local_size) {
  int provided = 0;
  int err = MPI_Init_thread(nullptr, nullptr, MPI_THREAD_FUNNELED, &provided);
  if (err == MPI_SUCCESS) err = MPI_Comm_rank(MPI_COMM_WORLD, rank);
  if (err == MPI_SUCCESS) err = MPI_Comm_size(MPI_COMM_WORLD, size);
  MPI_Comm local = MPI_COMM_NULL;
  if (err == MPI_SUCCESS)
    err = MPI_Comm_split_type(MPI_COMM_WORLD, MPI_COMM_TYPE_SHARED, *rank, MPI_INFO_NULL, &local);
  if (err == MPI_SUCCESS) err = MPI_Comm_size(local, local_size);
  if (local != MPI_COMM_NULL) MPI_Comm_free(&local);
  return err;
}

int nfoc_mpi_gather_counts(int count, int* counts) {
  return MPI_Gather(&count, 1, MPI_INT, counts, 1, MPI_INT, 0, MPI_COMM_WORLD);
}

int nfoc_mpi_gather_doubles(const double* mine, int count, double* all, const int* counts,
                            const int* offsets) {
  return MPI_Gatherv(mine, count, MPI_DOUBLE, all, counts, offsets, MPI_DOUBLE, 0, MPI_COMM_WORLD);
}

int nfoc_mpi_finalize() {
  return MPI_Finalize();
}
