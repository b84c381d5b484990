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

#include "tvray/device/opencl.hpp"
#include "tvray/skip/skip_config.hpp"
#include "tvray/volume/volume.hpp"

struct tvray_kd_live;  // kernels/kdtree.h: a node the next depth decides

namespace tvray {

class EmptinessGrid;

// How compute_maxEmptySlabs finds empty slabs is a SlabSearch (Scan: the
// thesis's visit of every cell of the node, Summed: one summed-table count
// per slab); the node structure of thesis 4.2.1 a NodeLayout (Box8,
// Compact2). Which of the two layouts a build writes (TVRAY_KD_LAYOUT_* bits):
enum class KdLayouts { Box8 = 1, Compact2 = 2, Both = 3 };

constexpr int kKdDefaultMaxDepth = 24;  // the thesis uses 14, 18 and 24
constexpr int kKdMaxBuildDepth = 27;    // 2^28 - 1 slots: 2 GiB of box8 nodes
constexpr int kKdMaxCells = 256;        // cells per axis (TVRAY_KD_MAX_CELLS)

// Milliseconds of the last build() or adapt(), from profiling events.
struct KdTreeTimes {
  std::vector<double> depth_ms;    // construct_depth[d] / adapt_depth[d] at index d, for every depth launched
  std::vector<uint32_t> live;      // live nodes (work-items) of each depth launched
  double total_ms() const {        // all construct_depth launches
    double t = 0;
    for (double m : depth_ms) t += m;
    return t;
  }
};

// What a build or an update accumulated over its leaves (TVRAY_KD_STAT_*).
struct KdTreeStats {
  // Occupied cells inside EMPTY leaves, every leaf checked in O(1) against
  // the summed table as it is written (not checked by scan-search builds).
  uint32_t violations = 0;
  uint32_t filled_cells = 0;     // cells inside FULL, CELL and MIXED leaves
  uint32_t filled_occupied = 0;  // occupied cells among them
  uint32_t local_rebuilds = 0;   // nodes where a local rebuild started
  uint32_t nodes = 0;            // nodes of the tree (inner and leaves)
  // The quality measure of `--update auto`: cells a ray may sample per
  // occupied cell (1 is a perfect tree; MIXED and not-really-FULL leaves
  // raise it). The occupied cells of EMPTY leaves count too, so a tree that
  // skips data does not look better for it.
  // One decided node's counts are added by kd_add_node_stats
  // (host/skip/kdtree/kdtree_host_reference.hpp), as the kernels add them.
  double filled_per_occupied() const {
    const double occ = double(filled_occupied) + double(violations);
    return occ > 0 ? double(filled_cells) / occ : 1.0;
  }
};

// Thesis 4.4 / 4.4.1 (kernels/kdtree_adapt.h): which rules an update applies.
enum class KdAdaptRules { Adapt = 0, Local = 1, Safe = 2 };  // TVRAY_KD_UPDATE_*
struct KdAdaptParams {
  KdAdaptRules rules = KdAdaptRules::Safe;
  int range = 4;                   // compute_newSplit scans this many slabs each side of the old plane
  uint32_t local_min_cells = 2;    // a not-really-FULL node this big (cells) is rebuilt locally (2: all)
};

class KdTree {
 public:
  explicit KdTree(ClContext& cl);

  // From the grid's occupancy and summed table: the grid must have been
  // classified. Throws tvray::Error for max_depth outside 0..27 or more than
  // TVRAY_KD_MAX_CELLS cells on an axis.
  void build(const EmptinessGrid& grid, int max_depth = kKdDefaultMaxDepth,
             SlabSearch search = SlabSearch::Summed, KdLayouts layouts = KdLayouts::Both);
  // From device buffers: uchar occupancy per cell (non-zero = occupied) and
  // its inclusive uint32 summed table, both x fastest. Only the buffer the
  // search reads must be valid (the other may be a default cl::Buffer).
  void build(const cl::Buffer& occupied, const cl::Buffer& summed, const Dims& cells, int max_depth,
             SlabSearch search, KdLayouts layouts = KdLayouts::Both);

  // The next step's tree from the tree of the last build() or adapt() and
  // the new summed table (same cells and depth; otherwise throws): one
  // adapt_depth launch per depth. The old nodes stay in the other of two
  // node arrays, allocated once (they ping-pong). Times as build()'s.
  void adapt(const EmptinessGrid& grid, const KdAdaptParams& params);
  void adapt(const cl::Buffer& summed, const Dims& cells, const KdAdaptParams& params);
  // Of the last build() or adapt().
  const KdTreeStats& stats() const { return stats_; }

  int max_depth() const { return max_depth_; }
  const Dims& cells() const { return cells_; }
  uint32_t slot_count() const { return slot_count_; }  // 2^(max_depth+1) - 1
  SlabSearch search() const { return search_; }
  bool has(NodeLayout layout) const;                      // written by the last build
  const cl::Buffer& box8_buffer() const { return box8_[current_]; }          // tvray_kd_node_box8 per slot
  const cl::Buffer& compact2_buffer() const { return compact2_[current_]; }  // tvray_kd_node_compact2 per slot
  uint64_t size_bytes(NodeLayout layout) const;           // slot_count * 8 or * 2
  const KdTreeTimes& times() const { return times_; }
  ClContext& context() const { return cl_; }

  // Throws the build's tvray::Error for a bad grid, depth or slab search
  // (None: SlabSearch covers the other structures too, which have none).
  static void check_build(const Dims& cells, int max_depth, SlabSearch search = SlabSearch::Summed);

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
  SlabSearch search_ = SlabSearch::Summed;
  int layouts_ = 0;  // TVRAY_KD_LAYOUT_* bits of the last build
  bool built_ = false;
  cl::Buffer box8_[2], compact2_[2], live_[2], counter_, stats_buffer_, dummy_;
  int current_ = 0;  // the node arrays of the last build or adapt
  size_t live_capacity_[2] = {0, 0};
  uint32_t group_nodes_max_ = 0;
  KdTreeTimes times_;
  KdTreeStats stats_;

  void ensure_nodes(int set, uint32_t slots, int bits);
  // The depth loop of build() and adapt(): `item` (and `group` for the
  // first depths when given) with their own arguments set; the shared ones
  // are numbered as construct_depth's less `arg_offset`. Launches are
  // recorded as kernel_name[d].
  void run_depths(cl::Kernel& item, cl::Kernel* group, int arg_offset, const char* kernel_name,
                  const tvray_kd_live& root);
};

}  // namespace tvray
