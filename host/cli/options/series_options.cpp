#include "host/cli/options/series_options.hpp"

#include <cmath>
#include <cstdio>

#include "host/cli/options/number_checks.hpp"
#include "tvray/render/renderer.hpp"
#include "tvray/volume/sidecar_hints.hpp"

namespace tvray {

CLI::Option* SeriesOptions::add(CLI::App* cmd, bool input_required) {
  CLI::Option* in =
      cmd->add_option("input", input, "Volume file (.raw, .nrrd, .nhdr, .nii, .nii.gz) or printf pattern such as step_%03d.raw");
  if (input_required) in->required();
  cmd->add_option("--dims", dims, "Raw dims X,Y,Z (else from NAME_XxYxZ_TYPE.raw or the JSON sidecar)");
  cmd->add_option("--type", type, "Raw voxel type: uint8|uint16|int16|float32");
  cmd->add_option("--spacing", spacing, "Voxel spacing SX,SY,SZ of the file's axes (default from header/sidecar, else 1,1,1)");
  cmd->add_option("--time", time, "Steps FIRST:LAST[:STRIDE] (pattern numbers, or indices into a 4-D file)");
  cmd->add_option("--flip", flip,
                  "Mirror array axes x,y,z (any of them, e.g. z) after the header's orientation; any format");
  cmd->add_flag("--strict", strict, "Reject NaN/Inf voxels instead of rendering them transparent");
  return in;
}

SeriesSpec SeriesOptions::spec() const {
  SeriesSpec s;
  s.names = {"--dims", "--type", "--spacing", "--time"};  // messages name the flags
  s.path = input;
  if (!dims.empty()) s.dims = parse_dims(dims, "--dims");
  if (!type.empty()) s.type = parse_voxel_type(type, "--type");
  if (!spacing.empty()) s.spacing = parse_vec3(spacing, "--spacing");
  if (!time.empty()) s.time = parse_time_range(time, "--time");
  if (!flip.empty()) s.flip = parse_flip(flip, "--flip");
  s.strict = strict;
  return s;
}

VolumeSeries SeriesOptions::open(bool print_note) const {
  VolumeSeries series = VolumeSeries::open(spec());
  if (print_note && !series.orientation().note.empty())
    std::fprintf(stderr, "tvray: note: %s\n", series.orientation().note.c_str());
  return series;
}

std::array<double, 3> parse_vec3(const std::string& text, const std::string& what) {
  std::array<double, 3> v{};
  char tail = 0;
  if (std::sscanf(text.c_str(), "%lf,%lf,%lf%c", &v[0], &v[1], &v[2], &tail) != 3)
    throw Error(what + ": expected three numbers X,Y,Z, got '" + text + "'");
  for (double c : v)
    if (!std::isfinite(c)) throw Error(what + ": values must be finite, got '" + text + "'");
  return v;
}

ValueRange parse_range(const std::string& text) {
  ValueRange r;
  char tail = 0;
  if (std::sscanf(text.c_str(), "%lf:%lf%c", &r.lo, &r.hi, &tail) != 2 || !(r.hi > r.lo))
    throw Error("--range: expected 'auto', LO:HI with LO < HI, or P%:Q%, got '" + text + "'");
  return r;
}

std::string default_tf(const std::string& given, const VolumeSeries& series) {
  if (!given.empty()) return given;
  const SidecarHints hints = sidecar_hints(series);
  if (!hints.transfer_function.empty()) return hints.transfer_function;
  return hints.units == "HU" ? "ct-bone" : "grayscale";  // a CT's first picture: its bone
}

void warn_nonfinite(const VolumeView& v, bool& warned) {
  if (v.nonfinite_count == 0 || warned) return;
  std::fprintf(stderr, "tvray: warning: %s: %llu non-finite voxels rendered transparent (--strict rejects them)\n",
               v.source.c_str(), (unsigned long long)v.nonfinite_count);
  warned = true;
}

double fit_distance(const Volume& vol, double fov_deg) {
  const VolumeBox box = volume_box(vol.dims, vol.spacing);
  const double r = std::sqrt(box.max[0] * box.max[0] + box.max[1] * box.max[1] + box.max[2] * box.max[2]);
  return 1.02 * r / std::sin(fov_deg * M_PI / 360.0);
}

double fit_distance(const VolumeSeries& series, double fov_deg) {
  Volume shape;  // dims and spacing only
  shape.dims = series.dims();
  shape.spacing = series.spacing();
  return fit_distance(shape, fov_deg);
}

void add_sampling_options(CLI::App* cmd, RenderSettings& settings) {
  cmd->add_option("--step", settings.step, "Sample distance (default 2/(5*max dim), thesis 5)")->check(positive_number());
  cmd->add_option("--opacity-unit", settings.opacity_unit, "Distance the TF's opacity refers to (default: default step)")
      ->check(positive_number());
  cmd->add_option("--ert", settings.ert_threshold, "Early ray termination opacity")->capture_default_str()->check(number_in(0, 1, true, false));
  cmd->add_option_function<std::string>(
      "--adaptive",
      [&settings](const std::string& name) {
        as_parse_error([&] { settings.adaptive = parse_adaptive(name, "--adaptive"); });
      },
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
      [&settings](int n) {
        as_parse_error([&] { settings.adaptive_max_stride = check_adaptive_max_stride(n, "--adaptive-max-stride"); });
      },
      "Largest stride in lattice steps, a power of two (default 8)");
  cmd->add_flag("--preintegrated", settings.preintegrated,
                "Pre-integrated transfer function: blend segments between samples from a 2-D table built on the "
                "device, so sharp transfer functions need fewer samples (not with --adaptive)");
  cmd->add_option_function<std::string>(
      "--shade", [&settings](const std::string& v) { settings.shade = parse_shading(v, "--shade"); },
      "Blinn-Phong headlight shading with the TF's material: on|off|auto (auto, the default: the TF's \"Shade\", "
      "on for the CT presets)")
      ->check(CLI::IsMember({"auto", "on", "off"}));
}

void add_transfer_options(CLI::App* cmd, RenderSettings& settings) {
  cmd->add_option("--density", settings.density, "Opacity scale (thesis 5.4)")->capture_default_str()->check(positive_number());
  cmd->add_option("--tf-scale", settings.tf_scale, "Transfer scale (thesis 5.4)")->capture_default_str()->check(positive_number());
  cmd->add_option("--tf-offset", settings.tf_offset, "Transfer offset")->capture_default_str()->check(finite_number());
}

}  // namespace tvray
