#pragma once
// 1-D RGBA transfer functions: ParaView colormap JSON and built-in presets.
#include <array>
#include <string>
#include <vector>

namespace tvray {

// A table of `kTableSize` RGBA entries spanning the normalised value range
// [0, 1] (entry i at i/(N-1)); the renderer maps the series' value range
// [lo, hi] onto it, as ParaView rescales a preset to the data range. Colour is
// straight (not premultiplied); alpha is the opacity of one sample taken at
// the reference step (see RenderSettings::opacity_unit).
struct TransferFunction {
  static constexpr int kTableSize = 1024;
  std::string name;
  std::vector<std::array<float, 4>> table;  // kTableSize entries

  // A ParaView colormap JSON file (an object or an array whose first element
  // is used) with "RGBPoints" (x,r,g,b)* and optional "Points" (x,alpha,mid,sharp)*
  // — missing "Points" means a linear ramp of opacity. Positions are rescaled
  // from their own [min, max] to [0, 1].
  static TransferFunction from_paraview_json(const std::string& path);
  // Same from JSON text; `context` names the source in errors.
  static TransferFunction from_paraview_json_text(const std::string& text, const std::string& context);
  static TransferFunction preset(const std::string& name);
  static std::vector<std::string> preset_names();
  // A preset name, or else a file path.
  static TransferFunction load(const std::string& file_or_preset);
  // Largest table alpha over the entries to which a linear lookup of some u
  // in [u0, u1] gives a non-zero weight (tvray_tf_entry_range: exact).
  float max_alpha(float u0, float u1) const;
};

}  // namespace tvray
