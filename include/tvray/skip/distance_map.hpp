#pragma once
// The Chebyshev distance map over the emptiness grid's occupancy, the
// empty-space-skipping baseline of Deakin & Knackstedt 2020: one uchar per
// cell, 0 for an occupied cell, else the L-infinity distance in cells to the
// nearest occupied cell, saturated at kSaturated (also when no cell is
// occupied). Cells outside the grid count as empty. A cell of value d > 0
// guarantees that every cell c' with max|c' - c| <= d - 1 is empty, so a ray
// in it may leap through that cube. Rebuilt per time step on the device by
// three separable passes (kernels/distmap.cl), one launch each, recorded as
// "distmap_x" / "distmap_y" / "distmap_z" with ClContext::record.
#include <cstdint>
#include <vector>

#include "tvray/device/opencl.hpp"
#include "tvray/volume/volume.hpp"

namespace tvray {

class EmptinessGrid;

// Milliseconds of the last build() per pass, from profiling events.
struct DistanceMapTimes {
  double x_ms = 0;  // distmap_x: occupancy -> distance along x
  double y_ms = 0;  // distmap_y
  double z_ms = 0;  // distmap_z
  double total_ms() const { return x_ms + y_ms + z_ms; }
};

class DistanceMap {
 public:
  static constexpr int kSaturated = 255;  // TVRAY_DM_SAT in kernels/tvray_distmap.h

  explicit DistanceMap(ClContext& cl);

  // From the grid's occupancy: the grid must have been classified (before
  // classify() its occupancy buffer holds no defined values).
  void build(const EmptinessGrid& grid);
  // From any device buffer of one uchar per cell (non-zero = occupied), x fastest.
  void build(const cl::Buffer& occupied, const Dims& cells);

  const cl::Buffer& distances() const { return distances_; }  // uchar per cell, x fastest
  const Dims& cells() const { return cells_; }
  // The distances, what a renderer reads; a build also holds one scratch byte per cell.
  uint64_t size_bytes() const { return cells_.count(); }
  const DistanceMapTimes& times() const { return times_; }
  std::vector<uint8_t> read_back() const;  // every cell, x fastest

 private:
  ClContext& cl_;
  Dims cells_{0, 0, 0};
  bool built_ = false;
  cl::Buffer distances_, scratch_;  // scratch_: D_xy between passes y and z
  DistanceMapTimes times_;
};

// The same map on the host, by its definition: per cell the smallest radius r
// whose cube [c - r, c + r] holds an occupied cell (binary search over r with
// O(1) box counts from a summed table), kSaturated if r would reach it.
// `occupied` holds one byte per cell (non-zero = occupied), x fastest.
std::vector<uint8_t> chebyshev_distance_host(const std::vector<uint8_t>& occupied, const Dims& cells);

}  // namespace tvray
