// The processes one `tvray render` runs as: one, or the ranks of an MPI job
// (`mpirun -n N tvray render ...`, or `tvray render --ranks N`, which starts
// mpirun itself). Built with MPI (host/ranks/rank_group_mpi.cpp) or without
// (host/ranks/rank_group_single.cpp: always one process).
#pragma once

#include <functional>
#include <string>
#include <vector>

namespace tvray {

class RankGroup {
 public:
  // The job this process belongs to; MPI is initialised on the first call
  // when the process was started by an MPI launcher.
  static RankGroup& world();
  // Whether this build can run as several ranks.
  static bool built_with_mpi();

  int rank() const { return rank_; }
  int size() const { return size_; }
  int local_rank() const { return local_rank_; }  // among the ranks on this host
  bool distributed() const { return size_ > 1; }

  // Rank 0's `values` replace every other rank's.
  void broadcast(std::vector<int>& values);
  void broadcast(std::vector<double>& values);
  // A rank other than 0: one frame finished (rank 0's progress bar counts it).
  void report_frame();
  // A rank other than 0: this rank is done, with exit status `status`.
  void report_done(int status);
  // Rank 0: handles the frames the others reported so far without waiting.
  void poll(const std::function<void(int rank)>& on_frame);
  // Rank 0: waits until every other rank is done; returns the largest status.
  int wait_done(const std::function<void(int rank)>& on_frame);
  // Ends every rank of the job (after this one said why on stderr).
  [[noreturn]] void abort(int code);
  void finalize();

 private:
  RankGroup() = default;
  int rank_ = 0, size_ = 1, local_rank_ = 0;
  int done_ = 0, status_ = 0;
  bool initialised_ = false;
};

}  // namespace tvray
