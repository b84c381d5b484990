#pragma once
// Host-side cell emptiness (thesis 4.1): min/max per cell including the
// one-voxel apron that trilinear interpolation reads, classified by the
// transfer function. Used by `tvray info`; the device version of later
// structures is tested against it.
#include <cstdint>
#include <limits>
#include <vector>

#include "tvray/base/render_settings.hpp"
#include "tvray/base/transfer_function.hpp"
#include "tvray/volume/volume.hpp"

namespace tvray {

// How raw voxel values reach the table, as the renderer maps the samples of
// one sampler: u = (v - value_origin) * value_to_tf, and the guard band of
// that sampler (tvray_cell_sample_range in kernels/tvray_classify.h). The
// buffer sampler on integer voxels has no guard: the classification is exact.
struct EmptinessMapping {
  float value_origin = 0, value_to_tf = 1, density = 1;
  float spread_guard = 0, value_guard = 0, value_floor = -std::numeric_limits<float>::infinity();
  // The renderer's mapping under `settings` for voxels of `type` read by
  // `sampler` (Image or Buffer: the renderer's active sampler, not Auto).
  static EmptinessMapping from_settings(const RenderSettings& settings, VoxelType type,
                                        SamplerKind sampler = SamplerKind::Buffer);
  bool operator==(const EmptinessMapping& o) const {
    return value_origin == o.value_origin && value_to_tf == o.value_to_tf && density == o.density &&
           spread_guard == o.spread_guard && value_guard == o.value_guard && value_floor == o.value_floor;
  }
  bool operator!=(const EmptinessMapping& o) const { return !(*this == o); }
};

// next_visible[i]: the first entry j >= i with alpha > 0, or n (n + 1 values),
// so that a cell's test is O(1).
std::vector<int32_t> next_visible_entries(const TransferFunction& tf);

struct CellGrid {
  Dims cells;        // ceil(dims / cell_size)
  int cell_size = 8;
  VoxelType type = VoxelType::UInt8;  // of the volume scanned
  std::vector<float> min, max;  // per cell, over non-NaN voxels; min > max if none
};
CellGrid cell_min_max(const Volume& volume, int cell_size);

// Per cell: 1 if some sample in it can be visible under the TF, else 0
// (tvray_cell_occupied, the device's rule).
std::vector<uint8_t> occupied_cells(const CellGrid& grid, const TransferFunction& tf, const EmptinessMapping& mapping);
// The same for the buffer sampler with the series' range mapped onto the TF.
std::vector<uint8_t> occupied_cells(const CellGrid& grid, const TransferFunction& tf, const ValueRange& range);

// The sample mask's table (kernels/emptiness.cl, classify_stencils) for
// integer voxels of `type` (not Float32): for each least value lo of a
// stencil's voxels, from the type's least value, the least greatest value hi
// with [lo, hi] visible under the rule of occupied_cells, or INT32_MAX.
std::vector<int32_t> first_visible_values(const TransferFunction& tf, const EmptinessMapping& mapping,
                                          VoxelType type);
// The least value of integer voxels of `type` (the table's first index).
int32_t least_voxel_value(VoxelType type);

// Fraction of cells that no sample can make visible (buffer sampler, range
// mapped onto the TF).
double empty_cell_fraction(const CellGrid& grid, const TransferFunction& tf, const ValueRange& range);

// Cells occupied in `now` that were not occupied in `before` and have no
// occupied cell of `before` among their 26 neighbours: new structure that
// appeared in previously empty space (what adaptation cannot find, thesis 5.3).
uint64_t isolated_new_cells(const std::vector<uint8_t>& before, const std::vector<uint8_t>& now, const Dims& cells);

// Number of 26-connected components of occupied cells.
int connected_components(const std::vector<uint8_t>& occupied, const Dims& cells);

}  // namespace tvray
