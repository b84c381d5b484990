#pragma once
// Sub-commands that live in their own files.
#include <CLI/CLI.hpp>

#include <cstdint>
#include <functional>
#include <nlohmann/json.hpp>
#include <string>
#include <utility>
#include <vector>

#include "host/cli/option_values.hpp"
#include "tvray/ess.hpp"
#include "tvray/image_io.hpp"
#include "tvray/renderer.hpp"

namespace tvray {

// --device and the developer knobs (host/cli/device_options.cpp).
struct DeviceOptions {
  std::string device, sample_batch, work_group;
  DeveloperOptions developer;
  void add(CLI::App* cmd, bool developer_flags = true);
  DeveloperOptions developer_options() const;  // validated; throws tvray::Error
  std::string selector() const;                // --device, else $TVRAY_DEVICE
  ClContext context() const { return ClContext(selector(), developer_options()); }
};

// `tvray render --ranks N` (host/cli/rank_launch.cpp): runs mpirun -n N
// with this program and `args`; returns mpirun's exit status.
int run_ranks(int ranks, const std::vector<std::string>& args);
// This program's own path; throws tvray::Error naming `what`.
std::string self_path(const std::string& what);
// Runs cmd[0] (searched in PATH) with `cmd` as its argv and waits for it;
// `started` sees its pid first. Returns the exit status (128 + signal).
int run_program(const std::vector<std::string>& cmd, const std::string& what, void (*started)(long pid) = nullptr);
// `args` without `name VALUE` and `name=VALUE`.
std::vector<std::string> without_option(const std::vector<std::string>& args, const std::string& name);

// `tvray bench SERIES --ranks 1,2,...` (host/cli/ranks_bench.cpp): wall time
// of `tvray render RENDER_ARGS [--ranks N]` per rank count, and efficiency.
nlohmann::json run_ranks_bench(const std::vector<std::string>& render_args, const std::vector<int>& ranks, int repeat);

// SIGINT/SIGTERM recorded instead of ending the process (host/cli/interrupt.cpp);
// interrupt_signal() is the signal caught, 0 if none.
void catch_interrupts();
int interrupt_signal();

// `tvray generate NAME ...`: writes generated data sets (raw + JSON sidecar).
class GenerateCommand {
 public:
  explicit GenerateCommand(CLI::App& app);
  bool parsed() const { return cmd_->parsed(); }
  int run();

 private:
  CLI::App* cmd_;
  std::string time_, name_, dims_, out_;
  DeviceOptions device_;
  int steps_ = 0;  // 0: the data set's default
  uint32_t seed_ = 1;
  bool list_ = false;
};


// The options that pick an empty-space skipping configuration (render, bench).
struct EssOptions {
  std::string structure = "auto", traversal, node_layout = "box8", slab_search = "summed", view = "image";
  std::string mixed_leaves = "composite";
  int max_depth = 24, cell_size = 8;
  std::string update = "auto";
  UpdatePolicy policy;  // --adapt-range, --local-rebuild-cells, --auto-bound
  void add(CLI::App* cmd, bool with_view);
  // --adapt-range, --local-rebuild-cells, --auto-bound into `policy` (render and bench).
  static void add_policy_options(CLI::App* cmd, UpdatePolicy& policy, CLI::Option* needs = nullptr);
  // --update and its settings, validated.
  UpdatePolicy update_policy() const;
  // Validated; throws tvray::Error on bad names or combinations. For auto
  // (resolved per device by StepPipeline) the structure is Naive.
  EssConfig config() const;
  bool is_auto() const { return structure == "auto"; }
};

// The --view image of a render that kept its per-pixel counts: "boxes"
// (thesis fig 5.1: red for empty boxes crossed, blue-green for filled ones) or
// "heat" (samples plus boxes visited per pixel; white at heat_full_scale, so
// that heat maps of different structures compare; <= 0: the image's maximum).
Image debug_view(const FrameStats& stats, int width, int height, const std::string& view,
                 double heat_full_scale = 0);

struct EssBenchOptions {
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

// Writes PATH.tmp and renames it; removes the temporary and throws naming
// the file on failure, so no half-written JSON is left.
void write_json_atomically(const nlohmann::json& doc, const std::string& path);

// Every requested structure configuration on one volume and camera set, in
// one process: build phases, render medians, samples against the ideal
// count, visits, bytes, and bitwise equality with the naive image. Prints the
// table and returns the JSON document (the caller writes it; o.json_path
// only gets its folder made up front, so a bad path fails before the work).
nlohmann::json run_ess_bench(const EssBenchOptions& o, const VolumeSeries& series, const TransferFunction& tf,
                             RenderSettings base, double fit_distance);

// `tvray bench SERIES --updates LIST` (host/cli/series_bench_command.cpp):
// every kd-tree update policy over the series' steps (--time), with naive,
// the macrocell DDA and the distance map rebuilt per step; prints a row per
// policy and step and returns the document (bench_series).
nlohmann::json run_series_bench(const EssBenchOptions& o, const VolumeSeries& series, const TransferFunction& tf,
                                RenderSettings base, double fit_distance);
std::vector<Camera> bench_cameras(const EssBenchOptions& o, double fit_distance);
// The cameras of `cameras_file` (a JSON list), else `orbit` around the volume.
std::vector<Camera> bench_cameras(const std::string& cameras_file, int orbit, double fit_distance);

// `tvray quality` (host/cli/quality_command.cpp): the options beyond the
// series, transfer function and sampling ones, and the run.
struct QualityOptions {
  DeviceOptions device;
  std::string input, configs = "default", sizes = "256x256", cameras_file, sampler = "auto", images_dir, json_path;
  int orbit = 1, repeat = 3, reference_factor = 4, cell_size = 8;
  void add(CLI::App* cmd);
};
nlohmann::json run_quality(const QualityOptions& o, const VolumeSeries& series, const TransferFunction& tf,
                           const RenderSettings& base, double fit_distance);

// `tvray bench --suite FILE` (host/cli/bench_suite.cpp): a named list of
// bench runs from a JSON file, in one process. OUT (json_path) is rewritten
// after every run, so a suite that is killed still leaves what finished.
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
