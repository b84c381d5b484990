// RankGroup without MPI: one process, so every call is trivial.
#include <cstdlib>

#include "host/ranks/rank_group.hpp"

namespace tvray {

RankGroup& RankGroup::world() {
  static RankGroup g;
  return g;
}
bool RankGroup::built_with_mpi() { return false; }
void RankGroup::broadcast(std::vector<int>&) {}
void RankGroup::broadcast(std::vector<double>&) {}
void RankGroup::report_frame() {}
void RankGroup::report_done(int) {}
void RankGroup::poll(const std::function<void(int)>&) {}
int RankGroup::wait_done(const std::function<void(int)>&) { return 0; }
void RankGroup::abort(int code) { std::exit(code); }
void RankGroup::finalize() {}

}  // namespace tvray
