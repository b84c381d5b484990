#include "tvray/volume/histogram_bins.hpp"

#include <algorithm>
#include <cmath>
#include <string>

#include "kernels/tvray_histogram.h"
#include "tvray/base/error.hpp"

namespace tvray {

HistogramBins HistogramBins::for_range(VoxelType type, ValueRange range, int max_bins) {
  if (max_bins < 1) throw Error("value histogram: bin count must be at least 1, got " + std::to_string(max_bins));
  if (!(range.hi >= range.lo)) range.hi = range.lo;
  HistogramBins b;
  b.type = type;
  b.range = range;
  if (type == VoxelType::Float32) {
    b.count = max_bins;
    b.float_lo = float(range.lo);
    // A range of one value: every finite voxel is background, the scale unused.
    b.float_scale = range.hi > range.lo ? float(double(max_bins) / (range.hi - range.lo)) : 0.0f;
    return b;
  }
  // Integer voxels: the scanned range is integral; int16 spans at most 2^16.
  const int64_t span = int64_t(range.hi) - int64_t(range.lo) + 1;
  b.int_lo = int32_t(range.lo);
  b.int_width = int32_t((span + max_bins - 1) / max_bins);
  b.count = int((span + b.int_width - 1) / b.int_width);
  return b;
}

int HistogramBins::slot(double value) const {
  if (type == VoxelType::Float32) return tvray_histogram_slot_float(float(value), float_lo, float_scale, count);
  if (!std::isfinite(value)) return count + 1;
  return tvray_histogram_slot_int(int32_t(value), int_lo, int_width, count);
}

ValueRange HistogramBins::interval(int bin) const {
  bin = std::clamp(bin, 0, count - 1);
  if (type != VoxelType::Float32)
    return {double(int_lo) + double(bin) * int_width,
            std::min(range.hi, double(int_lo) + double(bin + 1) * int_width - 1)};
  if (!(float_scale > 0)) return {range.lo, range.hi};
  const double width = 1.0 / double(float_scale);
  return {bin == 0 ? range.lo : range.lo + bin * width, bin == count - 1 ? range.hi : range.lo + (bin + 1) * width};
}

}  // namespace tvray
