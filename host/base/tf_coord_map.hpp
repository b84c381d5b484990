#pragma once
// How a sampler value becomes a transfer-function coordinate: what the
// classification of empty space and both renderers derive identically.
#include "tvray/base/render_settings.hpp"

namespace tvray {

// A sampler value's transfer-function coordinate, u = (v - origin) * to_tf
// (kernels/tvray_render_math.h, tvray_tf_coord): the series' range [lo, hi]
// onto [0, 1], then the transfer offset and scale of thesis 5.4,
// u = ((v - lo) / (hi - lo) - tf_offset) * tf_scale, folded in double.
struct TfCoordMap {
  double origin = 0, to_tf = 1;
  // For a sampler that returns v / norm (read_imagef of unorm/snorm data).
  TfCoordMap for_sampler(double norm) const { return {origin / norm, to_tf * norm}; }
};
TfCoordMap tf_coord_map(const RenderSettings& settings);

}  // namespace tvray
