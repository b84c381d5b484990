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
#include "tvray/pipeline.hpp"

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
  if (with_view)
    cmd->add_option("--view", view,
                    "image | boxes (red: empty boxes crossed, blue-green: filled boxes) | heat (samples + boxes "
                    "visited per pixel)")
        ->capture_default_str();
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

std::vector<std::string> split_list(const std::string& text) {
  std::vector<std::string> out;
  std::stringstream ss(text);
  std::string item;
  while (std::getline(ss, item, ','))
    if (!item.empty()) out.push_back(item);
  return out;
}

namespace {

const auto split = split_list;

double median(std::vector<double> v) {
  if (v.empty()) return 0;
  std::sort(v.begin(), v.end());
  return v.size() % 2 ? v[v.size() / 2] : 0.5 * (v[v.size() / 2 - 1] + v[v.size() / 2]);
}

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

std::vector<Camera> bench_cameras(const EssBenchOptions& o, double fit_distance) {
  std::vector<Camera> cams;
  if (!o.cameras_file.empty()) {
    std::ifstream in(o.cameras_file);
    if (!in) throw Error(o.cameras_file + ": cannot open the camera list");
    json list;
    try {
      list = json::parse(in);
    } catch (const std::exception& e) {
      throw Error(o.cameras_file + ": malformed JSON: " + e.what());
    }
    if (!list.is_array() || list.empty()) throw Error(o.cameras_file + ": expected a non-empty JSON list of cameras");
    for (size_t i = 0; i < list.size(); ++i)
      cams.push_back(Camera::from_json_text(list[i].dump(), o.cameras_file + " camera " + std::to_string(i)));
    return cams;
  }
  for (int c = 0; c < o.orbit; ++c) cams.push_back(Camera::orbit(30.0 + 360.0 * c / o.orbit, 20, fit_distance, 30.0));
  return cams;
}

// Samples as a SIMD machine executes them: a group of rays advances together,
// so each group costs its busiest ray's samples times its lanes. Groups are
// 32-lane warps: 32 consecutive work-items (x fastest) of the work-group shape
// the render ran with (16x8 pixels on GPUs: 16x2-pixel tiles). samples /
// simd_samples is the lanes' sampling efficiency; naive's simd_samples over a
// structure's bounds the speedup sampling allows. The same count of nodes
// visited (simd_visits) measures the traversal's chain of dependent node
// reads that each warp waits for.
double simd_count(const FrameStats& fs, const std::vector<uint32_t>& per_pixel, int width, int height) {
  constexpr int warp = 32;
  const int gw = std::max(fs.group_w, 1), gh = std::max(fs.group_h, 1), items = gw * gh;
  double total = 0;
  for (int gy = 0; gy < height; gy += gh)
    for (int gx = 0; gx < width; gx += gw)
      for (int first = 0; first < items; first += warp) {
        uint32_t most = 0;
        int lanes = 0;
        for (int l = first; l < std::min(items, first + warp); ++l) {
          const int x = gx + l % gw, y = gy + l / gw;
          if (x >= width || y >= height) continue;
          most = std::max(most, per_pixel[size_t(y) * size_t(width) + size_t(x)]);
          ++lanes;
        }
        total += double(most) * lanes;
      }
  return total;
}

// The most of a per-pixel count over the frame (keep_pixel_counts renders):
// of samples, the longest ray; of sample reads, the longest chain of them.
uint32_t frame_max(const std::vector<uint32_t>& per_pixel) {
  return per_pixel.empty() ? 0 : *std::max_element(per_pixel.begin(), per_pixel.end());
}

float max_abs_diff(const Image& a, const Image& b) {
  float m = 0;
  for (size_t i = 0; i < a.rgba.size(); ++i) m = std::max(m, std::fabs(a.rgba[i] - b.rgba[i]));
  return m;
}

}  // namespace

json run_ess_bench(const EssBenchOptions& o, const VolumeSeries& series, const TransferFunction& tf,
                   RenderSettings base, double fit_distance) {
  if (o.repeat < 1 || o.orbit < 1 || o.build_repeat < 1)
    throw Error("bench: --repeat, --build-repeat and --orbit must be >= 1");
  const std::vector<EssConfig> configs = requested_configs(o);
  const std::vector<Camera> cams = bench_cameras(o, fit_distance);
  std::vector<std::pair<int, int>> sizes;
  for (const std::string& size : split(o.sizes)) {
    int w = 0, h = 0;
    char tail = 0;
    if (std::sscanf(size.c_str(), "%dx%d%c", &w, &h, &tail) != 2 || w <= 0 || h <= 0 || w > 16384 || h > 16384)
      throw Error("--sizes: expected WxH entries with 1..16384, got '" + size + "'");
    sizes.push_back({w, h});
  }
  if (sizes.empty()) throw Error("--sizes: no image size given");
  if (!o.json_path.empty()) ensure_output_folder(o.json_path);
  int cell_size = o.cell_size;
  if (o.cells_per_axis > 0) {  // e.g. the thesis's 64 cells per axis for lambda2
    const uint32_t longest = std::max({series.dims().x, series.dims().y, series.dims().z});
    cell_size = int((longest + o.cells_per_axis - 1) / o.cells_per_axis);
  }
  // Step 0 through the step pipeline: one upload shared by grid and renderer.
  ClContext cl = o.device.context();
  PipelineOptions po;
  po.sampler = parse_sampler(o.sampler);
  po.grid = true;
  po.cell_size = cell_size;
  StepPipeline pipeline(cl, series, {0}, tf, base, po);
  pipeline.next();
  const Volume& vol = pipeline.volume();
  const double upload_ms = pipeline.times().upload_ms;
  Renderer& renderer = pipeline.renderer();
  EmptySpaceSkipping& ess = *pipeline.skipping();
  // Classify again: the first run paid for program builds and caches.
  ess.classify(tf, base, renderer.sampler());
  const Dims& cells = ess.grid().cells();
  std::fprintf(stderr, "tvray bench: %s, %zu configuration(s), %zu camera(s), cells %s of %d^3 voxels, %s\n",
               o.input.c_str(), configs.size(), cams.size(), to_string(cells).c_str(), cell_size,
               cl.info().name.c_str());

  json results = json::array();
  for (const auto& wh : sizes) {
    RenderSettings st = base;
    st.width = wh.first;
    st.height = wh.second;
    const std::string size = std::to_string(wh.first) + "x" + std::to_string(wh.second);
    const double rays = double(st.width) * st.height;

    // Naive images (the reference for bitwise equality) and the ideal sample
    // count: the cell-exact DDA samples exactly the lattice samples in
    // non-empty cells up to the (identical) termination point.
    std::vector<Image> naive(cams.size());
    std::vector<double> naive_ms_per_cam(cams.size()), naive_samples(cams.size()), ideal(cams.size()),
        naive_simd(cams.size()), ideal_simd(cams.size());
    uint32_t naive_ray_max = 0, ideal_ray_max = 0, naive_reads_max = 0;
    int naive_batch = 0;
    int group_w = 0, group_h = 0;  // the work-group shape the renders ran with
    EssConfig dda;
    dda.structure = Structure::Macrocell;
    dda = normalized(dda);
    ess.prepare(dda);
    SkipView dda_view;
    ess.view(dda, dda_view);
    for (size_t c = 0; c < cams.size(); ++c) {
      FrameStats fs;
      fs.keep_pixel_counts = true;
      naive[c] = renderer.render(cams[c], st, &fs);
      naive_simd[c] = simd_count(fs, fs.pixel_samples, st.width, st.height);
      group_w = fs.group_w;
      group_h = fs.group_h;
      naive_batch = fs.sample_batch;
      naive_reads_max = std::max(naive_reads_max, frame_max(fs.pixel_reads));
      naive_ray_max = std::max(naive_ray_max, frame_max(fs.pixel_samples));
      fs.keep_pixel_counts = false;
      std::vector<double> ms;
      for (int k = 0; k < o.repeat; ++k) {
        renderer.render(cams[c], st, &fs);
        ms.push_back(fs.render_ms);
      }
      naive_ms_per_cam[c] = median(ms);
      naive_samples[c] = double(fs.samples);
      fs.keep_pixel_counts = true;
      renderer.render(cams[c], st, &fs, &dda_view);
      ideal[c] = double(fs.samples);
      ideal_simd[c] = simd_count(fs, fs.pixel_samples, st.width, st.height);
      ideal_ray_max = std::max(ideal_ray_max, frame_max(fs.pixel_samples));
    }
    double naive_ms = 0, ideal_mean = 0, naive_simd_mean = 0, ideal_simd_mean = 0;
    for (size_t c = 0; c < cams.size(); ++c) {
      naive_ms += naive_ms_per_cam[c] / double(cams.size());
      ideal_mean += ideal[c] / double(cams.size());
      naive_simd_mean += naive_simd[c] / double(cams.size());
      ideal_simd_mean += ideal_simd[c] / double(cams.size());
    }
    std::printf("%s: SIMD-lane samples (32-lane warps of %dx%d work-groups): naive %.0f, ideal %.0f: sampling bounds "
                "the speedup at %.2fx; longest ray: naive %u, ideal %u samples\n",
                size.c_str(), group_w, group_h, naive_simd_mean, ideal_simd_mean,
                ideal_simd_mean > 0 ? naive_simd_mean / ideal_simd_mean : 0.0, naive_ray_max, ideal_ray_max);

    std::printf("%-40s %-9s %10s %10s %9s %12s %8s %8s %8s %7s %6s\n", "configuration", "size", "build_ms",
                "render_ms", "speedup", "samples", "/ideal", "simd_x", "visits", "chain", "exact");
    for (const EssConfig& cfg : configs) {
      // Structure builds: warm-up, then the median of build_repeat builds per phase.
      std::map<std::string, std::vector<double>> phase_runs;
      std::vector<std::string> phase_order;
      std::vector<std::vector<double>> depth_runs;  // kd-tree: per depth
      std::vector<uint32_t> depth_live;
      SkipView view;
      const bool skipping = cfg.structure != Structure::Naive;
      if (skipping) {
        for (int k = 0; k <= o.build_repeat; ++k) {
          const BuildReport br = ess.prepare(cfg, /*rebuild=*/k > 0);
          if (k == 0) continue;
          for (const auto& ph : br.phases) {
            if (!phase_runs.count(ph.first)) phase_order.push_back(ph.first);
            phase_runs[ph.first].push_back(ph.second);
          }
          if (depth_runs.size() < br.kd_depth_ms.size()) depth_runs.resize(br.kd_depth_ms.size());
          for (size_t d = 0; d < br.kd_depth_ms.size(); ++d) depth_runs[d].push_back(br.kd_depth_ms[d]);
          depth_live = br.kd_live;
        }
        ess.view(cfg, view);
      }
      json phases = json::object();
      double build_ms = 0;
      for (const std::string& name : phase_order) {
        const double m = median(phase_runs[name]);
        phases[name] = m;
        build_ms += m;
      }
      std::vector<double> depth_ms;
      for (auto& runs : depth_runs) depth_ms.push_back(median(runs));
      std::vector<double> per_cam_ms;
      uint32_t ray_samples_max = 0;  // the longest ray's chain of dependent samples bounds a GPU's render time
      uint32_t ray_reads_max = 0;    // and, read in batches, its chain of dependent reads
      int sample_batch = 0;
      double samples = 0, lane_samples = 0, lane_visits = 0, visited = 0, empty_boxes = 0, filled_boxes = 0,
             worst_diff = 0;
      uint64_t bound_hits = 0;
      bool equal = true;
      for (size_t c = 0; c < cams.size(); ++c) {
        if (!skipping) {  // the baseline measured above, so naive's speedup is exactly 1
          per_cam_ms.push_back(naive_ms_per_cam[c]);
          samples += naive_samples[c] / double(cams.size());
          lane_samples += naive_simd[c] / double(cams.size());
          ray_samples_max = naive_ray_max;
          ray_reads_max = naive_reads_max;
          sample_batch = naive_batch;
          continue;
        }
        FrameStats fs;
        fs.keep_pixel_counts = true;
        const Image img = renderer.render(cams[c], st, &fs, &view);  // warm-up
        lane_samples += simd_count(fs, fs.pixel_samples, st.width, st.height) / double(cams.size());
        lane_visits += simd_count(fs, fs.pixel_visited, st.width, st.height) / double(cams.size());
        ray_samples_max = std::max(ray_samples_max, frame_max(fs.pixel_samples));
        ray_reads_max = std::max(ray_reads_max, frame_max(fs.pixel_reads));
        sample_batch = fs.sample_batch;
        fs.keep_pixel_counts = false;
        equal = equal && img.rgba.size() == naive[c].rgba.size() &&
                std::memcmp(img.rgba.data(), naive[c].rgba.data(), img.rgba.size() * sizeof(float)) == 0;
        worst_diff = std::max(worst_diff, double(max_abs_diff(img, naive[c])));
        std::vector<double> ms;
        for (int k = 0; k < o.repeat; ++k) {
          renderer.render(cams[c], st, &fs, &view);
          ms.push_back(fs.render_ms);
        }
        per_cam_ms.push_back(median(ms));
        samples += double(fs.samples) / double(cams.size());
        visited += double(fs.visited) / double(cams.size());
        empty_boxes += double(fs.empty_boxes) / double(cams.size());
        filled_boxes += double(fs.filled_boxes) / double(cams.size());
        bound_hits += fs.bound_hits;
      }
      double render_ms = 0;
      for (double m : per_cam_ms) render_ms += m / double(per_cam_ms.size());
      const double speedup = render_ms > 0 ? naive_ms / render_ms : 0;
      std::printf("%-40s %-9s %10.2f %10.2f %8.2fx %12.0f %8.3f %7.2fx %8.2f %7u %6s\n", cfg.label().c_str(),
                  size.c_str(), build_ms, render_ms, speedup, samples, ideal_mean > 0 ? samples / ideal_mean : 0.0,
                  lane_samples > 0 ? naive_simd_mean / lane_samples : 0.0, visited / rays, ray_reads_max,
                  equal ? "yes" : "NO");
      std::fflush(stdout);
      results.push_back({{"input", o.input},
                         {"structure", structure_name(cfg.structure)},
                         {"traversal", traversal_name(cfg.traversal)},
                         {"node_layout", node_layout_name(cfg.node_layout)},
                         {"slab_search", slab_search_name(cfg.slab_search)},
                         {"mixed_leaves", mixed_leaves_name(cfg.mixed_leaves)},
                         {"max_depth", cfg.max_depth},
                         {"cell_size", cell_size},
                         {"sampler", sampler_name(renderer.sampler())},
                         {"width", st.width},
                         {"height", st.height},
                         {"build_ms", build_ms},
                         {"build_phases", phases},
                         {"kd_depth_ms", depth_ms},
                         {"kd_live", depth_live},
                         {"render_ms", render_ms},
                         {"render_ms_per_camera", per_cam_ms},
                         {"naive_render_ms", naive_ms},
                         {"speedup_vs_naive", speedup},
                         {"samples", samples},
                         {"ideal_samples", ideal_mean},
                         {"simd_samples", lane_samples},
                         {"simd_visits", lane_visits},
                         {"naive_simd_samples", naive_simd_mean},
                         {"ideal_simd_samples", ideal_simd_mean},
                         {"ray_samples_max", ray_samples_max},
                         {"ideal_ray_samples_max", ideal_ray_max},
                         {"ray_reads_max", ray_reads_max},
                         {"sample_batch", sample_batch},
                         {"nodes_visited", visited},
                         {"nodes_visited_per_ray", visited / rays},
                         {"empty_boxes_per_ray", empty_boxes / rays},
                         {"filled_boxes_per_ray", filled_boxes / rays},
                         {"structure_bytes", skipping ? ess.structure_bytes(cfg) : 0},
                         {"bitwise_equal_naive", equal},
                         {"max_abs_diff_naive", worst_diff},
                         {"bound_hits", bound_hits}});
      if (bound_hits)
        std::fprintf(stderr, "tvray bench: warning: %s: %llu rays hit a loop bound\n", cfg.label().c_str(),
                     (unsigned long long)bound_hits);
    }
  }
  json doc = {{"input", o.input},
              {"dims", {vol.dims.x, vol.dims.y, vol.dims.z}},
              {"type", voxel_type_name(vol.type)},
              {"cells", {cells.x, cells.y, cells.z}},
              {"cell_size", cell_size},
              {"device", cl.info().name},
              {"platform", cl.info().platform},
              {"sampler", sampler_name(renderer.sampler())},
              {"upload_ms", upload_ms},
              {"repeat", o.repeat},
              {"build_repeat", o.build_repeat},
              {"cameras", cams.size()},
              {"transfer_function", tf.name},
              {"results", results}};
  return doc;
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
