// The host reference of KdTree::adapt (thesis 4.4, 4.4.1) with the shared
// rules of kernels/kdtree_adapt.h, breadth first as the device's depth
// launches, and the empty-leaf violation count the tests and the series
// benchmark check trees with.
#include <vector>

#include "host/skip/kdtree/kdtree_host_reference.hpp"
#include "tvray/base/error.hpp"

namespace tvray {

std::vector<tvray_kd_node_box8> adapt_kdtree_host(const std::vector<tvray_kd_node_box8>& old,
                                                  const std::vector<uint8_t>& occupied, const Dims& cells,
                                                  int max_depth, const KdAdaptParams& params, KdTreeStats* stats) {
  KdTree::check_build(cells, max_depth);
  if (old.size() != tvray_kd_slot_count(max_depth))
    throw Error("kd-tree: adapt from " + std::to_string(old.size()) + " old slots at max depth " +
                std::to_string(max_depth));
  const std::vector<uint32_t> summed = kd_summed_table(occupied, cells);
  const tvray_cell3 d = tvray_make_cell3(int(cells.x), int(cells.y), int(cells.z));
  if (stats) *stats = KdTreeStats{};
  tvray_kd_node_box8 unused{};
  unused.split_dim = TVRAY_KD_UNUSED;
  std::vector<tvray_kd_node_box8> tree(old.size(), unused);
  std::vector<tvray_kd_live> live{tvray_kd_make_live(0u, tvray_make_cell3(0, 0, 0), d)}, next;
  for (int depth = 0; depth <= max_depth && !live.empty(); ++depth) {
    next.clear();
    for (const tvray_kd_live& node : live) {
      tvray_cell3 a, b;
      tvray_kd_live_box(node, &a, &b);
      int mode = node.mode, old_dim = TVRAY_KD_UNUSED, old_plane = 0, old_left = TVRAY_KD_UNUSED,
          old_right = TVRAY_KD_UNUSED;
      if (mode == TVRAY_KD_MODE_ADAPT) {
        old_dim = old[node.slot].split_dim;
        old_plane = old[node.slot].split_plane;
        if (!tvray_kd_is_leaf(old_dim)) {
          old_left = old[tvray_kd_left(node.slot)].split_dim;
          old_right = old[tvray_kd_right(node.slot)].split_dim;
        }
      }
      uint32_t violations = 0;
      int local_rebuild = 0;
      const tvray_kd_split s = tvray_kd_decide_adapt(summed.data(), d, a, b, depth, max_depth, old_dim, old_plane,
                                                     old_left, old_right, int(params.rules), params.range,
                                                     params.local_min_cells, &mode, &violations, &local_rebuild);
      if (stats) kd_add_node_stats(*stats, s, a, b, violations, local_rebuild);
      tvray_kd_live children[2];
      const int n = tvray_kd_write_node(node, s, TVRAY_KD_LAYOUT_BOX8, tree.data(), nullptr, children);
      for (int c = 0; c < n; ++c) {
        children[c].mode = tvray_u8(mode);
        next.push_back(children[c]);
      }
    }
    live.swap(next);
  }
  return tree;
}

uint64_t kd_empty_leaf_violations(const std::vector<tvray_kd_node_box8>& tree, const std::vector<uint8_t>& occupied,
                                  const Dims& cells) {
  if (tree.empty()) return 0;
  const std::vector<uint32_t> summed = kd_summed_table(occupied, cells);
  const tvray_cell3 d = tvray_make_cell3(int(cells.x), int(cells.y), int(cells.z));
  uint64_t n = 0;
  std::vector<uint32_t> stack{0u};
  while (!stack.empty()) {
    const uint32_t i = stack.back();
    stack.pop_back();
    const tvray_kd_node_box8& node = tree[i];
    if (node.split_dim == TVRAY_KD_EMPTY) {
      tvray_cell3 a, b;
      tvray_kd_box8_box(node, &a, &b);
      n += tvray_count_occupied(summed.data(), d, a, b);
    } else if (!tvray_kd_is_leaf(node.split_dim)) {
      stack.push_back(tvray_kd_left(i));
      stack.push_back(tvray_kd_right(i));
    }
  }
  return n;
}

}  // namespace tvray
