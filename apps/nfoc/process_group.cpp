#include "process_group.hpp"

#include <cstdlib>
#include <filesystem>
#include <stdexcept>
#include <string>
#include <system_error>

#ifdef NFOC_HAVE_MPI
#include <dlfcn.h>

#include "mpi_shim.h"
#endif

#include "nfoc/error.hpp"

namespace nfoc::cli {

#ifdef NFOC_HAVE_MPI
struct ProcessGroup::Mpi {
  NfocMpiInit init;
  NfocMpiGatherCounts gather_counts;
  NfocMpiGatherDoubles gather_doubles;
  NfocMpiFinalize finalize;
};
#else
struct ProcessGroup::Mpi {};
#endif

namespace {

// Set by Open MPI's and MPICH's launchers (and PMIx) in every process they start.
bool StartedByMpirun() {
  for (const char* v : {"OMPI_COMM_WORLD_SIZE", "PMI_SIZE", "PMIX_RANK"})
    if (std::getenv(v) != nullptr) return true;
  return false;
}

#ifdef NFOC_HAVE_MPI
void Check(int err, const char* call) {
  if (err != 0)
    throw std::runtime_error(std::string(call) + " failed (MPI error " + std::to_string(err) + ")");
}

// The module sits beside the executable (CMake builds it there), wherever the build tree is.
std::filesystem::path ModulePath() {
  std::error_code ec;
  const std::filesystem::path exe = std::filesystem::read_symlink("/proc/self/exe", ec);
  return (ec ? std::filesystem::path() : exe.parent_path()) / NFOC_MPI_MODULE;
}

std::string DlError() {
  const char* e = dlerror();
  return e != nullptr ? e : "no error text";
}

template <class F>
F Symbol(void* module, const std::filesystem::path& path, const char* name) {
  dlerror();
  void* f = dlsym(module, name);
  if (f == nullptr)
    throw InputError("mpirun", "nfoc's MPI module " + path.string() + " lacks " + name + ": " +
                                   DlError() + " (rebuild nfoc)");
  return reinterpret_cast<F>(f);
}
#endif

}  // namespace

ProcessGroup::ProcessGroup() {
  if (!StartedByMpirun()) return;
#ifdef NFOC_HAVE_MPI
  const std::filesystem::path path = ModulePath();
  // Never dlclosed: Open MPI leaves handlers and threads behind after MPI_Finalize, and the
  // process ends soon after anyway.
  void* module = dlopen(path.c_str(), RTLD_NOW | RTLD_LOCAL);
  if (module == nullptr)
    throw InputError("mpirun", "started by mpirun, but nfoc's MPI module (expected at " +
                                   path.string() + ") did not load: " + DlError());
  auto mpi = std::make_unique<Mpi>(Mpi{
      Symbol<NfocMpiInit>(module, path, "nfoc_mpi_init"),
      Symbol<NfocMpiGatherCounts>(module, path, "nfoc_mpi_gather_counts"),
      Symbol<NfocMpiGatherDoubles>(module, path, "nfoc_mpi_gather_doubles"),
      Symbol<NfocMpiFinalize>(module, path, "nfoc_mpi_finalize"),
  });
  Check(mpi->init(&rank_, &size_, &local_size_), "MPI_Init_thread");
  mpi_ = std::move(mpi);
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
  if (mpi_) mpi_->finalize();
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
  Check(mpi_->gather_counts(count, counts.data()), "MPI_Gather");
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
  Check(mpi_->gather_doubles(mine.data(), count, all.data(), counts.data(), offsets.data()),
        "MPI_Gatherv");
  if (is_root())
    for (int r = 0; r < size_; ++r)
      out.emplace_back(all.begin() + offsets[r], all.begin() + offsets[r] + counts[r]);
#endif
  return out;
}

}  // namespace nfoc::cli
