// Empty-space skipping on the command line: the options `tvray render`
// takes to pick a structure and a debug view, and the structure benchmark of
// `tvray bench` (thesis 5.1's table, plus the macrocell DDA and distance map).
#include <algorithm>
#include <cmath>
#include <cstdio>
#include <cstring>
#include <fstream>
#include <map>
#include <nlohmann/json.hpp>
#include <sstream>

#include "host/cli/commands.hpp"
#include "tvray/error.hpp"
#include "tvray/bench.hpp"

namespace tvray {

using nlohmann::json;

void EssOptions::add(CLI::App* cmd, bool with_view) {
  cmd->add_option("--structure", structure,
                  "Empty-space skipping: auto (the fastest measured on this device class; the image is the naive "
                  "one)|naive|octree|kdtree|macrocell|distmap")
      ->capture_default_str();
  cmd->add_option("--traversal", traversal,
                  "octree: stack|restart; kdtree: stack|restart|backtrack; macrocell: dda; distmap: leap "
                  "(default: the first)");
  cmd->add_option("--node-layout", node_layout, "kd-tree nodes: box8 (8 bytes, with box) or compact2 (2 bytes)")
      ->capture_default_str();
  cmd->add_option("--slab-search", slab_search, "kd-tree build: summed (O(1) per slab) or scan (thesis)")
      ->capture_default_str();
  cmd->add_option("--max-depth", max_depth, "kd-tree max depth (thesis: 14, 18, 24)")->capture_default_str();
  cmd->add_option("--mixed-leaves", mixed_leaves,
                  "kd-tree leaves at max depth that hold empty cells: composite (thesis: sample them whole) or dda "
                  "(walk their cells on the emptiness grid)")
      ->capture_default_str();
  cmd->add_option("--cell-size", cell_size, "Emptiness cell size in voxels (thesis 4.6: 8)")
      ->capture_default_str()
      ->check(CLI::Range(1, 256));
  cmd->add_option("--update", update,
                  "kd-tree from step to step: auto (safe adaptation while the tree stays good, else rebuild)|"
                  "rebuild|adapt (thesis 4.4; may skip new data)|local (+ local rebuild, 4.4.1; may skip new "
                  "data)|safe (never skips data)|window:K (one tree over K steps' occupancy)")
      ->capture_default_str();
  add_policy_options(cmd, policy);
  if (with_view)
    cmd->add_option("--view", view,
                    "image | boxes (red: empty boxes crossed, blue-green: filled boxes) | heat (samples + boxes "
                    "visited per pixel)")
        ->capture_default_str();
}

void EssOptions::add_policy_options(CLI::App* cmd, UpdatePolicy& policy, CLI::Option* needs) {
  std::vector<CLI::Option*> added;
  added.push_back(
      cmd->add_option("--adapt-range", policy.adapt_range, "kd adaptation: slabs scanned each side of the old plane")
          ->capture_default_str()
          ->check(CLI::Range(1, 256)));
  added.push_back(cmd->add_option("--local-rebuild-cells", policy.local_min_cells,
                                  "kd local rebuild: a not-really-full node of at least this many cells is rebuilt")
                      ->capture_default_str()
                      ->check(CLI::Range(1u, 1u << 24)));
  added.push_back(cmd->add_option("--auto-bound", policy.auto_bound,
                                  "--update auto rebuilds when the tree samples this many times the cells per "
                                  "occupied cell of its last build")
                      ->capture_default_str()
                      ->check(CLI::Range(1.0, 100.0)));
  if (needs)
    for (CLI::Option* o : added) o->needs(needs);
}

UpdatePolicy EssOptions::update_policy() const {
  UpdatePolicy p = parse_update(update);
  p.adapt_range = policy.adapt_range;
  p.local_min_cells = policy.local_min_cells;
  p.auto_bound = policy.auto_bound;
  return p;
}

EssConfig EssOptions::config() const {
  EssConfig c;
  if (is_auto() && !traversal.empty())
    throw Error("--traversal " + traversal + ": --structure auto chooses its own; name a structure to pick one");
  c.structure = is_auto() ? Structure::Naive : parse_structure(structure);
  c.traversal = traversal.empty() ? Traversal::None : parse_traversal(traversal);
  c.node_layout = parse_node_layout(node_layout);
  c.slab_search = parse_slab_search(slab_search);
  c.max_depth = max_depth;
  c.mixed_leaves = parse_mixed_leaves(mixed_leaves);
  if (max_depth < 1 || max_depth > 27)
    throw Error("--max-depth " + std::to_string(max_depth) + ": a kd-tree's depth must be 1 .. 27");
  if (view != "image" && view != "boxes" && view != "heat")
    throw Error("--view: unknown view '" + view + "' (image, boxes, heat)");
  // auto: the pipeline normalizes the update policy with the structure it picks.
  if (is_auto()) {
    c = normalized(c);
    c.update = update_policy();
    return c;
  }
  c.update = update_policy();
  return normalized(c);
}

Image debug_view(const FrameStats& st, int width, int height, const std::string& view, double heat_full_scale) {
  Image img;
  img.width = width;
  img.height = height;
  const size_t n = size_t(width) * height;
  img.rgba.assign(n * 4, 0.0f);
  if (st.pixel_samples.size() != n) throw Error("debug view: the render kept no per-pixel counts");
  const bool skipping = st.pixel_visited.size() == n;
  if (view == "boxes") {
    if (!skipping) throw Error("--view boxes needs a --structure other than naive");
    uint32_t max_empty = 1, max_filled = 1;
    for (size_t i = 0; i < n; ++i) {
      max_empty = std::max(max_empty, st.pixel_empty_boxes[i]);
      max_filled = std::max(max_filled, st.pixel_filled_boxes[i]);
    }
    for (size_t i = 0; i < n; ++i) {
      const float e = std::sqrt(float(st.pixel_empty_boxes[i]) / float(max_empty));
      const float f = std::sqrt(float(st.pixel_filled_boxes[i]) / float(max_filled));
      img.rgba[4 * i + 0] = e;
      img.rgba[4 * i + 1] = 0.8f * f;
      img.rgba[4 * i + 2] = f;
      img.rgba[4 * i + 3] = std::max(e, f) > 0 ? 1.0f : 0.0f;
    }
    return img;
  }
  // heat: samples plus boxes visited, black -> red -> yellow -> white.
  std::vector<float> cost(n);
  float max_cost = heat_full_scale > 0 ? float(heat_full_scale) : 1.0f;
  for (size_t i = 0; i < n; ++i) {
    cost[i] = float(st.pixel_samples[i]) + (skipping ? float(st.pixel_visited[i]) : 0.0f);
    if (!(heat_full_scale > 0)) max_cost = std::max(max_cost, cost[i]);
  }
  for (size_t i = 0; i < n; ++i) {
    const float x = 3.0f * cost[i] / max_cost;
    img.rgba[4 * i + 0] = std::min(x, 1.0f);
    img.rgba[4 * i + 1] = std::clamp(x - 1.0f, 0.0f, 1.0f);
    img.rgba[4 * i + 2] = std::clamp(x - 2.0f, 0.0f, 1.0f);
    img.rgba[4 * i + 3] = 1.0f;
  }
  return img;
}

namespace {

const auto split = split_list;


// The requested configurations: every structure x traversal x layout x
// search x depth named on the command line (all of them by default).
std::vector<EssConfig> requested_configs(const EssBenchOptions& o) {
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
  // Names are checked even when they select nothing.
  const auto check = [](const std::string& list, const char* option, auto parse) {
    for (const std::string& s : split(list)) {
      try {
        parse(s);
      } catch (const Error& e) {  // name the list option, not the single one
        std::string msg = e.what();
        const size_t colon = msg.find(':');
        throw Error(std::string(option) + (colon == std::string::npos ? ": " + msg : msg.substr(colon)));
      }
    }
  };
  check(o.structures, "--structures", parse_structure);
  check(o.traversals, "--traversals", parse_traversal);
  check(o.node_layouts, "--node-layouts", parse_node_layout);
  check(o.slab_searches, "--slab-searches", parse_slab_search);
  check(o.mixed_leaves, "--mixed-leaves", parse_mixed_leaves);
  std::vector<EssConfig> out;
  for (const EssConfig& c : all_configs(depths)) {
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

std::vector<Camera> bench_cameras(const EssBenchOptions& o, double fit_distance) {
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

json run_ess_bench(const EssBenchOptions& o, const VolumeSeries& series, const TransferFunction& tf,
                   RenderSettings base, double fit_distance) {
  if (o.repeat < 1 || o.orbit < 1 || o.build_repeat < 1)
    throw Error("bench: --repeat, --build-repeat and --orbit must be >= 1");
  const std::vector<EssConfig> configs = requested_configs(o);
  const std::vector<Camera> cams = bench_cameras(o, fit_distance);
  const std::vector<std::pair<int, int>> sizes = parse_sizes(o.sizes);
  if (!o.json_path.empty()) ensure_output_folder(o.json_path);
  StructureBench spec;
  spec.input = o.input;
  spec.configs = configs;
  spec.cameras = cams;
  spec.sizes = sizes;
  spec.sampler = parse_sampler(o.sampler);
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

void write_json_atomically(const nlohmann::json& doc, const std::string& path) {
  const std::string tmp = path + ".tmp";
  bool ok = false;
  {
    std::ofstream out(tmp);
    ok = static_cast<bool>(out << doc.dump(2) << "\n");
  }
  if (!ok || std::rename(tmp.c_str(), path.c_str()) != 0) {
    std::remove(tmp.c_str());
    throw Error(path + ": cannot write the benchmark JSON");
  }
}

}  // namespace tvray
