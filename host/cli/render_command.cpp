// `tvray render INPUT`: one image per time step, through the step pipeline,
// with resume, stats records, Ctrl-C and MPI ranks.
#include <cmath>
#include <csignal>
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <memory>
#include <optional>
#include <tuple>

#include "host/cli/command.hpp"
#include "host/cli/frame_settings.hpp"
#include "host/cli/input_warnings.hpp"
#include "host/cli/options/tf_range.hpp"
#include "host/cli/options/device_options.hpp"
#include "host/cli/options/number_checks.hpp"
#include "host/cli/interrupt.hpp"
#include "host/cli/options/option_values.hpp"
#include "host/cli/progress.hpp"
#include "host/cli/render_frames.hpp"
#include "host/cli/options/series_options.hpp"
#include "host/cli/options/skip_options.hpp"
#include "host/cli/options/stream_options.hpp"
#include "host/cli/run_clock.hpp"
#include "host/cli/stats_log.hpp"
#include "host/ranks/rank_launch.hpp"
#include "tvray/io/frame_writer.hpp"
#include "tvray/io/image_io.hpp"
#include "tvray/io/pvcc_camera.hpp"
#include "tvray/tools/quality.hpp"

namespace fs = std::filesystem;

namespace tvray {
namespace {

// 8192x8192: 1 GiB of float pixels and about 80 s a frame on a 2-core PoCL
// machine (16384x16384 took 325 s); larger sizes are mostly a slip.
constexpr uint64_t kDefaultMaxPixels = 8192ull * 8192;

struct RenderOptions {
  SeriesOptions series;
  DeviceOptions device;
  std::string sampler = "auto", layout = "auto", range = "auto", tf, size = "512x512";
  TfRangeOptions tf_range;
  std::string camera_file, eye, target, up, out, stats, background = "0,0,0";
  double azimuth = 30, elevation = 20, distance = 0, fov = 30, orbit_step = 0;
  bool ortho = false, force = false, no_progress = false;
  std::string quality = "default";
  double quality_target = 50;
  RenderSettings settings;
  SkipOptions skip;
  StreamOptions stream;
  int loop = 1;                   // --loop: passes over the steps
  int ranks = 1;                  // --ranks: start mpirun with this many ranks
  uint64_t max_pixels = kDefaultMaxPixels;  // --max-pixels: larger frames need --force
  std::vector<std::string> args;  // the command line, for --ranks to pass on
};

// --background R,G,B (each in [0, 1]), or none/transparent: 8-bit frames keep their alpha.
std::optional<std::array<float, 3>> parse_background(const std::string& text) {
  if (text == "none" || text == "transparent") return std::nullopt;
  const std::array<double, 3> bg = parse_vec3(text, "--background");
  std::array<float, 3> out{};
  for (int i = 0; i < 3; ++i) {
    if (!(bg[size_t(i)] >= 0 && bg[size_t(i)] <= 1))
      throw Error("--background: expected R,G,B in [0, 1] or none, got '" + text + "'");
    out[size_t(i)] = float(bg[size_t(i)]);
  }
  return out;
}

Camera make_camera(const RenderOptions& o, const VolumeSeries& series) {
  if (!o.camera_file.empty()) {
    std::string ext = fs::path(o.camera_file).extension().string();
    if (ext == ".pvcc") return read_pvcc_camera(o.camera_file, series.dims(), series.spacing());
    return Camera::from_json_file(o.camera_file);
  }
  Camera cam;
  if (!o.eye.empty()) {
    cam.eye = parse_vec3(o.eye, "--eye");
    if (!o.target.empty()) cam.target = parse_vec3(o.target, "--target");
    if (!o.up.empty()) cam.up = parse_vec3(o.up, "--up");
    cam.fov_deg = o.fov;
    cam.orthographic = o.ortho;
  } else {
    cam = Camera::orbit(o.azimuth, o.elevation, o.distance > 0 ? o.distance : fit_distance(series, o.fov), o.fov,
                        o.ortho);
  }
  camera_frame(cam, 16, 16);  // validates eye/target/up now, before any work
  return cam;
}

// --quality auto: the cheapest candidate within the target on a probe of the
// first step. Returns the configuration's name.
std::string choose_render_quality(ClContext& cl, const VolumeSeries& series, const TransferFunction& tf,
                                  const Camera& camera, RenderOptions& o, PipelineOptions& po) {
  QualityAutoSpec qa;
  qa.target_psnr_db = o.quality_target;
  qa.sampler = po.sampler;
  const QualityChoice choice = choose_quality(cl, series, tf, o.settings, camera, qa);
  o.settings = quality_settings(choice.config, o.settings, series.dims());
  if (choice.config.sampler) po.sampler = *choice.config.sampler;
  std::fprintf(stderr, "tvray: --quality auto picked '%s': PSNR %.1f dB against the reference on a %dx%d probe of "
                       "the first step (target %.1f dB%s), %.2f ms there\n",
               choice.config.name.c_str(), choice.psnr_db, qa.probe_width, qa.probe_height, qa.target_psnr_db,
               choice.reached ? "" : ", not reached by any candidate: the most accurate taken", choice.render_ms);
  return choice.config.name;
}

// A frame over the pixel budget is refused before any work, unless --force.
void check_pixel_budget(const RenderOptions& o) {
  const auto [w, h] = parse_image_size(o.size, "--size");
  const uint64_t pixels = uint64_t(w) * uint64_t(h);
  if (pixels <= o.max_pixels || o.force) return;
  throw Error("--size " + o.size + ": " + std::to_string(pixels) + " pixels a frame, more than --max-pixels " +
              std::to_string(o.max_pixels) + "; pass --force to render it anyway (it also redoes existing frames) " +
              "or raise --max-pixels");
}

int run_render(RenderOptions& o) {
  check_pixel_budget(o);
  RankGroup& world = RankGroup::world();
  if (o.ranks > 1 && !world.distributed()) return run_ranks(o.ranks, without_option(o.args, "--ranks"));
  const bool root = world.rank() == 0;
  if (world.distributed()) separate_kernel_caches(world);
  catch_interrupts();  // from here a Ctrl-C ends the run after the frame or band in progress
  if (o.quality != "default" && o.quality != "auto")
    throw Error("--quality: expected default or auto, got '" + o.quality + "'");
  if (world.distributed() && o.quality == "auto")
    throw Error("--quality auto: not with several ranks (each would probe on its own); run it once with one rank "
                "and pass the settings it picked");
  std::tie(o.settings.width, o.settings.height) = parse_image_size(o.size, "--size");
  const std::optional<std::array<float, 3>> background = parse_background(o.background);
  VolumeSeries series = o.series.open(root);
  const std::string tf_source = default_tf(o.tf, series);
  const TransferFunction tf = TransferFunction::load(tf_source);
  const SidecarHints hints = sidecar_hints(series);
  if (root) print_input_warnings(hints, tf);
  const Camera base_camera = make_camera(o, series);
  const auto camera_of = [&](int i) { return o.orbit_step != 0 ? base_camera.orbited(o.orbit_step * i) : base_camera; };
  const bool is_series = series.step_count() > 1;
  const std::string default_frame = image_format_supported("png") ? "frame_####.png" : "frame_####.raw";
  o.out = o.out.empty() ? "out/" + default_frame : output_pattern(o.out, default_frame);
  const std::string first_out = check_output(o.out, series, is_series);
  const std::string out_ext = fs::path(first_out).extension().string();
  if (!background && (out_ext == ".jpg" || out_ext == ".jpeg"))
    throw Error("--background none: " + first_out + ": JPEG cannot hold alpha (use .png, .tif, .exr or .raw)");
  // Options first, so a bad one leaves nothing behind.
  PipelineOptions po;
  po.structure = o.skip.config();
  po.auto_structure = o.skip.is_auto();
  po.cell_size = o.skip.cell_size;
  po.sampler = parse_sampler(o.sampler, "--sampler");
  po.layout = parse_layout(o.layout, "--layout");
  o.stream.apply(po);
  if (o.skip.view == "boxes" && !po.auto_structure && po.structure.structure == Structure::Naive)
    throw Error("--view boxes needs a --structure other than naive");
  ensure_output_folder(first_out);
  // A killed run may have left the temporaries of the images it was writing.
  const std::string out_folder = fs::path(first_out).parent_path().empty() ? "." : fs::path(first_out).parent_path().string();
  if (root)
    if (const int stale = remove_stale_temporaries(out_folder))
      std::fprintf(stderr, "tvray: removed %d temporary file(s) of an interrupted run from %s\n", stale,
                   out_folder.c_str());
  const TfMapping mapping =
      o.tf_range.map(tf, tf_source, series, [&] { return render_range(o.range, series, world, o.device); }, o.range);
  o.settings.range = mapping.range;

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

  // A rerun resumes where it stopped: a frame that exists is kept when it was
  // made with the same settings, and rendered anew otherwise.
  const RunSettings run = run_settings(series, tf, tf_source, o.settings, o.sampler, o.skip.view, background,
                                       o.quality, o.quality_target);
  const auto wanted = [&](int i) { return frame_settings(run, series, i, camera_of(i)); };
  const RenderPlan plan = plan_render(series, o.out, is_series, o.force, wanted, stats_path, world);
  if (root) {
    for (const auto& [why, count] : plan.redone)
      std::fprintf(stderr, "tvray: %d existing frame(s) rendered anew: %s%s\n", count,
                   why.find(' ') == std::string::npos || why.find(',') != std::string::npos ? "other " : "",
                   why.c_str());
    std::vector<std::string> run_outputs;
    for (int i = 0; i < series.step_count(); ++i)
      run_outputs.push_back(expand_output_pattern(o.out, series.time_index(i), is_series));
    if (const int others = other_settings_frames(o.out, run_outputs, run.common))
      std::fprintf(stderr, "tvray: note: %d other frame(s) matching %s, outside this run's steps, were made with other "
                           "settings\n", others, o.out.c_str());
  }
  // --loop N: the same steps N times over (each pass writes its frames again).
  std::vector<int> todo;
  for (int pass = 0; pass < o.loop; ++pass) todo.insert(todo.end(), plan.todo.begin(), plan.todo.end());
  std::unique_ptr<StatsLog> part_log;
  if (world.distributed()) part_log = std::make_unique<StatsLog>(rank_part_path(part_base, world.rank()));
  StatsLog& stats_log = part_log ? *part_log : *main_log;
  ClContext cl(rank_device(o.device, world), o.device.developer_options());
  std::string quality_config;
  if (o.quality == "auto" && !todo.empty()) quality_config = choose_render_quality(cl, series, tf, base_camera, o, po);
  po.stop_requested = [] { return interrupt_signal() != 0; };
  StepPipeline pipeline(cl, series, todo, tf, o.settings, po);
  if (o.skip.view == "boxes" && pipeline.structure().structure == Structure::Naive)
    throw Error("--view boxes needs a skipping structure (--structure auto chose naive)");
  // Once the device is up: a run that fails before says its one line only.
  if (root && !mapping.expected) std::fprintf(stderr, "tvray: note: %s\n", mapping.note.c_str());
  if (root && !pipeline.residency_note().empty()) std::fprintf(stderr, "tvray: note: %s\n", pipeline.residency_note().c_str());

  // Frames are encoded and written beside the next steps' work; each
  // frame's stats record goes out once the frame is in place, in step order,
  // with its period: the time since the frame before was in place.
  const double startup_ms = ms_since_run_start();
  double last_done_ms = startup_ms;
  FrameWriter writer(o.stream.writers, std::max(o.stream.writers, 1) * 2, background);
  // 8-bit frames over an opaque background come back as their display bytes.
  const bool display_bytes = o.skip.view == "image" && background && image_format_is_8bit(fs::path(first_out).extension().string());
  Progress progress(int(plan.total) * o.loop, !o.no_progress && root);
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
      const VolumeView& vol = pipeline.volume();
      warn_nonfinite(vol, warned);
      FrameStats st;
      st.keep_pixel_counts = o.skip.view != "image";
      const Camera cam = camera_of(i);
      Image img = pipeline.render(cam, o.settings, &st, display_bytes ? background->data() : nullptr);
      if (o.skip.view != "image") img = debug_view_of(st, img, vol, o.skip.view, o.settings.step);
      img.description = wanted(i).dump();
      if (rendered == 0 && !pipeline.renderer().fallback().empty())
        std::fprintf(stderr, "tvray: note: %s\n", pipeline.renderer().fallback().c_str());
      const StepTimes& t = pipeline.finish_step();
      nlohmann::json rec = frame_record(t, st, pipeline, cl, series, out, img, o.settings, tf, po.auto_structure);
      if (!quality_config.empty()) rec["quality_config"] = quality_config;
      if (world.distributed()) rec["rank"] = world.rank();
      if (o.loop > 1) rec["pass"] = rendered / std::max<int>(int(plan.todo.size()), 1);
      if (rendered == 0) rec["startup_ms"] = startup_ms;
      writer.submit(std::move(img), out, [&stats_log, &last_done_ms, t, rec = std::move(rec)](double write_ms) mutable {
        const double done_ms = ms_since_run_start();
        rec["write_ms"] = write_ms;
        rec["period_ms"] = done_ms - last_done_ms;
        rec["bound"] = bound_stage(t, write_ms);
        last_done_ms = done_ms;
        stats_log.append(rec.dump());
      });
      if (st.bound_hits > 0)
        std::fprintf(stderr, "tvray: warning: step %d: %llu rays hit the per-ray sample bound\n", t.step,
                     (unsigned long long)st.bound_hits);
      ++rendered;
      if (root)
        world.poll(other_frame);
      else
        world.report_frame();
    }
    writer.finish();  // every frame in place, its record written
  } catch (const RenderStopped&) {
    writer.finish();  // the frames before are whole; the stopped one is dropped, nothing of it written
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
                 sig == SIGTERM || status == 128 + SIGTERM ? "SIGTERM" : "SIGINT", plan.kept + written,
                 series.step_count());
    return status;
  }
  progress.update(int(plan.total), "done");
  progress.finish();
  const double run_s = (ms_since_run_start() - startup_ms) / 1000;
  std::fprintf(stderr, "tvray: %d image(s) written%s in %.1f s after %.1f s of start-up (%.1f frames/s), e.g. %s; stats in %s\n",
               written, plan.kept ? (", " + std::to_string(plan.kept) + " kept (made with the same settings; --force redoes them)").c_str() : "",
               run_s, startup_ms / 1000, run_s > 0 ? written / run_s : 0.0, first_out.c_str(), stats_path.c_str());
  return 0;
}

class RenderCommand : public Command {
 public:
  RenderCommand(CLI::App& app, const std::vector<std::string>& args)
      : Command(app.add_subcommand("render", "Render one image per time step")) {
    RenderOptions& o = o_;
    CLI::App* render = app_;
    o.args = args;
    o.series.add(render);
    render->add_option("--out", o.out,
                       "Output pattern: #### or %04d is the step (.png, .jpg, .tif, .exr, .raw); a folder (DIR/) "
                       "means DIR/frame_####.png");
    render->add_option("--tf", o.tf,
                       "Transfer function: preset name or ParaView colormap JSON (default: the sidecar's suggestion, "
                       "else grayscale)");
    render->add_option("--range", o.range,
                       "The data's value range, which --tf-range data stretches a TF over: auto (min..max of all "
                       "steps), LO:HI, or P%:Q% (percentiles of the non-background values: not NaN/Inf, not the "
                       "series' minimum)")
        ->capture_default_str();
    o.tf_range.add(render);
    render->add_option("--size", o.size, "Image size WxH")->capture_default_str();
    render->add_option("--camera", o.camera_file, "Camera file: tvray's JSON (look-at or orbit form) or a ParaView .pvcc");
    render->add_option("--azimuth", o.azimuth, "Orbit azimuth in degrees")->capture_default_str()->check(finite_number());
    render->add_option("--elevation", o.elevation, "Orbit elevation in degrees")->capture_default_str()
        ->check(number_in(-90, 90, false, false));
    render->add_option("--distance", o.distance, "Orbit distance (volume spans [-1,1]; default: fit the whole box)")
        ->check(positive_number());
    render->add_option("--fov", o.fov, "Vertical field of view in degrees")->capture_default_str()
        ->check(number_in(0, 180, true, true));
    render->add_flag("--ortho", o.ortho, "Orthographic projection");
    render->add_option("--eye", o.eye, "Look-at form: eye X,Y,Z (with --target, --up)");
    render->add_option("--target", o.target, "Look-at target X,Y,Z (default 0,0,0)");
    render->add_option("--up", o.up, "Look-at up X,Y,Z (default 0,0,1)");
    render->add_option("--orbit-step", o.orbit_step, "Degrees the camera orbits per time step")->check(finite_number());
    add_sampling_options(render, o.settings);
    add_transfer_options(render, o.settings);
    render->add_option("--background", o.background,
                       "Background of 8-bit frames, R,G,B in [0,1], or none: keep the alpha (.png, .tif)")
        ->capture_default_str();
    render->add_option("--sampler", o.sampler, "auto|image|buffer (auto: image on GPUs, buffer on CPUs)")
        ->capture_default_str();
    render->add_option("--layout", o.layout, "Buffer layout: auto (padded on CPUs, linear elsewhere) | linear | bricked (8^3 bricks) | padded (a one-voxel border)")->capture_default_str();
    o.device.add(render);
    o.skip.add(render, true);
    o.stream.add(render);
    render->add_option("--loop", o.loop, "Passes over the steps (each writes its frames again; with --resident the "
                                         "steps are read and uploaded once)")
        ->capture_default_str()
        ->check(CLI::Range(1, 1000000));
    render->add_option("--quality", o.quality,
                       "default (the settings given), or auto: the cheapest step, early termination and sampler whose "
                       "PSNR against the double reference reaches --quality-target on a probe of the first step")
        ->capture_default_str();
    render->add_option("--quality-target", o.quality_target, "PSNR in dB that --quality auto must reach")
        ->capture_default_str()
        ->check(CLI::Range(1.0, 200.0));
    render->add_option("--stats", o.stats, "JSON-lines stats file, '-' for stdout (default OUTDIR/stats.jsonl)");
    render->add_flag("--force", o.force,
                     "Overwrite existing images (default: keep them, so reruns resume); also renders frames over "
                     "--max-pixels");
    render->add_option("--max-pixels", o.max_pixels, "Pixel budget of a frame: a larger --size needs --force")
        ->capture_default_str()
        ->check(CLI::PositiveNumber);
    render->add_flag("--no-progress", o.no_progress, "No progress bar on stderr");
    render->add_option("--ranks", o.ranks,
                       "Render over N MPI ranks: starts mpirun -n N with this command (each rank takes a contiguous "
                       "range of steps and its own device)")
        ->check(CLI::Range(1, 4096));
    render->footer(
        "Example:\n"
        "  tvray render data/generated/blobs_96x96x96x8_uint8.raw --tf blobs --size 512x512 \\\n"
        "      --orbit-step 5 --out out/blobs_####.png\n"
        "  tvray render scan_%03d.nrrd --time 0:40:2 --range 0:4095 --tf ct-bone --out frames/%04d.png");
  }

  int run() override { return run_render(o_); }

 private:
  RenderOptions o_;
};

}  // namespace

std::unique_ptr<Command> make_render_command(CLI::App& app, const std::vector<std::string>& args) {
  return std::make_unique<RenderCommand>(app, args);
}

}  // namespace tvray
