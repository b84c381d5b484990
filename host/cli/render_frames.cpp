#include "host/cli/render_frames.hpp"

#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <set>
#include <regex>

#include "host/cli/frame_settings.hpp"
#include "host/cli/options/range_option.hpp"
#include "host/cli/options/series_options.hpp"
#include "host/cli/options/skip_options.hpp"
#include "tvray/base/error.hpp"
#include "tvray/io/image_io.hpp"
#include "tvray/tools/step_split.hpp"

namespace fs = std::filesystem;
using nlohmann::json;

namespace tvray {

namespace {

// This process's resident memory in KiB (/proc/self/status VmRSS; -1 where
// there is none), for the stats a long series is checked with.
long host_rss_kib() {
  std::ifstream status("/proc/self/status");
  std::string line;
  while (std::getline(status, line))
    if (line.rfind("VmRSS:", 0) == 0) return std::stol(line.substr(6));
  return -1;
}

}  // namespace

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

// PoCL's kernel cache is not safe for processes that compile into it at
// once (a rank's build fails renaming its temporaries): one per rank on
// the host, set before OpenCL starts. Other drivers ignore it.
void separate_kernel_caches(const RankGroup& world) {
  const char* given = std::getenv("POCL_CACHE_DIR");
  const char* home = std::getenv("HOME");
  const std::string base = given ? given : std::string(home ? home : "/tmp") + "/.cache/pocl/kcache";
  ::setenv("POCL_CACHE_DIR", (base + "/rank-" + std::to_string(world.local_rank())).c_str(), 1);
}

// Checks the output pattern before any work: a format this build writes,
// and one file per step. Returns the first step's file.
std::string check_output(const std::string& pattern, const VolumeSeries& series, bool is_series) {
  const std::string first_out = expand_output_pattern(pattern, series.time_index(0), is_series);
  std::string ext = fs::path(first_out).extension().string();
  if (!ext.empty()) ext = ext.substr(1);
  const std::string formats =
      image_format_supported("png") ? "use .png, .jpg, .tif, .exr or .raw" : "built without OpenImageIO: use .raw";
  if (ext.empty())
    throw Error("--out: '" + first_out + "' has no extension to name the image format (" + formats + ")");
  if (!image_format_supported(ext))
    throw Error(first_out + ": this build cannot write '" + ext + "' images (" + formats + ")");
  if (is_series && expand_output_pattern(pattern, series.time_index(0), true) ==
                       expand_output_pattern(pattern, series.time_index(series.step_count() - 1), true))
    throw Error("--out: pattern '" + pattern + "' gives every step the same file name");
  return first_out;
}

// --range; auto and P%:Q% read every step, rank 0 alone (P%:Q% counting on
// its device), which tells the others.
ValueRange render_range(const std::string& range, const VolumeSeries& series, RankGroup& world,
                        const DeviceOptions& device) {
  const RangeRequest request = parse_range_request(range);
  if (request.kind == RangeRequest::Kind::Values) return {request.lo, request.hi};
  std::vector<double> r;
  if (world.rank() == 0) {
    const ValueRange resolved = resolve_range(request, series, [&] {
      return ClContext(rank_device(device, world), device.developer_options());
    });
    r = {resolved.lo, resolved.hi};
  }
  world.broadcast(r);
  return ValueRange{r.at(0), r.at(1)};
}

// The debug views (--view boxes|heat) instead of the image: heat is white at
// the lattice samples of the box's diagonal, the same for every structure.
Image debug_view_of(const FrameStats& st, const Image& img, const VolumeView& vol, const std::string& view,
                    double step_setting) {
  const VolumeBox b = volume_box(vol.dims, vol.spacing);
  double diag = 0;
  for (int a = 0; a < 3; ++a) diag += (b.max[a] - b.min[a]) * (b.max[a] - b.min[a]);
  const double step = step_setting > 0 ? step_setting : default_step(vol.dims);
  return debug_view(st, img.width, img.height, view, std::sqrt(diag) / step);
}

RenderPlan plan_render(const VolumeSeries& series, const std::string& out_pattern, bool is_series, bool force,
                       const std::function<json(int)>& wanted, const std::string& stats_path, RankGroup& world) {
  RenderPlan p;
  std::vector<int> plan;
  if (world.rank() == 0) {
    for (int i = 0; i < series.step_count(); ++i) {
      const std::string out = expand_output_pattern(out_pattern, series.time_index(i), is_series);
      std::error_code ec;
      if (force || !fs::exists(out, ec)) {
        p.todo.push_back(i);
        continue;
      }
      const FrameMatch match = compare_settings(read_image_description(out), wanted(i));
      if (match.same) {
        ++p.kept;
      } else {
        ++p.redone[match.why];
        p.todo.push_back(i);
      }
    }
    plan = p.todo;
    if (world.distributed()) {
      std::vector<int> time_indices;
      for (int i : p.todo) time_indices.push_back(series.time_index(i));
      std::string basis;
      const std::vector<StepRange> ranges =
          split_steps(predicted_step_costs(time_indices, stats_path == "-" ? "" : stats_path, &basis), world.size());
      std::string sizes;
      for (const StepRange& r : ranges) {
        plan.push_back(int(r.begin));
        plan.push_back(int(r.end));
        sizes += (sizes.empty() ? "" : "+") + std::to_string(r.size());
      }
      plan.push_back(p.kept);
      std::fprintf(stderr, "tvray: %d ranks over %zu step(s), split by %s: %s\n", world.size(), p.todo.size(),
                   basis.c_str(), sizes.c_str());
    }
  }
  if (!world.distributed()) {
    p.total = p.todo.size();
    return p;
  }
  world.broadcast(plan);
  // plan: the steps to render, a [begin, end) pair per rank, the kept count
  const size_t n = plan.size() - 2 * size_t(world.size()) - 1;
  const size_t begin = size_t(plan[n + 2 * size_t(world.rank())]), end = size_t(plan[n + 2 * size_t(world.rank()) + 1]);
  p.kept = plan.back();
  p.todo.assign(plan.begin() + long(begin), plan.begin() + long(end));
  p.total = n;
  return p;
}

namespace {

std::string regex_escaped(const std::string& text) {
  static const std::regex special(R"([.^$|()\[\]{}*+?\\])");
  return std::regex_replace(text, special, R"(\$&)");
}

}  // namespace

int other_settings_frames(const std::string& out_pattern, const std::vector<std::string>& run_outputs,
                          const json& common) {
  // The step field: where the names of steps 0 and 1 first differ, back
  // over its padding.
  const std::string a = expand_output_pattern(out_pattern, 0, true), b = expand_output_pattern(out_pattern, 1, true);
  size_t end = 0;
  while (end < a.size() && end < b.size() && a[end] == b[end]) ++end;
  if (end >= a.size()) return 0;
  size_t begin = end;
  while (begin > 0 && (a[begin - 1] == '0' || a[begin - 1] == ' ')) --begin;
  const size_t slash = a.rfind('/');
  const size_t name_start = slash == std::string::npos ? 0 : slash + 1;
  if (begin < name_start) return 0;  // the step is in a folder's name
  const fs::path folder = name_start > 0 ? fs::path(a.substr(0, name_start)) : fs::path(".");
  const std::regex name(regex_escaped(a.substr(name_start, begin - name_start)) + "[ 0-9]+" +
                        regex_escaped(a.substr(end + 1)));
  std::set<std::string> in_run;
  for (const std::string& out : run_outputs) in_run.insert(fs::path(out).filename().string());
  int others = 0;
  std::error_code ec;
  for (const auto& entry : fs::directory_iterator(folder, ec)) {
    const std::string file = entry.path().filename().string();
    if (in_run.count(file) || !std::regex_match(file, name)) continue;
    json recorded = json::parse(read_image_description(entry.path().string()), nullptr, false);
    if (recorded.is_object()) recorded.erase("frame");
    if (recorded != common) ++others;
  }
  return others;
}

std::string output_pattern(const std::string& given, const std::string& default_name) {
  std::error_code ec;
  if (!given.empty() && (given.back() == '/' || fs::is_directory(given, ec)))
    return (fs::path(given) / default_name).string();
  return given;
}

json frame_record(const StepTimes& t, const FrameStats& st, StepPipeline& pipeline, ClContext& cl,
                  const VolumeSeries& series, const std::string& out, const Image& img,
                  const RenderSettings& settings, const TransferFunction& tf, bool auto_structure) {
  const SkipConfig& structure = pipeline.structure();
  json phases = json::object();
  for (const auto& ph : pipeline.build_report().phases) phases[ph.first] = ph.second;
  json rec = {{"step", t.step},
              {"input", series.step_file(pipeline.index())},
              {"orientation", series.orientation().text()},
              {"output", out},
              {"device", cl.info().name},
              {"platform", cl.info().platform},
              {"sampler", sampler_name(pipeline.renderer().sampler())},
              {"layout", layout_name(pipeline.renderer().layout())},
              {"width", img.width},
              {"height", img.height},
              {"structure", structure.label()},
              {"structure_choice", auto_structure ? "auto" : "given"},
              {"traversal", traversal_name(structure.traversal)},
              {"shading", shading_on(settings.shade, tf.material)},
              {"range", {settings.range.lo, settings.range.hi}},  // what --range resolved to
              {"read_ms", t.read_ms},
              {"upload_ms", t.upload_ms},
              {"layout_ms", t.layout_ms},
              {"grid_ms", t.grid_ms},
              {"build_ms", t.build_ms},
              {"render_ms", t.render_ms},
              {"bands", st.bands},
              {"readback_ms", t.readback_ms},
              {"wall_ms", t.wall_ms},
              {"wait_ms", t.wait_ms},
              {"read_threads", t.read_threads},
              {"resident", t.resident},
              {"prefetch_depth", pipeline.prefetch_depth()},
              {"upload_hidden_fraction", t.upload_hidden_fraction},
              {"build_phases", phases},
              {"samples", st.samples},
              {"bound_hits", st.bound_hits},
              {"visited", st.visited},
              {"adaptive", adaptive_name(settings.adaptive)},
              {"adaptive_tolerance", settings.adaptive_tolerance},
              {"max_stride", st.max_stride},
              {"preintegrated", settings.preintegrated},
              {"preintegrate_ms", st.preintegrate_ms},
              {"sample_mask_ms", st.sample_mask_ms}};
  // What a long series must keep flat: tvray's live device memory objects
  // and bytes, and the process's resident memory.
  const ClContext::Allocations live = cl.live_allocations();
  rec["device_objects"] = live.objects;
  rec["device_bytes"] = live.bytes;
  rec["host_rss_kib"] = host_rss_kib();
  const BuildReport& br = pipeline.build_report();
  if (br.has_kd_stats) {
    rec["update"] = structure.update.name();
    rec["update_action"] = br.update_action;
    if (!br.update_reason.empty()) rec["update_reason"] = br.update_reason;
    rec["empty_leaf_violations"] = br.kd_stats.violations;
    rec["filled_per_occupied"] = br.kd_stats.filled_per_occupied();
    rec["local_rebuilds"] = br.kd_stats.local_rebuilds;
  }
  if (pipeline.skipping()) rec["occupied_cells"] = pipeline.skipping()->grid().occupied_cells();
  if (!img.description.empty()) rec["settings"] = json::parse(img.description);
  return rec;
}

}  // namespace tvray
