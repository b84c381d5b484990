// `tvray quality INPUT --configs LIST|FILE`: speed against error. Prints a
// row per configuration and writes the document of tvray::bench_quality.
#include <cmath>
#include <cstdio>
#include <filesystem>

#include "host/cli/commands.hpp"
#include "tvray/error.hpp"
#include "tvray/quality.hpp"

namespace tvray {

using nlohmann::json;

void QualityOptions::add(CLI::App* cmd) {
  cmd->add_option("--configs", configs,
                  "Configurations, comma separated, or a JSON file of them: 'default' or key=value joined by '+' "
                  "(keys: step, sampler, structure, ert, precision, adaptive, adaptive_tolerance, adaptive_max_stride, shade, "
                  "preintegrated), e.g. default,step=2,sampler=image+step=2")
      ->capture_default_str();
  cmd->add_option("--sizes", sizes, "Image size WxH")->capture_default_str();
  cmd->add_option("--orbit", orbit, "Number of cameras around the volume")->capture_default_str()->check(CLI::Range(1, 1000));
  cmd->add_option("--cameras", cameras_file, "JSON list of cameras (the forms --camera takes) instead of --orbit");
  cmd->add_option("--sampler", sampler, "Sampler of configurations that name none: auto|image|buffer")
      ->capture_default_str();
  cmd->add_option("--repeat", repeat, "Timed renders per frame after one warm-up (median)")
      ->capture_default_str()
      ->check(CLI::Range(1, 1000));
  cmd->add_option("--reference-factor", reference_factor,
                  "The reference's first step is the default step divided by this; it halves the step until the "
                  "default's PSNR moves by less than 0.5 dB")
      ->capture_default_str()
      ->check(CLI::Range(1, 64));
  cmd->add_option("--cell-size", cell_size, "Emptiness cell size in voxels")->capture_default_str()->check(CLI::Range(1, 256));
  cmd->add_option("--images", images_dir,
                  "Write the first frame of each configuration, its absolute error and the reference as raw RGBA "
                  "float images into this folder (scripts/plot_quality.py's contact sheet)");
  cmd->add_option("--json", json_path, "Write the report as JSON");
  device.add(cmd);
}

json run_quality(const QualityOptions& o, const VolumeSeries& series, const TransferFunction& tf,
                 const RenderSettings& base, double fit_distance) {
  QualitySpec spec;
  spec.input = o.input;
  spec.configs = parse_quality_configs(o.configs);
  const std::vector<std::pair<int, int>> sizes = parse_sizes(o.sizes);
  if (sizes.size() != 1) throw Error("--sizes: the quality report renders one image size, got " + o.sizes);
  spec.width = sizes[0].first;
  spec.height = sizes[0].second;
  spec.cameras = bench_cameras(o.cameras_file, o.orbit, fit_distance);
  for (int i = 0; i < series.step_count(); ++i) spec.steps.push_back(i);
  spec.sampler = parse_sampler(o.sampler);
  spec.repeat = o.repeat;
  spec.reference_factor = o.reference_factor;
  spec.cell_size = o.cell_size;
  if (!o.json_path.empty()) ensure_output_folder(o.json_path);
  namespace fs = std::filesystem;
  if (!o.images_dir.empty()) ensure_output_folder((fs::path(o.images_dir) / "x").string());
  ClContext cl = o.device.context();

  QualityListener print;
  print.started = [](const json& j) {
    std::fprintf(stderr, "tvray quality: %s, %zu configuration(s), %zu step(s) x %zu camera(s) at %dx%d, %s\n",
                 j["input"].get<std::string>().c_str(), j["configurations"].get<size_t>(), j["steps"].get<size_t>(),
                 j["cameras"].get<size_t>(), j["width"].get<int>(), j["height"].get<int>(),
                 j["device"].get<std::string>().c_str());
  };
  auto db = [](const json& v) { return v.is_null() ? std::string("inf") : std::to_string(v.get<double>()).substr(0, 6); };
  print.reference = [db](const json& r) {
    std::fprintf(stderr,
                 "reference step/%d vs step/%d: default's PSNR %s -> %s dB (change %s); reference vs finer %s dB\n",
                 r["factor"].get<int>(), r["finer_factor"].get<int>(), db(r["default_psnr"]).c_str(),
                 db(r["default_psnr_finer"]).c_str(), db(r["psnr_change_db"]).c_str(),
                 db(r["reference_vs_finer_psnr"]).c_str());
  };
  std::printf("%-32s %-7s %-34s %10s %12s %8s %8s %9s %8s %8s\n", "config", "sampler", "structure", "render_ms",
              "samples", "psnr", "ssim", "max_abs", ">1/255", ">4/255");
  print.result = [db](const json& r) {
    std::printf("%-32s %-7s %-34s %10.2f %12.0f %8s %8.5f %9.2e %8.4f %8.4f\n", r["config"].get<std::string>().c_str(),
                r["sampler"].get<std::string>().c_str(), r["structure"].get<std::string>().c_str(),
                r["render_ms"].get<double>(), r["samples"].get<double>(), db(r["psnr"]).c_str(),
                r["ssim"].get<double>(), r["max_abs_any"].get<double>(), r["frac_over_1"].get<double>(),
                r["frac_over_4"].get<double>());
    std::fflush(stdout);
  };
  json images = json::object();
  if (!o.images_dir.empty()) {
    const std::string dir = o.images_dir;
    print.image = [dir, &images](const std::string& name, const Image& img) {
      std::string file = name;
      for (char& ch : file)
        if (ch == '/' || ch == ':' || ch == '+' || ch == '=') ch = '_';
      const std::string path = (fs::path(dir) / (file + ".raw")).string();
      const float black[3] = {0, 0, 0};
      write_image(img, path, black);
      images[name] = path;
    };
  }
  json doc = bench_quality(cl, series, tf, base, spec, print);
  if (!images.empty()) doc["images"] = images;
  return doc;
}

}  // namespace tvray
