#include "tvray/volume/value_histogram.hpp"

#include <algorithm>
#include <cmath>
#include <cstring>
#include <string>

#include "kernels/tvray_histogram.h"
#include "tvray/base/error.hpp"

namespace tvray {

namespace {

// One launch counts at most this many voxels: its 32-bit counts and its
// index stay below 2^32 (kernels/histogram.cl).
constexpr uint64_t kVoxelsPerLaunch = uint64_t(1) << 31;

template <typename T>
void count_int(const uint8_t* data, uint64_t n, const HistogramBins& b, std::vector<uint64_t>& slots) {
  for (uint64_t i = 0; i < n; ++i) {
    T v;
    std::memcpy(&v, data + i * sizeof(T), sizeof(T));
    ++slots[size_t(tvray_histogram_slot_int(int32_t(v), b.int_lo, b.int_width, b.count))];
  }
}

}  // namespace

ValueHistogram::ValueHistogram(const HistogramBins& bins) : bins_(bins), counts_(size_t(bins.count), 0) {}

void ValueHistogram::add_slots(const std::vector<uint64_t>& slots) {
  for (size_t k = 0; k < counts_.size(); ++k) counts_[k] += slots[k];
  background_ += slots[counts_.size()];
  nonfinite_ += slots[counts_.size() + 1];
}

void ValueHistogram::add_on_host(const VolumeView& step) {
  if (step.type != bins_.type) throw Error(step.source + ": value histogram of another voxel type");
  std::vector<uint64_t> slots(counts_.size() + 2, 0);
  const uint64_t n = step.dims.count();
  switch (step.type) {
    case VoxelType::UInt8: count_int<uint8_t>(step.data, n, bins_, slots); break;
    case VoxelType::UInt16: count_int<uint16_t>(step.data, n, bins_, slots); break;
    case VoxelType::Int16: count_int<int16_t>(step.data, n, bins_, slots); break;
    case VoxelType::Float32:
      for (uint64_t i = 0; i < n; ++i) {
        float v;
        std::memcpy(&v, step.data + i * sizeof(float), sizeof(float));
        ++slots[size_t(tvray_histogram_slot_float(v, bins_.float_lo, bins_.float_scale, bins_.count))];
      }
      break;
  }
  add_slots(slots);
}

void ValueHistogram::add_on_device(ClContext& cl, const VolumeView& step) {
  if (step.type != bins_.type) throw Error(step.source + ": value histogram of another voxel type");
  const uint64_t n = step.dims.count();
  if (n == 0) return;
  check_fits_device(cl.info(), step.bytes(), step.source);
  cl::Buffer voxels = cl.buffer(CL_MEM_READ_ONLY, size_t(step.bytes()), "value histogram volume");
  cl::Event up;
  cl_check(cl.queue().enqueueWriteBuffer(voxels, CL_TRUE, 0, size_t(step.bytes()), step.data, nullptr, &up),
           "clEnqueueWriteBuffer", step.source);
  cl.record("upload", ClContext::event_ms(up));

  const size_t slot_count = counts_.size() + 2;
  cl::Buffer slots_dev = cl.buffer(CL_MEM_READ_WRITE, slot_count * sizeof(cl_uint), "value histogram counts");
  std::string defines = voxel_type_define(step.type);
  if (step.type == VoxelType::Float32) defines += " -DTVRAY_HISTOGRAM_FLOAT=1";
  cl::Kernel k = cl.make_kernel("histogram.cl", "value_histogram", defines);
  size_t group = 256;
  size_t kernel_max = 0;
  if (k.getWorkGroupInfo(cl.device(), CL_KERNEL_WORK_GROUP_SIZE, &kernel_max) == CL_SUCCESS && kernel_max > 0)
    group = std::min(group, kernel_max);
  // Enough groups to fill the device; each work-item strides over its share.
  const size_t max_groups = std::max<size_t>(1, size_t(cl.info().compute_units) * 8);

  std::vector<cl_uint> part(slot_count);
  std::vector<uint64_t> slots(slot_count, 0);
  for (uint64_t first = 0; first < n; first += kVoxelsPerLaunch) {
    const uint64_t count = std::min(kVoxelsPerLaunch, n - first);
    const cl_uint zero = 0;
    cl_check(cl.queue().enqueueFillBuffer(slots_dev, zero, 0, slot_count * sizeof(cl_uint)), "clEnqueueFillBuffer",
             "value histogram counts");
    set_kernel_arg(k, 0, voxels, "voxels");
    set_kernel_arg(k, 1, cl_ulong(first), "first");
    set_kernel_arg(k, 2, cl_uint(count), "count");
    set_kernel_arg(k, 3, cl_float(bins_.float_lo), "lo_f");
    set_kernel_arg(k, 4, cl_float(bins_.float_scale), "scale");
    set_kernel_arg(k, 5, cl_int(bins_.int_lo), "lo_i");
    set_kernel_arg(k, 6, cl_int(bins_.int_width), "width");
    set_kernel_arg(k, 7, cl_int(bins_.count), "bins");
    set_kernel_arg(k, 8, slots_dev, "slots");
    set_kernel_arg(k, 9, cl::Local(slot_count * sizeof(cl_uint)), "local_slots");
    const size_t groups = std::min(max_groups, size_t((count + group - 1) / group));
    cl::Event ev;
    cl_check(cl.queue().enqueueNDRangeKernel(k, cl::NullRange, cl::NDRange(groups * group), cl::NDRange(group), nullptr,
                                             &ev),
             "clEnqueueNDRangeKernel", "value_histogram");
    cl_check(cl.queue().enqueueReadBuffer(slots_dev, CL_TRUE, 0, slot_count * sizeof(cl_uint), part.data()),
             "clEnqueueReadBuffer", "value histogram counts");
    cl.record("value_histogram", ClContext::event_ms(ev));
    for (size_t s = 0; s < slot_count; ++s) slots[s] += part[s];
  }
  add_slots(slots);
}

uint64_t ValueHistogram::value_count() const {
  uint64_t n = 0;
  for (uint64_t c : counts_) n += c;
  return n;
}

ValueRange ValueHistogram::percentile(double p) const {
  if (!(p >= 0 && p <= 100)) throw Error("value histogram: percentile must lie in [0, 100], got " + std::to_string(p));
  const uint64_t n = value_count();
  if (n == 0) {
    if (background_ == 0) throw Error("value histogram: no finite voxels to take percentiles of");
    return {background(), background()};
  }
  const uint64_t rank = std::max<uint64_t>(1, uint64_t(std::ceil(p * double(n) / 100.0)));
  uint64_t below = 0;
  for (size_t k = 0; k < counts_.size(); ++k) {
    below += counts_[k];
    if (below >= rank) return bins_.interval(int(k));
  }
  return bins_.interval(bins_.count - 1);  // not reached: rank <= n
}

ValueRange ValueHistogram::percentile_range(double p, double q) const {
  return {percentile(p).lo, percentile(q).hi};
}

std::vector<HistogramBar> ValueHistogram::coarse(int bars) const {
  const size_t per_bar = (counts_.size() + size_t(std::max(bars, 1)) - 1) / size_t(std::max(bars, 1));
  std::vector<HistogramBar> out;
  for (size_t first = 0; first < counts_.size(); first += per_bar) {
    const size_t last = std::min(counts_.size(), first + per_bar) - 1;
    HistogramBar bar;
    bar.values = {bins_.interval(int(first)).lo, bins_.interval(int(last)).hi};
    for (size_t k = first; k <= last; ++k) bar.count += counts_[k];
    out.push_back(bar);
  }
  return out;
}

ValueHistogram series_histogram(ClContext& cl, const VolumeSeries& series, ValueRange range) {
  ValueHistogram h(HistogramBins::for_range(series.type(), range));
  std::vector<uint8_t> staging(size_t(series.step_bytes()));
  for (int i = 0; i < series.step_count(); ++i) {
    VolumeView view;
    view.dims = series.dims();
    view.type = series.type();
    view.spacing = series.spacing();
    view.data = staging.data();
    view.source = series.step_file(i);
    view.nonfinite_count = series.read_into(i, staging.data()).nonfinite_count;
    h.add_on_device(cl, view);
  }
  return h;
}

}  // namespace tvray
