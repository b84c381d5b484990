#include "tvray/skip/octree.hpp"

#include <algorithm>
#include <string>

#include "kernels/octree.h"
#include "tvray/base/error.hpp"
#include "tvray/skip/emptiness_grid.hpp"

namespace tvray {

namespace {


}  // namespace

Octree::Octree(ClContext& cl) : cl_(cl) {}

int Octree::depth_for(const Dims& cells) {
  const uint32_t m = std::max({cells.x, cells.y, cells.z});
  int d = 0;
  while ((uint64_t(1) << d) < m) ++d;
  return d;
}

void Octree::build(const EmptinessGrid& grid) { build(grid.occupied_buffer(), grid.cells()); }

void Octree::build(const cl::Buffer& occupied, const Dims& cells) {
  if (cells.count() == 0) throw Error("octree: empty cell grid " + to_string(cells));
  const int depth = depth_for(cells);
  if (depth > TVRAY_OCT_MAX_DEPTH)
    throw Error("octree: cell grid " + to_string(cells) + " needs depth " + std::to_string(depth) + ", more than " +
                std::to_string(TVRAY_OCT_MAX_DEPTH));
  const uint64_t count = tvray_octree_node_count(depth);
  if (count > cl_.info().max_alloc)
    throw Error("octree: " + std::to_string(count) + " nodes for cell grid " + to_string(cells) +
                " exceed the device's largest buffer (" + std::to_string(cl_.info().max_alloc) + " bytes)");
  cells_ = cells;
  depth_ = depth;
  node_count_ = count;
  nodes_ = cl_.buffer(CL_MEM_READ_WRITE, size_t(count), "octree nodes");

  cl::CommandQueue& q = cl_.queue();
  cl::Kernel leaves = cl_.make_kernel("octree.cl", "octree_leaves");
  set_kernel_arg(leaves, 0, occupied, "occupied");
  set_kernel_arg(leaves, 1, cl_int(cells.x), "ncx");
  set_kernel_arg(leaves, 2, cl_int(cells.y), "ncy");
  set_kernel_arg(leaves, 3, cl_int(cells.z), "ncz");
  set_kernel_arg(leaves, 4, cl_int(depth), "depth");
  set_kernel_arg(leaves, 5, nodes_, "nodes");
  cl::Event leaves_ev;
  cl_check(q.enqueueNDRangeKernel(leaves, cl::NullRange, cl::NDRange(size_t(tvray_octree_level_size(depth))),
                                  cl::NullRange, nullptr, &leaves_ev),
           "clEnqueueNDRangeKernel", "octree_leaves");

  // Levels D-1 .. 0, no host waits in between: the in-order queue runs each
  // launch after the one that wrote its children. Kernel arguments are
  // captured at enqueue, so one kernel object serves every level.
  cl::Kernel level = cl_.make_kernel("octree.cl", "octree_level");
  set_kernel_arg(level, 0, nodes_, "nodes");
  std::vector<cl::Event> level_ev(static_cast<size_t>(depth));
  for (int L = depth - 1; L >= 0; --L) {
    set_kernel_arg(level, 1, cl_int(L), "level");
    cl_check(q.enqueueNDRangeKernel(level, cl::NullRange, cl::NDRange(size_t(tvray_octree_level_size(L))),
                                    cl::NullRange, nullptr, &level_ev[size_t(L)]),
             "clEnqueueNDRangeKernel", "octree_level[" + std::to_string(L) + "]");
  }
  cl_check(q.finish(), "clFinish", "octree build");

  times_ = OctreeTimes{};
  times_.leaves_ms = ClContext::event_ms(leaves_ev);
  cl_.record("octree_leaves", times_.leaves_ms);
  times_.level_ms.assign(size_t(depth), 0.0);
  for (int L = depth - 1; L >= 0; --L) {
    times_.level_ms[size_t(L)] = ClContext::event_ms(level_ev[size_t(L)]);
    cl_.record("octree_level[" + std::to_string(L) + "]", times_.level_ms[size_t(L)]);
  }
  built_ = true;
}

std::vector<uint8_t> Octree::read_back() const {
  if (!built_) throw Error("Octree::read_back called before build");
  std::vector<uint8_t> h(static_cast<size_t>(node_count_));
  cl_check(cl_.queue().enqueueReadBuffer(nodes_, CL_TRUE, 0, h.size(), h.data()), "clEnqueueReadBuffer",
           "octree nodes");
  return h;
}

}  // namespace tvray
