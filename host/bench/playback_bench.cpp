// tvray::bench_playback: a series streamed through the step pipeline against
// the machine's own read speed and one step's upload, in one process.
#include <fcntl.h>
#include <unistd.h>

#include <algorithm>
#include <cerrno>
#include <chrono>
#include <cstring>
#include <map>
#include <thread>

#include "host/bench/bench_util.hpp"
#include "tvray/base/error.hpp"
#include "tvray/tools/bench.hpp"

namespace tvray {

using nlohmann::json;

namespace {

using Clock = std::chrono::steady_clock;

double ms_since(Clock::time_point start) {
  return std::chrono::duration<double, std::milli>(Clock::now() - start).count();
}

double gb_per_s(uint64_t bytes, double ms) { return ms > 0 ? double(bytes) / (ms * 1e6) : 0; }

// The reference any reader is held to: one thread, read() straight into a
// buffer of the step's size, as `dd` or `cat` read a file.
double plain_read_ms(const VolumeSeries::Extent& e, std::vector<uint8_t>& buffer) {
  const int fd = ::open(e.file.c_str(), O_RDONLY | O_CLOEXEC);
  if (fd < 0) throw Error(e.file + ": cannot open (" + std::strerror(errno) + ")");
  const Clock::time_point start = Clock::now();
  if (::lseek(fd, off_t(e.offset), SEEK_SET) < 0) {
    ::close(fd);
    throw Error(e.file + ": cannot seek (" + std::strerror(errno) + ")");
  }
  for (uint64_t done = 0; done < e.bytes;) {
    const ssize_t got = ::read(fd, buffer.data() + done, size_t(e.bytes - done));
    if (got < 0 && errno == EINTR) continue;
    if (got <= 0) {
      ::close(fd);
      throw Error(e.file + ": ends early or fails to read at byte " + std::to_string(e.offset + done));
    }
    done += uint64_t(got);
  }
  const double ms = ms_since(start);
  ::close(fd);
  return ms;
}

// One pipeline run over `steps`: render each step and read back the 8 bits
// a PNG holds, the time from one step's completion to the next's, and the
// phases.
json stream(ClContext& cl, const VolumeSeries& series, const std::vector<int>& steps, const TransferFunction& tf,
            const RenderSettings& settings, const PipelineOptions& po, const Camera& camera, size_t timed_from) {
  const Clock::time_point start = Clock::now();
  StepPipeline pipeline(cl, series, steps, tf, settings, po);
  std::vector<double> periods, read, upload, layout, grid, build, render, readback;
  std::map<std::string, int> bounds;
  double last = ms_since(start), timed_start = 0;
  size_t q = 0;
  const float black[3] = {0, 0, 0};
  for (; pipeline.next(); ++q) {
    FrameStats fs;
    pipeline.render(camera, settings, &fs, black);  // a PNG's 8-bit read-back
    const StepTimes& t = pipeline.finish_step();
    const double now = ms_since(start);
    if (q == timed_from) timed_start = last;
    if (q >= timed_from) {
      periods.push_back(now - last);
      read.push_back(t.read_ms);
      upload.push_back(t.upload_ms);
      layout.push_back(t.layout_ms);
      grid.push_back(t.grid_ms);
      build.push_back(t.build_ms);
      render.push_back(t.render_ms);
      readback.push_back(t.readback_ms);
      ++bounds[bound_stage(t)];
    }
    last = now;
  }
  const double timed_ms = last - timed_start;
  std::string bound;
  int most = 0;
  for (const auto& [stage, n] : bounds)
    if (n > most) {
      most = n;
      bound = stage;
    }
  return {{"steps", steps.size()},
          {"timed_steps", periods.size()},
          {"resident", pipeline.resident()},
          {"prefetch_depth", pipeline.prefetch_depth()},
          {"structure", pipeline.structure().label()},
          {"period_ms", median(periods)},
          {"steps_per_s", timed_ms > 0 ? 1000.0 * double(periods.size()) / timed_ms : 0},
          {"timed_ms", timed_ms},
          {"read_ms", median(read)},
          {"upload_ms", median(upload)},
          {"layout_ms", median(layout)},
          {"grid_ms", median(grid)},
          {"build_ms", median(build)},
          {"render_ms", median(render)},
          {"readback_ms", median(readback)},
          {"bound", bound}};
}

}  // namespace

json bench_playback(ClContext& cl, const VolumeSeries& series, const TransferFunction& tf,
                    const RenderSettings& base, const PlaybackBench& spec, const PlaybackListener& listener) {
  if (series.step_count() < 1) throw Error("playback bench: the series has no step");
  if (spec.passes < 2) throw Error("playback bench: passes must be >= 2 (the first pass reads and uploads)");
  RenderSettings settings = base;
  settings.width = spec.width;
  settings.height = spec.height;
  const uint64_t step_bytes = series.step_bytes();
  const auto tell = [&](const json& j) {
    if (listener) listener(j);
  };
  json out = {{"mode", "playback"},
              {"input", spec.input},
              {"dims", {series.dims().x, series.dims().y, series.dims().z}},
              {"type", voxel_type_name(series.type())},
              {"steps", series.step_count()},
              {"step_bytes", step_bytes},
              {"width", spec.width},
              {"height", spec.height},
              {"device", cl.info().name},
              {"platform", cl.info().platform},
              {"hardware_threads", std::thread::hardware_concurrency()}};

  // References on the same files, after one pass that brings them into the
  // page cache as the runs below find them.
  std::vector<uint8_t> buffer(static_cast<size_t>(step_bytes));
  std::memset(buffer.data(), 0, buffer.size());  // touched: page faults are no part of a read
  std::vector<double> plain;
  for (int i = 0; i < series.step_count(); ++i) plain_read_ms(series.step_extent(i), buffer);
  uint64_t plain_bytes = 0;
  for (int i = 0; i < series.step_count(); ++i) {
    const VolumeSeries::Extent e = series.step_extent(i);
    if (e.bytes > buffer.size()) buffer.resize(size_t(e.bytes));
    plain.push_back(plain_read_ms(e, buffer));
    plain_bytes = std::max(plain_bytes, e.bytes);
  }
  out["plain_read"] = {{"what", "plain_read"}, {"ms", median(plain)}, {"gb_s", gb_per_s(plain_bytes, median(plain))}};
  tell(out["plain_read"]);

  const int hw = int(std::max(1u, std::thread::hardware_concurrency()));
  const int max_threads = spec.max_threads > 0 ? spec.max_threads : std::min(2 * hw, 32);
  json sweep = json::array();
  double best_ms = 0;
  int best_threads = 1;
  for (int threads = 1; threads <= max_threads; threads *= 2) {
    ReadOptions ro = spec.pipeline.read;
    ro.threads = threads;
    std::vector<double> ms;
    for (int i = 0; i < series.step_count(); ++i) {
      const Clock::time_point start = Clock::now();
      series.read_into(i, buffer.data(), ro);
      ms.push_back(ms_since(start));
    }
    const double m = median(ms);
    sweep.push_back({{"threads", threads}, {"ms", m}, {"gb_s", gb_per_s(step_bytes, m)}});
    if (best_ms == 0 || m < best_ms) {
      best_ms = m;
      best_threads = threads;
    }
  }
  out["parallel_read"] = {{"what", "parallel_read"}, {"ms", best_ms}, {"threads", best_threads},
                          {"gb_s", gb_per_s(step_bytes, best_ms)}, {"sweep", sweep}};
  tell(out["parallel_read"]);

  // One step's upload: the floor the pipeline's transfer can reach.
  {
    std::vector<double> ms;
    std::string how;
    if (cl.is_cpu()) {
      how = "memcpy";
      std::vector<uint8_t> to(buffer.size());
      std::memset(to.data(), 1, to.size());
      for (int k = 0; k < 5; ++k) {
        const Clock::time_point start = Clock::now();
        std::memcpy(to.data(), buffer.data(), size_t(step_bytes));
        ms.push_back(ms_since(start));
      }
    } else {
      how = "pinned to device";
      cl_int err = CL_SUCCESS;
      cl::Buffer pinned = cl.buffer(CL_MEM_READ_ONLY | CL_MEM_ALLOC_HOST_PTR, step_bytes, "pinned staging");
      cl::Buffer device = cl.buffer(CL_MEM_READ_ONLY, step_bytes, "step volume");
      void* host = cl.queue().enqueueMapBuffer(pinned, CL_TRUE, CL_MAP_WRITE, 0, step_bytes, nullptr, nullptr, &err);
      cl_check(err, "clEnqueueMapBuffer", "pinned staging");
      std::memcpy(host, buffer.data(), size_t(step_bytes));
      for (int k = 0; k < 6; ++k) {
        cl::Event done;
        cl_check(cl.queue().enqueueWriteBuffer(device, CL_TRUE, 0, step_bytes, host, nullptr, &done),
                 "clEnqueueWriteBuffer", "upload reference");
        if (k > 0) ms.push_back(ClContext::event_ms(done));
      }
      cl_check(cl.queue().enqueueUnmapMemObject(pinned, host), "clEnqueueUnmapMemObject", "pinned staging");
      cl_check(cl.queue().finish(), "clFinish", "upload reference");
    }
    out["upload"] = {{"what", "upload"}, {"how", how}, {"ms", median(ms)}, {"gb_s", gb_per_s(step_bytes, median(ms))}};
    tell(out["upload"]);
  }
  const double floor_ms = std::max(best_ms, out["upload"]["ms"].get<double>());
  out["floor_ms"] = floor_ms;

  std::vector<int> steps;
  for (int i = 0; i < series.step_count(); ++i) steps.push_back(i);
  PipelineOptions po = spec.pipeline;
  // Streaming: the first step pays for kernel builds, so it is left out.
  po.resident = PipelineOptions::Residency::Off;
  json streaming = stream(cl, series, steps, tf, settings, po, spec.camera, steps.size() > 1 ? 1 : 0);
  streaming["what"] = "streaming";
  streaming["period_to_floor"] = floor_ms > 0 ? streaming["period_ms"].get<double>() / floor_ms : 0;
  out["streaming"] = streaming;
  tell(streaming);

  std::vector<int> passes;
  for (int k = 0; k < spec.passes; ++k) passes.insert(passes.end(), steps.begin(), steps.end());
  po.resident = PipelineOptions::Residency::On;
  json resident;
  try {
    resident = stream(cl, series, passes, tf, settings, po, spec.camera, steps.size());
  } catch (const Error& e) {  // the series does not fit the device: the other figures stand
    resident = {{"skipped", e.what()}};
  }
  resident["what"] = "resident";
  resident["passes"] = spec.passes;
  out["resident"] = resident;
  tell(resident);
  return out;
}

}  // namespace tvray
