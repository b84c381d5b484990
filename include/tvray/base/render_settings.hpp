#pragma once
// The render settings that both empty-space skipping and the renderer read
// (the sampler decides which values a classification must bound), with the
// names of their enums. Base layer: includes nothing above it.
#include <string>

#include "tvray/base/transfer_function.hpp"
#include "tvray/base/value_range.hpp"

namespace tvray {

// Each parse_* throws tvray::Error naming `what` (the caller's name for the
// value: an option, a key) for a name it does not know.
enum class SamplerKind { Auto, Image, Buffer };
SamplerKind parse_sampler(const std::string& name, const std::string& what = "sampler");  // auto|image|buffer
const char* sampler_name(SamplerKind kind);

// How the buffer sampler's volume lies in device memory (kernels/tvray_layout.h).
// Auto: padded on CPUs (no index clamps in the sampler: faster on PoCL),
// linear elsewhere.
enum class VolumeLayout { Auto, Linear, Bricked, Padded };
VolumeLayout parse_layout(const std::string& name, const std::string& what = "layout");  // auto|linear|bricked|padded
const char* layout_name(VolumeLayout layout);

// Adaptive sampling (issue 25): off, the thesis's stride doubling (4.5) or
// tvray's error-bounded strides from the emptiness grid.
enum class AdaptiveMode { Off, Thesis, Bounded };
AdaptiveMode parse_adaptive(const std::string& name, const std::string& what = "adaptive sampling");  // off|thesis|bounded
const char* adaptive_name(AdaptiveMode mode);
// 1/255: the least change of an 8-bit opacity or opacity-weighted colour
// channel, so a stride is taken only where the classified samples it skips
// differ from the one composited by less than one display level.
constexpr double kDefaultAdaptiveTolerance = 1.0 / 255.0;
// The largest stride adaptive sampling takes (TVRAY_STRIDE_UNLIMITED of
// kernels/tvray_adaptive.h; the renderer asserts they agree).
constexpr int kMaxAdaptiveStride = 64;
// Throws tvray::Error naming `what` unless 1 <= n <= kMaxAdaptiveStride and n is a power of two.
int check_adaptive_max_stride(int n, const std::string& what = "adaptive max stride");
// Whether samples are shaded (kernels/tvray_lighting.h): Auto follows the
// transfer function's Material::shade.
enum class Shading { Auto, On, Off };
Shading parse_shading(const std::string& name, const std::string& what = "shading");  // auto|on|off
const char* shading_name(Shading shading);
// Whether a render lights its samples: the setting, or with Auto the
// transfer function's Material::shade.
bool shading_on(Shading shade, const Material& material);

struct RenderSettings {
  int width = 512, height = 512;
  double step = 0.0;           // 0: data range / (5 * points per axis) = 2 / (5 * max dim)
  double opacity_unit = 0.0;   // distance the TF's alpha refers to; 0: the default step
  double ert_threshold = 0.99;  // the thesis used 0.95: up to 5 % of an opaque ray left out (docs/quality.md)
  double density = 1.0;        // opacity scale (thesis 5.4)
  double tf_scale = 1.0, tf_offset = 0.0;  // transfer scale/offset (thesis 5.4)
  ValueRange range;            // the series' value range mapped onto the TF
  int max_samples = 0;         // per-ray bound; 0: derived from the box diagonal
  // Adaptive sampling: strides of 1..adaptive_max_stride lattice steps
  // (kernels/tvray_adaptive.h). thesis: a stride doubles while the
  // classified scans stay within the tolerance; bounded: a stride is taken
  // only where the transfer function over the emptiness cells around the
  // ray varies by at most the tolerance.
  AdaptiveMode adaptive = AdaptiveMode::Off;
  double adaptive_tolerance = kDefaultAdaptiveTolerance;  // of density-scaled opacity and opacity x colour
  int adaptive_max_stride = 8;                            // a power of two
  Shading shade = Shading::Auto;  // lighting with the transfer function's Material
  // Pre-integrated segments between neighbouring samples
  // (kernels/tvray_preintegrate.h) instead of point samples: transfer
  // functions with features narrower than a step's value change need fewer
  // samples. Not with adaptive sampling (a segment is one step).
  bool preintegrated = false;
};

}  // namespace tvray
