#include "host/skip/structures.hpp"
#include "tvray/base/error.hpp"
#include "tvray/skip/emptiness_grid.hpp"

namespace tvray {

// Adding a structure: its file under host/core/structures/, its value in
// tvray::Structure, and one line here.
const std::vector<const StructureInfo*>& registered_structures() {
  static const std::vector<const StructureInfo*> all = {&kNaiveInfo, &kOctreeInfo, &kKdTreeInfo, &kMacrocellInfo,
                                                         &kDistMapInfo};
  return all;
}

const StructureInfo& structure_info(Structure s) {
  for (const StructureInfo* info : registered_structures())
    if (info->structure == s) return *info;
  throw Error("no registered skipping structure " + std::to_string(int(s)));
}

}  // namespace tvray

namespace tvray {

SkipView grid_view(const EmptinessGrid& grid, const SkipConfig& config) {
  SkipView v;
  const Dims& cells = grid.cells();
  v.cells[0] = int(cells.x);
  v.cells[1] = int(cells.y);
  v.cells[2] = int(cells.z);
  v.cell_size = grid.cell_size();
  v.method = skip_method(config.structure, config.traversal);
  return v;
}

std::string structure_key(const SkipConfig& config) { return structure_name(config.structure); }

}  // namespace tvray
