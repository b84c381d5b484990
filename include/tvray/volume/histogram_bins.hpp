#pragma once
// The bin layout of a series' value histogram (tvray::ValueHistogram),
// decided once from the scanned min-max so that every step counts into the
// same bins. The value -> bin function is kernels/tvray_histogram.h, the
// same on the host and the device.
#include <cstdint>

#include "tvray/base/value_range.hpp"
#include "tvray/volume/volume.hpp"

namespace tvray {

constexpr int kDefaultHistogramBins = 4096;

struct HistogramBins {
  VoxelType type = VoxelType::UInt8;
  ValueRange range;  // the series' finite min-max; range.lo is the background value
  int count = 1;     // value bins
  // Integer voxels: bins of `int_width` consecutive values from `int_lo`.
  int32_t int_lo = 0, int_width = 1;
  // Float voxels: bin floor((value - float_lo) * float_scale), clamped.
  float float_lo = 0, float_scale = 0;

  // Integer voxels whose span fits `max_bins` get one bin per value (exact);
  // wider integer spans bins of equal integer width; float voxels
  // `max_bins` bins of equal width over the range.
  static HistogramBins for_range(VoxelType type, ValueRange range, int max_bins = kDefaultHistogramBins);
  bool exact() const { return type != VoxelType::Float32 && int_width == 1; }
  // The slot of one voxel value: a bin, count (background: equal to
  // range.lo) or count + 1 (non-finite).
  int slot(double value) const;
  // The closed interval of values bin `bin` holds: for integers its first
  // and last integer; for floats its edges lo + k / scale (the first from
  // range.lo, the last to range.hi), to within float rounding.
  ValueRange interval(int bin) const;
};

}  // namespace tvray
