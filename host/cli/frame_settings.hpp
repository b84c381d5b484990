#pragma once
// What a frame of `tvray render` was made with: every setting that changes
// its pixels, as one canonical JSON object. It is stored in the frame itself
// (the image's description; a .raw frame's sidecar) and in its stats record,
// so a rerun keeps a frame only when its settings are the same and a frame
// can be reproduced from its record.
#include <nlohmann/json.hpp>

#include <optional>
#include <string>

#include "tvray/base/render_settings.hpp"
#include "tvray/base/transfer_function.hpp"
#include "tvray/render/camera.hpp"
#include "tvray/volume/volume.hpp"

namespace tvray {

// The settings every frame of a run shares. `tf_source` is what --tf named
// (a preset, or a file: its table's hash catches an edited file).
struct RunSettings {
  nlohmann::json common;
};
RunSettings run_settings(const VolumeSeries& series, const TransferFunction& tf, const std::string& tf_source,
                         const RenderSettings& settings, const std::string& sampler, const std::string& view,
                         const std::optional<std::array<float, 3>>& background, const std::string& quality, double quality_target);

// The settings of step index `i` (its input file's identity and the camera
// it is seen from) on top of the run's.
nlohmann::json frame_settings(const RunSettings& run, const VolumeSeries& series, int i, const Camera& camera);

// The JSON object of a camera, in the camera file's look-at form.
nlohmann::json camera_json(const Camera& camera);

// How an existing frame compares with the settings a run would make it with.
struct FrameMatch {
  bool same = false;
  std::string why;  // when not: "no tvray settings recorded", or the differing keys ("tf, width")
};
// `recorded` is the frame's stored description ("" when it has none).
FrameMatch compare_settings(const std::string& recorded, const nlohmann::json& wanted);

// The keys of `wanted` that differ from `recorded` (top level, and one level
// into "frame"), comma separated.
std::string differing_keys(const nlohmann::json& recorded, const nlohmann::json& wanted);

}  // namespace tvray
