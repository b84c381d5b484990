#pragma once
// What a series' JSON sidecar says beyond the layout read when the series is
// opened: the transfer function it suggests, how its stored values map to
// physical ones (a CT's Hounsfield units), and the keys tvray does not read.
#include <optional>
#include <string>
#include <vector>

#include "tvray/volume/volume.hpp"

namespace tvray {

struct SidecarHints {
  std::string path;                // the sidecar read; "" when the series has none
  std::string transfer_function;   // "transfer_function": a preset name or file
  // physical = stored * rescale_slope + rescale_intercept (DICOM's rescale),
  // from "rescale_slope"/"rescale_intercept", or a "value_mapping" text of
  // the form "uint16 = HU + 1024"; `units` from "units" or that text.
  std::optional<double> rescale_slope, rescale_intercept;
  std::string units;
  // Keys that are neither read nor known descriptive ones (source, licence,
  // ...), each with the key it is probably a typo of: "spacings (spacing?)".
  std::vector<std::string> unread_keys;
};

// The first step's sidecar (NAME.json beside NAME.raw, or the sidecar given
// as the input). A sidecar that cannot be parsed gives empty hints (opening
// the series validated the keys it reads).
SidecarHints sidecar_hints(const VolumeSeries& series);

}  // namespace tvray
