#pragma once
// The options several commands share (host/cli/options/series_options.cpp): the
// input series, the value range, the transfer function's default, and the
// sampling options of render, bench and quality.
#include <CLI/CLI.hpp>

#include <array>
#include <string>

#include "tvray/base/error.hpp"
#include "tvray/base/render_settings.hpp"
#include "tvray/volume/volume.hpp"

namespace tvray {

struct SeriesOptions {
  std::string input, dims, type, spacing, time, flip;
  bool strict = false;
  CLI::Option* add(CLI::App* cmd, bool input_required = true);
  SeriesSpec spec() const;  // validated; throws tvray::Error naming the option
  // The series of spec(); prints its orientation note ("tvray: note: ...")
  // once where `print_note` (one rank of several prints it).
  VolumeSeries open(bool print_note = true) const;
};

// "X,Y,Z" of finite numbers; throws tvray::Error naming `what`.
std::array<double, 3> parse_vec3(const std::string& text, const std::string& what);
// "LO:HI" with LO < HI (--range).
ValueRange parse_range(const std::string& text);
// --tf if given, else the preset the series' sidecar suggests, else grayscale.
std::string default_tf(const std::string& given, const VolumeSeries& series);
// One warning per run for a step with non-finite voxels.
void warn_nonfinite(const VolumeView& v, bool& warned);
// Orbit distance at which the volume's bounding sphere fills the view.
double fit_distance(const Volume& vol, double fov_deg);
// The same for a series: its dims and spacing.
double fit_distance(const VolumeSeries& series, double fov_deg);

// The lattice, termination, adaptive, pre-integration and shading options
// that render, bench and quality share.
void add_sampling_options(CLI::App* cmd, RenderSettings& settings);
// --density, --tf-scale and --tf-offset (thesis 5.4): render and quality.
void add_transfer_options(CLI::App* cmd, RenderSettings& settings);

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

}  // namespace tvray
