#include "tvray/render/adaptive.hpp"

#include "host/base/kernel_math.hpp"
#include "tvray/base/error.hpp"
#include "tvray/skip/emptiness_grid.hpp"

namespace tvray {

std::vector<uint8_t> cell_stride_limits(const CellGrid& grid, const TransferFunction& tf,
                                        const EmptinessMapping& mapping, double tolerance) {
  if (tf.table.empty()) throw Error("transfer function '" + tf.name + "' has an empty table");
  std::vector<uint8_t> limits(grid.cells.count());
  const float* table = tf.table.front().data();
  for (size_t i = 0; i < limits.size(); ++i)
    limits[i] = uint8_t(f32::tvray_range_stride_limit(grid.min[i], grid.max[i], table, int(tf.table.size()),
                                                      mapping.value_origin, mapping.value_to_tf, mapping.density,
                                                      float(tolerance)));
  return limits;
}

std::vector<uint8_t> cell_stride_limits(const Volume& volume, const TransferFunction& tf,
                                        const RenderSettings& settings, int cell_size, Dims* cells) {
  const CellGrid grid = cell_min_max(volume, cell_size);
  if (cells) *cells = grid.cells;
  return cell_stride_limits(grid, tf, EmptinessMapping::from_settings(settings, volume.type),
                            settings.adaptive_tolerance);
}

void bind_stride_limits(Renderer& renderer, const EmptinessGrid& grid, const TransferFunction& tf,
                        const RenderSettings& settings) {
  EmptinessGrid::HostCopy host = grid.read_back();
  CellGrid cells;
  cells.cells = grid.cells();
  cells.cell_size = grid.cell_size();
  cells.type = grid.type();
  cells.min = std::move(host.min);
  cells.max = std::move(host.max);
  renderer.set_stride_limits(cell_stride_limits(cells, tf, EmptinessMapping::from_settings(settings, cells.type),
                                                settings.adaptive_tolerance),
                             cells.cells, cells.cell_size);
}

double strided_cell_fraction(const std::vector<uint8_t>& limits) {
  if (limits.empty()) return 0;
  size_t n = 0;
  for (uint8_t l : limits) n += l > 1;
  return double(n) / double(limits.size());
}

}  // namespace tvray
