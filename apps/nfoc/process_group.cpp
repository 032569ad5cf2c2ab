#include "process_group.hpp"

#include <cstdlib>
#include <string>

#ifdef NFOC_HAVE_MPI
#include <mpi.h>
#endif

#include "nfoc/error.hpp"

namespace nfoc::cli {

namespace {

// Set by Open MPI's and MPICH's launchers (and PMIx) in every process they start.
bool StartedByMpirun() {
  for (const char* v : {"OMPI_COMM_WORLD_SIZE", "PMI_SIZE", "PMIX_RANK"})
    if (std::getenv(v) != nullptr) return true;
  return false;
}

}  // namespace

ProcessGroup::ProcessGroup() {
  if (!StartedByMpirun()) return;
#ifdef NFOC_HAVE_MPI
  int provided = 0;
  // Only the main thread calls MPI; the workers compute.
  MPI_Init_thread(nullptr, nullptr, MPI_THREAD_FUNNELED, &provided);
  mpi_ = true;
  MPI_Comm_rank(MPI_COMM_WORLD, &rank_);
  MPI_Comm_size(MPI_COMM_WORLD, &size_);
  MPI_Comm local;
  MPI_Comm_split_type(MPI_COMM_WORLD, MPI_COMM_TYPE_SHARED, rank_, MPI_INFO_NULL, &local);
  MPI_Comm_size(local, &local_size_);
  MPI_Comm_free(&local);
#else
  const char* n = std::getenv("OMPI_COMM_WORLD_SIZE");
  if (n != nullptr && std::string(n) == "1") return;  // mpirun -n 1: the same as no mpirun
  throw InputError("mpirun",
                   "this nfoc was built without MPI (install libopenmpi-dev and rebuild); under "
                   "mpirun every copy would compute the whole sweep");
#endif
}

ProcessGroup::~ProcessGroup() {
#ifdef NFOC_HAVE_MPI
  if (mpi_) MPI_Finalize();
#endif
}

std::vector<std::vector<double>> ProcessGroup::GatherToRoot(const std::vector<double>& mine) const {
  std::vector<std::vector<double>> out;
  if (!mpi_) {
    out.push_back(mine);
    return out;
  }
#ifdef NFOC_HAVE_MPI
  const int count = static_cast<int>(mine.size());
  std::vector<int> counts(is_root() ? size_ : 0), offsets;
  MPI_Gather(&count, 1, MPI_INT, counts.data(), 1, MPI_INT, 0, MPI_COMM_WORLD);
  std::vector<double> all;
  if (is_root()) {
    offsets.resize(size_);
    int total = 0;
    for (int r = 0; r < size_; ++r) {
      offsets[r] = total;
      total += counts[r];
    }
    all.resize(total);
  }
  MPI_Gatherv(mine.data(), count, MPI_DOUBLE, all.data(), counts.data(), offsets.data(), MPI_DOUBLE,
              0, MPI_COMM_WORLD);
  if (is_root())
    for (int r = 0; r < size_; ++r)
      out.emplace_back(all.begin() + offsets[r], all.begin() + offsets[r] + counts[r]);
#endif
  return out;
}

}  // namespace nfoc::cli
