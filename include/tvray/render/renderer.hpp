#pragma once
// The device renderer: uploads one time step, renders images of it.
#include <cstdint>
#include <exception>
#include <functional>
#include <memory>
#include <string>
#include <vector>

#include "tvray/base/image.hpp"
#include "tvray/base/render_settings.hpp"
#include "tvray/device/opencl.hpp"
#include "tvray/render/camera.hpp"
#include "tvray/volume/volume.hpp"

namespace tvray {

// The largest stride a render with `settings` takes (1 when off); bounded:
// halved until stride * step fits one cell edge of `cell_size` voxels.
int effective_max_stride(const RenderSettings& settings, double step, const double voxels_per_unit[3], int cell_size);

// Geometry of a volume in world space: centred at the origin, longest
// physical side spanning [-1, 1] (thesis 3.2.1).
struct VolumeBox {
  double min[3], max[3];
};
VolumeBox volume_box(const Dims& dims, const std::array<double, 3>& spacing);
double default_step(const Dims& dims);  // 2 / (5 * max(dims))

struct FrameStats {
  double upload_ms = 0, render_ms = 0;
  double readback_ms = 0;  // image and counters back to the host (events)
  uint64_t samples = 0;
  uint64_t bound_hits = 0;  // rays stopped by a loop bound (sample count or traversal steps; should be 0)
  // Empty-space skipping only: nodes or cells visited, boxes met (sums over the image).
  uint64_t visited = 0, empty_boxes = 0, filled_boxes = 0;
  // The work-group shape the kernel ran with (pixels in x, y), and the
  // samples its compositing loop reads at once (DeveloperOptions::sample_batch_*).
  int group_w = 0, group_h = 0, sample_batch = 0;
  int max_stride = 1;  // adaptive sampling's largest stride after the cell cap (1: fixed step)
  double preintegrate_ms = 0;  // the pre-integrated table's build before this frame (0: kept from the last)
  // The skipping kernels' sample mask, classified for this step before this
  // frame on CPUs (0: kept from the last, or not used).
  double sample_mask_ms = 0;
  // Launches the frame took: its row bands (host/render/frame_bands.hpp).
  int bands = 0;
  // Per pixel, row 0 at the top, filled if keep_pixel_counts is set before render().
  bool keep_pixel_counts = false;
  std::vector<uint32_t> pixel_samples, pixel_visited, pixel_empty_boxes, pixel_filled_boxes;
  // The ray's chain of dependent sample reads: the batches it read.
  std::vector<uint32_t> pixel_reads;
};

struct SkipView;  // tvray/skip/skipping.hpp

// Thrown by Renderer::render when its stop check said so between two bands
// of a frame: the frame is dropped, nothing of it comes back.
class RenderStopped : public std::exception {
 public:
  const char* what() const noexcept override { return "the frame was stopped between two of its bands"; }
};

class Renderer {
 public:
  // The layout applies to the buffer sampler; images are laid out by the driver.
  Renderer(ClContext& cl, SamplerKind sampler = SamplerKind::Auto, VolumeLayout layout = VolumeLayout::Auto);
  ~Renderer();
  SamplerKind sampler() const;
  // Why the last upload rendered with the buffer sampler although the image
  // one was asked for (or chosen by auto): the volume exceeds the device's
  // 3-D image limits, its image copy does not fit the device's memory, or
  // the device failed to allocate it. "" when it did not fall back.
  const std::string& fallback() const;
  VolumeLayout layout() const;  // the layout in use (Linear for images; never Auto after an upload)
  // Uploads a step (replaces the previous one); returns upload ms (events).
  // With `on_device` (the step's voxels already on this device, linear, as
  // StepPipeline holds them) nothing crosses the bus again: the buffer
  // sampler reads that buffer itself (linear) or pads a copy of it on the
  // device (padded), the image sampler copies it on the device, and only the
  // bricked layout rebuilds from the host voxels. Device
  // allocations are kept while the dims and type stay.
  double upload(const VolumeView& volume, const cl::Buffer* on_device = nullptr);
  void set_transfer_function(const TransferFunction& tf);
  // Bounded adaptive sampling's per-cell stride limits (tvray::cell_stride_limits)
  // over cells of `cell_size` voxels of the uploaded volume; kept until replaced.
  void set_stride_limits(const std::vector<uint8_t>& limits, const Dims& cells, int cell_size);
  // Asked between the launches of a frame rendered in row bands (one too
  // large for one band, host/render/frame_bands.hpp): true drops the frame,
  // render() throws RenderStopped. A frame of one band always finishes.
  // Empty (the default): never stops.
  void set_stop_check(std::function<bool()> stop);
  // With `skip` (a structure of EmptySpaceSkipping over the same step), only
  // the intervals its traversal reports as non-empty are sampled; the image
  // is bitwise the naive one.
  // With `display_background` (RGB in [0, 1]) the image comes back as the
  // display bytes a PNG holds over that background (Image::rgb8, made on the
  // device by kernels/display.cl: a quarter of the bytes), not as floats.
  Image render(const Camera& camera, const RenderSettings& settings, FrameStats* stats = nullptr,
               const SkipView* skip = nullptr, const float* display_background = nullptr);
  // The sample mask the skipping kernels read under `settings` on CPUs
  // (kernels/emptiness.cl, classify_stencils), one byte per voxel of the
  // padded layout; empty where the renderer reads none (GPUs, float voxels,
  // other layouts, adaptive or pre-integrated sampling). For tests.
  std::vector<uint8_t> sample_mask(const RenderSettings& settings);

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

// display_rgb8 (tvray/base/image.hpp) on the device: `image` uploaded and
// converted by the kernel Renderer::render uses for its 8-bit read-back.
// For tests: the device's bytes must be the host's.
std::vector<uint8_t> display_rgb8_on_device(ClContext& cl, const Image& image, const float background[3]);

// The double-precision host reference: same model, same lattice, same
// compositing loop (kernels/tvray_composite_loop.h instantiated with double).
Image render_reference(const Volume& volume, const TransferFunction& tf, const Camera& camera,
                       const RenderSettings& settings, uint64_t* samples = nullptr,
                       uint64_t* bound_hits = nullptr);  // rays the per-ray sample bound stopped

}  // namespace tvray
