#include "tvray/pipeline.hpp"

#include <algorithm>
#include <chrono>
#include <cstring>
#include <future>

#include "tvray/base/error.hpp"
#include "tvray/render/adaptive.hpp"
#include "tvray/skip/occupancy_window.hpp"

namespace tvray {

namespace {

using Clock = std::chrono::steady_clock;

double ms_since(Clock::time_point start) {
  return std::chrono::duration<double, std::milli>(Clock::now() - start).count();
}

bool is_grid_phase(const std::string& name) { return name == "minmax" || name == "classify" || name == "summed"; }

}  // namespace

// One of the two device volumes: a step's voxels on the device, the host
// copy they came from, and (GPUs) the pinned staging memory of the upload.
struct Slot {
  Volume volume;
  cl::Buffer device;
  cl::Buffer pinned;
  void* pinned_ptr = nullptr;
  cl::Event uploaded;
  double read_ms = 0;
};

struct StepPipeline::Impl {
  ClContext& cl;
  const VolumeSeries& series;
  std::vector<int> steps;
  const TransferFunction& tf;
  RenderSettings settings;
  PipelineOptions options;
  SkipConfig structure;
  cl::CommandQueue transfer;  // the uploads' own queue, so they overlap the main queue's kernels
  uint64_t step_bytes = 0;
  Slot slots[2];
  int slot_count = 1;
  std::future<void> pending;  // the read and upload of steps[position + 1]
  size_t position = 0;        // steps[position - 1] is current once next() has run
  bool current = false, finished = true;
  bool stopped = false;  // stop_requested ended the series with steps left
  Clock::time_point step_start;
  StepTimes times;
  BuildReport build;
  Renderer renderer;
  std::unique_ptr<EmptySpaceSkipping> skipping;
  std::unique_ptr<OccupancyWindow> window;  // --update window:K
  SkipView view;
  bool has_view = false;

  Impl(ClContext& c, const VolumeSeries& s, std::vector<int> st, const TransferFunction& t, const RenderSettings& rs,
       const PipelineOptions& o)
      : cl(c), series(s), steps(std::move(st)), tf(t), settings(rs), options(o), structure(normalized(o.structure)),
        renderer(c, o.sampler, o.layout) {
    if (options.auto_structure) {
      const Dims& d = series.dims();
      const uint32_t cs = uint32_t(std::max(options.cell_size, 1));
      SkipConfig chosen = auto_config(cl.is_cpu(), Dims{(d.x + cs - 1) / cs, (d.y + cs - 1) / cs, (d.z + cs - 1) / cs});
      chosen.update = options.structure.update;
      structure = normalized(chosen);
    }
    for (int i : steps)
      if (i < 0 || i >= series.step_count())
        throw Error("step pipeline: step index " + std::to_string(i) + " outside the series' " +
                    std::to_string(series.step_count()) + " steps");
    step_bytes = series.dims().count() * voxel_size(series.type());
    const std::string source = series.step_count() > 0 ? series.step_file(0) : std::string("volume");
    check_fits_device(cl.info(), step_bytes, source);
    cl_int err = CL_SUCCESS;
    transfer = cl::CommandQueue(cl.context(), cl.device(), CL_QUEUE_PROFILING_ENABLE, &err);
    cl_check(err, "clCreateCommandQueue", "upload queue");
    // Two volumes only where a second step can overlap and both fit twice
    // over in device memory (the structures and the renderer need room too).
    slot_count = options.prefetch && steps.size() > 1 && 4 * step_bytes <= cl.info().global_mem ? 2 : 1;
    for (int k = 0; k < slot_count; ++k) {
      Slot& slot = slots[k];
      slot.device = cl.buffer(CL_MEM_READ_ONLY, step_bytes, "step volume");
      // Pinned memory makes a GPU's upload a DMA that runs beside kernels;
      // on CPUs device memory is host memory, and the copy would only cost.
      if (!cl.is_cpu()) {
        slot.pinned = cl.buffer(CL_MEM_READ_ONLY | CL_MEM_ALLOC_HOST_PTR, step_bytes, "pinned staging");
        slot.pinned_ptr = transfer.enqueueMapBuffer(slot.pinned, CL_TRUE, CL_MAP_WRITE, 0, step_bytes, nullptr,
                                                    nullptr, &err);
        cl_check(err, "clEnqueueMapBuffer", "pinned staging");
      }
    }
    // Bounded adaptive sampling takes its stride limits from the grid's cell
    // min/max, so the grid is built for the naive renderer too.
    if (options.grid || structure.structure != Structure::Naive || settings.adaptive == AdaptiveMode::Bounded)
      skipping = std::make_unique<EmptySpaceSkipping>(cl, options.cell_size);
    if (skipping && structure.update.mode == UpdateMode::Window) {
      window = std::make_unique<OccupancyWindow>(cl, options.cell_size);
      skipping->set_window(window.get());
    }
  }

  ~Impl() {
    try {
      if (pending.valid()) pending.wait();
      transfer.finish();
      for (Slot& slot : slots)
        if (slot.pinned_ptr) transfer.enqueueUnmapMemObject(slot.pinned, slot.pinned_ptr);
      transfer.finish();
    } catch (...) {  // a destructor reports nothing; the step's own error was thrown already
    }
  }

  // Reads steps[p] into `slot` and starts its upload on the transfer queue
  // (a second host thread runs this for the step after the current one).
  void fetch(Slot& slot, size_t p) {
    const Clock::time_point start = Clock::now();
    slot.volume = series.load(steps[p]);
    if (slot.volume.bytes.size() != step_bytes)
      throw Error(slot.volume.source + ": step holds " + std::to_string(slot.volume.bytes.size()) +
                  " bytes, the series' first step " + std::to_string(step_bytes));
    const void* source = slot.volume.bytes.data();
    if (slot.pinned_ptr) {
      std::memcpy(slot.pinned_ptr, source, step_bytes);
      source = slot.pinned_ptr;
    }
    slot.read_ms = ms_since(start);
    cl_check(transfer.enqueueWriteBuffer(slot.device, CL_FALSE, 0, step_bytes, source, nullptr, &slot.uploaded),
             "clEnqueueWriteBuffer", slot.volume.source);
    cl_check(transfer.flush(), "clFlush", "upload queue");
  }

  Slot& slot_of(size_t p) { return slots[p % size_t(slot_count)]; }

  void finish() {
    if (current && !finished) {
      times.wall_ms = ms_since(step_start);
      finished = true;
    }
  }

  // Bounded adaptive sampling: the stride limit of every cell
  // (tvray_range_stride_limit) from the grid's min/max, computed on the host
  // (a few ten thousand cells) and handed to the renderer. Its host time
  // counts as the grid's ("stride_limits").
  void set_stride_limits() {
    const Clock::time_point start = Clock::now();
    bind_stride_limits(renderer, skipping->grid(), tf, settings);
    const double ms = ms_since(start);
    times.grid_ms += ms;
    build.phases.push_back({"stride_limits", ms});
  }

  bool advance() {
    finish();
    if (position >= steps.size()) {
      current = false;
      return false;
    }
    if (options.stop_requested && options.stop_requested()) {
      current = false;
      stopped = true;
      return false;  // a prefetched step is dropped; the destructor waits for its read
    }
    const size_t p = position++;
    step_start = Clock::now();
    times = StepTimes{};
    times.step = series.time_index(steps[p]);
    Slot& slot = slot_of(p);
    const bool prefetched = pending.valid();
    if (prefetched)
      pending.get();  // rethrows the reader's error
    else
      fetch(slot, p);
    cl_check(slot.uploaded.wait(), "clWaitForEvents", slot.volume.source);
    times.wait_ms = ms_since(step_start);
    times.read_ms = slot.read_ms;
    times.upload_ms = ClContext::event_ms(slot.uploaded);
    const double transfer_ms = times.read_ms + times.upload_ms;
    times.upload_hidden_fraction =
        prefetched && transfer_ms > 0 ? std::clamp(1.0 - times.wait_ms / transfer_ms, 0.0, 1.0) : 0.0;
    current = true;
    finished = false;

    // The step after this one reads and uploads into the other volume,
    // which the step before this one has finished with.
    if (slot_count == 2 && position < steps.size()) {
      const size_t following = position;
      pending = std::async(std::launch::async, [this, following] { fetch(slot_of(following), following); });
    }

    times.upload_ms += renderer.upload(slot.volume, &slot.device);  // the image sampler's device copy, if any
    build = BuildReport{};
    has_view = false;
    if (skipping) {
      skipping->build_grid(slot.device, slot.volume.dims, slot.volume.type);
      skipping->classify(tf, settings, renderer.sampler());
      const EmptinessTimes& g = skipping->grid().times();
      times.grid_ms = g.minmax_ms + g.classify_ms + g.summed_ms;
      build.phases = {{"minmax", g.minmax_ms}, {"classify", g.classify_ms}, {"summed", g.summed_ms}};
      if (settings.adaptive == AdaptiveMode::Bounded) set_stride_limits();
      if (structure.structure != Structure::Naive) {
        // A window's first step reads the window's steps and unites their
        // occupancy (its cost is this step's build).
        double window_ms = 0;
        if (window && (p % size_t(structure.update.window)) == 0)
          window_ms = window->fill(series, steps, p, structure.update.window, tf, settings, renderer.sampler());
        if (window) {
          build.phases.push_back({"window", window_ms});
          times.build_ms += window_ms;
        }
        BuildReport structure_build = skipping->prepare(structure);
        for (const auto& phase : structure_build.phases)
          if (!is_grid_phase(phase.first)) {
            build.phases.push_back(phase);
            times.build_ms += phase.second;
          }
        build.kd_depth_ms = structure_build.kd_depth_ms;
        build.kd_live = structure_build.kd_live;
        build.update_action = structure_build.update_action;
        build.update_reason = structure_build.update_reason;
        build.kd_stats = structure_build.kd_stats;
        build.has_kd_stats = structure_build.has_kd_stats;
        has_view = skipping->view(structure, view);
      }
    }
    return true;
  }
};

StepPipeline::StepPipeline(ClContext& cl, const VolumeSeries& series, std::vector<int> steps,
                           const TransferFunction& tf, const RenderSettings& settings, const PipelineOptions& options)
    : impl_(std::make_unique<Impl>(cl, series, std::move(steps), tf, settings, options)) {
  impl_->renderer.set_transfer_function(tf);
}

StepPipeline::~StepPipeline() = default;

bool StepPipeline::next() { return impl_->advance(); }

bool StepPipeline::stopped() const { return impl_->stopped; }

int StepPipeline::index() const {
  if (!impl_->current) throw Error("StepPipeline: no current step (call next() first)");
  return impl_->steps[impl_->position - 1];
}

const Volume& StepPipeline::volume() const {
  if (!impl_->current) throw Error("StepPipeline: no current step (call next() first)");
  return impl_->slot_of(impl_->position - 1).volume;
}

Image StepPipeline::render(const Camera& camera, const RenderSettings& settings, FrameStats* stats) {
  Impl& m = *impl_;
  if (!m.current) throw Error("StepPipeline::render: no current step (call next() first)");
  FrameStats local;
  FrameStats& st = stats ? *stats : local;
  Image img = m.renderer.render(camera, settings, &st, m.has_view ? &m.view : nullptr);
  if (m.has_view) m.skipping->record_render(m.structure, st.render_ms);
  m.times.render_ms += st.render_ms;
  m.times.readback_ms += st.readback_ms;
  return img;
}

const StepTimes& StepPipeline::finish_step() {
  impl_->finish();
  return impl_->times;
}

const StepTimes& StepPipeline::times() const { return impl_->times; }
const SkipConfig& StepPipeline::structure() const { return impl_->structure; }
const BuildReport& StepPipeline::build_report() const { return impl_->build; }
Renderer& StepPipeline::renderer() { return impl_->renderer; }
EmptySpaceSkipping* StepPipeline::skipping() { return impl_->skipping.get(); }
const SkipView* StepPipeline::view() const { return impl_->has_view ? &impl_->view : nullptr; }

}  // namespace tvray
