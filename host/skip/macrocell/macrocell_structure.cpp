// The macrocell grid (as Open VKL): the emptiness grid's own occupancy,
// walked cell by cell by a 3-D DDA. Nothing to build.
#include "host/skip/structures.hpp"
#include "kernels/tvray_skip_method.h"
#include "tvray/skip/emptiness_grid.hpp"

namespace tvray {

namespace {

class MacrocellStructure final : public SkipStructure {
 public:
  void build(const EmptinessGrid&, const SkipConfig&) override {}
  SkipView bind(const EmptinessGrid& grid, const SkipConfig& config) const override {
    SkipView v = grid_view(grid, config);
    v.bytes = &grid.occupied_buffer();
    return v;
  }
  uint64_t bytes(const EmptinessGrid& grid, const SkipConfig&) const override { return grid.cells().count(); }
  void report(const EmptinessGrid&, BuildReport&) const override {}
};

}  // namespace

const StructureInfo kMacrocellInfo = {Structure::Macrocell, "macrocell", {{Traversal::Dda, TVRAY_SKIP_MACROCELL_DDA}},
                                      structure_key, [](ClContext&) -> std::unique_ptr<SkipStructure> {
                                        return std::make_unique<MacrocellStructure>();
                                      }};

}  // namespace tvray
