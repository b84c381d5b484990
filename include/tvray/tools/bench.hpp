#pragma once
// The structure benchmark (thesis 5.1's table, plus the macrocell DDA and the
// distance map): every requested configuration on step 0 of a series and one
// camera set, in one process: build phases (median of repeated builds),
// render medians, samples against the ideal count (the cell-exact DDA's),
// SIMD-lane counts, visits, bytes, and bitwise equality with the naive
// image. The library measures; the caller prints (BenchListener).
#include <functional>
#include <nlohmann/json.hpp>
#include <string>
#include <utility>
#include <vector>

#include "tvray/base/transfer_function.hpp"
#include "tvray/device/opencl.hpp"
#include "tvray/pipeline.hpp"
#include "tvray/render/camera.hpp"
#include "tvray/render/renderer.hpp"
#include "tvray/skip/skipping.hpp"
#include "tvray/volume/volume.hpp"

namespace tvray {

struct StructureBench {
  std::string input;  // named in the JSON
  std::vector<SkipConfig> configs;
  std::vector<Camera> cameras;
  std::vector<std::pair<int, int>> sizes;  // width, height
  SamplerKind sampler = SamplerKind::Auto;
  int cell_size = 8;
  int cells_per_axis = 0;  // > 0: the cell size that gives this many cells on the longest axis
  int repeat = 5, build_repeat = 3;
};

// Progress, each a JSON object the caller may print: started (input,
// configurations, cameras, cells, cell_size, device), size_started (size,
// group_w/h, naive/ideal SIMD samples, longest rays) before a size's rows,
// result (one configuration's row, as the document's results hold it).
struct BenchListener {
  std::function<void(const nlohmann::json&)> started, size_started, result;
};

// The document `tvray bench --json` writes: input, dims, type, cells,
// device, sampler, upload_ms, repeat, cameras, transfer_function, results.
nlohmann::json bench_structures(ClContext& cl, const VolumeSeries& series, const TransferFunction& tf,
                                RenderSettings base, const StructureBench& spec, const BenchListener& listener = {});

// The naive renderer's baseline: median render ms (profiling events) over
// `repeat` renders per camera after a warm-up, per sampler, buffer layout
// and image size, on the same step and cameras in one process, so ratios
// between rows are meaningful.
struct BaselineBench {
  std::string input;
  std::vector<SamplerKind> samplers;  // image skipped where the device has none
  std::vector<VolumeLayout> layouts;  // buffer sampler only
  std::vector<std::pair<int, int>> sizes;
  std::vector<Camera> cameras;
  int repeat = 5;
};
nlohmann::json bench_baseline(ClContext& cl, const Volume& volume, const TransferFunction& tf,
                              const RenderSettings& base, const BaselineBench& spec, const BenchListener& listener = {});

// The playback benchmark: how fast a series streams through the step
// pipeline against what the machine can do, in one process on the same
// files. References: a plain one-thread read() loop over each step's bytes,
// the fastest parallel read (read_into over a sweep of thread counts) and
// one step's upload (GPUs: pinned host memory to the device; CPUs: a memcpy,
// the floor of any copy). Then the pipeline renders every step (render and
// the 8-bit read-back of a PNG, no file written) with residency off, and `passes` times with
// residency on (the first pass reads and uploads); per run the median
// period, steps/s and the stage that bounds it.
struct PlaybackBench {
  std::string input;
  int width = 1024, height = 1024;
  int passes = 3;        // resident passes; steps/s is over passes 2..N
  int max_threads = 0;   // the parallel read sweep's largest count (0: twice the hardware threads, at most 32)
  PipelineOptions pipeline;  // sampler, structure, read-ahead, read threads (residency is set per run)
  Camera camera;
};
// Progress: one JSON object per measurement as it finishes ("what": plain_read,
// parallel_read, upload, streaming, resident).
using PlaybackListener = std::function<void(const nlohmann::json&)>;
nlohmann::json bench_playback(ClContext& cl, const VolumeSeries& series, const TransferFunction& tf,
                              const RenderSettings& settings, const PlaybackBench& spec,
                              const PlaybackListener& listener = {});

// The series benchmark (thesis 5.2, 5.3; figs 5.4-5.10): every kd-tree update
// policy over the same steps and cameras in one process, beside the naive
// renderer and the macrocell DDA and distance map rebuilt per step. Per
// step: one upload and one grid shared by all, then for each policy its own
// tree (carried from the step before), updated, rendered and compared
// bitwise with the naive image.
struct SeriesBench {
  std::string input;
  std::vector<UpdatePolicy> updates;  // kd-tree policies (rebuild, adapt, local, safe, auto, window:K)
  SkipConfig kd;                       // the kd-tree every policy updates (traversal, layout, depth)
  bool baselines = true;              // the macrocell DDA and the distance map, rebuilt per step
  std::vector<Camera> cameras;
  int width = 512, height = 512;
  SamplerKind sampler = SamplerKind::Auto;
  int cell_size = 8;
  int repeat = 3;  // timed renders per camera after the warm-up (median)
};

// Progress: started (input, steps, policies, cells, device), row (one entry
// of `series`), and `view` with the warm-up render of camera 0 of each row
// (per-pixel counts kept: the box view of figs 5.5/5.7).
struct SeriesListener {
  std::function<void(const nlohmann::json&)> started, row;
  std::function<void(const nlohmann::json& row, const FrameStats& stats)> view;
};

// The document: input, dims, type, cells, device, sampler, width, height,
// cameras, kd (the tree's label), updates, steps, series: [{update,
// structure, step, upload_ms, grid_ms, update_ms, render_ms, samples,
// ideal_samples, empty_leaf_violations, bitwise_equal_naive, nodes, ...}].
nlohmann::json bench_series(ClContext& cl, const VolumeSeries& series, const TransferFunction& tf,
                            const RenderSettings& base, const SeriesBench& spec, const SeriesListener& listener = {});

// Samples as a SIMD machine executes them (32-lane warps of the render's
// work-group shape; each warp costs its busiest ray): see bench.cpp.
double simd_count(const FrameStats& fs, const std::vector<uint32_t>& per_pixel, int width, int height);

}  // namespace tvray
