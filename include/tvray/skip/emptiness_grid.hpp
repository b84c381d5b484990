#pragma once
// The device emptiness grid (thesis 4.1): per cell of cell_size^3 voxels the
// min/max a sample in it can see (apron included, as tvray::cell_min_max on
// the host), its occupancy under a transfer function, and a 3-D summed table
// of occupancy so that a cell box's occupied count is O(1)
// (tvray_count_occupied in kernels/tvray_emptiness.h). A transfer-function
// change re-runs only classify(); the min/max scan is kept.
#include <cstdint>
#include <vector>

#include "tvray/base/render_settings.hpp"
#include "tvray/base/transfer_function.hpp"
#include "tvray/device/opencl.hpp"
#include "tvray/skip/classification.hpp"
#include "tvray/volume/volume.hpp"

namespace tvray {

// Milliseconds of the last build()/classify() per phase, from profiling events.
struct EmptinessTimes {
  double minmax_ms = 0;    // compute_cell_minmax
  double classify_ms = 0;  // classify_cells (plus the next_visible upload)
  double summed_ms = 0;    // summed_table_x + _y + _z
};

class EmptinessGrid {
 public:
  explicit EmptinessGrid(ClContext& cl, int cell_size = 8);

  // Scans a volume already on the device (linear layout, voxels of `type`).
  void build(const cl::Buffer& volume, const Dims& dims, VoxelType type);
  // Uploads the volume into a buffer of its own, then scans it.
  void build(const Volume& volume);

  // Occupancy and summed table under `tf`; needs a build() first.
  void classify(const TransferFunction& tf, const EmptinessMapping& mapping);
  // The same with the buffer sampler's mapping under `settings` (exact for
  // integer voxels): what `tvray info` counts.
  void classify(const TransferFunction& tf, const RenderSettings& settings) {
    classify(tf, EmptinessMapping::from_settings(settings, type_));
  }

  // This grid's occupancy ORed with another classified grid's of the same
  // cells, and the summed table again: the union of several steps'
  // occupancy (--update window:K). The min/max are this grid's own.
  void unite(const EmptinessGrid& other);

  int cell_size() const { return cell_size_; }
  VoxelType type() const { return type_; }
  const Dims& cells() const { return cells_; }
  const cl::Buffer& min_buffer() const { return min_; }        // float per cell
  const cl::Buffer& max_buffer() const { return max_; }        // float per cell
  const cl::Buffer& occupied_buffer() const { return occupied_; }  // uchar per cell
  const cl::Buffer& summed_buffer() const { return summed_; }  // uint32 per cell, inclusive
  const EmptinessTimes& times() const { return times_; }
  // Occupied cells under the last classify()/unite(): the summed table's last
  // entry (one 4-byte read). What a step is predicted to cost (step_split.hpp).
  uint64_t occupied_cells() const;

  struct HostCopy {
    std::vector<float> min, max;
    std::vector<uint8_t> occupied;  // empty before classify()
    std::vector<uint32_t> summed;   // empty before classify()
  };
  HostCopy read_back() const;

 private:
  ClContext& cl_;
  int cell_size_;
  Dims dims_{0, 0, 0}, cells_{0, 0, 0};
  VoxelType type_ = VoxelType::UInt8;
  bool built_ = false, classified_ = false;
  size_t allocated_cells_ = 0;
  cl::Buffer uploaded_, min_, max_, occupied_, summed_, next_visible_;
  EmptinessTimes times_;

  void compute_summed();
};

}  // namespace tvray
