#pragma once
// The device kd-tree of thesis 4.2 over the emptiness grid's occupancy
// (kernels/kdtree.h: node codes, the implicit complete-array layout, both
// node structures and the construction rules). Built top-down, one
// construct_depth launch per depth over only the live (undecided) nodes of
// that depth; the host reads back the next depth's live count (4 bytes)
// between launches. Each launch is recorded as "construct_depth[d]" with
// ClContext::record.
#include <cstdint>
#include <string>
#include <vector>

#include "kernels/kdtree.h"
#include "tvray/opencl.hpp"
#include "tvray/volume.hpp"

namespace tvray {

class EmptinessGrid;

// How compute_maxEmptySlabs finds empty slabs: the thesis's visit of every
// cell of the node (uchar occupancy), or one summed-table count per slab.
enum class KdSlabSearch { Scan, Summed };
KdSlabSearch parse_kd_slab_search(const std::string& name);  // scan|summed
const char* kd_slab_search_name(KdSlabSearch search);

// The two node structures of thesis 4.2.1, and which of them a build writes.
enum class KdLayout { Box8, Compact2 };
enum class KdLayouts { Box8 = TVRAY_KD_LAYOUT_BOX8, Compact2 = TVRAY_KD_LAYOUT_COMPACT2, Both = 3 };
const char* kd_layout_name(KdLayout layout);  // "box8", "compact2"

constexpr int kKdDefaultMaxDepth = 24;  // the thesis uses 14, 18 and 24
constexpr int kKdMaxBuildDepth = 27;    // 2^28 - 1 slots: 2 GiB of box8 nodes

// Milliseconds of the last build(), from profiling events.
struct KdTreeTimes {
  std::vector<double> depth_ms;    // construct_depth[d] at index d, for every depth launched
  std::vector<uint32_t> live;      // live nodes (work-items) of each depth launched
  double total_ms() const {        // all construct_depth launches
    double t = 0;
    for (double m : depth_ms) t += m;
    return t;
  }
};

class KdTree {
 public:
  explicit KdTree(ClContext& cl);

  // From the grid's occupancy and summed table: the grid must have been
  // classified. Throws tvray::Error for max_depth outside 0..27 or more than
  // TVRAY_KD_MAX_CELLS cells on an axis.
  void build(const EmptinessGrid& grid, int max_depth = kKdDefaultMaxDepth,
             KdSlabSearch search = KdSlabSearch::Summed, KdLayouts layouts = KdLayouts::Both);
  // From device buffers: uchar occupancy per cell (non-zero = occupied) and
  // its inclusive uint32 summed table, both x fastest. Only the buffer the
  // search reads must be valid (the other may be a default cl::Buffer).
  void build(const cl::Buffer& occupied, const cl::Buffer& summed, const Dims& cells, int max_depth,
             KdSlabSearch search, KdLayouts layouts = KdLayouts::Both);

  int max_depth() const { return max_depth_; }
  const Dims& cells() const { return cells_; }
  uint32_t slot_count() const { return slot_count_; }  // 2^(max_depth+1) - 1
  KdSlabSearch search() const { return search_; }
  bool has(KdLayout layout) const;                      // written by the last build
  const cl::Buffer& box8_buffer() const { return box8_; }          // tvray_kd_node_box8 per slot
  const cl::Buffer& compact2_buffer() const { return compact2_; }  // tvray_kd_node_compact2 per slot
  uint64_t size_bytes(KdLayout layout) const;           // slot_count * 8 or * 2
  const KdTreeTimes& times() const { return times_; }
  // Every slot, in array order; those below leaves (never written) as TVRAY_KD_UNUSED.
  std::vector<tvray_kd_node_box8> read_back_box8() const;
  std::vector<tvray_kd_node_compact2> read_back_compact2() const;

  // Throws the build's tvray::Error for a bad grid or depth.
  static void check_build(const Dims& cells, int max_depth);

  // Summed search: depths with at most this many live nodes run
  // construct_depth_group (a work-group per node) instead of construct_depth
  // (a work-item per node); both build the same tree. Default: 4096 on GPUs,
  // 0 on CPUs (where one work-item per node is already fastest);
  // DeveloperOptions::kd_group_nodes overrides the default.
  void set_group_nodes_max(uint32_t nodes) { group_nodes_max_ = nodes; }
  uint32_t group_nodes_max() const { return group_nodes_max_; }

 private:
  ClContext& cl_;
  Dims cells_{0, 0, 0};
  int max_depth_ = 0;
  uint32_t slot_count_ = 0;
  KdSlabSearch search_ = KdSlabSearch::Summed;
  int layouts_ = 0;  // TVRAY_KD_LAYOUT_* bits of the last build
  bool built_ = false;
  cl::Buffer box8_, compact2_, live_[2], counter_, dummy_;
  size_t live_capacity_[2] = {0, 0};
  uint32_t group_nodes_max_ = 0;
  KdTreeTimes times_;
};

// The same construction on the CPU, breadth first with the shared functions
// of kernels/kdtree.h: the reference the device tree must equal byte for byte.
std::vector<tvray_kd_node_box8> build_kdtree_host(const std::vector<uint8_t>& occupied, const Dims& cells,
                                                  int max_depth, KdSlabSearch search = KdSlabSearch::Summed);
// The inclusive 3-D summed table of uchar occupancy (what EmptinessGrid's
// summed_table_x/y/z compute), x fastest.
std::vector<uint32_t> kd_summed_table(const std::vector<uint8_t>& occupied, const Dims& cells);

}  // namespace tvray
