#include "tvray/emptiness.hpp"

#include <algorithm>
#include <cmath>
#include <limits>

namespace tvray {

CellGrid cell_min_max(const Volume& volume, int cell_size) {
  CellGrid g;
  g.cell_size = cell_size;
  const Dims& d = volume.dims;
  g.cells = {(d.x + cell_size - 1) / cell_size, (d.y + cell_size - 1) / cell_size, (d.z + cell_size - 1) / cell_size};
  g.min.assign(g.cells.count(), std::numeric_limits<float>::infinity());
  g.max.assign(g.cells.count(), -std::numeric_limits<float>::infinity());
  // Each voxel belongs to its own cell and, through the apron, to the
  // neighbouring cells whose samples may blend it: voxel i feeds cells
  // floor((i-1)/c) .. floor((i+1)/c).
  auto cell_span = [&](uint32_t i, uint32_t n, uint32_t ncell, uint32_t& lo, uint32_t& hi) {
    lo = (i == 0 ? 0 : i - 1) / cell_size;
    hi = std::min<uint32_t>(std::min(i + 1, n - 1) / cell_size, ncell - 1);
  };
  for (uint32_t z = 0; z < d.z; ++z)
    for (uint32_t y = 0; y < d.y; ++y)
      for (uint32_t x = 0; x < d.x; ++x) {
        const double v = volume.value(x, y, z);
        if (!std::isfinite(v)) continue;
        uint32_t x0, x1, y0, y1, z0, z1;
        cell_span(x, d.x, g.cells.x, x0, x1);
        cell_span(y, d.y, g.cells.y, y0, y1);
        cell_span(z, d.z, g.cells.z, z0, z1);
        for (uint32_t cz = z0; cz <= z1; ++cz)
          for (uint32_t cy = y0; cy <= y1; ++cy)
            for (uint32_t cx = x0; cx <= x1; ++cx) {
              const size_t c = (size_t(cz) * g.cells.y + cy) * g.cells.x + cx;
              g.min[c] = std::min(g.min[c], float(v));
              g.max[c] = std::max(g.max[c], float(v));
            }
      }
  return g;
}

double empty_cell_fraction(const CellGrid& grid, const TransferFunction& tf, const ValueRange& range) {
  if (grid.min.empty()) return 1.0;
  const double span = range.hi > range.lo ? range.hi - range.lo : 1.0;
  size_t empty = 0;
  for (size_t c = 0; c < grid.min.size(); ++c) {
    if (grid.min[c] > grid.max[c]) {
      ++empty;  // only non-finite voxels: transparent
      continue;
    }
    const float u0 = float((grid.min[c] - range.lo) / span), u1 = float((grid.max[c] - range.lo) / span);
    if (tf.max_alpha(u0, u1) <= 0.0f) ++empty;
  }
  return double(empty) / double(grid.min.size());
}

}  // namespace tvray
