// `tvray bench`: the naive baseline per sampler and layout, the structure
// benchmark, the series benchmark (--updates), a suite of runs (--suite) and
// the series over MPI ranks (--ranks), each on one device in one process.
#include <limits>
#include <nlohmann/json.hpp>

#include "host/cli/bench/bench_runs.hpp"
#include <cstdio>

#include "host/cli/command.hpp"
#include "host/cli/input_warnings.hpp"
#include "host/cli/options/tf_range.hpp"
#include "host/cli/json_output.hpp"
#include "host/cli/options/option_values.hpp"
#include "host/cli/options/range_option.hpp"
#include "host/cli/options/series_options.hpp"
#include "host/cli/options/skip_options.hpp"
#include "tvray/tools/bench.hpp"

using nlohmann::json;

namespace tvray {
namespace {

struct BenchOptions {
  SeriesOptions series;
  SkipBenchOptions skip;
  std::string tf, range = "auto", sizes = "512x512", samplers = "buffer,image", json_path;
  TfRangeOptions tf_range;
  std::string layouts = "linear,bricked,padded";
  std::string ranks;  // --ranks 1,2,4: the series over MPI ranks (run_ranks_bench)
  int repeat = 5, orbit = 4;
  bool playback = false;  // --playback: run_playback_bench
  int passes = 3;
  StreamOptions stream;
  RenderSettings settings;  // step, ERT, per-ray sample bound (size and range come from --sizes, --range)
};

// Naive-renderer baseline: median render ms (profiling events) over
// `repeat` runs after a warm-up, per sampler and image size, on the same
// data and cameras in one process, so ratios between rows are meaningful.
// Without `baseline`, the structure benchmark (run_structure_bench). Prints the
// table and returns the JSON document --json writes.
json run_bench(BenchOptions& o, bool baseline) {
  if (o.repeat < 1 || o.orbit < 1) throw Error("bench: --repeat and --orbit must be >= 1");
  VolumeSeries series = o.series.open();
  Volume vol = series.load(0);
  const std::string tf_source = default_tf(o.tf, series);
  const TransferFunction tf = TransferFunction::load(tf_source);
  print_input_warnings(sidecar_hints(series), tf);
  RenderSettings base = o.settings;
  // auto: the first step's min-max, the data the bench renders.
  const RangeRequest range = parse_range_request(o.range);
  const TfMapping mapping = o.tf_range.map(
      tf, tf_source, series,
      [&] {
        return range.kind == RangeRequest::Kind::Auto
                   ? vol.finite_range()
                   : resolve_range(range, series, [&] { return o.skip.device.context(); });
      },
      o.range);
  base.range = mapping.range;
  if (o.playback) {
    PlaybackOptions p;
    p.device = &o.skip.device;
    p.input = o.series.input;
    p.sizes = o.sizes;
    p.sampler = o.skip.sampler;
    p.structures = o.skip.structures;
    p.cell_size = o.skip.cell_size;
    p.passes = o.passes;
    p.stream = o.stream;
    return run_playback_bench(p, series, tf, base, fit_distance(vol, 30.0));
  }
  if (!baseline) {
    o.skip.input = o.series.input;
    o.skip.sizes = o.sizes;
    o.skip.json_path = o.json_path;
    o.skip.repeat = o.repeat;
    o.skip.orbit = o.orbit;
    if (!o.skip.updates.empty()) return run_series_bench(o.skip, series, tf, base, fit_distance(vol, 30.0));
    return run_structure_bench(o.skip, series, tf, base, fit_distance(vol, 30.0));
  }
  BaselineBench spec;
  spec.input = o.series.input;
  for (const std::string& name : split_list(o.samplers)) spec.samplers.push_back(parse_sampler(name, "--samplers"));
  for (const std::string& name : split_list(o.layouts)) spec.layouts.push_back(parse_layout(name, "--layouts"));
  spec.sizes = parse_sizes(o.sizes);
  for (int c = 0; c < o.orbit; ++c)
    spec.cameras.push_back(Camera::orbit(30.0 + 360.0 * c / o.orbit, 20, fit_distance(vol, 30.0), 30.0));
  spec.repeat = o.repeat;
  std::printf("%-10s %-7s %-8s %-10s %12s %12s %14s\n", "structure", "sampler", "layout", "size", "render_ms",
              "samples", "samples/s");
  BenchListener print;
  print.result = [](const json& r) {
    const std::string size = std::to_string(r["width"].get<int>()) + "x" + std::to_string(r["height"].get<int>());
    std::printf("%-10s %-7s %-8s %-10s %12.2f %12.0f %14.4g\n", "naive", r["sampler"].get<std::string>().c_str(),
                r["layout"].get<std::string>().c_str(), size.c_str(), r["render_ms"].get<double>(),
                r["samples"].get<double>(), r["samples_per_s"].get<double>());
  };
  ClContext cl = o.skip.device.context();
  return bench_baseline(cl, vol, tf, base, spec, print);
}

// The options of one bench run, on `tvray bench` itself and on the fresh
// parser each run of a suite gets (one definition, so a suite's "args" are
// exactly the command line's).
void add_bench_options(CLI::App* cmd, BenchOptions& o, bool input_required) {
  o.series.add(cmd, input_required);
  cmd->add_option("--tf", o.tf, "Transfer function (default: the sidecar's suggestion, else grayscale)");
  cmd->add_option("--range", o.range,
                  "Value range: auto (the first step's min-max), LO:HI, or P%:Q% (percentiles of the "
                  "non-background values of all steps)")
      ->capture_default_str();
  o.tf_range.add(cmd);
  cmd->add_option("--sizes", o.sizes, "Image sizes, comma separated")->capture_default_str();
  cmd->add_option("--samplers", o.samplers, "Samplers, comma separated (image skipped without image support)")
      ->capture_default_str();
  cmd->add_option("--layouts", o.layouts, "Buffer layouts, comma separated: linear,bricked,padded")->capture_default_str();
  cmd->add_option("--ranks", o.ranks,
                  "Series over MPI ranks: wall time of `tvray render --ranks N` for each count (e.g. 1,2,4), "
                  "medians of --repeat runs, and parallel efficiency; with --time, --sizes (the first), --tf, --range");
  add_sampling_options(cmd, o.settings);
  cmd->add_option("--max-samples", o.settings.max_samples,
                  "Per-ray sample bound (default: the box diagonal's samples; rays it stops are counted)")
      ->check(CLI::Range(0, std::numeric_limits<int>::max()));
  cmd->add_option("--repeat", o.repeat, "Timed renders per camera after one warm-up")->capture_default_str();
  cmd->add_option("--orbit", o.orbit, "Number of cameras around the volume")->capture_default_str();
  o.skip.device.add(cmd);
  cmd->add_option("--json", o.json_path, "Write the results as JSON");
  const size_t first_structure_option = cmd->get_options().size();
  cmd->add_option("--structures", o.skip.structures,
                  "Structures, comma separated: naive,octree,kdtree,macrocell,distmap (default: all)");
  cmd->add_option("--traversals", o.skip.traversals,
                  "Traversals, comma separated: restart,backtrack,stack,dda,leap (default: all)");
  cmd->add_option("--node-layouts", o.skip.node_layouts, "kd-tree node layouts: box8,compact2 (default: both)");
  cmd->add_option("--slab-searches", o.skip.slab_searches, "kd-tree slab searches: scan,summed (default: both)");
  cmd->add_option("--mixed-leaves", o.skip.mixed_leaves,
                  "kd-tree MIXED leaves (max depth, empty cells inside): composite,dda (default: both)");
  cmd->add_option("--max-depths", o.skip.max_depths, "kd-tree max depths")->capture_default_str();
  cmd->add_option("--cell-size", o.skip.cell_size, "Emptiness cell size in voxels")->capture_default_str()
      ->check(CLI::Range(1, 256));
  cmd->add_option("--cells-per-axis", o.skip.cells_per_axis,
                  "Cells along the longest axis instead of --cell-size (thesis: 64)");
  cmd->add_option("--cameras", o.skip.cameras_file, "JSON list of cameras (the forms --camera takes)");
  cmd->add_option("--sampler", o.skip.sampler, "Sampler of the structure benchmark: auto|image|buffer")
      ->capture_default_str();
  cmd->add_option("--build-repeat", o.skip.build_repeat, "Timed builds per structure after one warm-up")
      ->capture_default_str();
  CLI::Option* updates = cmd->add_option(
      "--updates", o.skip.updates,
      "Series benchmark: kd-tree update policies over every step of --time, comma separated: "
      "rebuild,adapt,local,safe,auto,window:K (with naive, the macrocell DDA and the distance map rebuilt per step)");
  SkipOptions::add_policy_options(cmd, o.skip.policy, updates);
  cmd->add_option("--max-depth", o.skip.kd_depth, "Series benchmark: kd-tree max depth (default: the device's auto)")
      ->needs(updates)
      ->check(CLI::Range(1, 27));
  cmd->add_option("--box-views", o.skip.box_views,
                  "Series benchmark: write each row's box view of the first camera (figs 5.5/5.7) into this folder")
      ->needs(updates);
  cmd->add_flag("!--no-baselines", o.skip.baselines,
                "Series benchmark: leave out the macrocell DDA and the distance map")
      ->needs(updates);
  CLI::Option* playback = cmd->add_flag(
      "--playback",
      o.playback,
      "Playback: the series (--time) streamed through the pipeline at the first of --sizes, "
      "residency off and on, beside a plain one-thread read, the fastest parallel read and one step's upload");
  const size_t first_stream_option = cmd->get_options().size();
  cmd->add_option("--passes", o.passes, "Playback: resident passes (steps/s over passes 2..N)")
      ->capture_default_str()
      ->check(CLI::Range(2, 1000));
  o.stream.add(cmd, false);
  for (size_t k = first_stream_option; k < cmd->get_options().size(); ++k) cmd->get_options()[k]->needs(playback);
  std::vector<CLI::Option*> structure_options = cmd->get_options();  // a copy: every option so far
  structure_options.erase(structure_options.begin(), structure_options.begin() + long(first_structure_option));
  cmd->add_flag("--baseline", "Naive renderer only, per sampler and layout (the foundation's baseline; implied by "
                              "--samplers or --layouts)");
  // The baseline runs no structure, so a structure option next to it would
  // be ignored silently: refuse the pair instead.
  for (CLI::Option* structure_option : structure_options)
    for (const char* baseline_option : {"--baseline", "--samplers", "--layouts"})
      cmd->get_option(baseline_option)->excludes(structure_option);
}

// --baseline, or an option only the baseline takes.
bool wants_baseline(const CLI::App* cmd) {
  return cmd->count("--baseline") + cmd->count("--samplers") + cmd->count("--layouts") > 0;
}

// One run of a suite: ARGS parsed by a fresh bench parser, then the same
// run_bench as `tvray bench ARGS`, writing the run's own --json if it has one.
json run_suite_entry(const std::vector<std::string>& args) {
  BenchOptions o;
  CLI::App cmd{"tvray bench"};
  add_bench_options(&cmd, o, true);
  std::vector<std::string> reversed(args.rbegin(), args.rend());  // CLI11 takes the arguments last first
  try {
    cmd.parse(reversed);
  } catch (const CLI::ParseError& e) {
    throw Error(std::string("bench options: ") + (e.get_exit_code() == 0 ? "--help is not a run" : e.what()));
  }
  json doc = run_bench(o, wants_baseline(&cmd));
  if (!o.json_path.empty()) write_json_atomically(doc, o.json_path);
  return doc;
}

// `tvray bench SERIES --ranks 1,2,4`: `tvray render` of the series for each count.
int run_bench_ranks(const BenchOptions& o, bool repeat_given) {
  std::vector<int> counts;
  for (const std::string& c : split_list(o.ranks)) {
    if (c.empty() || c.size() > 4 || c.find_first_not_of("0123456789") != std::string::npos || std::stoi(c) < 1)
      throw Error("--ranks: expected rank counts 1..9999 such as 1,2,4, got '" + o.ranks + "'");
    counts.push_back(std::stoi(c));
  }
  std::vector<std::string> args = {"render", o.series.input, "--size", split_list(o.sizes).at(0),
                                   "--range", o.range};
  for (const auto& [flag, value] : std::vector<std::pair<std::string, std::string>>{
           {"--dims", o.series.dims}, {"--type", o.series.type}, {"--spacing", o.series.spacing},
           {"--time", o.series.time}, {"--tf", o.tf}})
    if (!value.empty()) args.insert(args.end(), {flag, value});
  const json doc = run_ranks_bench(args, counts, repeat_given ? o.repeat : 1);
  if (!o.json_path.empty()) write_json_atomically(doc, o.json_path);
  return 0;
}

class BenchCommand : public Command {
 public:
  explicit BenchCommand(CLI::App& app)
      : Command(app.add_subcommand("bench", "Benchmark the renderer on one volume (medians of repeated runs)")) {
    CLI::App* bench = app_;
    add_bench_options(bench, o_, false);
    CLI::Option* suite_option = bench->add_option(
        "--suite", suite_.path,
        "Run the bench runs of a JSON suite file in order, in one process (the other options go into its runs)");
    // Options of the suite itself; every other one belongs to a run.
    for (CLI::Option* option : bench->get_options())
      if (option != suite_option && option->get_name() != "--help" && option->get_name() != "--json" &&
          option->get_name() != "--device")
        suite_option->excludes(option);
    bench->add_option("--time-limit", suite_.time_limit_s,
                      "Suite: seconds after which no further run starts (default: the file's time_limit_s, else none)")
        ->check(CLI::NonNegativeNumber)
        ->needs(suite_option);
    bench->footer("Examples:\n"
                  "  tvray bench data/generated/flower_1024x1024x1024x1_uint8.raw --sizes 1024x1024 \\\n"
                  "      --structures naive,octree,kdtree,macrocell,distmap --max-depths 18,24 --json out/bench.json\n"
                  "  python3 scripts/plot_bench.py out/bench.json --out out/plots\n"
                  "  tvray bench data/generated/blobs_256x256x256x1_uint8.raw --baseline --sizes 512x512,1024x1024 \\\n"
                  "      --samplers buffer,image --repeat 5 --json out/baseline.json\n"
                  "  tvray bench --suite scripts/suites/pocl_smoke.json --json out/suite.json --time-limit 60\n"
                  "Suite file: {\"name\": \"...\", \"time_limit_s\": 420, \"runs\": [{\"name\": \"...\", \"input\": \"x.raw\",\n"
                  "  \"args\": [\"--sizes\", \"512x512\", ...], \"generate\": [\"blobs\", \"--dims\", \"32,32,32\"]}, ...]}: each run's\n"
                  "  args are this command's options; input (and generate's --out, default the input) is relative to\n"
                  "  the suite file's folder; generate makes a missing input as `tvray generate` would. OUT holds every\n"
                  "  run's status (ok, failed, skipped (time limit)) and result, rewritten after each run.");
  }

  int run() override {
    if (!suite_.path.empty()) {
      suite_.json_path = o_.json_path;
      suite_.device = o_.skip.device.device;
      return run_bench_suite(suite_, run_suite_entry);
    }
    if (o_.series.input.empty()) throw Error("bench: give an INPUT volume, or --suite FILE");
    if (!o_.ranks.empty()) return run_bench_ranks(o_, app_->count("--repeat") > 0);
    const json doc = run_bench(o_, wants_baseline(app_));
    if (!o_.json_path.empty()) write_json_atomically(doc, o_.json_path);
    return 0;
  }

 private:
  BenchOptions o_;
  SuiteOptions suite_;
};

}  // namespace

std::unique_ptr<Command> make_bench_command(CLI::App& app) { return std::make_unique<BenchCommand>(app); }

}  // namespace tvray
