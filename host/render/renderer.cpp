#include <algorithm>
#include <array>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <cstring>

#include "host/base/kernel_math.hpp"
#include "host/render/frame_bands.hpp"
#include "host/render/frame_readback.hpp"
#include "host/render/render_setup.hpp"
#include "kernels/tvray_layout.h"
#include "kernels/tvray_render_params.h"
#include "kernels/tvray_skip_params.h"
#include "kernels/tvray_skip_method.h"
#include "tvray/base/error.hpp"
#include "tvray/render/preintegration.hpp"
#include "tvray/render/renderer.hpp"
#include "tvray/skip/classification.hpp"
#include "tvray/skip/skipping.hpp"

namespace tvray {

static_assert(kMaxAdaptiveStride == TVRAY_STRIDE_UNLIMITED, "the host's stride bound is the kernels'");

namespace {
int adaptive_kernel_mode(AdaptiveMode mode) {
  switch (mode) {
    case AdaptiveMode::Thesis:
      return TVRAY_ADAPTIVE_THESIS;
    case AdaptiveMode::Bounded:
      return TVRAY_ADAPTIVE_BOUNDED;
    default:
      return TVRAY_ADAPTIVE_OFF;
  }
}

}  // namespace

// The largest stride a render takes: 1 when off; bounded: capped so a stride
// fits one cell edge (tvray_stride_cap: a stride's box of cells spans at most 2 per axis).
int effective_max_stride(const RenderSettings& settings, double step, const double voxels_per_unit[3], int cell_size) {
  if (settings.adaptive == AdaptiveMode::Off) return 1;
  const int requested = check_adaptive_max_stride(settings.adaptive_max_stride);
  if (!(settings.adaptive_tolerance >= 0))
    throw Error("adaptive tolerance: expected a value >= 0, got " + std::to_string(settings.adaptive_tolerance));
  if (settings.adaptive != AdaptiveMode::Bounded) return requested;
  const double cells_edge =
      double(cell_size) / std::max(voxels_per_unit[0], std::max(voxels_per_unit[1], voxels_per_unit[2]));
  return f32::tvray_stride_cap(requested, float(step), float(cells_edge));
}

namespace {

// The voxels of `vol` in 8^3 bricks (kernels/tvray_layout.h), padded with
// copies of the edge voxels (never read: the sampler clamps indices).
std::vector<uint8_t> to_bricked(const VolumeView& vol) {
  const size_t vs = voxel_size(vol.type);
  const int bx = int((vol.dims.x + 7) / 8), by = int((vol.dims.y + 7) / 8), bz = int((vol.dims.z + 7) / 8);
  std::vector<uint8_t> out(size_t(bx) * by * bz * 512 * vs, 0);
  for (uint32_t z = 0; z < vol.dims.z; ++z)
    for (uint32_t y = 0; y < vol.dims.y; ++y) {
      const uint8_t* row = vol.data + (size_t(z) * vol.dims.y + y) * vol.dims.x * vs;
      for (uint32_t x = 0; x < vol.dims.x; ++x)
        std::memcpy(&out[tvray_bricked_offset(int(x), int(y), int(z), bx, by) * vs], row + size_t(x) * vs, vs);
    }
  return out;
}

// What read_imagef returns for integer data is normalised; this undoes it.
double image_value_scale(VoxelType t) {
  switch (t) {
    case VoxelType::UInt8:
      return 255.0;
    case VoxelType::UInt16:
      return 65535.0;
    case VoxelType::Int16:
      return 32767.0;
    default:
      return 1.0;
  }
}

void copy3(float dst[3], const double src[3]) {
  for (int a = 0; a < 3; ++a) dst[a] = float(src[a]);
}

}  // namespace

struct Renderer::Impl {
  ClContext& cl;
  SamplerKind requested;
  SamplerKind active = SamplerKind::Buffer;
  VolumeLayout layout_requested;
  VolumeLayout layout = VolumeLayout::Linear;
  Dims dims;
  VoxelType type = VoxelType::UInt8;
  std::array<double, 3> spacing{1, 1, 1};
  bool have_volume = false;
  bool owns_buffer = false;  // volume_buffer is ours (not a caller's shared step)
  cl::Buffer volume_buffer;
  cl::Image3D volume_image;
  cl::Buffer tf_buffer;
  int tf_size = 0;
  Material material;  // the transfer function's lighting
  TransferFunction tf;  // for the pre-integrated table
  // The pre-integrated table of `tf` (kernels/preintegrate.cl) and what it was built for.
  cl::Buffer preint_prefix, preint_table;
  bool preint_valid = false;
  double preint_density = 0, preint_exponent = 0;
  cl::Buffer image_buffer, samples_buffer, counts_buffer, bound_buffer;
  size_t image_capacity = 0;
  // Where the frame's buffers are read back to (host/render/frame_readback.hpp).
  PinnedHost host_image, host_samples, host_counts, host_rgb8;
  cl::Buffer rgb8_buffer;  // the 8-bit read-back's device side (kernels/display.cl)
  cl::Buffer stride_limits;  // bounded adaptive sampling; one byte until set
  // The skipping kernels' sample mask on CPUs (kernels/emptiness.cl,
  // classify_stencils): built for this step and this mapping, or not valid.
  cl::Buffer sample_mask, first_visible;
  bool sample_mask_valid = false;
  EmptinessMapping sample_mask_mapping;
  Dims stride_cells{0, 0, 0};
  int stride_cell_size = 0;
  std::string fallback;  // why the last upload took the buffer sampler instead of the image one
  std::function<bool()> stop;  // asked between a frame's bands (set_stop_check)
  double ms_per_pixel = -1;    // the last frame's device time per pixel: how the next one is banded

  Impl(ClContext& c, SamplerKind s, VolumeLayout l) : cl(c), requested(s), layout_requested(l) {}

  // Samples the compositing loop reads before compositing them
  // (kernels/tvray_composite_loop.h): any value gives the same image; the
  // defaults are the fastest measured per device class and renderer
  // (docs/performance.md); DeveloperOptions::sample_batch_* override them.
  int sample_batch(bool skipping) const {
    const DeveloperOptions& dev = cl.developer();
    const int chosen = skipping ? dev.sample_batch_skipping : dev.sample_batch_naive;
    if (chosen > 0) return chosen;
    return skipping ? 4 : (cl.is_cpu() ? 4 : 1);
  }

  // 2-D work-groups of neighbouring pixels keep their rays coherent.
  std::array<size_t, 2> local_size() const {
    const DeveloperOptions& dev = cl.developer();
    if (dev.group_w > 0 && dev.group_h > 0) return {size_t(dev.group_w), size_t(dev.group_h)};
    return {cl.is_cpu() ? 32u : 16u, cl.is_cpu() ? 4u : 8u};
  }

  // Builds the pre-integrated table on the device unless it was built for
  // this transfer function, density and exponent; returns its ms (events).
  double preintegrate(float density, float exponent) {
    if (preint_valid && preint_density == density && preint_exponent == exponent) return 0;
    const int n = tf_size;
    const std::vector<float> prefix = preintegration_prefix(tf, density);
    cl_int err = CL_SUCCESS;
    preint_prefix = cl::Buffer(cl.context(), CL_MEM_READ_ONLY | CL_MEM_COPY_HOST_PTR, prefix.size() * sizeof(float),
                               const_cast<float*>(prefix.data()), &err);
    cl_check(err, "clCreateBuffer", "pre-integration prefix sums");
    const uint64_t bytes = uint64_t(n) * n * 4 * sizeof(float);
    check_fits_device(cl.info(), bytes, "the pre-integrated table");
    if (!preint_table()) preint_table = cl.buffer(CL_MEM_READ_WRITE, bytes, "pre-integrated table");
    cl::Kernel k = cl.make_kernel("preintegrate.cl", "preintegrate_table");
    int arg = 0;
    set_kernel_arg(k, arg++, tf_buffer, "tf");
    set_kernel_arg(k, arg++, preint_prefix, "prefix sums");
    set_kernel_arg(k, arg++, cl_int(n), "n");
    set_kernel_arg(k, arg++, cl_float(density), "density");
    set_kernel_arg(k, arg++, cl_float(exponent), "exponent");
    set_kernel_arg(k, arg++, preint_table, "table");
    const size_t side = (size_t(n) + 15) / 16 * 16;
    cl::Event ev;
    cl_check(cl.queue().enqueueNDRangeKernel(k, cl::NullRange, cl::NDRange(side, side), cl::NDRange(16, 16), nullptr,
                                             &ev),
             "clEnqueueNDRangeKernel", "preintegrate_table");
    cl_check(ev.wait(), "clWaitForEvents", "preintegrate_table");
    const double ms = ClContext::event_ms(ev);
    cl.record("preintegrate_table", ms);
    preint_valid = true;
    preint_density = density;
    preint_exponent = exponent;
    return ms;
  }

  uint64_t padded_count() const { return uint64_t(dims.x + 2) * uint64_t(dims.y + 2) * uint64_t(dims.z + 2); }

  // Whether a skipping render reads the sample mask: the compositing loop's
  // CPU batch of four samples from the padded integer layout
  // (TVRAY_VECTOR_SAMPLES, kernels/tvray_composite_loop.h), at fixed steps.
  bool uses_sample_mask(int adaptive, bool preintegrated, bool finite_map) const {
    return cl.is_cpu() && active == SamplerKind::Buffer && layout == VolumeLayout::Padded &&
           padded_count() <= 0xffffffffull && type != VoxelType::Float32 && finite_map &&
           adaptive == TVRAY_ADAPTIVE_OFF && !preintegrated && sample_batch(true) == 4;
  }

  // Classifies every stencil of the padded step under `mapping` unless the
  // mask was built for this step and mapping; returns its ms (events).
  double build_sample_mask(const EmptinessMapping& mapping) {
    if (sample_mask_valid && sample_mask_mapping == mapping) return 0;
    const uint64_t n = padded_count();
    check_fits_device(cl.info(), n, "the sample mask");
    if (!sample_mask() || sample_mask.getInfo<CL_MEM_SIZE>() != n)
      sample_mask = cl.buffer(CL_MEM_READ_WRITE, n, ("sample mask (" + human_bytes(n) + ")").c_str());
    const auto table_start = std::chrono::steady_clock::now();
    const std::vector<int32_t> first = first_visible_values(tf, mapping, type);
    const double table_ms =
        std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - table_start).count();
    first_visible = cl.buffer(CL_MEM_READ_ONLY, first.size() * sizeof(int32_t), "first visible values");
    cl_check(cl.queue().enqueueWriteBuffer(first_visible, CL_TRUE, 0, first.size() * sizeof(int32_t), first.data()),
             "clEnqueueWriteBuffer", "first visible values");
    // The emptiness grid's program (the same options): one build for both.
    cl::Kernel k = cl.make_kernel("emptiness.cl", "classify_stencils", voxel_type_define(type));
    int a = 0;
    set_kernel_arg(k, a++, volume_buffer, "padded volume");
    for (uint32_t d : {dims.x, dims.y, dims.z}) set_kernel_arg(k, a++, cl_int(d), "dims");
    set_kernel_arg(k, a++, first_visible, "first visible values");
    set_kernel_arg(k, a++, cl_int(least_voxel_value(type)), "value_min");
    set_kernel_arg(k, a++, sample_mask, "sample mask");
    cl::Event ev;
    cl_check(cl.queue().enqueueNDRangeKernel(k, cl::NullRange, cl::NDRange(dims.x + 2, dims.y + 2, dims.z + 2),
                                             cl::NullRange, nullptr, &ev),
             "clEnqueueNDRangeKernel", "classify_stencils");
    cl_check(ev.wait(), "clWaitForEvents", "classify_stencils");
    const double ms = table_ms + ClContext::event_ms(ev);  // the host's table counts too
    cl.record("classify_stencils", ms);
    sample_mask_valid = true;
    sample_mask_mapping = mapping;
    return ms;
  }

  // Writes the padded layout of the linear step `linear` into volume_buffer
  // on the device (kernels/pad_volume.cl); returns its ms.
  double pad(const cl::Buffer& linear, const std::string& source) {
    cl::Kernel k = cl.make_kernel("pad_volume.cl", "pad_volume", voxel_type_define(type));
    int arg = 0;
    cl_check(k.setArg(arg++, linear), "clSetKernelArg", "pad_volume");
    cl_check(k.setArg(arg++, volume_buffer), "clSetKernelArg", "pad_volume");
    for (uint32_t n : {dims.x, dims.y, dims.z}) cl_check(k.setArg(arg++, int(n)), "clSetKernelArg", "pad_volume");
    cl::Event ev;
    cl_check(cl.queue().enqueueNDRangeKernel(k, cl::NullRange, cl::NDRange(dims.x + 2, dims.y + 2, dims.z + 2),
                                             cl::NullRange, nullptr, &ev),
             "clEnqueueNDRangeKernel", source + " (pad_volume)");
    cl_check(ev.wait(), "clWaitForEvents", source + " (pad_volume)");
    return ClContext::event_ms(ev);
  }

  // finite_map: the render's value origin and to_tf are finite floats.
  cl::Kernel kernel(int method, int adaptive, bool lit, bool preintegrated, bool finite_map, bool masked) {
    std::string opts = "-DTVRAY_SAMPLE_BATCH=" + std::to_string(sample_batch(method != TVRAY_SKIP_NONE));
    // Integer voxels give finite samples (either sampler) and, with a finite
    // map, numbers as TF coordinates: the hot loop drops its NaN guards.
    if (type != VoxelType::Float32 && finite_map) opts += " -DTVRAY_FINITE_SAMPLES";
    if (adaptive != TVRAY_ADAPTIVE_OFF) opts += " -DTVRAY_ADAPTIVE=" + std::to_string(adaptive);
    // A program of its own, so unshaded renders run exactly the code they did.
    if (lit) opts += " -DTVRAY_LIGHTING";
    // The table (n x n entries, 16 MB at 1024) is read from global memory.
    if (preintegrated) opts += " -DTVRAY_PREINTEGRATED -DTVRAY_TF_SPACE=__global";
    else if (cl.is_cpu()) opts += " -DTVRAY_TF_PAIRS";  // the table's pairs follow its entries (set_transfer_function)
    // Inlined on CPUs too (GPUs get it for every program, ClContext::kernel):
    // 1.1x faster renders on PoCL (docs/performance.md).
    if (cl.is_cpu()) opts += " -DTVRAY_FORCE_INLINE";
    if (active == SamplerKind::Image)
      opts += " -DTVRAY_SAMPLER_IMAGE";
    else
      opts += " " + voxel_type_define(type) +
              (type == VoxelType::Float32 ? " -DTVRAY_FLOAT_VOXELS=1" : "") +
              (layout == VolumeLayout::Bricked                                   ? " -DTVRAY_BRICKED"
               : layout == VolumeLayout::Padded && cl.is_cpu() && padded_count() <= 0xffffffffull ? " -DTVRAY_PADDED -DTVRAY_VOXEL_INDEX32"
               : layout == VolumeLayout::Padded                                    ? " -DTVRAY_PADDED"
               : cl.is_cpu() && dims.count() <= 0xffffffffull                      ? " -DTVRAY_VOXEL_INDEX32"
                                                                                   : "");
    if (method == TVRAY_SKIP_NONE) return cl.make_kernel("render_naive.cl", "render_naive", opts);
    opts += " -DTVRAY_SKIP_METHOD=" + std::to_string(method);
    if (masked) opts += " -DTVRAY_SAMPLE_MASK";
    return cl.make_kernel("render_skip.cl", "render_skip", opts);
  }
};

Renderer::Renderer(ClContext& cl, SamplerKind sampler, VolumeLayout layout)
    : impl_(std::make_unique<Impl>(cl, sampler, layout)) {
  if (sampler == SamplerKind::Image && !cl.info().image_support)
    throw Error("image sampler: device '" + cl.info().name + "' has no image support");
}

Renderer::~Renderer() = default;

SamplerKind Renderer::sampler() const { return impl_->active; }
const std::string& Renderer::fallback() const { return impl_->fallback; }
VolumeLayout Renderer::layout() const { return impl_->layout; }

double Renderer::upload(const VolumeView& volume, const cl::Buffer* on_device) {
  Impl& m = *impl_;
  const uint64_t bytes = volume.data ? volume.bytes() : 0;
  const uint64_t voxel_bytes = volume.dims.count() * voxel_size(volume.type);
  if (on_device ? (*on_device)() == nullptr : bytes != voxel_bytes)
    throw Error(volume.source + ": volume holds " + std::to_string(bytes) + " bytes, dims say otherwise");
  check_fits_device(m.cl.info(), voxel_bytes, volume.source);

  // Images are faster on GPUs (texture units), buffers on PoCL (measured).
  m.active = m.requested;
  if (m.active == SamplerKind::Auto)
    m.active = (!m.cl.is_cpu() && m.cl.info().image_support) ? SamplerKind::Image : SamplerKind::Buffer;
  // A volume the device cannot hold as a 3-D image is rendered by the
  // buffer sampler (the same image to within the samplers' difference,
  // docs/quality.md), and fallback() says why.
  m.fallback.clear();
  const auto fall_back = [&](const std::string& why) {
    m.fallback = volume.source + ": " + why + ": rendering with the buffer sampler";
    m.active = SamplerKind::Buffer;
    m.volume_image = cl::Image3D();
  };
  if (m.active == SamplerKind::Image) {
    const DeviceInfo& d = m.cl.info();
    const ClContext::Allocations live = m.cl.live_allocations();
    if (volume.dims.x > d.image3d_max[0] || volume.dims.y > d.image3d_max[1] || volume.dims.z > d.image3d_max[2])
      fall_back(to_string(volume.dims) + " voxels exceed the 3-D image limit " + std::to_string(d.image3d_max[0]) +
                "x" + std::to_string(d.image3d_max[1]) + "x" + std::to_string(d.image3d_max[2]) + " of device '" +
                d.name + "'");
    else if (!(m.volume_image() && m.have_volume && m.dims.x == volume.dims.x && m.dims.y == volume.dims.y &&
               m.dims.z == volume.dims.z && m.type == volume.type) &&
             uint64_t(live.bytes) + voxel_bytes > d.global_mem)
      fall_back("its 3-D image copy of " + human_bytes(voxel_bytes) + " does not fit beside the " +
                human_bytes(uint64_t(live.bytes)) + " tvray holds on device '" + d.name + "' (" +
                human_bytes(d.global_mem) + " of global memory)");
  }
  // Auto takes the padded layout on CPUs where its copy fits beside what
  // tvray holds (a shared step stays, a host step goes up linear first), and
  // the linear one otherwise: the same image either way.
  const auto resolve = [&](VolumeLayout requested) {
    if (requested != VolumeLayout::Auto) return requested;
    if (!m.cl.is_cpu()) return VolumeLayout::Linear;
    const bool holds_padded = m.have_volume && m.layout == VolumeLayout::Padded && m.owns_buffer &&
                              m.dims.x == volume.dims.x && m.dims.y == volume.dims.y && m.dims.z == volume.dims.z &&
                              m.type == volume.type;
    const uint64_t padded_bytes = uint64_t(volume.dims.x + 2) * uint64_t(volume.dims.y + 2) *
                                  uint64_t(volume.dims.z + 2) * voxel_size(volume.type);
    const uint64_t need = padded_bytes + (on_device ? 0 : voxel_bytes);
    const bool fits = holds_padded || uint64_t(m.cl.live_allocations().bytes) + need <= m.cl.info().global_mem;
    return fits ? VolumeLayout::Padded : VolumeLayout::Linear;
  };
  VolumeLayout layout = m.active == SamplerKind::Image ? VolumeLayout::Linear : resolve(m.layout_requested);
  if (on_device && layout == VolumeLayout::Bricked && !volume.data)
    throw Error(volume.source + ": the bricked layout needs the step's voxels on the host");
  // Allocations are kept while a series keeps its dims and type.
  bool same_shape = m.have_volume && m.dims.x == volume.dims.x && m.dims.y == volume.dims.y &&
                    m.dims.z == volume.dims.z && m.type == volume.type && m.layout == layout;

  cl_int err = CL_SUCCESS;
  cl::Event ev;
  m.dims = volume.dims;
  m.type = volume.type;
  m.spacing = volume.spacing;
  m.layout = layout;
  double ms = 0;
  if (m.active == SamplerKind::Image) {
    if (!same_shape || !m.volume_image()) {
      cl::ImageFormat format(CL_R, CL_FLOAT);
      if (volume.type == VoxelType::UInt8) format.image_channel_data_type = CL_UNORM_INT8;
      if (volume.type == VoxelType::UInt16) format.image_channel_data_type = CL_UNORM_INT16;
      if (volume.type == VoxelType::Int16) format.image_channel_data_type = CL_SNORM_INT16;
      m.volume_image = cl::Image3D(m.cl.context(), CL_MEM_READ_ONLY, format, volume.dims.x, volume.dims.y,
                                   volume.dims.z, 0, 0, nullptr, &err);
      if (!is_out_of_memory(err)) {
        cl_check(err, "clCreateImage", volume.source + " (" + human_bytes(voxel_bytes) + ")");
        m.cl.track(m.volume_image, voxel_bytes);
      }
    }
    // Drivers may allocate lazily, so the first copy can be where memory runs out.
    if (err == CL_SUCCESS && on_device) {  // a device-side copy: the step crossed the bus once
      err = m.cl.queue().enqueueCopyBufferToImage(*on_device, m.volume_image, 0, {0, 0, 0},
                                                  {volume.dims.x, volume.dims.y, volume.dims.z}, nullptr, &ev);
      if (!is_out_of_memory(err)) cl_check(err, "clEnqueueCopyBufferToImage", volume.source);
      if (err == CL_SUCCESS) err = ev.wait();
      if (!is_out_of_memory(err)) cl_check(err, "clWaitForEvents", volume.source);
    } else if (err == CL_SUCCESS) {
      err = m.cl.queue().enqueueWriteImage(m.volume_image, CL_TRUE, {0, 0, 0},
                                           {volume.dims.x, volume.dims.y, volume.dims.z}, 0, 0,
                                           const_cast<uint8_t*>(volume.data), nullptr, &ev);
      if (!is_out_of_memory(err)) cl_check(err, "clEnqueueWriteImage", volume.source);
    }
    if (err == CL_SUCCESS) {
      ms = ClContext::event_ms(ev);
      m.volume_buffer = cl::Buffer();
    } else {
      fall_back(std::string("the device could not allocate its 3-D image of ") + human_bytes(voxel_bytes) + " (" +
                cl_error_name(err) + ")");
      layout = m.layout = resolve(m.layout_requested);
      same_shape = false;
      if (on_device && layout == VolumeLayout::Bricked && !volume.data)
        throw Error(volume.source + ": the bricked layout needs the step's voxels on the host");
    }
  }
  if (m.active == SamplerKind::Image) {
    // uploaded above
  } else if (on_device && layout == VolumeLayout::Linear) {
    m.volume_buffer = *on_device;  // shared, not copied
  } else if (layout == VolumeLayout::Padded) {
    const uint64_t size = m.padded_count() * voxel_size(volume.type);
    check_fits_device(m.cl.info(), size, volume.source + " (padded)");
    if (!same_shape || !m.owns_buffer)
      m.volume_buffer = m.cl.buffer(CL_MEM_READ_ONLY, size, (volume.source + " (padded, " + human_bytes(size) + ")").c_str());
    if (on_device) {
      ms = m.pad(*on_device, volume.source);
    } else {  // the step goes up as it is and is padded there, as a shared step is; then the linear copy goes
      cl::Buffer linear = m.cl.buffer(CL_MEM_READ_ONLY, bytes, (volume.source + " (" + human_bytes(bytes) + ")").c_str());
      err = m.cl.queue().enqueueWriteBuffer(linear, CL_TRUE, 0, bytes, volume.data, nullptr, &ev);
      cl_check(err, "clEnqueueWriteBuffer", volume.source);
      ms = ClContext::event_ms(ev) + m.pad(linear, volume.source);
    }
    m.volume_image = cl::Image3D();
  } else {
    std::vector<uint8_t> bricked;
    if (layout == VolumeLayout::Bricked) {
      bricked = to_bricked(volume);
      check_fits_device(m.cl.info(), bricked.size(), volume.source + " (bricked)");
    }
    const uint8_t* data = bricked.empty() ? volume.data : bricked.data();
    const size_t size = bricked.empty() ? bytes : bricked.size();
    if (!same_shape || !m.owns_buffer) {
      m.volume_buffer = m.cl.buffer(CL_MEM_READ_ONLY, size, (volume.source + " (" + human_bytes(size) + ")").c_str());
    }
    err = m.cl.queue().enqueueWriteBuffer(m.volume_buffer, CL_TRUE, 0, size, data, nullptr, &ev);
    cl_check(err, "clEnqueueWriteBuffer", volume.source);
    ms = ClContext::event_ms(ev);
    m.volume_image = cl::Image3D();
  }
  m.owns_buffer = !(on_device && layout == VolumeLayout::Linear && m.active == SamplerKind::Buffer);
  m.have_volume = true;
  m.sample_mask_valid = false;  // a new step
  if (ms > 0) m.cl.record("upload", ms);
  return ms;
}

void Renderer::set_stride_limits(const std::vector<uint8_t>& limits, const Dims& cells, int cell_size) {
  Impl& m = *impl_;
  if (limits.size() != cells.count() || limits.empty() || cell_size < 1)
    throw Error("stride limits: " + std::to_string(limits.size()) + " limits for " + to_string(cells) + " cells");
  m.stride_limits = m.cl.buffer(CL_MEM_READ_ONLY, limits.size(), "stride limits");
  cl_check(m.cl.queue().enqueueWriteBuffer(m.stride_limits, CL_TRUE, 0, limits.size(), limits.data()),
           "clEnqueueWriteBuffer", "stride limits");
  m.stride_cells = cells;
  m.stride_cell_size = cell_size;
}

std::vector<uint8_t> Renderer::sample_mask(const RenderSettings& settings) {
  Impl& m = *impl_;
  if (!m.have_volume || m.tf_size == 0) throw Error("Renderer::sample_mask called before upload and set_transfer_function");
  const EmptinessMapping mapping = EmptinessMapping::from_settings(settings, m.type, SamplerKind::Buffer);
  const bool finite_map = std::isfinite(mapping.value_origin) && std::isfinite(mapping.value_to_tf);
  if (!m.uses_sample_mask(adaptive_kernel_mode(settings.adaptive), settings.preintegrated, finite_map)) return {};
  m.build_sample_mask(mapping);
  std::vector<uint8_t> mask(m.padded_count());
  cl_check(m.cl.queue().enqueueReadBuffer(m.sample_mask, CL_TRUE, 0, mask.size(), mask.data()), "clEnqueueReadBuffer",
           "sample mask");
  return mask;
}

void Renderer::set_stop_check(std::function<bool()> stop) { impl_->stop = std::move(stop); }

void Renderer::set_transfer_function(const TransferFunction& tf) {
  Impl& m = *impl_;
  if (tf.table.empty()) throw Error("transfer function '" + tf.name + "' has an empty table");
  // On CPUs the entries are followed by the table's pairs
  // (TVRAY_TF_PAIRS_AT, kernels/tvray_render_math.h).
  const size_t n = tf.table.size();
  std::vector<float> data(TVRAY_TF_PAIRS_AT(n) + (m.cl.is_cpu() ? TVRAY_TF_PAIR_FLOATS * n : 0));
  for (size_t i = 0; i < n; ++i)
    for (size_t c = 0; c < 4; ++c) {
      data[i * 4 + c] = tf.table[i][c];
      if (!m.cl.is_cpu()) continue;
      float* pair = &data[TVRAY_TF_PAIRS_AT(n) + TVRAY_TF_PAIR_FLOATS * i];
      pair[c] = tf.table[i][c];
      pair[4 + c] = tf.table[std::min(i + 1, n - 1)][c] - tf.table[i][c];
    }
  const size_t bytes = data.size() * sizeof(float);
  m.tf_buffer = m.cl.buffer(CL_MEM_READ_ONLY, bytes, "transfer function");
  cl_check(m.cl.queue().enqueueWriteBuffer(m.tf_buffer, CL_TRUE, 0, bytes, data.data()), "clEnqueueWriteBuffer",
           "transfer function");
  m.tf_size = int(tf.table.size());
  m.material = tf.material;
  m.tf = tf;
  m.preint_valid = false;
  m.sample_mask_valid = false;
  if (m.preint_table() && tf.table.size() * tf.table.size() * 16 != m.preint_table.getInfo<CL_MEM_SIZE>())
    m.preint_table = cl::Buffer();
}

Image Renderer::render(const Camera& camera, const RenderSettings& settings, FrameStats* stats,
                       const SkipView* skip, const float* display_background) {
  Impl& m = *impl_;
  if (!m.have_volume) throw Error("Renderer::render called before upload");
  if (m.tf_size == 0) throw Error("Renderer::render called before set_transfer_function");
  const RenderSetup s = make_render_setup(m.dims, m.spacing, camera, settings);

  tvray_render_params p;
  std::memset(&p, 0, sizeof p);
  copy3(p.eye, s.ray_plane_centre.data());
  p.plane_distance = float(s.ray_plane_distance);
  copy3(p.forward, s.frame.forward.data());
  copy3(p.right, s.frame.right.data());
  copy3(p.up, s.frame.up.data());
  copy3(p.box_min, s.box.min);
  copy3(p.box_max, s.box.max);
  copy3(p.voxels_per_unit, s.voxels_per_unit);
  p.step = float(s.step);
  p.ert_threshold = float(settings.ert_threshold);
  p.opacity_exponent = float(s.opacity_exponent);
  p.density = float(settings.density);
  const double norm = m.active == SamplerKind::Image ? image_value_scale(m.type) : 1.0;
  const TfCoordMap tf_coord = s.tf_coord.for_sampler(norm);
  p.value_origin = float(tf_coord.origin);
  p.value_to_tf = float(tf_coord.to_tf);
  p.dims[0] = int(m.dims.x);
  p.dims[1] = int(m.dims.y);
  p.dims[2] = int(m.dims.z);
  p.width = settings.width;
  p.height = settings.height;
  p.tf_size = m.tf_size;
  p.orthographic = s.frame.orthographic ? 1 : 0;
  p.max_samples = s.max_samples;
  const int adaptive = adaptive_kernel_mode(settings.adaptive);
  if (adaptive == TVRAY_ADAPTIVE_BOUNDED) {
    const uint32_t cs = uint32_t(std::max(m.stride_cell_size, 1));
    const Dims want{(m.dims.x + cs - 1) / cs, (m.dims.y + cs - 1) / cs, (m.dims.z + cs - 1) / cs};
    if (!m.stride_limits() || m.stride_cell_size < 1 || want.x != m.stride_cells.x || want.y != m.stride_cells.y ||
        want.z != m.stride_cells.z)
      throw Error("bounded adaptive sampling: the renderer has no stride limits for this volume (the step pipeline builds "
                  "them from the emptiness grid)");
  }
  p.max_stride = effective_max_stride(settings, s.step, s.voxels_per_unit, std::max(m.stride_cell_size, 1));
  p.adaptive_tolerance = float(settings.adaptive_tolerance);
  p.stride_cell_size = std::max(m.stride_cell_size, 1);
  p.stride_cells[0] = int(m.stride_cells.x);
  p.stride_cells[1] = int(m.stride_cells.y);
  p.stride_cells[2] = int(m.stride_cells.z);
  const bool lit = shading_on(settings.shade, m.material);
  p.ambient = float(m.material.ambient);
  p.diffuse = float(m.material.diffuse);
  p.specular = float(m.material.specular);
  p.specular_power = float(m.material.specular_power);
  p.band_scatter = 1;  // one band: the launch's own rows (kernels/tvray_band.h)

  const size_t pixels = size_t(settings.width) * settings.height;
  cl_int err = CL_SUCCESS;
  if (!m.stride_limits()) {  // a valid argument for the modes that never read it
    const uint8_t one = 1;
    m.stride_limits = m.cl.buffer(CL_MEM_READ_ONLY, 1, "stride limits");
    cl_check(m.cl.queue().enqueueWriteBuffer(m.stride_limits, CL_TRUE, 0, 1, &one), "clEnqueueWriteBuffer",
             "stride limits");
  }
  if (pixels > m.image_capacity) {
    // The per-pixel counts are the largest of the image's buffers.
    const uint64_t largest = uint64_t(pixels) * 4 * sizeof(cl_uint);
    if (largest > m.cl.info().max_alloc)
      throw Error("image size " + std::to_string(settings.width) + "x" + std::to_string(settings.height) + ": the image's " +
                  "per-pixel buffers need " + human_bytes(largest) + " each but device '" + m.cl.info().name +
                  "' allows at most " + human_bytes(m.cl.info().max_alloc) + " in one allocation");
    m.image_buffer = m.cl.buffer(CL_MEM_WRITE_ONLY, pixels * 4 * sizeof(float), "image");
    m.samples_buffer = m.cl.buffer(CL_MEM_WRITE_ONLY, pixels * sizeof(cl_uint), "samples");
    m.counts_buffer = m.cl.buffer(CL_MEM_WRITE_ONLY, pixels * 4 * sizeof(cl_uint), "per-pixel counts");
    m.host_image = PinnedHost(m.cl, pixels * 4 * sizeof(float), "image read-back");
    m.host_samples = PinnedHost(m.cl, pixels * sizeof(cl_uint), "samples read-back");
    m.host_counts = PinnedHost(m.cl, pixels * 4 * sizeof(cl_uint), "per-pixel counts read-back");
    m.rgb8_buffer = m.cl.buffer(CL_MEM_WRITE_ONLY, pixels * 3, "display bytes");
    m.host_rgb8 = PinnedHost(m.cl, pixels * 3, "display bytes read-back");
    m.image_capacity = pixels;
  }
  if (!m.bound_buffer()) {
    m.bound_buffer = m.cl.buffer(CL_MEM_READ_WRITE, sizeof(cl_uint), "bound counter");
  }
  const cl_uint zero = 0;
  cl_check(m.cl.queue().enqueueWriteBuffer(m.bound_buffer, CL_TRUE, 0, sizeof zero, &zero), "clEnqueueWriteBuffer");

  double preintegrate_ms = 0;
  if (settings.preintegrated) {
    if (adaptive != TVRAY_ADAPTIVE_OFF)
      throw Error("pre-integration does not combine with adaptive sampling (a pre-integrated segment is one step)");
    preintegrate_ms = m.preintegrate(p.density, p.opacity_exponent);
  }
  const int method = skip ? skip->method : TVRAY_SKIP_NONE;
  const bool skipping = method != TVRAY_SKIP_NONE;
  const bool finite_map = std::isfinite(p.value_origin) && std::isfinite(p.value_to_tf);
  const bool masked = skipping && m.uses_sample_mask(adaptive, settings.preintegrated, finite_map);
  const double sample_mask_ms =
      masked ? m.build_sample_mask(EmptinessMapping::from_settings(settings, m.type, SamplerKind::Buffer)) : 0;
  cl::Kernel k = m.kernel(method, adaptive, lit, settings.preintegrated, finite_map, masked);
  const char* kernel_name = skipping ? "render_skip" : "render_naive";
  int arg = 0;
  cl_check(k.setArg(arg++, sizeof p, &p), "clSetKernelArg", "render params");
  if (m.active == SamplerKind::Image)
    cl_check(k.setArg(arg++, m.volume_image), "clSetKernelArg", "volume image");
  else
    cl_check(k.setArg(arg++, m.volume_buffer), "clSetKernelArg", "volume buffer");
  cl_check(k.setArg(arg++, settings.preintegrated ? m.preint_table : m.tf_buffer), "clSetKernelArg", "tf");
  cl_check(k.setArg(arg++, m.image_buffer), "clSetKernelArg", "image");
  cl_check(k.setArg(arg++, m.samples_buffer), "clSetKernelArg", "samples");
  if (skipping) set_kernel_arg(k, arg++, m.counts_buffer, "per-pixel counts");
  cl_check(k.setArg(arg++, m.bound_buffer), "clSetKernelArg", "bound hits");

  const auto [lx, ly] = m.local_size();
  if (skipping) {
    if (!skip->bytes || !(*skip->bytes)()) throw Error("render: the skipping structure is not built");
    set_kernel_arg(k, arg++, *skip->bytes, "structure");
    tvray_skip_params sp{};
    sp.node_stride = skip->node_stride;
    for (int a = 0; a < 3; ++a) sp.cells[a] = skip->cells[a];
    sp.cell_size = skip->cell_size;
    sp.depth = skip->depth;
    sp.stack_capacity = skip->stack_capacity;
    sp.mixed_dda = skip->mixed_cells ? 1 : 0;
    cl_check(k.setArg(arg++, sizeof sp, &sp), "clSetKernelArg", "skip params");
    // One stack per work-item in local memory (thesis: shared memory).
    cl_check(k.setArg(arg++, cl::Local(lx * ly * size_t(skip->stack_capacity) * 8)), "clSetKernelArg", "stacks");
    // A valid buffer either way: the kernel reads it only when mixed_dda is set.
    set_kernel_arg(k, arg++, skip->mixed_cells ? *skip->mixed_cells : *skip->bytes, "mixed-leaf occupancy");
  }
  set_kernel_arg(k, arg++, m.stride_limits, "stride limits");
  // Read only with -DTVRAY_SAMPLE_MASK; any valid buffer otherwise.
  if (skipping) set_kernel_arg(k, arg++, masked ? m.sample_mask : m.stride_limits, "sample mask");
  // The frame in row bands, one launch each (host/render/frame_bands.hpp):
  // the stop check is asked between them. The last (on GPUs mostly the
  // only) band is waited for by the read-backs, as a frame of one launch.
  const size_t global_w = (settings.width + lx - 1) / lx * lx, group_rows = (settings.height + ly - 1) / ly;
  const double frame_pixels = double(global_w) * double(group_rows * ly);
  FrameBands bands(global_w, group_rows, ly, m.cl.is_cpu(), m.cl.developer().band_pixels,
                   m.ms_per_pixel >= 0 ? m.ms_per_pixel * frame_pixels : -1.0);
  std::vector<cl::Event> band_events;
  for (;;) {
    if (!bands.last() || bands.first_group() > 0) {  // a frame of one band keeps its parameters' 0 and 1
      p.band_group = int(bands.first_group());
      p.band_scatter = bands.scatter();
      cl_check(k.setArg(0, sizeof p, &p), "clSetKernelArg", "render params");
    }
    cl::Event ev;
    err = m.cl.queue().enqueueNDRangeKernel(k, cl::NullRange, cl::NDRange(global_w, bands.groups() * ly),
                                            cl::NDRange(lx, ly), nullptr, &ev);
    cl_check(err, "clEnqueueNDRangeKernel", kernel_name);
    band_events.push_back(ev);
    if (bands.last()) break;
    cl_check(ev.wait(), "clWaitForEvents", kernel_name);
    bands.advance(ClContext::event_ms(ev));  // the device's time: a first launch's build does not count
    if (m.stop && m.stop()) throw RenderStopped();
  }

  Image img;
  img.width = settings.width;
  img.height = settings.height;
  cl_uint bound_hits = 0;
  double readback_ms = 0;
  const auto read = [&](const cl::Buffer& from, size_t size, void* to, const char* what) {
    cl::Event done;
    cl_check(m.cl.queue().enqueueReadBuffer(from, CL_TRUE, 0, size, to, nullptr, &done), "clEnqueueReadBuffer", what);
    readback_ms += ClContext::event_ms(done);
  };
  if (display_background) {
    // A PNG's bytes made on the device: a quarter of the image's bytes cross the bus.
    readback_ms += enqueue_display(m.cl, m.image_buffer, m.rgb8_buffer, pixels, display_background);
    read(m.rgb8_buffer, pixels * 3, m.host_rgb8.data(), "display bytes");
    const uint8_t* rgb = static_cast<const uint8_t*>(m.host_rgb8.data());
    img.rgb8.assign(rgb, rgb + pixels * 3);
    for (int c = 0; c < 3; ++c) img.display_background[c] = display_background[c];
  } else {
    read(m.image_buffer, pixels * 4 * sizeof(float), m.host_image.data(), "image");
    const float* rgba = static_cast<const float*>(m.host_image.data());
    img.rgba.assign(rgba, rgba + pixels * 4);
  }
  read(m.samples_buffer, pixels * sizeof(cl_uint), m.host_samples.data(), "samples");
  read(m.bound_buffer, sizeof bound_hits, &bound_hits, "bound hits");
  if (skipping) read(m.counts_buffer, pixels * 4 * sizeof(cl_uint), m.host_counts.data(), "per-pixel counts");
  const cl_uint* samples = static_cast<const cl_uint*>(m.host_samples.data());
  const cl_uint* counts = static_cast<const cl_uint*>(m.host_counts.data());
  const size_t count_values = skipping ? pixels * 4 : 0;
  double ms = 0;
  for (const cl::Event& ev : band_events) ms += ClContext::event_ms(ev);
  m.cl.record(kernel_name, ms);
  m.ms_per_pixel = ms / frame_pixels;
  if (stats) {
    stats->render_ms = ms;
    stats->bands = int(band_events.size());
    stats->readback_ms = readback_ms;
    stats->group_w = int(lx);
    stats->group_h = int(ly);
    stats->sample_batch = adaptive == TVRAY_ADAPTIVE_OFF ? m.sample_batch(skipping) : 1;
    stats->max_stride = p.max_stride;
    stats->preintegrate_ms = preintegrate_ms;
    stats->sample_mask_ms = sample_mask_ms;
    stats->samples = 0;
    for (size_t i = 0; i < pixels; ++i) stats->samples += samples[i];
    stats->bound_hits = bound_hits;
    stats->visited = stats->empty_boxes = stats->filled_boxes = 0;
    for (size_t i = 0; i < count_values; i += 4) {
      stats->visited += counts[i];
      stats->empty_boxes += counts[i + 1];
      stats->filled_boxes += counts[i + 2];
    }
    if (stats->keep_pixel_counts) {
      stats->pixel_samples.assign(samples, samples + pixels);
      stats->pixel_visited.assign(pixels, 0);
      stats->pixel_empty_boxes.assign(pixels, 0);
      stats->pixel_filled_boxes.assign(pixels, 0);
      // The skipping kernel counts its reads; the naive ray composites one
      // interval, read in batches of its samples.
      stats->pixel_reads.resize(pixels);
      for (size_t i = 0; i < pixels; ++i)
        stats->pixel_reads[i] = count_values == 0 ? cl_uint(f32::tvray_batch_reads(int(samples[i]), stats->sample_batch))
                                               : counts[4 * i + 3];
      for (size_t i = 0; i < pixels && count_values > 0; ++i) {
        stats->pixel_visited[i] = counts[4 * i];
        stats->pixel_empty_boxes[i] = counts[4 * i + 1];
        stats->pixel_filled_boxes[i] = counts[4 * i + 2];
      }
    }
  }
  return img;
}

}  // namespace tvray
