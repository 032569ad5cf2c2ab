#pragma once
// The processes a sweep is split over: one, or the ranks of an MPI job when nfoc was built with
// MPI and started by mpirun. Without MPI it is always one process, and a launch by mpirun is
// refused (each copy would compute and write the whole sweep).
#include <cstddef>
#include <memory>
#include <vector>

namespace nfoc::cli {

class ProcessGroup {
 public:
  /// Joins the MPI job when started by mpirun (MPI_Init_thread, before any worker thread),
  /// loading the MPI module built beside the executable only then: an ordinary start stays free
  /// of Open MPI's libraries.
  /// @throws InputError("mpirun", ...) when started by mpirun without MPI support built in, or
  /// when the MPI module cannot be loaded.
  ProcessGroup();
  ~ProcessGroup();  // MPI_Finalize
  ProcessGroup(const ProcessGroup&) = delete;
  ProcessGroup& operator=(const ProcessGroup&) = delete;

  int rank() const { return rank_; }
  int size() const { return size_; }
  bool is_root() const { return rank_ == 0; }
  /// Processes of this job on this machine (for splitting the cores between them).
  int local_size() const { return local_size_; }

  /// Rank 0 receives every rank's @p mine, in rank order; the others get an empty vector.
  std::vector<std::vector<double>> GatherToRoot(const std::vector<double>& mine) const;

 private:
  struct Mpi;  // the loaded module's functions; null when not in an MPI job
  int rank_ = 0, size_ = 1, local_size_ = 1;
  std::unique_ptr<const Mpi> mpi_;
};

}  // namespace nfoc::cli
