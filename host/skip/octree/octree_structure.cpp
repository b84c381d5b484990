// The octree of thesis 4.1.1 over the grid's occupancy (tvray::Octree),
// walked by octree-restart or octree-stack.
#include "host/skip/structures.hpp"
#include "kernels/tvray_skip_method.h"
#include "tvray/base/error.hpp"
#include "tvray/skip/octree.hpp"

namespace tvray {

namespace {

class OctreeStructure final : public SkipStructure {
 public:
  explicit OctreeStructure(ClContext& cl) : tree_(cl) {}
  void build(const EmptinessGrid& grid, const SkipConfig&) override { tree_.build(grid); }
  SkipView bind(const EmptinessGrid& grid, const SkipConfig& config) const override {
    if (tree_.depth() > 10)
      throw Error("octree of depth " + std::to_string(tree_.depth()) +
                  ": the traversals support at most 1024 cells per axis (use larger cells)");
    SkipView v = grid_view(grid, config);
    v.bytes = &tree_.nodes();
    v.depth = tree_.depth();
    // Only the stack traversal has a stack: __local memory it does not use
    // would still cut the work-groups a GPU core can hold.
    if (config.traversal == Traversal::Stack) v.stack_capacity = 3 * v.depth + 1;
    return v;
  }
  uint64_t bytes(const EmptinessGrid&, const SkipConfig&) const override { return tree_.size_bytes(); }
  void report(const EmptinessGrid&, BuildReport& out) const override { out.phases.push_back({"octree", tree_.times().total_ms()}); }

 private:
  Octree tree_;
};

}  // namespace

const StructureInfo kOctreeInfo = {
    Structure::Octree, "octree",
    {{Traversal::Stack, TVRAY_SKIP_OCTREE_STACK}, {Traversal::Restart, TVRAY_SKIP_OCTREE_RESTART}}, structure_key,
    [](ClContext& cl) -> std::unique_ptr<SkipStructure> { return std::make_unique<OctreeStructure>(cl); }};

}  // namespace tvray
