#pragma once
// One time step's path through tvray, the same for `render`, `info` and
// `bench`: read the step's file -> upload it once into a device volume that
// the emptiness grid and the renderer share -> grid (min/max, classify,
// summed table) -> structure build -> render -> read back. While a step
// works, a reader thread reads the steps after it (several preads in flight,
// straight into reusable staging memory: pinned host memory on GPUs, the
// device volumes themselves on CPUs) and an upload thread copies them on a
// queue of their own into the next device volume. Device volumes are
// allocated once per series: two, or (residency) one per distinct step,
// read and uploaded once per pipeline however often the step comes back.
#include <functional>
#include <memory>
#include <string>
#include <vector>

#include "tvray/base/transfer_function.hpp"
#include "tvray/device/opencl.hpp"
#include "tvray/render/renderer.hpp"
#include "tvray/skip/skipping.hpp"
#include "tvray/volume/volume.hpp"

namespace tvray {

// One step's phases (ms). read and wall are host clocks; upload, grid,
// build, render and readback come from profiling events.
struct StepTimes {
  int step = 0;  // the series' time index
  double read_ms = 0, upload_ms = 0, grid_ms = 0, build_ms = 0, render_ms = 0, readback_ms = 0;
  // The renderer's device-side copy of the step in its own layout: the 3-D
  // image (image sampler) or the padded buffer (CPUs); 0 when it samples the
  // step's device volume itself.
  double layout_ms = 0;
  bool inflated = false;  // read_ms inflated a gzip stream
  int read_threads = 0;   // reads in flight at once for this step (0: resident, not read)
  bool resident = false;  // already on the device from an earlier visit: neither read nor uploaded
  double wait_ms = 0;  // the step's start waited this long for its read and upload
  double wall_ms = 0;  // from the step's start to StepPipeline::finish_step()
  // Of read + upload, the share that ran while the step before worked
  // (0 for the first step, which nothing hides).
  double upload_hidden_fraction = 0;
};

// The stage that limits a step's period where the stages overlap: the
// longest of read (or "inflate" for gzip), upload, render (layout + grid +
// build + render), readback and write (`write_ms`, the caller's).
const char* bound_stage(const StepTimes& times, double write_ms = 0);

struct PipelineOptions {
  SamplerKind sampler = SamplerKind::Auto;
  VolumeLayout layout = VolumeLayout::Auto;
  SkipConfig structure;   // naive: no structure (and no grid unless `grid`)
  bool auto_structure = false;  // replace `structure` by auto_config() for this device and series
  int cell_size = 8;
  bool grid = false;     // build and classify the emptiness grid even for naive (`tvray info`)
  bool prefetch = true;  // overlap the next steps' reads and uploads with this step's work
  // Steps read ahead of the current one (host staging buffers, at least 1;
  // capped by prefetch_bytes). On CPUs each is a device volume.
  int prefetch_depth = 2;
  uint64_t prefetch_bytes = 0;  // host memory the read-ahead may hold (0: no cap beyond the depth)
  // Keep every distinct step on the device: read and uploaded once, however
  // often the step list visits it. Auto: on where some step is visited more
  // than once and all fit in 80 % of the device memory tvray does not hold,
  // beside a working set of two steps (StepPipeline::residency_note() says so).
  enum class Residency { Off, On, Auto } resident = Residency::Off;
  ReadOptions read;
  // Asked before each step starts: true ends the series there, after the
  // step before has been finished (next() returns false, stopped() says
  // why). Also asked between the row bands of a frame too large for one
  // launch (Renderer::set_stop_check): true there drops that frame, render()
  // throws RenderStopped and stopped() says so. The CLI answers it from its
  // SIGINT flag; the core installs no signal handler.
  std::function<bool()> stop_requested;
};

class StepPipeline {
 public:
  // `steps`: indices into `series`, in the order they are processed. The
  // series, the context and the transfer function must outlive the pipeline.
  StepPipeline(ClContext& cl, const VolumeSeries& series, std::vector<int> steps, const TransferFunction& tf,
               const RenderSettings& settings, const PipelineOptions& options);
  ~StepPipeline();

  // Finishes the current step if that was not done, then makes the next
  // step current: waits for its read and upload, starts the ones after it,
  // binds it to the renderer and builds the grid and the structure. false
  // when no step is left. A step whose file fails throws here, after every
  // step before it has been processed. Also false once
  // PipelineOptions::stop_requested says so, with steps left.
  bool next();
  // Whether next() ended the series early, or render() dropped a frame
  // (RenderStopped), because stop_requested said so.
  bool stopped() const;
  // The current step: its series index and host voxels (borrowed staging
  // memory, valid until next(); a resident step's later visits read nothing,
  // so their data is null, while dims and the non-finite count stay).
  int index() const;
  const VolumeView& volume() const;
  // Renders the current step; its render and readback times add to the step's.
  // `display_background`: as Renderer::render (the PNG's bytes, read back as 8 bits).
  // Throws RenderStopped where stop_requested stopped the frame between its bands.
  Image render(const Camera& camera, const RenderSettings& settings, FrameStats* stats = nullptr,
               const float* display_background = nullptr);
  // Ends the current step's wall clock (call after its outputs are written).
  const StepTimes& finish_step();
  const StepTimes& times() const;

  const SkipConfig& structure() const;  // normalized
  bool resident() const;  // whether the steps are kept on the device
  // Why residency is on or off when Auto chose it ("" otherwise).
  const std::string& residency_note() const;
  // How many steps the reader holds ahead of the current one.
  int prefetch_depth() const;
  const BuildReport& build_report() const;  // the current step's grid and structure phases
  Renderer& renderer();
  EmptySpaceSkipping* skipping();  // nullptr without a grid
  const SkipView* view() const;    // nullptr for naive

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

}  // namespace tvray
