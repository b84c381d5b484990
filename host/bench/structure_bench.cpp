#include "tvray/tools/bench.hpp"

#include "host/bench/bench_util.hpp"
#include "tvray/tools/image_metrics.hpp"

#include <algorithm>
#include <cmath>
#include <cstring>
#include <map>

#include "tvray/base/error.hpp"
#include "tvray/pipeline.hpp"

namespace tvray {

using nlohmann::json;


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

json bench_structures(ClContext& cl, const VolumeSeries& series, const TransferFunction& tf, RenderSettings base,
                      const StructureBench& spec, const BenchListener& listener) {
  if (spec.repeat < 1 || spec.build_repeat < 1) throw Error("structure bench: repeat and build repeat must be >= 1");
  if (spec.sizes.empty()) throw Error("structure bench: no image size given");
  if (spec.cameras.empty()) throw Error("bench: no camera");
  if (spec.configs.empty()) throw Error("bench: no configuration");
  const std::vector<SkipConfig>& configs = spec.configs;
  const std::vector<Camera>& cams = spec.cameras;
  int cell_size = spec.cell_size;
  if (spec.cells_per_axis > 0) {  // e.g. the thesis's 64 cells per axis for lambda2
    const uint32_t longest = std::max({series.dims().x, series.dims().y, series.dims().z});
    cell_size = int((longest + spec.cells_per_axis - 1) / spec.cells_per_axis);
  }
  // Step 0 through the step pipeline: one upload shared by grid and renderer.
  PipelineOptions po;
  po.sampler = spec.sampler;
  po.grid = true;
  po.cell_size = cell_size;
  StepPipeline pipeline(cl, series, {0}, tf, base, po);
  pipeline.next();
  const VolumeView& vol = pipeline.volume();
  const double upload_ms = pipeline.times().upload_ms + pipeline.times().layout_ms;
  Renderer& renderer = pipeline.renderer();
  EmptySpaceSkipping& structures = *pipeline.skipping();
  // Classify again: the first run paid for program builds and caches.
  structures.classify(tf, base, renderer.sampler());
  const Dims& cells = structures.grid().cells();
  if (listener.started)
    listener.started({{"input", spec.input},
                      {"configurations", configs.size()},
                      {"cameras", cams.size()},
                      {"cells", to_string(cells)},
                      {"cell_size", cell_size},
                      {"device", cl.info().name}});

  json results = json::array();
  // The skipping kernels' sample mask on CPUs (Renderer::sample_mask): built
  // once per step and mapping, in the first skipping render (the ideal count's
  // or a warm-up), and shared by every structure; each skipping configuration
  // reports it as a build phase.
  double sample_mask_ms = 0;
  // With adaptive sampling the baseline ("naive", the reference of every
  // image comparison) stays the fixed step; every configuration, naive
  // included, renders adaptively and is compared with it.
  const bool adaptive = base.adaptive != AdaptiveMode::Off;
  for (const auto& wh : spec.sizes) {
    RenderSettings st = base;
    st.width = wh.first;
    st.height = wh.second;
    RenderSettings fixed = st;
    fixed.adaptive = AdaptiveMode::Off;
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
    SkipConfig dda;
    dda.structure = Structure::Macrocell;
    dda = normalized(dda);
    structures.prepare(dda);
    SkipView dda_view;
    structures.view(dda, dda_view);
    for (size_t c = 0; c < cams.size(); ++c) {
      FrameStats fs;
      fs.keep_pixel_counts = true;
      naive[c] = renderer.render(cams[c], fixed, &fs);
      naive_simd[c] = simd_count(fs, fs.pixel_samples, st.width, st.height);
      group_w = fs.group_w;
      group_h = fs.group_h;
      naive_batch = fs.sample_batch;
      naive_reads_max = std::max(naive_reads_max, frame_max(fs.pixel_reads));
      naive_ray_max = std::max(naive_ray_max, frame_max(fs.pixel_samples));
      fs.keep_pixel_counts = false;
      std::vector<double> ms;
      for (int k = 0; k < spec.repeat; ++k) {
        renderer.render(cams[c], fixed, &fs);
        ms.push_back(fs.render_ms);
      }
      naive_ms_per_cam[c] = median(ms);
      naive_samples[c] = double(fs.samples);
      fs.keep_pixel_counts = true;
      renderer.render(cams[c], fixed, &fs, &dda_view);
      if (fs.sample_mask_ms > 0) sample_mask_ms = fs.sample_mask_ms;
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
    if (listener.size_started)
      listener.size_started({{"size", size},
                             {"group_w", group_w},
                             {"group_h", group_h},
                             {"naive_simd_samples", naive_simd_mean},
                             {"ideal_simd_samples", ideal_simd_mean},
                             {"naive_ray_samples_max", naive_ray_max},
                             {"ideal_ray_samples_max", ideal_ray_max}});
    for (const SkipConfig& cfg : configs) {
      // Structure builds: warm-up, then the median of build_repeat builds per phase.
      std::map<std::string, std::vector<double>> phase_runs;
      std::vector<std::string> phase_order;
      std::vector<std::vector<double>> depth_runs;  // kd-tree: per depth
      std::vector<uint32_t> depth_live;
      SkipView view;
      const bool skipping = cfg.structure != Structure::Naive;
      if (skipping) {
        for (int k = 0; k <= spec.build_repeat; ++k) {
          const BuildReport br = structures.prepare(cfg, /*rebuild=*/k > 0);
          if (k == 0) continue;
          for (const auto& ph : br.phases) {
            if (!phase_runs.count(ph.first)) phase_order.push_back(ph.first);
            phase_runs[ph.first].push_back(ph.second);
          }
          if (depth_runs.size() < br.kd_depth_ms.size()) depth_runs.resize(br.kd_depth_ms.size());
          for (size_t d = 0; d < br.kd_depth_ms.size(); ++d) depth_runs[d].push_back(br.kd_depth_ms[d]);
          depth_live = br.kd_live;
        }
        structures.view(cfg, view);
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
      int sample_batch = 0, max_stride = 1;
      double psnr = INFINITY;
      double samples = 0, lane_samples = 0, lane_visits = 0, visited = 0, empty_boxes = 0, filled_boxes = 0,
             worst_diff = 0;
      uint64_t bound_hits = 0;
      bool equal = true;
      for (size_t c = 0; c < cams.size(); ++c) {
        if (!skipping && !adaptive) {  // the baseline measured above, so naive's speedup is exactly 1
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
        const SkipView* skip = skipping ? &view : nullptr;
        const Image img = renderer.render(cams[c], st, &fs, skip);  // warm-up
        if (fs.sample_mask_ms > 0) sample_mask_ms = fs.sample_mask_ms;
        max_stride = fs.max_stride;
        psnr = std::min(psnr, compare_images(img, naive[c]).psnr);
        lane_samples += simd_count(fs, fs.pixel_samples, st.width, st.height) / double(cams.size());
        lane_visits += simd_count(fs, fs.pixel_visited, st.width, st.height) / double(cams.size());
        ray_samples_max = std::max(ray_samples_max, frame_max(fs.pixel_samples));
        ray_reads_max = std::max(ray_reads_max, frame_max(fs.pixel_reads));
        sample_batch = fs.sample_batch;
        fs.keep_pixel_counts = false;
        equal = equal && bitwise_equal(img, naive[c]);
        worst_diff = std::max(worst_diff, double(max_abs_diff(img, naive[c])));
        std::vector<double> ms;
        for (int k = 0; k < spec.repeat; ++k) {
          renderer.render(cams[c], st, &fs, skip);
          ms.push_back(fs.render_ms);
        }
        per_cam_ms.push_back(median(ms));
        samples += double(fs.samples) / double(cams.size());
        visited += double(fs.visited) / double(cams.size());
        empty_boxes += double(fs.empty_boxes) / double(cams.size());
        filled_boxes += double(fs.filled_boxes) / double(cams.size());
        bound_hits += fs.bound_hits;
      }
      if (skipping && sample_mask_ms > 0) {
        phases["sample_mask"] = sample_mask_ms;
        build_ms += sample_mask_ms;
      }
      double render_ms = 0;
      for (double m : per_cam_ms) render_ms += m / double(per_cam_ms.size());
      const double speedup = render_ms > 0 ? naive_ms / render_ms : 0;
      results.push_back({{"input", spec.input},
                         {"label", cfg.label()},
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
                         {"structure_bytes", skipping ? structures.structure_bytes(cfg) : 0},
                         {"bitwise_equal_naive", equal},
                         {"max_abs_diff_naive", worst_diff},
                         {"adaptive", adaptive_name(st.adaptive)},
                         {"adaptive_tolerance", st.adaptive_tolerance},
                         {"max_stride", max_stride},
                         {"psnr_naive_db", std::isinf(psnr) ? json(nullptr) : json(psnr)},
                         {"bound_hits", bound_hits}});
      if (listener.result) listener.result(results.back());
    }
  }
  json doc = {{"input", spec.input},
              {"dims", {vol.dims.x, vol.dims.y, vol.dims.z}},
              {"type", voxel_type_name(vol.type)},
              {"cells", {cells.x, cells.y, cells.z}},
              {"cell_size", cell_size},
              {"device", cl.info().name},
              {"platform", cl.info().platform},
              {"sampler", sampler_name(renderer.sampler())},
              {"upload_ms", upload_ms},
              {"repeat", spec.repeat},
              {"build_repeat", spec.build_repeat},
              {"cameras", cams.size()},
              {"transfer_function", tf.name},
              {"results", results}};
  return doc;
}

json bench_baseline(ClContext& cl, const Volume& vol, const TransferFunction& tf, const RenderSettings& base,
                    const BaselineBench& spec, const BenchListener& listener) {
  if (spec.repeat < 1) throw Error("baseline bench: repeat must be >= 1");
  if (spec.cameras.empty()) throw Error("bench: no camera");
  json results = json::array();
  for (const SamplerKind kind : spec.samplers) {
    if (kind == SamplerKind::Image && !cl.info().image_support) continue;
    // Layouts apply to buffers only; images are laid out by the driver.
    const std::vector<VolumeLayout> layouts =
        kind == SamplerKind::Image ? std::vector<VolumeLayout>{VolumeLayout::Linear} : spec.layouts;
    for (const VolumeLayout layout : layouts) {
      Renderer r(cl, kind, layout);
      const double upload_ms = r.upload(vol);
      r.set_transfer_function(tf);
      for (const auto& [width, height] : spec.sizes) {
        RenderSettings st = base;
        st.width = width;
        st.height = height;
        std::vector<double> frame_ms;
        uint64_t samples = 0;
        for (const Camera& cam : spec.cameras) {
          FrameStats fs;
          r.render(cam, st, &fs);  // warm-up: program build, caches
          for (int k = 0; k < spec.repeat; ++k) {
            r.render(cam, st, &fs);
            frame_ms.push_back(fs.render_ms);
          }
          samples += fs.samples;
        }
        std::vector<double> sorted = frame_ms;
        std::sort(sorted.begin(), sorted.end());
        const double median_ms = sorted[sorted.size() / 2];
        const double per_frame = double(samples) / double(spec.cameras.size());
        const double rate = per_frame / (median_ms * 1e-3);
        results.push_back({{"structure", "naive"},
                           {"traversal", "none"},
                           {"sampler", sampler_name(r.sampler())},
                           {"layout", layout_name(r.layout())},
                           {"width", st.width},
                           {"height", st.height},
                           {"render_ms", median_ms},
                           {"render_ms_all", sorted},
                           {"samples", per_frame},
                           {"samples_per_s", rate},
                           {"upload_ms", upload_ms}});
        if (listener.result) listener.result(results.back());
      }
    }
  }
  return {{"input", spec.input},
          {"dims", {vol.dims.x, vol.dims.y, vol.dims.z}},
          {"type", voxel_type_name(vol.type)},
          {"device", cl.info().name},
          {"platform", cl.info().platform},
          {"repeat", spec.repeat},
          {"cameras", spec.cameras.size()},
          {"results", results}};
}

}  // namespace tvray
