// `tvray bench INPUT [--structures ...]`: the structure benchmark (thesis
// 5.1's table, plus the macrocell DDA and distance map): every requested
// configuration against naive on one volume and camera set.
#include <algorithm>
#include <cstdio>
#include <fstream>
#include <nlohmann/json.hpp>

#include "host/cli/bench/bench_runs.hpp"
#include "host/cli/options/option_values.hpp"
#include "tvray/base/error.hpp"
#include "tvray/io/image_io.hpp"
#include "tvray/tools/bench.hpp"

namespace tvray {

using nlohmann::json;

namespace {

const auto split = split_list;

// The requested configurations: every structure x traversal x layout x
// search x depth named on the command line (all of them by default).
std::vector<SkipConfig> requested_configs(const SkipBenchOptions& o) {
  std::vector<int> depths;
  for (const std::string& d : split(o.max_depths)) {
    char tail = 0;
    int depth = 0;
    if (std::sscanf(d.c_str(), "%d%c", &depth, &tail) != 1 || depth < 1 || depth > 27)
      throw Error("--max-depths: '" + d + "' is not a kd-tree depth 1 .. 27");
    depths.push_back(depth);
  }
  if (depths.empty()) throw Error("--max-depths: no depth given");
  const auto want = [](const std::string& list, const char* name) {
    const auto items = split(list);
    return list.empty() || std::find(items.begin(), items.end(), name) != items.end();
  };
  // Names are checked even when they select nothing; errors name the list option.
  const auto check = [](const std::string& list, const char* option, auto parse) {
    for (const std::string& s : split(list)) parse(s, option);
  };
  check(o.structures, "--structures", parse_structure);
  check(o.traversals, "--traversals", parse_traversal);
  check(o.node_layouts, "--node-layouts", parse_node_layout);
  check(o.slab_searches, "--slab-searches", parse_slab_search);
  check(o.mixed_leaves, "--mixed-leaves", parse_mixed_leaves);
  std::vector<SkipConfig> out;
  for (const SkipConfig& c : all_configs(depths)) {
    if (!want(o.structures, structure_name(c.structure))) continue;
    if (c.structure != Structure::Naive && !want(o.traversals, traversal_name(c.traversal))) continue;
    if (c.structure == Structure::KdTree &&
        (!want(o.node_layouts, node_layout_name(c.node_layout)) ||
         !want(o.slab_searches, slab_search_name(c.slab_search)) ||
         !want(o.mixed_leaves, mixed_leaves_name(c.mixed_leaves))))
      continue;
    out.push_back(c);
  }
  if (out.empty()) throw Error("bench: the structure/traversal lists select no configuration");
  return out;
}

}  // namespace

std::vector<Camera> bench_cameras(const SkipBenchOptions& o, double fit_distance) {
  return bench_cameras(o.cameras_file, o.orbit, fit_distance);
}

std::vector<Camera> bench_cameras(const std::string& cameras_file, int orbit, double fit_distance) {
  std::vector<Camera> cams;
  if (!cameras_file.empty()) {
    std::ifstream in(cameras_file);
    if (!in) throw Error(cameras_file + ": cannot open the camera list");
    json list;
    try {
      list = json::parse(in);
    } catch (const std::exception& e) {
      throw Error(cameras_file + ": malformed JSON: " + e.what());
    }
    if (!list.is_array() || list.empty()) throw Error(cameras_file + ": expected a non-empty JSON list of cameras");
    for (size_t i = 0; i < list.size(); ++i)
      cams.push_back(Camera::from_json_text(list[i].dump(), cameras_file + " camera " + std::to_string(i)));
    return cams;
  }
  for (int c = 0; c < orbit; ++c) cams.push_back(Camera::orbit(30.0 + 360.0 * c / orbit, 20, fit_distance, 30.0));
  return cams;
}

json run_structure_bench(const SkipBenchOptions& o, const VolumeSeries& series, const TransferFunction& tf,
                         RenderSettings base, double fit_distance) {
  if (o.repeat < 1 || o.orbit < 1 || o.build_repeat < 1)
    throw Error("bench: --repeat, --build-repeat and --orbit must be >= 1");
  const std::vector<SkipConfig> configs = requested_configs(o);
  const std::vector<Camera> cams = bench_cameras(o, fit_distance);
  const std::vector<std::pair<int, int>> sizes = parse_sizes(o.sizes);
  if (!o.json_path.empty()) ensure_output_folder(o.json_path);
  StructureBench spec;
  spec.input = o.input;
  spec.configs = configs;
  spec.cameras = cams;
  spec.sizes = sizes;
  spec.sampler = parse_sampler(o.sampler, "--sampler");
  spec.cell_size = o.cell_size;
  spec.cells_per_axis = o.cells_per_axis;
  spec.repeat = o.repeat;
  spec.build_repeat = o.build_repeat;
  BenchListener print;
  print.started = [](const json& j) {
    std::fprintf(stderr, "tvray bench: %s, %zu configuration(s), %zu camera(s), cells %s of %d^3 voxels, %s\n",
                 j["input"].get<std::string>().c_str(), j["configurations"].get<size_t>(), j["cameras"].get<size_t>(),
                 j["cells"].get<std::string>().c_str(), j["cell_size"].get<int>(),
                 j["device"].get<std::string>().c_str());
  };
  double naive_simd = 0, ideal = 0;  // of the current size, for the rows' ratios
  print.size_started = [&naive_simd](const json& j) {
    naive_simd = j["naive_simd_samples"].get<double>();
    const double ideal_simd = j["ideal_simd_samples"].get<double>();
    std::printf("%s: SIMD-lane samples (32-lane warps of %dx%d work-groups): naive %.0f, ideal %.0f: sampling bounds "
                "the speedup at %.2fx; longest ray: naive %u, ideal %u samples\n",
                j["size"].get<std::string>().c_str(), j["group_w"].get<int>(), j["group_h"].get<int>(), naive_simd,
                ideal_simd, ideal_simd > 0 ? naive_simd / ideal_simd : 0.0, j["naive_ray_samples_max"].get<unsigned>(),
                j["ideal_ray_samples_max"].get<unsigned>());
    std::printf("%-40s %-9s %10s %10s %9s %12s %8s %8s %8s %7s %6s\n", "configuration", "size", "build_ms",
                "render_ms", "speedup", "samples", "/ideal", "simd_x", "visits", "chain", "exact");
  };
  print.result = [&naive_simd, &ideal](const json& r) {
    ideal = r["ideal_samples"].get<double>();
    const double samples = r["samples"].get<double>(), lanes = r["simd_samples"].get<double>();
    const std::string size = std::to_string(r["width"].get<int>()) + "x" + std::to_string(r["height"].get<int>());
    std::printf("%-40s %-9s %10.2f %10.2f %8.2fx %12.0f %8.3f %7.2fx %8.2f %7u %6s\n",
                r["label"].get<std::string>().c_str(), size.c_str(), r["build_ms"].get<double>(),
                r["render_ms"].get<double>(), r["speedup_vs_naive"].get<double>(), samples,
                ideal > 0 ? samples / ideal : 0.0, lanes > 0 ? naive_simd / lanes : 0.0,
                r["nodes_visited_per_ray"].get<double>(), r["ray_reads_max"].get<unsigned>(),
                r["bitwise_equal_naive"].get<bool>() ? "yes" : "NO");
    if (r["adaptive"].get<std::string>() != "off")  // compared with the fixed step
      std::printf("%-40s adaptive %s, tolerance %g, max stride %d: max abs diff %.5f, PSNR %s dB\n", "",
                  r["adaptive"].get<std::string>().c_str(), r["adaptive_tolerance"].get<double>(),
                  r["max_stride"].get<int>(), r["max_abs_diff_naive"].get<double>(),
                  r["psnr_naive_db"].is_null() ? "inf" : std::to_string(r["psnr_naive_db"].get<double>()).c_str());
    std::fflush(stdout);
    if (r["bound_hits"].get<uint64_t>())
      std::fprintf(stderr, "tvray bench: warning: %s: %llu rays hit a loop bound\n",
                   r["label"].get<std::string>().c_str(), (unsigned long long)r["bound_hits"].get<uint64_t>());
  };
  ClContext cl = o.device.context();
  return bench_structures(cl, series, tf, base, spec, print);
}

}  // namespace tvray
