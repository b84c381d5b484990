#pragma once
// Speed against error (issue 25): a configuration of the renderer named by
// the settings in which it differs from the defaults, and the quality report
// that renders each configuration beside the double-precision reference on
// the same steps and cameras, with its render time and its error measures
// (tvray/tools/image_metrics.hpp). The library measures; the caller prints.
#include <functional>
#include <nlohmann/json.hpp>
#include <optional>
#include <string>
#include <vector>

#include "tvray/base/transfer_function.hpp"
#include "tvray/device/opencl.hpp"
#include "tvray/render/camera.hpp"
#include "tvray/render/renderer.hpp"
#include "tvray/skip/skipping.hpp"
#include "tvray/tools/image_metrics.hpp"
#include "tvray/volume/volume.hpp"

namespace tvray {

// The voxels' precision on the device: as stored, or re-quantised over the
// series' value range to 16 or 8 bits (lossy where the data has more).
enum class DataPrecision { Native, Bits16, Bits8 };

// "default", or key=value settings joined by '+', e.g. "step=2",
// "sampler=image+step=2", "structure=kdtree", "ert=0.99", "precision=8".
// Keys (each at most once): step (factor of the default step, > 0), sampler
// (image|buffer), structure (naive|octree|kdtree|macrocell|distmap, with its
// default traversal), ert (early-termination opacity in (0, 1]), precision
// (native|16|8), adaptive (off|thesis|bounded), adaptive_tolerance (>= 0),
// adaptive_max_stride (a power of two), shade (on|off|auto), preintegrated
// (on|off). Throws
// tvray::Error naming the configuration and the bad key or value, listing
// the known keys.
struct QualityConfig {
  std::string name = "default";
  double step_factor = 1;
  std::optional<SamplerKind> sampler;   // unset: the run's sampler
  std::optional<SkipConfig> structure;   // unset: --structure auto's choice for the device
  std::optional<double> ert;            // unset: the run's threshold
  DataPrecision precision = DataPrecision::Native;
  std::optional<AdaptiveMode> adaptive;
  std::optional<double> adaptive_tolerance;
  std::optional<int> adaptive_max_stride;
  std::optional<Shading> shade;  // changes the model: such a configuration gets a reference shaded alike
  std::optional<bool> preintegrated;  // segments instead of point samples (same model, integrated)
};
QualityConfig parse_quality_config(const std::string& name);
// --configs: a comma-separated list of names, or a JSON file holding a list
// of names (or {"configs": [...]}); names must be unique.
std::vector<QualityConfig> parse_quality_configs(const std::string& list_or_file);

// `volume` re-quantised to `precision` over `range` (value lo -> 0, hi -> the
// largest code, rounded to nearest, clamped; NaN -> 0): a uint8 or uint16
// volume whose value range for the transfer function is [0, largest code].
// Native returns a copy.
Volume quantized(const Volume& volume, DataPrecision precision, const ValueRange& range);

struct QualitySpec {
  std::string input;
  std::vector<int> steps;  // indices into the series
  std::vector<Camera> cameras;
  std::vector<QualityConfig> configs;
  int width = 512, height = 512;
  SamplerKind sampler = SamplerKind::Auto;
  int cell_size = 8;
  int repeat = 3;  // timed renders per frame after one warm-up (median)
  // The reference: the double-precision host renderer, no early
  // termination, at step = default step / factor. The factor starts here and
  // doubles until halving the step again moves the default configuration's
  // PSNR on the first frame by less than `convergence_db`.
  int reference_factor = 4, max_reference_factor = 64;
  double convergence_db = 0.5;
};

// Progress: started (input, device, size, counts), reference (one row of
// the convergence check), result (a configuration's row); image (the first
// frame of "reference", of each configuration NAME and its absolute error
// NAME.error) for the caller to write.
struct QualityListener {
  std::function<void(const nlohmann::json&)> started, reference, result;
  std::function<void(const std::string& name, const Image&)> image;
};

// The document `tvray quality --json` writes: input, device, size, steps,
// cameras, reference {step, factor, convergence: [...], converged}, and
// results: [{config, render_ms, samples, psnr, ssim, max_abs, frac_over_1,
// frac_over_4, ..., frames: [...]}], each metric the worst over the frames
// and render_ms the mean over frames of each frame's median.
nlohmann::json bench_quality(ClContext& cl, const VolumeSeries& series, const TransferFunction& tf,
                             const RenderSettings& base, const QualitySpec& spec,
                             const QualityListener& listener = {});

}  // namespace tvray

namespace tvray {

// `--quality auto` (model only what a scene needs): the cheapest
// configuration whose PSNR against the reference reaches the target on a
// probe (the first step, the render's camera, a small image), chosen from
// candidates that change only what the step pipeline can render (step,
// early termination, sampler, adaptive sampling, pre-integration; not the
// data's precision).
struct QualityAutoSpec {
  double target_psnr_db = 50;
  int probe_width = 160, probe_height = 160;
  int repeat = 2;
  SamplerKind sampler = SamplerKind::Auto;  // the render's --sampler
  std::vector<std::string> candidates;      // empty: quality_auto_candidates(...)
};
// step x 1, 1.5, 2, 3, 4 and ert 0.95, 0.99, 0.996 (just below 1 - 1/255:
// what early termination leaves out stays under one 8-bit level), and the
// thesis's adaptive scan at ert 0.99 and 0.996, pre-integrated segments at
// step x 2 and 4 (ert 0.99); on a device with images and a sampler not
// forced, each with both samplers.
std::vector<std::string> quality_auto_candidates(bool cpu, bool image_support, SamplerKind sampler);

struct QualityChoice {
  QualityConfig config;
  double psnr_db = 0, render_ms = 0;  // on the probe
  bool reached = false;               // false: no candidate reached the target; the best PSNR is taken
  nlohmann::json report;              // the probe's bench_quality document
};
QualityChoice choose_quality(ClContext& cl, const VolumeSeries& series, const TransferFunction& tf,
                             const RenderSettings& base, const Camera& camera, const QualityAutoSpec& spec);

// The render settings of a configuration over `base` (step factor of the
// default step for `dims`, early termination, adaptive sampling, shading);
// its sampler, structure and precision are the caller's to apply.
RenderSettings quality_settings(const QualityConfig& config, const RenderSettings& base, const Dims& dims);

}  // namespace tvray
