// `tvray quality INPUT --configs LIST|FILE`: speed against error. Prints a
// row per configuration and writes the document of tvray::bench_quality.
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <nlohmann/json.hpp>

#include "host/cli/bench/bench_runs.hpp"
#include "host/cli/command.hpp"
#include "host/cli/input_warnings.hpp"
#include "host/cli/options/tf_range.hpp"
#include "host/cli/options/device_options.hpp"
#include "host/cli/json_output.hpp"
#include "host/cli/options/option_values.hpp"
#include "host/cli/options/range_option.hpp"
#include "host/cli/options/series_options.hpp"
#include "tvray/io/image_io.hpp"
#include "tvray/tools/quality.hpp"

namespace fs = std::filesystem;

namespace tvray {
namespace {

using nlohmann::json;

// The options beyond the series, transfer function and sampling ones.
struct QualityOptions {
  DeviceOptions device;
  std::string input, configs = "default", sizes = "256x256", cameras_file, sampler = "auto", images_dir, json_path;
  int orbit = 1, repeat = 3, reference_factor = 4, cell_size = 8;
  void add(CLI::App* cmd);
};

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
  spec.sampler = parse_sampler(o.sampler, "--sampler");
  spec.repeat = o.repeat;
  spec.reference_factor = o.reference_factor;
  spec.cell_size = o.cell_size;
  if (!o.json_path.empty()) ensure_output_folder(o.json_path);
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

class QualityCommand : public Command {
 public:
  explicit QualityCommand(CLI::App& app)
      : Command(app.add_subcommand(
            "quality", "Speed against error: configurations beside the double-precision reference (PSNR, SSIM, max error)")) {
    CLI::App* quality = app_;
    series_.add(quality);
    quality->add_option("--tf", tf_, "Transfer function (default: the sidecar's suggestion, else grayscale)");
    quality->add_option("--range", range_,
                        "Value range the TF spans: auto (min-max of all steps), LO:HI, or P%:Q% (percentiles "
                        "of the non-background values)")
        ->capture_default_str();
    tf_range_.add(quality);
    add_sampling_options(quality, settings_);
    add_transfer_options(quality, settings_);
    quality_.add(quality);
    quality->footer(
        "Example:\n"
        "  tvray quality data/generated/supernova_256x256x256x1_float32.raw --sizes 512x512 \\\n"
        "      --configs default,step=2,step=4,sampler=image,structure=naive,ert=0.99,precision=8 \\\n"
        "      --json out/quality.json --images out/quality\n"
        "  python3 scripts/plot_quality.py out/quality.json --out out/quality-plots\n"
        "A configuration is 'default' or the settings that differ from it, key=value joined by '+'. The reference\n"
        "is the double-precision host renderer without early termination at a step several times finer.");
  }

  int run() override {
    VolumeSeries series = series_.open();
    const std::string tf_source = default_tf(tf_, series);
    const TransferFunction tf = TransferFunction::load(tf_source);
    print_input_warnings(sidecar_hints(series), tf);
    RenderSettings base = settings_;
    const TfMapping mapping = tf_range_.map(
        tf, tf_source, series,
        [&] { return resolve_range(parse_range_request(range_), series, [&] { return quality_.device.context(); }); },
        range_);
    base.range = mapping.range;
    quality_.input = series_.input;
    const json doc = run_quality(quality_, series, tf, base, fit_distance(series, 30.0));
    if (!quality_.json_path.empty()) write_json_atomically(doc, quality_.json_path);
    return 0;
  }

 private:
  SeriesOptions series_;
  QualityOptions quality_;
  TfRangeOptions tf_range_;
  std::string tf_, range_ = "auto";
  RenderSettings settings_;
};

}  // namespace

std::unique_ptr<Command> make_quality_command(CLI::App& app) { return std::make_unique<QualityCommand>(app); }

}  // namespace tvray
