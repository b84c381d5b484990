/* The value histogram's bins, shared by kernels/histogram.cl and the host
 * (tvray::HistogramBins), so that both count every voxel in the same slot.
 * Slots 0 .. bins-1 are value bins; slot `bins` is the background (a voxel
 * equal to the series' minimum `lo`); slot bins+1 a non-finite voxel (NaN
 * or Inf; the loaders store Inf as NaN). */
#ifndef TVRAY_HISTOGRAM_H
#define TVRAY_HISTOGRAM_H

#include "tvray_compat.h"

/* Integer voxels: bins of `width` consecutive values from `lo` (width 1:
 * one bin per value, so percentiles are exact order statistics). */
TVRAY_INLINE tvray_i32 tvray_histogram_slot_int(tvray_i32 value, tvray_i32 lo, tvray_i32 width, tvray_i32 bins) {
  if (value == lo) return bins;
  const tvray_i32 b = (value - lo) / width;
  return b < 0 ? 0 : (b >= bins ? bins - 1 : b);
}

/* Float voxels: bin floor((value - lo) * scale), clamped. A subtraction then
 * a product, each a correctly rounded single-precision operation on the host
 * and every OpenCL device, with nothing to fuse: host and device agree bit
 * for bit. */
TVRAY_INLINE tvray_i32 tvray_histogram_slot_float(float value, float lo, float scale, tvray_i32 bins) {
  if (!(value - value == 0.0f)) return bins + 1; /* NaN or +-Inf, without isfinite's host/device spellings */
  if (value == lo) return bins;
  const float t = (value - lo) * scale;
  if (!(t < (float)bins)) return bins - 1; /* also an overflow to +Inf */
  return t < 0.0f ? 0 : (tvray_i32)t;
}

#endif /* TVRAY_HISTOGRAM_H */
