#pragma once
// The histogram of a series' values over a fixed bin layout
// (tvray/volume/histogram_bins.hpp), counted on the device step by step, and
// the percentiles of its non-background values (`--range P%:Q%`, `tvray info`).
//
// Background: non-finite voxels (NaN, Inf) and voxels
// equal to the series' minimum, the air, padding or missing value of CT,
// microscopy and ocean data. Where nothing else is left, every percentile is
// the minimum itself (all finite voxels are then background).
#include <cstdint>
#include <vector>

#include "tvray/base/value_range.hpp"
#include "tvray/device/opencl.hpp"
#include "tvray/volume/histogram_bins.hpp"
#include "tvray/volume/volume.hpp"

namespace tvray {

// One bar of a coarse histogram: the values it spans and how many it counts.
struct HistogramBar {
  ValueRange values;
  uint64_t count = 0;
};

class ValueHistogram {
 public:
  explicit ValueHistogram(const HistogramBins& bins);

  // Counts a step (dims and type as the bins') on `cl`'s device
  // (kernels/histogram.cl): uploads its voxels, reads back the counts.
  void add_on_device(ClContext& cl, const VolumeView& step);
  // The same counts on the host: the reference the device is tested against.
  void add_on_host(const VolumeView& step);

  const HistogramBins& bins() const { return bins_; }
  // Per value bin: the non-background voxels it holds.
  const std::vector<uint64_t>& counts() const { return counts_; }
  double background() const { return bins_.range.lo; }
  uint64_t background_count() const { return background_; }  // finite voxels equal to the minimum
  uint64_t nonfinite_count() const { return nonfinite_; }
  uint64_t value_count() const;  // the non-background voxels
  uint64_t voxel_count() const { return value_count() + background_ + nonfinite_; }

  // The bin holding the p-th percentile (0 <= p <= 100) of the non-background
  // values, nearest rank: the value of rank max(1, ceil(p/100 N)) of the N
  // sorted. Its closed interval (HistogramBins::interval): lo == hi for
  // exact bins. Throws tvray::Error where no voxel is finite.
  ValueRange percentile(double p) const;
  // A value range from percentiles, conservative where bins are wider than
  // one value: the lower edge of p's bin to the upper edge of q's.
  ValueRange percentile_range(double p, double q) const;
  // The non-background counts in at most `bars` bars of whole bins.
  std::vector<HistogramBar> coarse(int bars) const;

 private:
  void add_slots(const std::vector<uint64_t>& slots);
  HistogramBins bins_;
  std::vector<uint64_t> counts_;
  uint64_t background_ = 0, nonfinite_ = 0;
};

// The histogram of every step of `series` over the bins of its scanned
// `range` (VolumeSeries::scan_range()): each step read on the host and
// counted on `cl`'s device.
ValueHistogram series_histogram(ClContext& cl, const VolumeSeries& series, ValueRange range);

}  // namespace tvray
