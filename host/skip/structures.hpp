#pragma once
// Private to the structure files: each structure's StructureInfo, which
// registry.cpp lists.
#include "tvray/skip/skip_structure.hpp"

namespace tvray {

extern const StructureInfo kNaiveInfo, kOctreeInfo, kKdTreeInfo, kMacrocellInfo, kDistMapInfo;

// The SkipView fields every structure fills alike: the grid's cells and the
// configuration's kernel method.
SkipView grid_view(const EmptinessGrid& grid, const SkipConfig& config);
std::string structure_key(const SkipConfig& config);  // one instance per structure

}  // namespace tvray
