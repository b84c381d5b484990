// `tvray bench SERIES --time A:B --playback`: the series streamed through the
// step pipeline beside the machine's own read speed and one step's upload.
#include <cstdio>

#include "host/cli/bench/bench_runs.hpp"
#include "host/cli/options/option_values.hpp"
#include "tvray/base/error.hpp"
#include "tvray/tools/bench.hpp"

namespace tvray {

using nlohmann::json;

json run_playback_bench(const PlaybackOptions& o, const VolumeSeries& series, const TransferFunction& tf,
                        const RenderSettings& base, double fit_distance) {
  PlaybackBench spec;
  spec.input = o.input;
  std::tie(spec.width, spec.height) = parse_image_size(split_list(o.sizes).at(0), "--sizes");
  spec.passes = o.passes;
  spec.camera = Camera::orbit(30, 20, fit_distance, 30);
  PipelineOptions& po = spec.pipeline;
  o.stream.apply(po);
  po.sampler = parse_sampler(o.sampler, "--sampler");
  po.cell_size = o.cell_size;
  const std::vector<std::string> names = split_list(o.structures);
  if (names.size() > 1) throw Error("--playback: give at most one of --structures (default: the device's auto choice)");
  if (names.empty()) {
    po.auto_structure = true;
  } else {
    po.structure.structure = parse_structure(names[0], "--structures");
  }
  ClContext cl = o.device->context();
  std::printf("playback of %s (%d steps of %s) at %dx%d on %s\n", o.input.c_str(), series.step_count(),
              human_bytes(series.step_bytes()).c_str(), spec.width, spec.height, cl.info().name.c_str());
  const auto print = [](const json& r) {
    const std::string what = r["what"].get<std::string>();
    if (r.contains("skipped")) {
      std::printf("  %-14s skipped: %s\n", what.c_str(), r["skipped"].get<std::string>().c_str());
    } else if (what == "streaming" || what == "resident") {
      std::printf("  %-14s period %8.2f ms  %8.1f steps/s  bound %-8s (read %.1f, upload %.1f, layout %.1f, grid %.1f, "
                  "build %.1f, render %.1f, readback %.1f ms)\n",
                  what.c_str(), r["period_ms"].get<double>(), r["steps_per_s"].get<double>(),
                  r["bound"].get<std::string>().c_str(), r["read_ms"].get<double>(), r["upload_ms"].get<double>(),
                  r["layout_ms"].get<double>(), r["grid_ms"].get<double>(), r["build_ms"].get<double>(),
                  r["render_ms"].get<double>(), r["readback_ms"].get<double>());
    } else {
      std::printf("  %-14s %8.2f ms a step  %6.2f GB/s%s\n", what.c_str(), r["ms"].get<double>(),
                  r["gb_s"].get<double>(),
                  r.contains("threads") ? ("  (" + std::to_string(r["threads"].get<int>()) + " threads)").c_str()
                  : r.contains("how")   ? ("  (" + r["how"].get<std::string>() + ")").c_str()
                                        : "");
    }
    std::fflush(stdout);
  };
  json doc = bench_playback(cl, series, tf, base, spec, print);
  std::printf("  streaming period / max(fastest read, upload) = %.2f\n", doc["streaming"]["period_to_floor"].get<double>());
  return doc;
}

}  // namespace tvray
