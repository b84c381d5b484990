#include "tvray/skip/classification.hpp"

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <limits>

#include "host/base/kernel_math.hpp"
#include "host/base/tf_coord_map.hpp"
#include "tvray/base/error.hpp"

namespace tvray {

EmptinessMapping EmptinessMapping::from_settings(const RenderSettings& settings, VoxelType type,
                                                 SamplerKind sampler) {
  if (sampler == SamplerKind::Auto)
    throw Error("emptiness mapping: needs the renderer's active sampler (image or buffer), not auto");
  // The renderer folds the image sampler's normalisation into its own map;
  // the grid sees raw voxels, so it keeps the raw map and the image's guard.
  const TfCoordMap map = tf_coord_map(settings);
  EmptinessMapping m;
  m.value_origin = float(map.origin);
  m.value_to_tf = float(map.to_tf);
  m.density = float(settings.density);
  if (type == VoxelType::Float32) m.spread_guard = TVRAY_SAMPLE_GUARD;
  if (sampler == SamplerKind::Image) {
    m.spread_guard = m.value_guard = TVRAY_SAMPLE_GUARD;
    if (type == VoxelType::Int16) m.value_floor = -32767.0f;  // snorm reads clamp at -1
  }
  return m;
}

std::vector<int32_t> next_visible_entries(const TransferFunction& tf) {
  const size_t n = tf.table.size();
  std::vector<int32_t> next(n + 1, int32_t(n));
  for (size_t i = n; i-- > 0;) next[i] = tf.table[i][3] > 0.0f ? int32_t(i) : next[i + 1];
  return next;
}

CellGrid cell_min_max(const Volume& volume, int cell_size) {
  CellGrid g;
  g.cell_size = cell_size;
  g.type = volume.type;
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
        if (std::isnan(v)) continue;  // transparent; infinities count, as on the device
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

std::vector<uint8_t> occupied_cells(const CellGrid& grid, const TransferFunction& tf, const EmptinessMapping& m) {
  const std::vector<int32_t> next = next_visible_entries(tf);
  const int n = int(tf.table.size());
  std::vector<uint8_t> occ(grid.min.size(), 0);
  for (size_t c = 0; c < grid.min.size(); ++c)
    occ[c] = uint8_t(f32::tvray_cell_occupied(grid.min[c], grid.max[c], next.data(), n, m.value_origin,
                                              m.value_to_tf, m.spread_guard, m.value_guard, m.value_floor,
                                              m.density));
  return occ;
}

int32_t least_voxel_value(VoxelType type) { return type == VoxelType::Int16 ? -32768 : 0; }

// The rule only grows with the range (a wider range maps onto a wider run of
// table entries), so a binary search per lo finds the least visible hi.
std::vector<int32_t> first_visible_values(const TransferFunction& tf, const EmptinessMapping& m, VoxelType type) {
  if (type == VoxelType::Float32) throw Error("first_visible_values: needs integer voxels");
  const std::vector<int32_t> next = next_visible_entries(tf);
  const int n = int(tf.table.size());
  const int32_t value_min = least_voxel_value(type), count = type == VoxelType::UInt8 ? 256 : 65536,
                value_max = value_min + count - 1;
  const auto visible = [&](int32_t lo, int32_t hi) {
    return f32::tvray_cell_occupied(float(lo), float(hi), next.data(), n, m.value_origin, m.value_to_tf,
                                    m.spread_guard, m.value_guard, m.value_floor, m.density) != 0;
  };
  std::vector<int32_t> first(size_t(count), INT32_MAX);
  for (int32_t lo = value_min; lo <= value_max; ++lo) {
    if (!visible(lo, value_max)) continue;
    int32_t a = lo, b = value_max;  // visible at b; the least such hi lies in [a, b]
    while (a < b) {
      const int32_t mid = a + (b - a) / 2;
      if (visible(lo, mid))
        b = mid;
      else
        a = mid + 1;
    }
    first[size_t(lo - value_min)] = a;
  }
  return first;
}

std::vector<uint8_t> occupied_cells(const CellGrid& grid, const TransferFunction& tf, const ValueRange& range) {
  RenderSettings s;
  s.range = range;
  return occupied_cells(grid, tf, EmptinessMapping::from_settings(s, grid.type));
}

double empty_cell_fraction(const CellGrid& grid, const TransferFunction& tf, const ValueRange& range) {
  if (grid.min.empty()) return 1.0;
  const auto occ = occupied_cells(grid, tf, range);
  size_t empty = 0;
  for (uint8_t o : occ) empty += !o;
  return double(empty) / double(occ.size());
}

namespace {

// Calls f(neighbour index) for the cell and its 26 neighbours inside the grid.
template <typename F>
void for_each_neighbour(const Dims& d, uint32_t x, uint32_t y, uint32_t z, F&& f) {
  for (int dz = -1; dz <= 1; ++dz)
    for (int dy = -1; dy <= 1; ++dy)
      for (int dx = -1; dx <= 1; ++dx) {
        const int64_t nx = int64_t(x) + dx, ny = int64_t(y) + dy, nz = int64_t(z) + dz;
        if (nx < 0 || ny < 0 || nz < 0 || nx >= d.x || ny >= d.y || nz >= d.z) continue;
        f((size_t(nz) * d.y + size_t(ny)) * d.x + size_t(nx));
      }
}

}  // namespace

uint64_t isolated_new_cells(const std::vector<uint8_t>& before, const std::vector<uint8_t>& now, const Dims& cells) {
  uint64_t count = 0;
  for (uint32_t z = 0; z < cells.z; ++z)
    for (uint32_t y = 0; y < cells.y; ++y)
      for (uint32_t x = 0; x < cells.x; ++x) {
        const size_t c = (size_t(z) * cells.y + y) * cells.x + x;
        if (!now[c]) continue;
        bool near_old = false;
        for_each_neighbour(cells, x, y, z, [&](size_t n) { near_old = near_old || before[n]; });
        count += !near_old;
      }
  return count;
}

int connected_components(const std::vector<uint8_t>& occupied, const Dims& cells) {
  std::vector<uint8_t> seen(occupied.size(), 0);
  std::vector<size_t> stack;
  int components = 0;
  for (size_t start = 0; start < occupied.size(); ++start) {
    if (!occupied[start] || seen[start]) continue;
    ++components;
    seen[start] = 1;
    stack.push_back(start);
    while (!stack.empty()) {
      const size_t c = stack.back();
      stack.pop_back();
      const uint32_t x = uint32_t(c % cells.x), y = uint32_t((c / cells.x) % cells.y), z = uint32_t(c / (size_t(cells.x) * cells.y));
      for_each_neighbour(cells, x, y, z, [&](size_t n) {
        if (occupied[n] && !seen[n]) {
          seen[n] = 1;
          stack.push_back(n);
        }
      });
    }
  }
  return components;
}

}  // namespace tvray
