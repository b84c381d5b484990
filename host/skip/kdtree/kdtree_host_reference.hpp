#pragma once
// The kd-tree at the level of its nodes (kernels/kdtree.h): the device
// tree read back, and the host reference the device tree must equal byte
// for byte. Private to the project (the kd-tree's files and the tests): the
// public tvray/skip/kdtree.hpp exposes no kernel type.
#include <cstdint>
#include <vector>

#include "kernels/kdtree_adapt.h"
#include "tvray/skip/kdtree.hpp"

namespace tvray {

// Every slot of the last build() or adapt(), in array order; those below
// leaves (never written) as TVRAY_KD_UNUSED.
std::vector<tvray_kd_node_box8> kd_read_back_box8(const KdTree& tree);
std::vector<tvray_kd_node_compact2> kd_read_back_compact2(const KdTree& tree);

// One decided node's counts (tvray_kd_node_stats), added as the kernels add them.
void kd_add_node_stats(KdTreeStats& stats, const tvray_kd_split& s, tvray_cell3 a, tvray_cell3 b,
                       uint32_t violations_of_node, int local_rebuild);

// The same construction on the CPU, breadth first with the shared functions
// of kernels/kdtree.h: the reference the device tree must equal byte for byte.
// `stats` (optional) receives what the device build's counters hold.
std::vector<tvray_kd_node_box8> build_kdtree_host(const std::vector<uint8_t>& occupied, const Dims& cells,
                                                  int max_depth, SlabSearch search = SlabSearch::Summed,
                                                  KdTreeStats* stats = nullptr);
// KdTree::adapt on the CPU with the functions of kernels/kdtree_adapt.h,
// from an old tree as build_kdtree_host or kd_read_back_box8 gives it.
std::vector<tvray_kd_node_box8> adapt_kdtree_host(const std::vector<tvray_kd_node_box8>& old,
                                                  const std::vector<uint8_t>& occupied, const Dims& cells,
                                                  int max_depth, const KdAdaptParams& params,
                                                  KdTreeStats* stats = nullptr);
// Occupied cells inside the EMPTY leaves reachable from the root of `tree`.
uint64_t kd_empty_leaf_violations(const std::vector<tvray_kd_node_box8>& tree, const std::vector<uint8_t>& occupied,
                                  const Dims& cells);
// The inclusive 3-D summed table of uchar occupancy (what EmptinessGrid's
// summed_table_x/y/z compute), x fastest.
std::vector<uint32_t> kd_summed_table(const std::vector<uint8_t>& occupied, const Dims& cells);

}  // namespace tvray
