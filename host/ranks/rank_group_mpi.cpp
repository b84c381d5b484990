// RankGroup over MPI. Only rank 0 draws the progress bar and writes the merged
// stats; the others tell it about each finished frame with a small message
// (eager-sent, so a rank never waits on rank 0 while it renders).
#include <mpi.h>

#include <cstdio>
#include <cstdlib>

#include "host/ranks/rank_group.hpp"

namespace tvray {

namespace {

enum Tag { kFrame = 1, kDone = 2 };

// Started by an MPI launcher (Open MPI, PMIx, MPICH's PMI)?
bool under_mpi_launcher() {
  for (const char* v : {"OMPI_COMM_WORLD_SIZE", "PMIX_RANK", "PMI_RANK"})
    if (std::getenv(v)) return true;
  return false;
}

// Rank 0's vector, its size first, to every rank.
template <typename T>
void broadcast_from_root(std::vector<T>& values, MPI_Datatype type) {
  int n = int(values.size());
  MPI_Bcast(&n, 1, MPI_INT, 0, MPI_COMM_WORLD);
  values.resize(size_t(n));
  if (n > 0) MPI_Bcast(values.data(), n, type, 0, MPI_COMM_WORLD);
}

}  // namespace

RankGroup& RankGroup::world() {
  static RankGroup g;
  if (!g.initialised_ && under_mpi_launcher()) {
    int provided = 0;
    MPI_Init_thread(nullptr, nullptr, MPI_THREAD_FUNNELED, &provided);
    MPI_Comm_set_errhandler(MPI_COMM_WORLD, MPI_ERRORS_ARE_FATAL);
    MPI_Comm_rank(MPI_COMM_WORLD, &g.rank_);
    MPI_Comm_size(MPI_COMM_WORLD, &g.size_);
    MPI_Comm local;
    MPI_Comm_split_type(MPI_COMM_WORLD, MPI_COMM_TYPE_SHARED, g.rank_, MPI_INFO_NULL, &local);
    MPI_Comm_rank(local, &g.local_rank_);
    MPI_Comm_free(&local);
    g.initialised_ = true;
    std::atexit([] { RankGroup::world().finalize(); });
  }
  return g;
}

bool RankGroup::built_with_mpi() { return true; }

void RankGroup::broadcast(std::vector<int>& values) {
  if (initialised_) broadcast_from_root(values, MPI_INT);
}

void RankGroup::broadcast(std::vector<double>& values) {
  if (initialised_) broadcast_from_root(values, MPI_DOUBLE);
}

void RankGroup::report_frame() {
  if (!initialised_ || rank_ == 0) return;
  int one = 1;
  MPI_Send(&one, 1, MPI_INT, 0, kFrame, MPI_COMM_WORLD);
}

void RankGroup::report_done(int status) {
  if (!initialised_ || rank_ == 0) return;
  MPI_Send(&status, 1, MPI_INT, 0, kDone, MPI_COMM_WORLD);
}

void RankGroup::poll(const std::function<void(int)>& on_frame) {
  if (!initialised_ || rank_ != 0) return;
  for (;;) {
    int flag = 0;
    MPI_Status st;
    MPI_Iprobe(MPI_ANY_SOURCE, MPI_ANY_TAG, MPI_COMM_WORLD, &flag, &st);
    if (!flag) return;
    int value = 0;
    MPI_Recv(&value, 1, MPI_INT, st.MPI_SOURCE, st.MPI_TAG, MPI_COMM_WORLD, MPI_STATUS_IGNORE);
    if (st.MPI_TAG == kFrame) {
      on_frame(st.MPI_SOURCE);
    } else {
      ++done_;
      if (value > status_) status_ = value;
    }
  }
}

int RankGroup::wait_done(const std::function<void(int)>& on_frame) {
  if (!initialised_ || rank_ != 0) return 0;
  while (done_ < size_ - 1) {
    MPI_Status st;
    int value = 0;
    MPI_Recv(&value, 1, MPI_INT, MPI_ANY_SOURCE, MPI_ANY_TAG, MPI_COMM_WORLD, &st);
    if (st.MPI_TAG == kFrame) {
      on_frame(st.MPI_SOURCE);
    } else {
      ++done_;
      if (value > status_) status_ = value;
    }
  }
  return status_;
}

void RankGroup::abort(int code) {
  std::fflush(stderr);
  if (initialised_) MPI_Abort(MPI_COMM_WORLD, code);
  std::exit(code);
}

void RankGroup::finalize() {
  if (!initialised_) return;
  initialised_ = false;
  int finalized = 0;
  MPI_Finalized(&finalized);
  if (!finalized) MPI_Finalize();
}

}  // namespace tvray
