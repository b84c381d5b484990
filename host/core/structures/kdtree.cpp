// The kd-tree of thesis 4.2 over the grid's occupancy (tvray::KdTree), one
// instance per max depth and slab search; every traversal (kd-stack,
// kd-restart, kd-backtrack) and node layout of that depth reads its nodes.
#include "host/core/structures/structures.hpp"
#include "kernels/tvray_skip_method.h"
#include "tvray/emptiness_grid.hpp"
#include "tvray/kdtree.hpp"

namespace tvray {

namespace {

KdSlabSearch kd_search(SlabSearch s) { return s == SlabSearch::Scan ? KdSlabSearch::Scan : KdSlabSearch::Summed; }

class KdTreeStructure final : public SkipStructure {
 public:
  explicit KdTreeStructure(ClContext& cl) : tree_(cl) {}
  void build(const EmptinessGrid& grid, const EssConfig& config) override {
    tree_.build(grid, config.max_depth, kd_search(config.slab_search));
    search_ = config.slab_search;
  }
  SkipView bind(const EmptinessGrid& grid, const EssConfig& config) const override {
    SkipView v = grid_view(grid, config);
    const bool box8 = config.node_layout == NodeLayout::Box8;
    v.bytes = box8 ? &tree_.box8_buffer() : &tree_.compact2_buffer();
    v.node_stride = box8 ? 8 : 2;
    v.depth = config.max_depth;
    if (config.traversal == Traversal::Stack) v.stack_capacity = config.max_depth + 1;
    if (config.mixed_leaves == MixedLeaves::Dda) v.mixed_cells = &grid.occupied_buffer();
    return v;
  }
  uint64_t bytes(const EmptinessGrid& grid, const EssConfig& config) const override {
    const uint64_t nodes = uint64_t(tree_.slot_count()) * (config.node_layout == NodeLayout::Box8 ? 8u : 2u);
    return nodes + (config.mixed_leaves == MixedLeaves::Dda ? grid.cells().count() : 0u);
  }
  void report(const EmptinessGrid& grid, BuildReport& out) const override {
    out.phases.push_back({"summed", grid.times().summed_ms});  // the slab search reads the grid's summed table
    out.phases.push_back({std::string("kdtree_") + slab_search_name(search_), tree_.times().total_ms()});
    out.kd_depth_ms = tree_.times().depth_ms;
    out.kd_live = tree_.times().live;
  }

 private:
  KdTree tree_;
  SlabSearch search_ = SlabSearch::Summed;
};

std::string kd_key(const EssConfig& c) {
  return std::string("kdtree/") + std::to_string(c.max_depth) + "/" + slab_search_name(c.slab_search);
}

}  // namespace

const StructureInfo kKdTreeInfo = {
    Structure::KdTree, "kdtree",
    {{Traversal::Stack, TVRAY_SKIP_KD_STACK},
     {Traversal::Restart, TVRAY_SKIP_KD_RESTART},
     {Traversal::Backtrack, TVRAY_SKIP_KD_BACKTRACK}},
    kd_key, [](ClContext& cl) -> std::unique_ptr<SkipStructure> { return std::make_unique<KdTreeStructure>(cl); }};

}  // namespace tvray
