#include "tvray/pipeline.hpp"

#include <algorithm>
#include <chrono>
#include <cstring>
#include <condition_variable>
#include <exception>
#include <mutex>
#include <thread>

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

// Host memory a step is read into: pinned staging on GPUs (mapped for the
// pipeline's life), the device volume itself on CPUs (mapped for writing
// while the reader fills it, for reading while its step is current).
struct Staging {
  cl::Buffer buffer;
  uint8_t* host = nullptr;  // GPUs: always; CPUs: while mapped for reading
};

// Where each position of the step list stands. The reader and the uploader
// fill it in order; next() waits on it. Guarded by Impl::mutex.
struct StepState {
  bool read = false, uploaded = false;
  std::exception_ptr error;
  StepRead info;
  double read_ms = 0, upload_ms = 0;
  int staging = -1;  // the staging entry holding its voxels (-1: a resident revisit)
  int volume = -1;   // the device volume holding them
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
  bool zero_copy = false;     // CPUs: the staging entries are the device volumes
  bool resident = false;
  std::string residency_note;
  int depth = 0;              // steps read ahead of the current one
  std::vector<Staging> staging;   // depth + 1 entries (CPU resident: one per distinct step)
  std::vector<cl::Buffer> volumes;  // device volumes (zero copy: staging[k].buffer)
  std::vector<int> first_visit;   // per position: the first position with the same step
  std::vector<int> volume_of_step;  // resident: series index -> device volume
  std::vector<StepState> state;
  std::mutex mutex;
  std::condition_variable changed;
  size_t finished_count = 0;  // positions whose step is finished (the current one is finished_count)
  bool closing = false;
  std::thread reader, uploader;
  size_t position = 0;        // steps[position - 1] is current once next() has run
  bool current = false, finished = true;
  bool stopped = false;  // stop_requested ended the series with steps left
  Clock::time_point step_start;
  StepTimes times;
  VolumeView view_of_current;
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
    step_bytes = series.step_bytes();
    const std::string source = series.step_count() > 0 ? series.step_file(0) : std::string("volume");
    check_fits_device(cl.info(), step_bytes, source);
    cl_int err = CL_SUCCESS;
    transfer = cl::CommandQueue(cl.context(), cl.device(), CL_QUEUE_PROFILING_ENABLE, &err);
    cl_check(err, "clCreateCommandQueue", "upload queue");
    zero_copy = cl.is_cpu();
    plan_residency(source);
    plan_depth();
    allocate();
    // Bounded adaptive sampling takes its stride limits from the grid's cell
    // min/max, so the grid is built for the naive renderer too.
    if (options.grid || structure.structure != Structure::Naive || settings.adaptive == AdaptiveMode::Bounded)
      skipping = std::make_unique<EmptySpaceSkipping>(cl, options.cell_size);
    if (skipping && structure.update.mode == UpdateMode::Window) {
      window = std::make_unique<OccupancyWindow>(cl, options.cell_size);
      skipping->set_window(window.get());
    }
    state.resize(steps.size());
    if (!steps.empty()) {
      reader = std::thread([this] { run_reader(); });
      if (!zero_copy) uploader = std::thread([this] { run_uploader(); });
    }
  }

  ~Impl() {
    {
      std::lock_guard<std::mutex> lock(mutex);
      closing = true;
    }
    changed.notify_all();
    if (reader.joinable()) reader.join();
    if (uploader.joinable()) uploader.join();
    try {
      transfer.finish();
      for (Staging& st : staging)
        if (st.host) transfer.enqueueUnmapMemObject(st.buffer, st.host);
      transfer.finish();
    } catch (...) {  // a destructor reports nothing; the step's own error was thrown already
    }
  }

  // Residency: every distinct step gets a device volume of its own.
  void plan_residency(const std::string& source) {
    first_visit.resize(steps.size());
    std::vector<int> seen(size_t(series.step_count()), -1);
    size_t distinct = 0;
    for (size_t q = 0; q < steps.size(); ++q) {
      int& f = seen[size_t(steps[q])];
      if (f < 0) {
        f = int(q);
        ++distinct;
      }
      first_visit[q] = f;
    }
    using R = PipelineOptions::Residency;
    if (options.resident == R::Off) return;
    const uint64_t need = uint64_t(distinct) * step_bytes;
    const uint64_t held = uint64_t(std::max<int64_t>(cl.live_allocations().bytes, 0));
    const uint64_t global = cl.info().global_mem;
    // Beside the steps: the renderer's copy (image or padded) and the
    // structures, about two steps.
    const uint64_t working = 2 * step_bytes;
    const uint64_t room = global > held + working ? uint64_t(0.8 * double(global - held - working)) : 0;
    const std::string sizes = std::to_string(distinct) + " step(s) of " + human_bytes(step_bytes) + " need " +
                              human_bytes(need) + "; device '" + cl.info().name + "' has " + human_bytes(room) +
                              " for them (80 % of " + human_bytes(global) + " less the " + human_bytes(held + working) +
                              " tvray holds or works in)";
    if (options.resident == R::On) {
      if (need > room) throw Error("residency: " + sizes + " (" + source + ")");
      resident = true;
      return;
    }
    const bool revisits = distinct < steps.size();
    resident = revisits && need <= room;
    residency_note = resident ? "residency on: " + sizes
                              : revisits ? "residency off: " + sizes : "";
  }

  // How far the reader runs ahead: the depth asked for, under the host
  // memory budget, and (CPUs, where each entry is a device volume) what fits.
  void plan_depth() {
    if (!options.prefetch || steps.size() < 2) {
      depth = 0;
      return;
    }
    depth = std::max(options.prefetch_depth, 1);
    if (options.prefetch_bytes > 0) depth = int(std::clamp<uint64_t>(options.prefetch_bytes / step_bytes, 1, uint64_t(depth)));
    depth = int(std::min<size_t>(size_t(depth), steps.size() - 1));
    const uint64_t global = cl.info().global_mem;
    if (zero_copy && !resident)
      while (depth > 0 && uint64_t(depth + 3) * step_bytes > global) --depth;  // + the current one and a working set
    if (!zero_copy && !resident && 4 * step_bytes > global) depth = 0;  // a second device volume would not fit
  }

  void allocate() {
    cl_int err = CL_SUCCESS;
    const auto map_write = [&](Staging& st) {
      st.host = static_cast<uint8_t*>(
          transfer.enqueueMapBuffer(st.buffer, CL_TRUE, CL_MAP_WRITE, 0, step_bytes, nullptr, nullptr, &err));
      cl_check(err, "clEnqueueMapBuffer", "pinned staging");
    };
    if (resident) {
      volume_of_step.assign(size_t(series.step_count()), -1);
      for (size_t q = 0; q < steps.size(); ++q)
        if (first_visit[q] == int(q)) {
          volume_of_step[size_t(steps[q])] = int(volumes.size());
          volumes.push_back(cl.buffer(CL_MEM_READ_ONLY | (zero_copy ? CL_MEM_ALLOC_HOST_PTR : 0), step_bytes,
                                      "resident step volume"));
        }
      if (zero_copy) {
        for (const cl::Buffer& b : volumes) staging.push_back({b, nullptr});
      } else {
        for (int k = 0; k <= depth; ++k) {
          staging.push_back({cl.buffer(CL_MEM_READ_ONLY | CL_MEM_ALLOC_HOST_PTR, step_bytes, "pinned staging"), nullptr});
          map_write(staging.back());
        }
      }
      return;
    }
    const int entries = depth + 1;
    if (zero_copy) {
      // Host memory the device reads in place: the reader fills it, and the
      // "upload" is its unmap.
      for (int k = 0; k < entries; ++k) {
        volumes.push_back(cl.buffer(CL_MEM_READ_ONLY | CL_MEM_ALLOC_HOST_PTR, step_bytes, "step volume"));
        staging.push_back({volumes.back(), nullptr});
      }
    } else {
      for (int k = 0; k < std::min(entries, 2); ++k) volumes.push_back(cl.buffer(CL_MEM_READ_ONLY, step_bytes, "step volume"));
      for (int k = 0; k < entries; ++k) {
        // Pinned memory makes a GPU's upload a DMA that runs beside kernels.
        staging.push_back({cl.buffer(CL_MEM_READ_ONLY | CL_MEM_ALLOC_HOST_PTR, step_bytes, "pinned staging"), nullptr});
        map_write(staging.back());
      }
    }
  }

  int staging_of(size_t q) const {
    if (resident && zero_copy) return volume_of_step[size_t(steps[q])];
    return int(q % staging.size());
  }
  int volume_of(size_t q) const {
    if (resident) return volume_of_step[size_t(steps[q])];
    return int(q % volumes.size());
  }

  // Waits under `lock` until `ready` or the pipeline closes; false: closing.
  template <class Ready>
  bool wait_for(std::unique_lock<std::mutex>& lock, Ready ready) {
    changed.wait(lock, [&] { return closing || ready(); });
    return !closing;
  }

  // The reader thread: steps in order, each once its staging entry is free
  // (the step depth + 1 before it has finished), straight into that entry.
  void run_reader() {
    for (size_t q = 0; q < steps.size(); ++q) {
      const bool revisit = resident && first_visit[q] != int(q);
      if (revisit) continue;  // already on the device (next() waits on its first visit)
      const int k = staging_of(q);
      {
        std::unique_lock<std::mutex> lock(mutex);
        if (!wait_for(lock, [&] { return q <= finished_count + size_t(depth); })) return;
      }
      StepState result;
      result.staging = k;
      result.volume = volume_of(q);
      try {
        const Clock::time_point start = Clock::now();
        Staging& st = staging[size_t(k)];
        cl_int err = CL_SUCCESS;
        if (zero_copy) {
          if (st.host) {  // the read mapping of the step that used it last
            cl::Event unmapped;
            cl_check(transfer.enqueueUnmapMemObject(st.buffer, st.host, nullptr, &unmapped), "clEnqueueUnmapMemObject",
                     "step volume");
            cl_check(unmapped.wait(), "clWaitForEvents", "step volume");
            st.host = nullptr;
          }
          uint8_t* dst = static_cast<uint8_t*>(transfer.enqueueMapBuffer(
              st.buffer, CL_TRUE, CL_MAP_WRITE_INVALIDATE_REGION, 0, step_bytes, nullptr, nullptr, &err));
          cl_check(err, "clEnqueueMapBuffer", "step volume");
          try {
            result.info = series.read_into(steps[q], dst, options.read);
          } catch (...) {
            transfer.enqueueUnmapMemObject(st.buffer, dst);
            transfer.finish();
            throw;
          }
          result.read_ms = ms_since(start);
          // The upload: the device takes the memory back (no copy on CPUs),
          // then the step's own mapping for reading while it is current. Their
          // device times, not the host's wait behind the kernels of the step
          // before on the same device threads.
          cl::Event unmapped, mapped;
          cl_check(transfer.enqueueUnmapMemObject(st.buffer, dst, nullptr, &unmapped), "clEnqueueUnmapMemObject",
                   "step volume");
          st.host = static_cast<uint8_t*>(
              transfer.enqueueMapBuffer(st.buffer, CL_TRUE, CL_MAP_READ, 0, step_bytes, nullptr, &mapped, &err));
          cl_check(err, "clEnqueueMapBuffer", "step volume");
          result.upload_ms = ClContext::event_ms(unmapped) + ClContext::event_ms(mapped);
          result.uploaded = true;
        } else {
          result.info = series.read_into(steps[q], st.host, options.read);
          result.read_ms = ms_since(start);
        }
        result.read = true;
      } catch (...) {
        result.error = std::current_exception();
      }
      {
        std::lock_guard<std::mutex> lock(mutex);
        state[q] = result;
        state[q].read = true;
        if (result.error) state[q].uploaded = true;
      }
      changed.notify_all();
      if (result.error) return;
    }
  }

  // The upload thread (GPUs): each read step into its device volume once
  // that is free (the step two before it has finished), on the transfer queue.
  void run_uploader() {
    for (size_t q = 0; q < steps.size(); ++q) {
      if (resident && first_visit[q] != int(q)) continue;
      const int v = volume_of(q);
      {
        std::unique_lock<std::mutex> lock(mutex);
        if (!wait_for(lock, [&] {
              return state[q].read && (resident || finished_count + volumes.size() >= q + 1);
            }))
          return;
        if (state[q].error) return;
      }
      double upload_ms = 0;
      std::exception_ptr error;
      try {
        const Staging& st = staging[size_t(state[q].staging)];
        cl::Event done;
        cl_check(transfer.enqueueWriteBuffer(volumes[size_t(v)], CL_FALSE, 0, step_bytes, st.host, nullptr, &done),
                 "clEnqueueWriteBuffer", series.step_file(steps[q]));
        cl_check(transfer.flush(), "clFlush", "upload queue");
        cl_check(done.wait(), "clWaitForEvents", series.step_file(steps[q]));
        upload_ms = ClContext::event_ms(done);  // complete: its profiling is there
      } catch (...) {
        error = std::current_exception();
      }
      {
        std::lock_guard<std::mutex> lock(mutex);
        state[q].upload_ms = upload_ms;
        state[q].uploaded = true;
        state[q].error = error;
      }
      changed.notify_all();
      if (error) return;
    }
  }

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
    {
      std::lock_guard<std::mutex> lock(mutex);
      finished_count = position;  // the step before is done: its staging and volume are free
    }
    changed.notify_all();
    if (position >= steps.size()) {
      current = false;
      return false;
    }
    if (options.stop_requested && options.stop_requested()) {
      current = false;
      stopped = true;
      return false;  // read-ahead steps are dropped; the destructor stops the reader
    }
    const size_t p = position++;
    step_start = Clock::now();
    times = StepTimes{};
    times.step = series.time_index(steps[p]);
    const size_t f = resident ? size_t(first_visit[p]) : p;
    StepState got;
    {
      std::unique_lock<std::mutex> lock(mutex);
      changed.wait(lock, [&] { return state[f].uploaded; });
      got = state[f];
    }
    if (got.error) std::rethrow_exception(got.error);
    times.wait_ms = ms_since(step_start);
    const bool revisit = f != p;
    times.resident = revisit;
    if (!revisit) {
      times.read_ms = got.read_ms;
      times.upload_ms = got.upload_ms;
      times.inflated = got.info.inflated;
      times.read_threads = got.info.threads;
    }
    const double transfer_ms = times.read_ms + times.upload_ms;
    times.upload_hidden_fraction =
        p > 0 && transfer_ms > 0 ? std::clamp(1.0 - times.wait_ms / transfer_ms, 0.0, 1.0) : 0.0;
    current = true;
    finished = false;

    const cl::Buffer& device = volumes[size_t(got.volume)];
    view_of_current.dims = series.dims();
    view_of_current.type = series.type();
    view_of_current.spacing = series.spacing();
    view_of_current.source = series.step_file(steps[p]);
    view_of_current.nonfinite_count = got.info.nonfinite_count;
    view_of_current.data = revisit ? nullptr : staging[size_t(got.staging)].host;
    times.layout_ms = renderer.upload(view_of_current, &device);  // the image or padded copy, if any
 // the image sampler's device copy, if any
    build = BuildReport{};
    has_view = false;
    if (skipping) {
      skipping->build_grid(device, series.dims(), series.type());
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

const char* bound_stage(const StepTimes& t, double write_ms) {
  const std::pair<const char*, double> stages[] = {{t.inflated ? "inflate" : "read", t.read_ms},
                                                   {"upload", t.upload_ms},
                                                   {"render", t.layout_ms + t.grid_ms + t.build_ms + t.render_ms},
                                                   {"readback", t.readback_ms},
                                                   {"write", write_ms}};
  const auto* longest = &stages[0];
  for (const auto& s : stages)
    if (s.second > longest->second) longest = &s;
  return longest->first;
}

StepPipeline::StepPipeline(ClContext& cl, const VolumeSeries& series, std::vector<int> steps,
                           const TransferFunction& tf, const RenderSettings& settings, const PipelineOptions& options)
    : impl_(std::make_unique<Impl>(cl, series, std::move(steps), tf, settings, options)) {
  impl_->renderer.set_transfer_function(tf);
  impl_->renderer.set_stop_check(options.stop_requested);  // also between a large frame's bands
}

StepPipeline::~StepPipeline() = default;

bool StepPipeline::next() { return impl_->advance(); }

bool StepPipeline::stopped() const { return impl_->stopped; }

int StepPipeline::index() const {
  if (!impl_->current) throw Error("StepPipeline: no current step (call next() first)");
  return impl_->steps[impl_->position - 1];
}

const VolumeView& StepPipeline::volume() const {
  if (!impl_->current) throw Error("StepPipeline: no current step (call next() first)");
  return impl_->view_of_current;
}

Image StepPipeline::render(const Camera& camera, const RenderSettings& settings, FrameStats* stats,
                           const float* display_background) {
  Impl& m = *impl_;
  if (!m.current) throw Error("StepPipeline::render: no current step (call next() first)");
  FrameStats local;
  FrameStats& st = stats ? *stats : local;
  Image img;
  try {
    img = m.renderer.render(camera, settings, &st, m.has_view ? &m.view : nullptr, display_background);
  } catch (const RenderStopped&) {
    m.stopped = true;  // the frame is dropped; the caller ends the series
    throw;
  }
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
bool StepPipeline::resident() const { return impl_->resident; }
const std::string& StepPipeline::residency_note() const { return impl_->residency_note; }
int StepPipeline::prefetch_depth() const { return impl_->depth; }
const BuildReport& StepPipeline::build_report() const { return impl_->build; }
Renderer& StepPipeline::renderer() { return impl_->renderer; }
EmptySpaceSkipping* StepPipeline::skipping() { return impl_->skipping.get(); }
const SkipView* StepPipeline::view() const { return impl_->has_view ? &impl_->view : nullptr; }

}  // namespace tvray
