#pragma once
// The device octree of thesis 4.1.1 over the emptiness grid's occupancy:
// one uchar code per node (TVRAY_OCT_EMPTY / FULL / MIXED), complete-array
// layout with the root at 0 and Morton order within each level
// (kernels/octree.h). Built level by level on the device: octree_leaves
// (finest level, padding EMPTY), then octree_level for L = D-1 .. 0 on the
// in-order queue; each launch is recorded as "octree_leaves" /
// "octree_level[L]" with ClContext::record.
#include <cstdint>
#include <vector>

#include "tvray/device/opencl.hpp"
#include "tvray/volume/volume.hpp"

namespace tvray {

class EmptinessGrid;

// Milliseconds of the last build(), from profiling events.
struct OctreeTimes {
  double leaves_ms = 0;           // octree_leaves (level D)
  std::vector<double> level_ms;   // octree_level[L] at index L, L = 0 .. D-1
  double total_ms() const {
    double t = leaves_ms;
    for (double m : level_ms) t += m;
    return t;
  }
};

class Octree {
 public:
  explicit Octree(ClContext& cl);

  // From the grid's occupancy: the grid must have been classified (before
  // classify() its occupancy buffer holds no defined values).
  void build(const EmptinessGrid& grid);
  // From any device buffer of one uchar per cell (non-zero = occupied), x fastest.
  void build(const cl::Buffer& occupied, const Dims& cells);

  int depth() const { return depth_; }                   // D: levels 0 .. D, 2^D finest nodes per axis
  const Dims& cells() const { return cells_; }           // the grid it was built over (unpadded)
  uint64_t node_count() const { return node_count_; }    // (8^(D+1) - 1) / 7
  uint64_t size_bytes() const { return node_count_; }    // one byte per node
  const cl::Buffer& nodes() const { return nodes_; }     // uchar per node
  const OctreeTimes& times() const { return times_; }
  std::vector<uint8_t> read_back() const;                // every node, in array order

  // D for a grid of cells: ceil(log2(max cells per axis)), 0 for 1 cell.
  static int depth_for(const Dims& cells);

 private:
  ClContext& cl_;
  Dims cells_{0, 0, 0};
  int depth_ = 0;
  uint64_t node_count_ = 0;
  bool built_ = false;
  cl::Buffer nodes_;
  OctreeTimes times_;
};

}  // namespace tvray
