#pragma once
// The runs `tvray bench` makes besides the naive baseline: the structure
// benchmark (structure_bench_command.cpp), the series benchmark
// (series_bench_command.cpp), a suite of runs (bench_suite.cpp) and the
// series over MPI ranks (ranks_bench.cpp). Each prints its table and returns
// the JSON document --json writes.
#include <functional>
#include <nlohmann/json.hpp>
#include <string>
#include <vector>

#include "host/cli/options/device_options.hpp"
#include "host/cli/options/stream_options.hpp"
#include "tvray/base/render_settings.hpp"
#include "tvray/render/camera.hpp"
#include "tvray/skip/update_policy.hpp"
#include "tvray/volume/volume.hpp"

namespace tvray {

struct SkipBenchOptions {
  DeviceOptions device;
  std::string input, sampler = "auto", sizes = "512x512", json_path, cameras_file;
  std::string structures, traversals, node_layouts, slab_searches, mixed_leaves, max_depths = "14,18,24";
  int repeat = 5, build_repeat = 3, orbit = 4, cell_size = 8, cells_per_axis = 0;
  // The series benchmark (--updates): its policies, the kd-tree's depth
  // (0: the device's auto choice), where the box views go (empty: nowhere).
  std::string updates, box_views;
  UpdatePolicy policy;  // --adapt-range, --local-rebuild-cells, --auto-bound for every policy
  int kd_depth = 0;
  bool baselines = true;
};

// Every requested structure configuration on one volume and camera set, in
// one process: build phases, render medians, samples against the ideal
// count, visits, bytes, and bitwise equality with the naive image
// (o.json_path only gets its folder made up front, so a bad path fails
// before the work).
nlohmann::json run_structure_bench(const SkipBenchOptions& o, const VolumeSeries& series, const TransferFunction& tf,
                                   RenderSettings base, double fit_distance);

// `tvray bench SERIES --updates LIST`: every kd-tree update policy over the
// series' steps (--time), with naive, the macrocell DDA and the distance map
// rebuilt per step; a row per policy and step.
nlohmann::json run_series_bench(const SkipBenchOptions& o, const VolumeSeries& series, const TransferFunction& tf,
                                RenderSettings base, double fit_distance);

std::vector<Camera> bench_cameras(const SkipBenchOptions& o, double fit_distance);
// The cameras of `cameras_file` (a JSON list), else `orbit` around the volume.
std::vector<Camera> bench_cameras(const std::string& cameras_file, int orbit, double fit_distance);

// `tvray bench SERIES --playback` (playback_bench_command.cpp): the series
// streamed with residency off and on, beside the plain and the fastest
// parallel read of its files and one step's upload.
struct PlaybackOptions {
  const DeviceOptions* device = nullptr;
  std::string input, sizes, sampler = "auto", structures;
  int passes = 3, cell_size = 8;
  StreamOptions stream;
};
nlohmann::json run_playback_bench(const PlaybackOptions& o, const VolumeSeries& series, const TransferFunction& tf,
                                  const RenderSettings& base, double fit_distance);

// `tvray bench SERIES --ranks 1,2,...`: wall time of `tvray render
// RENDER_ARGS [--ranks N]` per rank count, and efficiency.
nlohmann::json run_ranks_bench(const std::vector<std::string>& render_args, const std::vector<int>& ranks, int repeat);

// `tvray bench --suite FILE`: a named list of bench runs from a JSON file, in
// one process. OUT (json_path) is rewritten after every run, so a suite that
// is killed still leaves what finished.
struct SuiteOptions {
  std::string path, json_path, device;
  double time_limit_s = -1;  // < 0: the suite file's time_limit_s, else none
};

// One bench run: ARGS are `tvray bench`'s own command line (input first),
// parsed by the same option definitions; returns the run's JSON document.
using BenchRunner = std::function<nlohmann::json(const std::vector<std::string>& args)>;

// Returns 0 when every run that started finished, 1 when one failed.
// Throws tvray::Error for a suite file it cannot read or that is malformed.
int run_bench_suite(const SuiteOptions& o, const BenchRunner& run_one);

}  // namespace tvray
