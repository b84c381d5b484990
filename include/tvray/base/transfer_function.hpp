#pragma once
// 1-D RGBA transfer functions: ParaView colormap JSON and built-in presets.
#include <array>
#include <optional>
#include <string>
#include <vector>

#include "tvray/base/value_range.hpp"

namespace tvray {

// How samples are lit when shading is on (kernels/tvray_lighting.h): the
// Blinn-Phong coefficients of ParaView's volume property, with its defaults.
// In the JSON object: "Shade" (bool), "Ambient", "Diffuse", "Specular",
// "SpecularPower", each a number >= 0.
struct Material {
  bool shade = false;  // what `--shade auto` does
  double ambient = 0.0, diffuse = 1.0, specular = 0.0, specular_power = 10.0;
};

// A table of `kTableSize` RGBA entries spanning the positions' own
// [min, max] (entry i at u = i/(N-1)); the renderer maps the series' value
// range [lo, hi] onto it, as ParaView rescales a preset to the data range.
// Where the positions are data values (`positions` set), mapping
// RenderSettings::range = *positions renders the file's values exactly.
// Colour is straight (not premultiplied); alpha is the opacity of one sample
// taken at the reference step (see RenderSettings::opacity_unit).
struct TransferFunction {
  static constexpr int kTableSize = 1024;
  std::string name;
  std::vector<std::array<float, 4>> table;  // kTableSize entries
  Material material;
  // The data values the table spans (its entry 0 and N-1), when the
  // positions are data values; unset for a normalised map (the generic
  // presets), which is stretched over whatever range the caller picks.
  std::optional<ValueRange> positions;
  std::string units;  // of `positions`: "HU" for the CT presets, else empty
  // What the file holds that tvray does not use, one sentence each naming
  // the file and key (the library prints nothing; the CLI shows them).
  std::vector<std::string> warnings;

  // A ParaView colormap JSON file: an object, or an array of them. An array
  // of several must be narrowed by `colormap_name` (the object whose "Name"
  // it is); empty takes the only one. Keys:
  //  - "RGBPoints" (x,r,g,b)* and optional "Points" (x,alpha,mid,sharp)*;
  //    missing "Points" means a linear ramp of opacity. Positions increase;
  //    one position may appear twice in a list for a sharp step (ParaView's
  //    discontinuity), never three times.
  //  - "PositionUnits": "data" (the default: ParaView exports colormaps in
  //    data units) or "normalized" (positions are fractions of whatever range
  //    the map is stretched over; `positions` stays unset). "Units" (a
  //    string, with data positions) names the data unit, e.g. "HU".
  //  - "ColorSpace", "HSVWrap" (ParaView's default 0: hue is interpolated
  //    linearly; 1 takes the short way round) and the Material keys above.
  //  - "IndexedColors" (categorical maps) and "UseLogScale": true are refused.
  //  - ParaView's metadata (Creator, License, Source, Groups, DefaultMap,
  //    Annotations, Above/BelowRangeColor) is accepted silently; keys whose
  //    effect tvray does not reproduce (NanColor, NanOpacity,
  //    UseAbove/BelowRangeColor: true) and unknown keys add `warnings`.
  static TransferFunction from_paraview_json(const std::string& path, const std::string& colormap_name = "");
  // Same from JSON text; `context` names the source in errors and warnings.
  static TransferFunction from_paraview_json_text(const std::string& text, const std::string& context,
                                                  const std::string& colormap_name = "");
  static TransferFunction preset(const std::string& name);
  static std::vector<std::string> preset_names();
  // A preset name, else a file path, else "FILE:NAME": the colormap named
  // NAME in FILE (a path that exists as given is never split at a ':').
  static TransferFunction load(const std::string& file_or_preset);
  // Largest table alpha over the entries to which a linear lookup of some u
  // in [u0, u1] gives a non-zero weight (tvray_tf_entry_range: exact).
  float max_alpha(float u0, float u1) const;
};

}  // namespace tvray
