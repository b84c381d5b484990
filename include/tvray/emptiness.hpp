#pragma once
// Host-side cell emptiness (thesis 4.1): min/max per cell including the
// one-voxel apron that trilinear interpolation reads, classified by the
// transfer function. Used by `tvray info`; the device version of later
// structures is tested against it.
#include <cstdint>
#include <vector>

#include "tvray/transfer_function.hpp"
#include "tvray/volume.hpp"

namespace tvray {

struct CellGrid {
  Dims cells;        // ceil(dims / cell_size)
  int cell_size = 8;
  std::vector<float> min, max;  // per cell, over finite voxels; min > max if none
};
CellGrid cell_min_max(const Volume& volume, int cell_size);

// Fraction of cells that no sample can make visible: the TF's maximum alpha
// over the cell's normalised [min, max] is zero.
double empty_cell_fraction(const CellGrid& grid, const TransferFunction& tf, const ValueRange& range);

// Per cell: 1 if some sample in it can be visible under the TF, else 0.
std::vector<uint8_t> occupied_cells(const CellGrid& grid, const TransferFunction& tf, const ValueRange& range);

// Cells occupied in `now` that were not occupied in `before` and have no
// occupied cell of `before` among their 26 neighbours: new structure that
// appeared in previously empty space (what adaptation cannot find, thesis 5.3).
uint64_t isolated_new_cells(const std::vector<uint8_t>& before, const std::vector<uint8_t>& now, const Dims& cells);

// Number of 26-connected components of occupied cells.
int connected_components(const std::vector<uint8_t>& occupied, const Dims& cells);

}  // namespace tvray
