#include "tvray/base/render_settings.hpp"

#include "host/base/name_table.hpp"
#include "host/base/tf_coord_map.hpp"

namespace tvray {

namespace {
const NameTable<SamplerKind> kSamplers[] = {
    {SamplerKind::Auto, "auto"}, {SamplerKind::Image, "image"}, {SamplerKind::Buffer, "buffer"}};
const NameTable<VolumeLayout> kLayouts[] = {{VolumeLayout::Auto, "auto"},
                                            {VolumeLayout::Linear, "linear"},
                                            {VolumeLayout::Bricked, "bricked"},
                                            {VolumeLayout::Padded, "padded"}};
const NameTable<AdaptiveMode> kAdaptive[] = {
    {AdaptiveMode::Off, "off"}, {AdaptiveMode::Thesis, "thesis"}, {AdaptiveMode::Bounded, "bounded"}};
const NameTable<Shading> kShading[] = {{Shading::Auto, "auto"}, {Shading::On, "on"}, {Shading::Off, "off"}};
}  // namespace

SamplerKind parse_sampler(const std::string& name, const std::string& what) {
  return parse_name(kSamplers, name, what);
}
const char* sampler_name(SamplerKind kind) { return name_of(kSamplers, kind); }
VolumeLayout parse_layout(const std::string& name, const std::string& what) {
  return parse_name(kLayouts, name, what);
}
const char* layout_name(VolumeLayout layout) { return name_of(kLayouts, layout); }
AdaptiveMode parse_adaptive(const std::string& name, const std::string& what) {
  return parse_name(kAdaptive, name, what);
}
const char* adaptive_name(AdaptiveMode mode) { return name_of(kAdaptive, mode); }
Shading parse_shading(const std::string& name, const std::string& what) { return parse_name(kShading, name, what); }
const char* shading_name(Shading shading) { return name_of(kShading, shading); }

bool shading_on(Shading shade, const Material& material) {
  return shade == Shading::On || (shade == Shading::Auto && material.shade);
}

int check_adaptive_max_stride(int n, const std::string& what) {
  if (n < 1 || n > kMaxAdaptiveStride || (n & (n - 1)) != 0)
    throw Error(what + ": expected a power of two in 1.." + std::to_string(kMaxAdaptiveStride) +
                ", got " + std::to_string(n));
  return n;
}

TfCoordMap tf_coord_map(const RenderSettings& settings) {
  const double lo = settings.range.lo;
  double hi = settings.range.hi;
  if (!(hi > lo)) hi = lo + 1.0;  // a constant series still maps to the table's start
  const double span = hi - lo;
  // origin is lo exactly when there is no transfer offset, so voxels at the
  // series' minimum map to exactly 0 in float too.
  return {lo + settings.tf_offset * span, settings.tf_scale / span};
}

}  // namespace tvray
