// `tvray bench SERIES --time A:B --updates rebuild,adapt,local,safe,auto,window:4`:
// prints the per-step table of bench_series and writes the box views.
#include <cstdio>
#include <filesystem>

#include "host/cli/bench/bench_runs.hpp"
#include "host/cli/options/option_values.hpp"
#include "host/cli/options/skip_options.hpp"
#include "tvray/base/error.hpp"
#include "tvray/io/image_io.hpp"
#include "tvray/tools/bench.hpp"

namespace tvray {

using nlohmann::json;

json run_series_bench(const SkipBenchOptions& o, const VolumeSeries& series, const TransferFunction& tf,
                      RenderSettings base, double fit_distance) {
  if (o.repeat < 1 || o.orbit < 1) throw Error("bench: --repeat and --orbit must be >= 1");
  const std::vector<std::pair<int, int>> sizes = parse_sizes(o.sizes);
  if (sizes.size() != 1) throw Error("--sizes: the series benchmark renders one image size, got " + o.sizes);
  ClContext cl = o.device.context();
  SeriesBench spec;
  spec.input = o.input;
  for (const std::string& name : split_list(o.updates)) {
    UpdatePolicy u = parse_update(name, "--updates");
    u.adapt_range = o.policy.adapt_range;
    u.local_min_cells = o.policy.local_min_cells;
    u.auto_bound = o.policy.auto_bound;
    spec.updates.push_back(u);
  }
  if (spec.updates.empty()) throw Error("--updates: no policy given");
  const Dims& d = series.dims();
  const uint32_t cs = uint32_t(o.cell_size);
  const Dims cells{(d.x + cs - 1) / cs, (d.y + cs - 1) / cs, (d.z + cs - 1) / cs};
  spec.kd = auto_config(cl.is_cpu(), cells);
  if (spec.kd.structure != Structure::KdTree)
    throw Error("bench: cell grid " + to_string(cells) + " is too large for a kd-tree (at most " +
                std::to_string(kKdMaxCells) + " cells an axis); use a larger --cell-size");
  if (o.kd_depth > 0) spec.kd.max_depth = o.kd_depth;
  spec.kd = normalized(spec.kd);
  spec.baselines = o.baselines;
  spec.cameras = bench_cameras(o, fit_distance);
  spec.width = sizes[0].first;
  spec.height = sizes[0].second;
  spec.sampler = parse_sampler(o.sampler, "--sampler");
  spec.cell_size = o.cell_size;
  spec.repeat = o.repeat;
  if (!o.json_path.empty()) ensure_output_folder(o.json_path);
  if (!o.box_views.empty()) ensure_output_folder((std::filesystem::path(o.box_views) / "x").string());
  const char* ext = image_format_supported("png") ? "png" : "raw";

  SeriesListener print;
  print.started = [](const json& j) {
    std::printf("series bench: %s, %zu steps, kd-tree %s, cells %s, %s\n", j["input"].get<std::string>().c_str(),
                j["steps"].get<size_t>(), j["kd"].get<std::string>().c_str(), j["cells"].get<std::string>().c_str(),
                j["device"].get<std::string>().c_str());
    std::printf("%-5s %-10s %-34s %9s %9s %10s %12s %12s %10s %5s\n", "step", "update", "structure", "update_ms",
                "render_ms", "action", "samples", "ideal", "violations", "equal");
  };
  print.row = [](const json& r) {
    std::printf("%-5d %-10s %-34s %9.2f %9.2f %10s %12.0f %12.0f %10llu %5s\n", r["step"].get<int>(),
                r["update"].get<std::string>().c_str(), r["structure"].get<std::string>().c_str(),
                r["update_ms"].get<double>(), r["render_ms"].get<double>(),
                r.value("update_action", std::string("-")).c_str(), r["samples"].get<double>(),
                r["ideal_samples"].get<double>(), (unsigned long long)r["empty_leaf_violations"].get<uint64_t>(),
                r["bitwise_equal_naive"].get<bool>() ? "yes" : "NO");
    std::fflush(stdout);
  };
  if (!o.box_views.empty()) {
    const std::string dir = o.box_views;
    const int w = spec.width, h = spec.height;
    print.view = [dir, ext, w, h](const json& r, const FrameStats& fs) {
      if (r["structure"] == "naive") return;
      std::string name = r["update"].get<std::string>() + "_" + r["structure"].get<std::string>();
      for (char& ch : name)
        if (ch == '/' || ch == ':' || ch == '+') ch = '-';
      char file[64];
      std::snprintf(file, sizeof(file), "_%04d.", r["step"].get<int>());
      const Image img = debug_view(fs, w, h, "boxes");
      const float black[3] = {0, 0, 0};
      write_image(img, (std::filesystem::path(dir) / ("boxes_" + name + file + ext)).string(), black);
    };
  }
  return bench_series(cl, series, tf, base, spec, print);
}

}  // namespace tvray
