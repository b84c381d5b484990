// tvray: command-line batch rendering of volume time series.
//   tvray render  INPUT [options]   one image per time step
//   tvray devices                   OpenCL platforms and devices
//   tvray info    INPUT             dims, type, range, steps, emptiness
#include <CLI/CLI.hpp>
#include <unistd.h>

#include <chrono>
#include <csignal>
#include <cstdlib>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <sstream>
#include <tuple>
#include <algorithm>
#include <iostream>
#include <limits>
#include <memory>
#include <nlohmann/json.hpp>

#include "tvray/emptiness.hpp"
#include "tvray/emptiness_grid.hpp"
#include "tvray/opencl.hpp"
#include "tvray/error.hpp"
#include "host/cli/commands.hpp"
#include "host/cli/rank_group.hpp"
#include "host/cli/stats_log.hpp"
#include "tvray/step_split.hpp"
#include "tvray/image_io.hpp"
#include "tvray/bench.hpp"
#include "tvray/pipeline.hpp"
#include "tvray/quality.hpp"
#include "tvray/renderer.hpp"

namespace fs = std::filesystem;
using nlohmann::json;

namespace tvray {
namespace {

struct SeriesOptions {
  std::string input, dims, type, spacing, time;
  bool strict = false;

  CLI::Option* add(CLI::App* cmd, bool input_required = true) {
    CLI::Option* in =
        cmd->add_option("input", input, "Volume file (.raw, .nrrd, .nhdr, .nii, .nii.gz) or printf pattern such as step_%03d.raw");
    if (input_required) in->required();
    cmd->add_option("--dims", dims, "Raw dims X,Y,Z (else from NAME_XxYxZ_TYPE.raw or the JSON sidecar)");
    cmd->add_option("--type", type, "Raw voxel type: uint8|uint16|int16|float32");
    cmd->add_option("--spacing", spacing, "Voxel spacing SX,SY,SZ (default from header/sidecar, else 1,1,1)");
    cmd->add_option("--time", time, "Steps FIRST:LAST[:STRIDE] (pattern numbers, or indices into a 4-D file)");
    cmd->add_flag("--strict", strict, "Reject NaN/Inf voxels instead of rendering them transparent");
    return in;
  }

  SeriesSpec spec() const {
    SeriesSpec s;
    s.path = input;
    if (!dims.empty()) s.dims = parse_dims(dims, "--dims");
    if (!type.empty()) s.type = parse_voxel_type(type, "--type");
    if (!spacing.empty()) s.spacing = parse_vec3(spacing, "--spacing");
    if (!time.empty()) s.time = parse_time_range(time);
    s.strict = strict;
    return s;
  }

  static std::array<double, 3> parse_vec3(const std::string& text, const std::string& what) {
    std::array<double, 3> v{};
    char tail = 0;
    if (std::sscanf(text.c_str(), "%lf,%lf,%lf%c", &v[0], &v[1], &v[2], &tail) != 3)
      throw Error(what + ": expected three numbers X,Y,Z, got '" + text + "'");
    for (double c : v)
      if (!std::isfinite(c)) throw Error(what + ": values must be finite, got '" + text + "'");
    return v;
  }
};

ValueRange parse_range(const std::string& text) {
  ValueRange r;
  char tail = 0;
  if (std::sscanf(text.c_str(), "%lf:%lf%c", &r.lo, &r.hi, &tail) != 2 || !(r.hi > r.lo))
    throw Error("--range: expected 'auto' or LO:HI with LO < HI, got '" + text + "'");
  return r;
}

// --tf if given, else the preset the series' sidecar suggests, else grayscale.
std::string default_tf(const std::string& given, const VolumeSeries& series) {
  if (!given.empty()) return given;
  const std::string hint = suggested_transfer_function(series);
  return hint.empty() ? "grayscale" : hint;
}

void warn_nonfinite(const Volume& v, bool& warned) {
  if (v.nonfinite_count == 0 || warned) return;
  std::fprintf(stderr, "tvray: warning: %s: %llu non-finite voxels rendered transparent (--strict rejects them)\n",
               v.source.c_str(), (unsigned long long)v.nonfinite_count);
  warned = true;
}

class Progress {
 public:
  Progress(int total, bool enabled) : total_(total), enabled_(enabled && isatty(2)) {}
  void update(int done, const std::string& what) {
    if (!enabled_) return;
    const double elapsed = seconds();
    const double eta = done > 0 ? elapsed / done * (total_ - done) : 0.0;
    const int width = 30, filled = total_ > 0 ? width * done / total_ : width;
    std::fprintf(stderr, "\r[%.*s%*s] %d/%d  %5.1fs  ETA %5.1fs  %-30.30s", filled,
                 "##############################", width - filled, "", done, total_, elapsed, eta, what.c_str());
    std::fflush(stderr);
  }
  void finish() {
    if (enabled_) std::fprintf(stderr, "\n");
  }

 private:
  double seconds() const {
    return std::chrono::duration<double>(std::chrono::steady_clock::now() - start_).count();
  }
  int total_;
  bool enabled_;
  std::chrono::steady_clock::time_point start_ = std::chrono::steady_clock::now();
};

struct RenderOptions {
  SeriesOptions series;
  DeviceOptions device;
  std::string sampler = "auto", layout = "auto", range = "auto", tf, size = "512x512";
  std::string camera_file, eye, target, up, out, stats, background = "0,0,0";
  double azimuth = 30, elevation = 20, distance = 0, fov = 30, orbit_step = 0;
  bool ortho = false, force = false, no_progress = false;
  std::string quality = "default";
  double quality_target = 50;
  RenderSettings settings;
  EssOptions ess;
  int ranks = 1;                  // --ranks: start mpirun with this many ranks
  std::vector<std::string> args;  // the command line, for --ranks to pass on
};

// Orbit distance at which the volume's bounding sphere fills the view.
double fit_distance(const Volume& vol, double fov_deg) {
  const VolumeBox box = volume_box(vol.dims, vol.spacing);
  const double r = std::sqrt(box.max[0] * box.max[0] + box.max[1] * box.max[1] + box.max[2] * box.max[2]);
  return 1.02 * r / std::sin(fov_deg * M_PI / 360.0);
}

Camera make_camera(const RenderOptions& o, const Volume& first) {
  if (!o.camera_file.empty()) return Camera::from_json_file(o.camera_file);
  Camera cam;
  if (!o.eye.empty()) {
    cam.eye = SeriesOptions::parse_vec3(o.eye, "--eye");
    if (!o.target.empty()) cam.target = SeriesOptions::parse_vec3(o.target, "--target");
    if (!o.up.empty()) cam.up = SeriesOptions::parse_vec3(o.up, "--up");
    cam.fov_deg = o.fov;
    cam.orthographic = o.ortho;
  } else {
    cam = Camera::orbit(o.azimuth, o.elevation, o.distance > 0 ? o.distance : fit_distance(first, o.fov), o.fov,
                        o.ortho);
  }
  camera_frame(cam, 16, 16);  // validates eye/target/up now, before any work
  return cam;
}

// This process's resident memory in KiB (/proc/self/status VmRSS; -1 where
// there is none), for the stats a long series is checked with.
long host_rss_kib() {
  std::ifstream status("/proc/self/status");
  std::string line;
  while (std::getline(status, line))
    if (line.rfind("VmRSS:", 0) == 0) return std::stol(line.substr(6));
  return -1;
}

// The device a rank of a multi-rank run takes unless --device or
// $TVRAY_DEVICE names one: its rank on the host modulo the host's GPUs
// (none: the default device, PoCL on a CPU).
std::string rank_device(const DeviceOptions& d, const RankGroup& world) {
  const std::string given = d.selector();
  if (!given.empty() || !world.distributed()) return given;
  std::vector<int> gpus;
  for (const DeviceInfo& info : list_devices())
    if (info.type.find("GPU") != std::string::npos) gpus.push_back(info.index);
  if (gpus.empty()) return given;
  return std::to_string(gpus[size_t(world.local_rank()) % gpus.size()]);
}

int run_render(RenderOptions& o) {
  RankGroup& world = RankGroup::world();
  if (o.ranks > 1 && !world.distributed()) return run_ranks(o.ranks, without_option(o.args, "--ranks"));
  const bool root = world.rank() == 0;
  if (world.distributed()) {
    // PoCL's kernel cache is not safe for processes that compile into it at
    // once (a rank's build fails renaming its temporaries): one per rank on
    // the host, set before OpenCL starts. Other drivers ignore it.
    const char* given = std::getenv("POCL_CACHE_DIR");
    const char* home = std::getenv("HOME");
    const std::string base = given ? given : std::string(home ? home : "/tmp") + "/.cache/pocl/kcache";
    ::setenv("POCL_CACHE_DIR", (base + "/rank-" + std::to_string(world.local_rank())).c_str(), 1);
  }
  catch_interrupts();  // from here a Ctrl-C finishes the frame in progress
  if (o.quality != "default" && o.quality != "auto")
    throw Error("--quality: expected default or auto, got '" + o.quality + "'");
  if (world.distributed() && o.quality == "auto")
    throw Error("--quality auto: not with several ranks (each would probe on its own); run it once with one rank "
                "and pass the settings it picked");
  std::tie(o.settings.width, o.settings.height) = parse_image_size(o.size, "--size");
  float background[3];
  {
    auto bg = SeriesOptions::parse_vec3(o.background, "--background");
    for (int i = 0; i < 3; ++i) background[i] = float(bg[i]);
  }
  VolumeSeries series = VolumeSeries::open(o.series.spec());
  const TransferFunction tf = TransferFunction::load(default_tf(o.tf, series));
  Volume shape;  // dims and spacing only, for the default camera distance
  shape.dims = series.dims();
  shape.spacing = series.spacing();
  const Camera base_camera = make_camera(o, shape);
  const bool is_series = series.step_count() > 1;
  if (o.out.empty()) o.out = image_format_supported("png") ? "out/frame_####.png" : "out/frame_####.raw";
  const std::string first_out = expand_output_pattern(o.out, series.time_index(0), is_series);
  {
    std::string ext = fs::path(first_out).extension().string();
    if (!ext.empty()) ext = ext.substr(1);
    if (!image_format_supported(ext))
      throw Error(first_out + ": this build cannot write '" + ext + "' images" +
                  (image_format_supported("png") ? " (use .png, .exr or .raw)" : " (built without OpenImageIO: use .raw)"));
  }
  if (is_series && expand_output_pattern(o.out, series.time_index(0), true) ==
                       expand_output_pattern(o.out, series.time_index(series.step_count() - 1), true))
    throw Error("--out: pattern '" + o.out + "' gives every step the same file name");
  // Options first, so a bad one leaves nothing behind.
  PipelineOptions po;
  po.structure = o.ess.config();
  po.auto_structure = o.ess.is_auto();
  po.cell_size = o.ess.cell_size;
  po.sampler = parse_sampler(o.sampler);
  po.layout = parse_layout(o.layout);
  if (o.ess.view == "boxes" && !po.auto_structure && po.structure.structure == Structure::Naive)
    throw Error("--view boxes needs a --structure other than naive");
  ensure_output_folder(first_out);
  // A killed run may have left the temporaries of the images it was writing.
  const std::string out_folder = fs::path(first_out).parent_path().empty() ? "." : fs::path(first_out).parent_path().string();
  if (root)
    if (const int stale = remove_stale_temporaries(out_folder))
      std::fprintf(stderr, "tvray: removed %d temporary file(s) of an interrupted run from %s\n", stale,
                   out_folder.c_str());
  if (o.range != "auto") {
    o.settings.range = parse_range(o.range);
  } else {
    // Every step is read for the range: by rank 0 alone, which tells the others.
    std::vector<double> range;
    if (root) {
      const ValueRange r = series.scan_range();
      range = {r.lo, r.hi};
    }
    world.broadcast(range);
    o.settings.range = ValueRange{range.at(0), range.at(1)};
  }

  // Rank 0 writes the stats file; with several ranks each writes a part of
  // its own, which rank 0 merges in step order at the end.
  std::string stats_path = o.stats.empty() ? (fs::path(first_out).parent_path() / "stats.jsonl").string() : o.stats;
  const std::string part_base = stats_path == "-" ? (fs::path(out_folder) / ".tvray-stats.jsonl").string() : stats_path;
  std::unique_ptr<StatsLog> main_log;
  if (root) {
    main_log = std::make_unique<StatsLog>(stats_path);
    if (main_log->dropped_bytes() > 0)
      std::fprintf(stderr, "tvray: removed the unfinished last line (%ld bytes) of an interrupted run from %s\n",
                   main_log->dropped_bytes(), stats_path.c_str());
    if (const int merged = merge_rank_parts(part_base, *main_log))
      std::fprintf(stderr, "tvray: merged %d stats record(s) that the ranks of an interrupted run left into %s\n",
                   merged, stats_path.c_str());
  }

  // A rerun resumes where it stopped: steps whose image exists are kept.
  // Rank 0 decides, and splits what is left into contiguous ranges of
  // about equal predicted cost, one per rank.
  std::vector<int> todo, plan;
  int kept = 0;
  if (root) {
    for (int i = 0; i < series.step_count(); ++i) {
      if (!o.force && fs::exists(expand_output_pattern(o.out, series.time_index(i), is_series)))
        ++kept;
      else
        todo.push_back(i);
    }
    plan = todo;
    if (world.distributed()) {
      std::vector<int> time_indices;
      for (int i : todo) time_indices.push_back(series.time_index(i));
      std::string basis;
      const std::vector<StepRange> ranges =
          split_steps(predicted_step_costs(time_indices, stats_path == "-" ? "" : stats_path, &basis), world.size());
      std::string sizes;
      for (const StepRange& r : ranges) {
        plan.push_back(int(r.begin));
        plan.push_back(int(r.end));
        sizes += (sizes.empty() ? "" : "+") + std::to_string(r.size());
      }
      plan.push_back(kept);
      std::fprintf(stderr, "tvray: %d ranks over %zu step(s), split by %s: %s\n", world.size(), todo.size(),
                   basis.c_str(), sizes.c_str());
    }
  }
  const size_t total_todo = [&] {
    if (!world.distributed()) return todo.size();
    world.broadcast(plan);
    // plan: the steps to render, a [begin, end) pair per rank, the kept count
    const size_t n = plan.size() - 2 * size_t(world.size()) - 1;
    const size_t begin = size_t(plan[n + 2 * size_t(world.rank())]), end = size_t(plan[n + 2 * size_t(world.rank()) + 1]);
    kept = plan.back();
    todo.assign(plan.begin() + long(begin), plan.begin() + long(end));
    return n;
  }();
  std::unique_ptr<StatsLog> part_log;
  if (world.distributed()) part_log = std::make_unique<StatsLog>(rank_part_path(part_base, world.rank()));
  StatsLog& stats_log = part_log ? *part_log : *main_log;
  ClContext cl(rank_device(o.device, world), o.device.developer_options());
  std::string quality_config;
  if (o.quality == "auto" && !todo.empty()) {
    // Model only what the scene needs: the cheapest candidate within the target on a probe of the first step.
    QualityAutoSpec qa;
    qa.target_psnr_db = o.quality_target;
    qa.sampler = po.sampler;
    const QualityChoice choice = choose_quality(cl, series, tf, o.settings, base_camera, qa);
    o.settings = quality_settings(choice.config, o.settings, series.dims());
    if (choice.config.sampler) po.sampler = *choice.config.sampler;
    quality_config = choice.config.name;
    std::fprintf(stderr, "tvray: --quality auto picked '%s': PSNR %.1f dB against the reference on a %dx%d probe of "
                         "the first step (target %.1f dB%s), %.2f ms there\n",
                 quality_config.c_str(), choice.psnr_db, qa.probe_width, qa.probe_height, qa.target_psnr_db,
                 choice.reached ? "" : ", not reached by any candidate: the most accurate taken", choice.render_ms);
  }
  po.stop_requested = [] { return interrupt_signal() != 0; };
  StepPipeline pipeline(cl, series, todo, tf, o.settings, po);
  const EssConfig& ess_config = pipeline.structure();
  if (o.ess.view == "boxes" && ess_config.structure == Structure::Naive)
    throw Error("--view boxes needs a skipping structure (--structure auto chose naive)");

  Progress progress(int(total_todo), !o.no_progress && root);
  bool warned = false;
  int rendered = 0, others_rendered = 0;  // this rank's frames, and (rank 0) the other ranks'
  std::string last_frame;
  const auto other_frame = [&](int) {
    ++others_rendered;
    progress.update(rendered + others_rendered, last_frame);
  };
  int current_step = -1;  // the time index a failing rank names: the one next() reads or the one rendered
  try {
    for (;;) {
      current_step = size_t(rendered) < todo.size() ? series.time_index(todo[size_t(rendered)]) : -1;
      if (!pipeline.next()) break;
      const int i = pipeline.index();
      current_step = series.time_index(i);
      const std::string out = expand_output_pattern(o.out, series.time_index(i), is_series);
      last_frame = fs::path(out).filename().string();
      progress.update(rendered + others_rendered, last_frame);
      const Volume& vol = pipeline.volume();
      warn_nonfinite(vol, warned);
      FrameStats st;
      st.keep_pixel_counts = o.ess.view != "image";
      const Camera cam = o.orbit_step != 0 ? base_camera.orbited(o.orbit_step * i) : base_camera;
      Image img = pipeline.render(cam, o.settings, &st);
      if (rendered == 0 && !pipeline.renderer().fallback().empty())
        std::fprintf(stderr, "tvray: note: %s\n", pipeline.renderer().fallback().c_str());
      if (o.ess.view != "image") {
        // Heat is white at the lattice samples of the box's diagonal, the same for every structure.
        const VolumeBox b = volume_box(vol.dims, vol.spacing);
        double diag = 0;
        for (int a = 0; a < 3; ++a) diag += (b.max[a] - b.min[a]) * (b.max[a] - b.min[a]);
        const double step = o.settings.step > 0 ? o.settings.step : default_step(vol.dims);
        img = debug_view(st, img.width, img.height, o.ess.view, std::sqrt(diag) / step);
      }
      write_image(img, out, background);
      const StepTimes& t = pipeline.finish_step();
      json phases = json::object();
      for (const auto& ph : pipeline.build_report().phases) phases[ph.first] = ph.second;
      json rec = {{"step", t.step},
                  {"input", series.step_file(i)},
                  {"output", out},
                  {"device", cl.info().name},
                  {"platform", cl.info().platform},
                  {"sampler", sampler_name(pipeline.renderer().sampler())},
                  {"layout", layout_name(pipeline.renderer().layout())},
                  {"width", img.width},
                  {"height", img.height},
                  {"structure", ess_config.label()},
                  {"structure_choice", po.auto_structure ? "auto" : "given"},
                  {"traversal", traversal_name(ess_config.traversal)},
                  {"shading", shading_on(o.settings.shade, tf.material)},
                  {"read_ms", t.read_ms},
                  {"upload_ms", t.upload_ms},
                  {"grid_ms", t.grid_ms},
                  {"build_ms", t.build_ms},
                  {"render_ms", t.render_ms},
                  {"readback_ms", t.readback_ms},
                  {"wall_ms", t.wall_ms},
                  {"wait_ms", t.wait_ms},
                  {"upload_hidden_fraction", t.upload_hidden_fraction},
                  {"build_phases", phases},
                  {"samples", st.samples},
                  {"bound_hits", st.bound_hits},
                  {"visited", st.visited},
                  {"adaptive", adaptive_name(o.settings.adaptive)},
                  {"adaptive_tolerance", o.settings.adaptive_tolerance},
                  {"max_stride", st.max_stride},
                  {"preintegrated", o.settings.preintegrated},
                  {"preintegrate_ms", st.preintegrate_ms},
                  {"sample_mask_ms", st.sample_mask_ms}};
      // What a long series must keep flat: tvray's live device memory objects
      // and bytes, and the process's resident memory.
      const ClContext::Allocations live = cl.live_allocations();
      rec["device_objects"] = live.objects;
      rec["device_bytes"] = live.bytes;
      rec["host_rss_kib"] = host_rss_kib();
      if (!quality_config.empty()) rec["quality_config"] = quality_config;
      const BuildReport& br = pipeline.build_report();
      if (br.has_kd_stats) {
        rec["update"] = ess_config.update.name();
        rec["update_action"] = br.update_action;
        if (!br.update_reason.empty()) rec["update_reason"] = br.update_reason;
        rec["empty_leaf_violations"] = br.kd_stats.violations;
        rec["filled_per_occupied"] = br.kd_stats.filled_per_occupied();
        rec["local_rebuilds"] = br.kd_stats.local_rebuilds;
      }
      if (pipeline.skipping()) rec["occupied_cells"] = pipeline.skipping()->grid().occupied_cells();
      if (world.distributed()) rec["rank"] = world.rank();
      stats_log.append(rec.dump());
      if (st.bound_hits > 0)
        std::fprintf(stderr, "tvray: warning: step %d: %llu rays hit the per-ray sample bound\n", t.step,
                     (unsigned long long)st.bound_hits);
      ++rendered;
      if (root)
        world.poll(other_frame);
      else
        world.report_frame();
    }
  } catch (const std::exception& e) {
    if (!world.distributed()) throw;
    // One rank's failure ends the whole job: frames already written are whole.
    std::fprintf(stderr, "tvray: rank %d: %s%s\n", world.rank(),
                 current_step >= 0 ? ("step " + std::to_string(current_step) + ": ").c_str() : "",
                 printable_text(e.what()).c_str());
    world.abort(1);
  }
  const int sig = pipeline.stopped() ? interrupt_signal() : 0;
  int status = sig ? 128 + sig : 0;
  if (world.distributed()) {
    if (!root) {
      world.report_done(status);
      return status;
    }
    status = std::max(status, world.wait_done(other_frame));
    part_log.reset();
    merge_rank_parts(part_base, *main_log);
  }
  const int written = rendered + others_rendered;
  if (status != 0) {
    progress.finish();
    std::fprintf(stderr, "tvray: interrupted (%s) after frame %d of %d; rerun to resume\n",
                 sig == SIGTERM || status == 128 + SIGTERM ? "SIGTERM" : "SIGINT", kept + written,
                 series.step_count());
    return status;
  }
  progress.update(int(total_todo), "done");
  progress.finish();
  std::fprintf(stderr, "tvray: %d image(s) written%s, e.g. %s; stats in %s\n", written,
               kept ? (", " + std::to_string(kept) + " kept (use --force to redo)").c_str() : "", first_out.c_str(),
               stats_path.c_str());
  return 0;
}

// The table the renderer looks up: what a peer renderer needs to reproduce
// the transfer function exactly (scripts/bench_peers.py).
int run_tf(const std::string& name) {
  const TransferFunction tf = TransferFunction::load(name);
  nlohmann::json table = nlohmann::json::array();
  for (const auto& e : tf.table) table.push_back({e[0], e[1], e[2], e[3]});
  const Material& m = tf.material;  // under ParaView's names, as the TF JSON has them
  const nlohmann::json material = {{"Shade", m.shade},
                                   {"Ambient", m.ambient},
                                   {"Diffuse", m.diffuse},
                                   {"Specular", m.specular},
                                   {"SpecularPower", m.specular_power}};
  const nlohmann::json doc = {
      {"name", tf.name}, {"entries", tf.table.size()}, {"material", material}, {"table", table}};
  std::printf("%s\n", doc.dump().c_str());
  return 0;
}

int run_devices() {
  for (const auto& d : list_devices()) {
    std::printf("%d: %s / %s [%s] %s, %u compute units, %.0f MiB global, %.0f MiB max alloc, images %s\n", d.index,
                d.platform.c_str(), d.name.c_str(), d.type.c_str(), d.version.c_str(), d.compute_units,
                d.global_mem / 1048576.0, d.max_alloc / 1048576.0, d.image_support ? "yes" : "no");
  }
  return 0;
}

int run_info(const SeriesOptions& so, const DeviceOptions& device, const std::string& tf_name, int cell_size,
             bool as_json) {
  VolumeSeries series = VolumeSeries::open(so.spec());
  const TransferFunction tf = TransferFunction::load(default_tf(tf_name, series));
  const ValueRange range = series.scan_range();
  json steps = json::array();
  std::vector<uint8_t> previous;
  // The renderer's device emptiness grid (thesis 4.1), through the step
  // pipeline: the cells info counts are the ones the skipping structures see
  // (the buffer sampler's exact classification).
  ClContext cl = device.context();
  RenderSettings mapping;
  mapping.range = range;
  PipelineOptions po;
  po.grid = true;
  po.cell_size = cell_size;
  po.sampler = SamplerKind::Buffer;
  std::vector<int> all(size_t(series.step_count()));
  for (int i = 0; i < series.step_count(); ++i) all[size_t(i)] = i;
  StepPipeline pipeline(cl, series, all, tf, mapping, po);
  while (pipeline.next()) {
    const int i = pipeline.index();
    const Volume& v = pipeline.volume();
    const EmptinessGrid& grid = pipeline.skipping()->grid();
    const std::vector<uint8_t> occupied = grid.read_back().occupied;
    uint64_t occupied_count = 0;
    for (uint8_t o : occupied) occupied_count += o;
    const ValueRange r = v.finite_range();
    steps.push_back({{"step", series.time_index(i)},
                     {"file", series.step_file(i)},
                     {"min", r.lo},
                     {"max", r.hi},
                     {"nonfinite", v.nonfinite_count},
                     {"empty_fraction", 1.0 - double(occupied_count) / double(occupied.size())},
                     {"occupied_cells", occupied_count},
                     // The first step has no previous one: nothing counts as newly isolated.
                     {"isolated_new_cells", previous.empty() ? 0 : isolated_new_cells(previous, occupied, grid.cells())},
                     {"components", connected_components(occupied, grid.cells())}});
    previous = occupied;
  }
  const auto& sp = series.spacing();
  if (as_json) {
    json j = {{"input", so.input},
              {"dims", {series.dims().x, series.dims().y, series.dims().z}},
              {"type", voxel_type_name(series.type())},
              {"spacing", {sp[0], sp[1], sp[2]}},
              {"time_steps", series.step_count()},
              {"range", {range.lo, range.hi}},
              {"cell_size", cell_size},
              {"transfer_function", tf.name},
              {"steps", steps}};
    std::printf("%s\n", j.dump(2).c_str());
    return 0;
  }
  std::printf("%s\n  dims %s, %s, spacing %g,%g,%g, %d step(s), range %g..%g\n", so.input.c_str(),
              to_string(series.dims()).c_str(), voxel_type_name(series.type()), sp[0], sp[1], sp[2],
              series.step_count(), range.lo, range.hi);
  std::printf("  cells of %d^3 voxels (%s) under TF '%s':\n", cell_size, to_string(
      Dims{(series.dims().x + cell_size - 1) / cell_size, (series.dims().y + cell_size - 1) / cell_size,
           (series.dims().z + cell_size - 1) / cell_size}).c_str(), tf.name.c_str());
  for (auto& s : steps)
    std::printf("    step %4d: %6.2f%% empty, %llu occupied, %llu isolated new, %d component(s), values %g..%g%s\n",
                s["step"].get<int>(), 100.0 * s["empty_fraction"].get<double>(),
                (unsigned long long)s["occupied_cells"].get<uint64_t>(),
                (unsigned long long)s["isolated_new_cells"].get<uint64_t>(), s["components"].get<int>(),
                s["min"].get<double>(), s["max"].get<double>(),
                s["nonfinite"].get<uint64_t>() ? (", " + std::to_string(s["nonfinite"].get<uint64_t>()) +
                                                  " non-finite").c_str()
                                               : "");
  return 0;
}

// Runs a parse callback, reporting tvray's one-line error as CLI11's, so it
// leaves app.parse as every other bad option does.
template <class Parse>
void as_parse_error(Parse parse) {
  try {
    parse();
  } catch (const Error& e) {
    throw CLI::ValidationError(e.what());
  }
}

// The lattice and termination options that render and bench share.
void add_sampling_options(CLI::App* cmd, RenderSettings& settings) {
  cmd->add_option("--step", settings.step, "Sample distance (default 2/(5*max dim), thesis 5)");
  cmd->add_option("--opacity-unit", settings.opacity_unit, "Distance the TF's opacity refers to (default: default step)");
  cmd->add_option("--ert", settings.ert_threshold, "Early ray termination opacity")->capture_default_str();
  cmd->add_option_function<std::string>(
      "--adaptive",
      [&settings](const std::string& name) { as_parse_error([&] { settings.adaptive = parse_adaptive(name); }); },
      "Adaptive sampling: off|thesis|bounded (thesis 4.5 stride doubling; bounded: strides only where the TF over "
      "the emptiness cells varies by at most the tolerance)");
  cmd->add_option_function<double>(
      "--adaptive-tolerance",
      [&settings](double t) {
        as_parse_error([&] {
          if (!(t >= 0)) throw Error("--adaptive-tolerance: expected a value >= 0, got " + std::to_string(t));
          settings.adaptive_tolerance = t;
        });
      },
      "Largest change of the classified sample (opacity, opacity x colour) a stride may skip (default 1/255)");
  cmd->add_option_function<int>(
      "--adaptive-max-stride",
      [&settings](int n) { as_parse_error([&] { settings.adaptive_max_stride = check_adaptive_max_stride(n); }); },
      "Largest stride in lattice steps, a power of two (default 8)");
  cmd->add_flag("--preintegrated", settings.preintegrated,
                "Pre-integrated transfer function: blend segments between samples from a 2-D table built on the "
                "device, so sharp transfer functions need fewer samples (not with --adaptive)");
  cmd->add_option_function<std::string>(
      "--shade", [&settings](const std::string& v) { settings.shade = parse_shading(v); },
      "Blinn-Phong headlight shading with the TF's material: on|off|auto (auto, the default: the TF's \"Shade\", "
      "on for the CT presets)")
      ->check(CLI::IsMember({"auto", "on", "off"}));
}

struct BenchOptions {
  SeriesOptions series;
  EssBenchOptions ess;
  std::string tf, range = "auto", sizes = "512x512", samplers = "buffer,image", json_path;
  std::string layouts = "linear,bricked,padded";
  std::string ranks;  // --ranks 1,2,4: the series over MPI ranks (run_ranks_bench)
  int repeat = 5, orbit = 4;
  RenderSettings settings;  // step, ERT, per-ray sample bound (size and range come from --sizes, --range)
};

// Naive-renderer baseline: median render ms (profiling events) over
// `repeat` runs after a warm-up, per sampler and image size, on the same
// data and cameras in one process, so ratios between rows are meaningful.
// Without `baseline`, the structure benchmark (run_ess_bench). Prints the
// table and returns the JSON document --json writes.
json run_bench(BenchOptions& o, bool baseline) {
  if (o.repeat < 1 || o.orbit < 1) throw Error("bench: --repeat and --orbit must be >= 1");
  VolumeSeries series = VolumeSeries::open(o.series.spec());
  Volume vol = series.load(0);
  const TransferFunction tf = TransferFunction::load(default_tf(o.tf, series));
  RenderSettings base = o.settings;
  base.range = o.range == "auto" ? vol.finite_range() : parse_range(o.range);
  if (!baseline) {
    o.ess.input = o.series.input;
    o.ess.sizes = o.sizes;
    o.ess.json_path = o.json_path;
    o.ess.repeat = o.repeat;
    o.ess.orbit = o.orbit;
    if (!o.ess.updates.empty()) return run_series_bench(o.ess, series, tf, base, fit_distance(vol, 30.0));
    return run_ess_bench(o.ess, series, tf, base, fit_distance(vol, 30.0));
  }
  BaselineBench spec;
  spec.input = o.series.input;
  for (const std::string& name : split_list(o.samplers)) spec.samplers.push_back(parse_sampler(name));
  for (const std::string& name : split_list(o.layouts)) spec.layouts.push_back(parse_layout(name));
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
  ClContext cl = o.ess.device.context();
  return bench_baseline(cl, vol, tf, base, spec, print);
}

// The options of one bench run, on `tvray bench` itself and on the fresh
// parser each run of a suite gets (one definition, so a suite's "args" are
// exactly the command line's).
void add_bench_options(CLI::App* cmd, BenchOptions& o, bool input_required) {
  o.series.add(cmd, input_required);
  cmd->add_option("--tf", o.tf, "Transfer function (default: the sidecar's suggestion, else grayscale)");
  cmd->add_option("--range", o.range, "Value range: auto or LO:HI")->capture_default_str();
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
  o.ess.device.add(cmd);
  cmd->add_option("--json", o.json_path, "Write the results as JSON");
  const size_t first_structure_option = cmd->get_options().size();
  cmd->add_option("--structures", o.ess.structures,
                  "Structures, comma separated: naive,octree,kdtree,macrocell,distmap (default: all)");
  cmd->add_option("--traversals", o.ess.traversals,
                  "Traversals, comma separated: restart,backtrack,stack,dda,leap (default: all)");
  cmd->add_option("--node-layouts", o.ess.node_layouts, "kd-tree node layouts: box8,compact2 (default: both)");
  cmd->add_option("--slab-searches", o.ess.slab_searches, "kd-tree slab searches: scan,summed (default: both)");
  cmd->add_option("--mixed-leaves", o.ess.mixed_leaves,
                  "kd-tree MIXED leaves (max depth, empty cells inside): composite,dda (default: both)");
  cmd->add_option("--max-depths", o.ess.max_depths, "kd-tree max depths")->capture_default_str();
  cmd->add_option("--cell-size", o.ess.cell_size, "Emptiness cell size in voxels")->capture_default_str()
      ->check(CLI::Range(1, 256));
  cmd->add_option("--cells-per-axis", o.ess.cells_per_axis,
                  "Cells along the longest axis instead of --cell-size (thesis: 64)");
  cmd->add_option("--cameras", o.ess.cameras_file, "JSON list of cameras (the forms --camera takes)");
  cmd->add_option("--sampler", o.ess.sampler, "Sampler of the structure benchmark: auto|image|buffer")
      ->capture_default_str();
  cmd->add_option("--build-repeat", o.ess.build_repeat, "Timed builds per structure after one warm-up")
      ->capture_default_str();
  CLI::Option* updates = cmd->add_option(
      "--updates", o.ess.updates,
      "Series benchmark: kd-tree update policies over every step of --time, comma separated: "
      "rebuild,adapt,local,safe,auto,window:K (with naive, the macrocell DDA and the distance map rebuilt per step)");
  EssOptions::add_policy_options(cmd, o.ess.policy, updates);
  cmd->add_option("--max-depth", o.ess.kd_depth, "Series benchmark: kd-tree max depth (default: the device's auto)")
      ->needs(updates)
      ->check(CLI::Range(1, 27));
  cmd->add_option("--box-views", o.ess.box_views,
                  "Series benchmark: write each row's box view of the first camera (figs 5.5/5.7) into this folder")
      ->needs(updates);
  cmd->add_flag("!--no-baselines", o.ess.baselines,
                "Series benchmark: leave out the macrocell DDA and the distance map")
      ->needs(updates);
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

// `tvray quality`: the series, its transfer function and the sampling
// options as `render` takes them; the rest in host/cli/quality_command.cpp.
struct QualityCommandOptions {
  SeriesOptions series;
  QualityOptions quality;
  std::string tf, range = "auto";
  RenderSettings settings;
};

int run_quality_command(QualityCommandOptions& o) {
  VolumeSeries series = VolumeSeries::open(o.series.spec());
  const TransferFunction tf = TransferFunction::load(default_tf(o.tf, series));
  RenderSettings base = o.settings;
  base.range = o.range == "auto" ? series.scan_range() : parse_range(o.range);
  Volume shape;
  shape.dims = series.dims();
  shape.spacing = series.spacing();
  o.quality.input = o.series.input;
  const json doc = run_quality(o.quality, series, tf, base, fit_distance(shape, 30.0));
  if (!o.quality.json_path.empty()) write_json_atomically(doc, o.quality.json_path);
  return 0;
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

}  // namespace
}  // namespace tvray

int main(int argc, char** argv) {
  using namespace tvray;
  CLI::App app{"tvray: GPU/CPU volume ray casting of time series through OpenCL"};
  app.require_subcommand(1);
  app.footer("Run 'tvray COMMAND --help' for a worked example of each command.");

  RenderOptions ro;
  CLI::App* render = app.add_subcommand("render", "Render one image per time step");
  ro.series.add(render);
  render->add_option("--out", ro.out, "Output pattern: #### or %04d is the step (.png, .exr, .raw)");
  render->add_option("--tf", ro.tf,
                     "Transfer function: preset name or ParaView colormap JSON (default: the sidecar's suggestion, "
                     "else grayscale)");
  render->add_option("--range", ro.range, "Value range the TF spans: auto (all steps) or LO:HI")
      ->capture_default_str();
  render->add_option("--size", ro.size, "Image size WxH")->capture_default_str();
  render->add_option("--camera", ro.camera_file, "Camera JSON file (look-at or orbit form)");
  render->add_option("--azimuth", ro.azimuth, "Orbit azimuth in degrees")->capture_default_str();
  render->add_option("--elevation", ro.elevation, "Orbit elevation in degrees")->capture_default_str();
  render->add_option("--distance", ro.distance, "Orbit distance (volume spans [-1,1]; default: fit the whole box)");
  render->add_option("--fov", ro.fov, "Vertical field of view in degrees")->capture_default_str();
  render->add_flag("--ortho", ro.ortho, "Orthographic projection");
  render->add_option("--eye", ro.eye, "Look-at form: eye X,Y,Z (with --target, --up)");
  render->add_option("--target", ro.target, "Look-at target X,Y,Z (default 0,0,0)");
  render->add_option("--up", ro.up, "Look-at up X,Y,Z (default 0,0,1)");
  render->add_option("--orbit-step", ro.orbit_step, "Degrees the camera orbits per time step");
  add_sampling_options(render, ro.settings);
  render->add_option("--density", ro.settings.density, "Opacity scale (thesis 5.4)")->capture_default_str();
  render->add_option("--tf-scale", ro.settings.tf_scale, "Transfer scale (thesis 5.4)")->capture_default_str();
  render->add_option("--tf-offset", ro.settings.tf_offset, "Transfer offset")->capture_default_str();
  render->add_option("--background", ro.background, "PNG background R,G,B in [0,1]")->capture_default_str();
  render->add_option("--sampler", ro.sampler, "auto|image|buffer (auto: image on GPUs, buffer on CPUs)")
      ->capture_default_str();
  render->add_option("--layout", ro.layout, "Buffer layout: auto (padded on CPUs, linear elsewhere) | linear | bricked (8^3 bricks) | padded (a one-voxel border)")->capture_default_str();
  ro.device.add(render);
  ro.ess.add(render, true);
  render->add_option("--quality", ro.quality,
                     "default (the settings given), or auto: the cheapest step, early termination and sampler whose "
                     "PSNR against the double reference reaches --quality-target on a probe of the first step")
      ->capture_default_str();
  render->add_option("--quality-target", ro.quality_target, "PSNR in dB that --quality auto must reach")
      ->capture_default_str()
      ->check(CLI::Range(1.0, 200.0));
  render->add_option("--stats", ro.stats, "JSON-lines stats file, '-' for stdout (default OUTDIR/stats.jsonl)");
  render->add_flag("--force", ro.force, "Overwrite existing images (default: keep them, so reruns resume)");
  render->add_flag("--no-progress", ro.no_progress, "No progress bar on stderr");
  render->add_option("--ranks", ro.ranks,
                     "Render over N MPI ranks: starts mpirun -n N with this command (each rank takes a contiguous "
                     "range of steps and its own device)")
      ->check(CLI::Range(1, 4096));
  for (int a = 1; a < argc; ++a) ro.args.push_back(argv[a]);
  render->footer(
      "Example:\n"
      "  tvray render data/generated/blobs_96x96x96x8_uint8.raw --tf blobs --size 512x512 \\\n"
      "      --orbit-step 5 --out out/blobs_####.png\n"
      "  tvray render scan_%03d.nrrd --time 0:40:2 --range 0:4095 --tf ct-bone --out frames/%04d.png");

  CLI::App* devices = app.add_subcommand("devices", "List OpenCL platforms and devices");
  devices->footer("Example:\n  tvray devices\n  tvray render ... --device pthread   # or TVRAY_DEVICE=pthread: choose a device by name");

  SeriesOptions io;
  std::string info_tf;
  int info_cell = 8;
  bool info_json = false;
  CLI::App* info = app.add_subcommand("info", "Describe a volume or series: dims, type, range, emptiness");
  io.add(info);
  info->add_option("--tf", info_tf, "Transfer function deciding emptiness (default: the sidecar's suggestion, else grayscale)");
  info->add_option("--cell-size", info_cell, "Emptiness cell size in voxels")->capture_default_str()
      ->check(CLI::Range(1, 256));
  info->add_flag("--json", info_json, "Print one JSON object");
  DeviceOptions info_device;
  info_device.add(info, false);
  info->footer("Example:\n  tvray info data/generated/blobs_96x96x96x8_uint8.raw --tf blobs");

  std::string tf_name;
  CLI::App* tf_cmd = app.add_subcommand("tf", "Print a transfer function's lookup table and material as JSON");
  tf_cmd->add_option("tf", tf_name, "Preset name or ParaView colormap JSON")->required();
  tf_cmd->footer("Table entry i is the RGBA at u = i / (entries - 1) of the value range; lookups are linear.\n"
                 "Example:\n  tvray tf ct-bone > ct-bone-table.json");

  GenerateCommand generate_cmd(app);

  BenchOptions bo;
  CLI::App* bench = app.add_subcommand("bench", "Benchmark the renderer on one volume (medians of repeated runs)");
  add_bench_options(bench, bo, false);
  SuiteOptions suite;
  CLI::Option* suite_option = bench->add_option(
      "--suite", suite.path,
      "Run the bench runs of a JSON suite file in order, in one process (the other options go into its runs)");
  // Options of the suite itself; every other one belongs to a run.
  for (CLI::Option* option : bench->get_options())
    if (option != suite_option && option->get_name() != "--help" && option->get_name() != "--json" &&
        option->get_name() != "--device")
      suite_option->excludes(option);
  bench->add_option("--time-limit", suite.time_limit_s,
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

  QualityCommandOptions qo;
  CLI::App* quality = app.add_subcommand(
      "quality", "Speed against error: configurations beside the double-precision reference (PSNR, SSIM, max error)");
  qo.series.add(quality);
  quality->add_option("--tf", qo.tf, "Transfer function (default: the sidecar's suggestion, else grayscale)");
  quality->add_option("--range", qo.range, "Value range the TF spans: auto (all steps) or LO:HI")->capture_default_str();
  add_sampling_options(quality, qo.settings);
  quality->add_option("--density", qo.settings.density, "Opacity scale (thesis 5.4)")->capture_default_str();
  quality->add_option("--tf-scale", qo.settings.tf_scale, "Transfer scale (thesis 5.4)")->capture_default_str();
  quality->add_option("--tf-offset", qo.settings.tf_offset, "Transfer offset")->capture_default_str();
  qo.quality.add(quality);
  quality->footer(
      "Example:\n"
      "  tvray quality data/generated/supernova_256x256x256x1_float32.raw --sizes 512x512 \\\n"
      "      --configs default,step=2,step=4,sampler=image,structure=naive,ert=0.99,precision=8 \\\n"
      "      --json out/quality.json --images out/quality\n"
      "  python3 scripts/plot_quality.py out/quality.json --out out/quality-plots\n"
      "A configuration is 'default' or the settings that differ from it, key=value joined by '+'. The reference\n"
      "is the double-precision host renderer without early termination at a step several times finer.");

  try {
    app.parse(argc, argv);
  } catch (const CLI::ParseError& e) {
    if (e.get_exit_code() == 0) return app.exit(e);  // --help
    // One line, like every other error (CLI11's own adds a second).
    std::fprintf(stderr, "tvray: error: %s (see --help)\n", printable_text(e.what()).c_str());
    return e.get_exit_code();
  }
  try {
    if (render->parsed()) return run_render(ro);
    if (devices->parsed()) return run_devices();
    if (tf_cmd->parsed()) return run_tf(tf_name);
    if (info->parsed()) return run_info(io, info_device, info_tf, info_cell, info_json);
    if (bench->parsed()) {
      if (!suite.path.empty()) {
        suite.json_path = bo.json_path;
        suite.device = bo.ess.device.device;
        return run_bench_suite(suite, run_suite_entry);
      }
      if (bo.series.input.empty()) throw Error("bench: give an INPUT volume, or --suite FILE");
      if (!bo.ranks.empty()) {
        std::vector<int> counts;
        for (const std::string& c : split_list(bo.ranks)) {
          if (c.empty() || c.size() > 4 || c.find_first_not_of("0123456789") != std::string::npos || std::stoi(c) < 1)
            throw Error("--ranks: expected rank counts 1..9999 such as 1,2,4, got '" + bo.ranks + "'");
          counts.push_back(std::stoi(c));
        }
        std::vector<std::string> args = {"render", bo.series.input, "--size", split_list(bo.sizes).at(0),
                                         "--range", bo.range};
        for (const auto& [flag, value] : std::vector<std::pair<std::string, std::string>>{
                 {"--dims", bo.series.dims}, {"--type", bo.series.type}, {"--spacing", bo.series.spacing},
                 {"--time", bo.series.time}, {"--tf", bo.tf}})
          if (!value.empty()) args.insert(args.end(), {flag, value});
        const json doc = run_ranks_bench(args, counts, bench->count("--repeat") ? bo.repeat : 1);
        if (!bo.json_path.empty()) write_json_atomically(doc, bo.json_path);
        return 0;
      }
      const json doc = run_bench(bo, wants_baseline(bench));
      if (!bo.json_path.empty()) write_json_atomically(doc, bo.json_path);
      return 0;
    }
    if (generate_cmd.parsed()) return generate_cmd.run();
    if (quality->parsed()) return run_quality_command(qo);
  } catch (const std::exception& e) {
    // tvray::Error is escaped already; others (filesystem, JSON) may quote raw paths.
    if (RankGroup::world().distributed()) {
      // A rank that returned would leave rank 0 waiting for it: end the job.
      std::fprintf(stderr, "tvray: rank %d: error: %s\n", RankGroup::world().rank(), printable_text(e.what()).c_str());
      RankGroup::world().abort(1);
    }
    std::fprintf(stderr, "tvray: error: %s\n", printable_text(e.what()).c_str());
    return 1;
  }
  return 1;
}
