// The Chebyshev distance map over the grid's occupancy (tvray::DistanceMap),
// walked by leaps over the empty cube around each cell.
#include "host/skip/structures.hpp"
#include "kernels/tvray_skip_method.h"
#include "tvray/skip/distance_map.hpp"
#include "tvray/skip/emptiness_grid.hpp"

namespace tvray {

namespace {

class DistanceMapStructure final : public SkipStructure {
 public:
  explicit DistanceMapStructure(ClContext& cl) : map_(cl) {}
  void build(const EmptinessGrid& grid, const SkipConfig&) override { map_.build(grid); }
  SkipView bind(const EmptinessGrid& grid, const SkipConfig& config) const override {
    SkipView v = grid_view(grid, config);
    v.bytes = &map_.distances();
    return v;
  }
  uint64_t bytes(const EmptinessGrid& grid, const SkipConfig&) const override { return grid.cells().count(); }
  void report(const EmptinessGrid&, BuildReport& out) const override {
    out.phases.push_back({"distmap", map_.times().total_ms()});
  }

 private:
  DistanceMap map_;
};

}  // namespace

const StructureInfo kDistMapInfo = {Structure::DistMap, "distmap", {{Traversal::Leap, TVRAY_SKIP_DISTMAP_LEAP}},
                                    structure_key, [](ClContext& cl) -> std::unique_ptr<SkipStructure> {
                                      return std::make_unique<DistanceMapStructure>(cl);
                                    }};

}  // namespace tvray
