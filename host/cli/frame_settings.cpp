#include "host/cli/frame_settings.hpp"

#include <sys/stat.h>

#include <cstdint>
#include <cstdio>
#include <cstring>

namespace tvray {

using nlohmann::json;

namespace {

// FNV-1a, 64 bit: a stable fingerprint of a table (not a security hash).
uint64_t fnv1a(const void* data, size_t bytes, uint64_t h = 14695981039346656037ull) {
  const unsigned char* p = static_cast<const unsigned char*>(data);
  for (size_t i = 0; i < bytes; ++i) h = (h ^ p[i]) * 1099511628211ull;
  return h;
}

std::string hex64(uint64_t v) {
  char text[17];
  std::snprintf(text, sizeof text, "%016llx", (unsigned long long)v);
  return text;
}

// What the pixels see of a transfer function: its table and its material.
std::string tf_hash(const TransferFunction& tf) {
  uint64_t h = fnv1a(tf.table.data(), tf.table.size() * sizeof(tf.table[0]));
  const Material& m = tf.material;
  const double material[5] = {m.shade ? 1.0 : 0.0, m.ambient, m.diffuse, m.specular, m.specular_power};
  return hex64(fnv1a(material, sizeof material, h));
}

json vec3(const std::array<double, 3>& v) { return json::array({v[0], v[1], v[2]}); }

}  // namespace

json camera_json(const Camera& c) {
  json j = {{"eye", vec3(c.eye)},
            {"target", vec3(c.target)},
            {"up", vec3(c.up)},
            {"fov", c.fov_deg},
            {"projection", c.orthographic ? "orthographic" : "perspective"}};
  if (c.orthographic) j["parallel_scale"] = c.parallel_scale;
  return j;
}

RunSettings run_settings(const VolumeSeries& series, const TransferFunction& tf, const std::string& tf_source,
                         const RenderSettings& s, const std::string& sampler, const std::string& view,
                         const std::optional<std::array<float, 3>>& background, const std::string& quality, double quality_target) {
  RunSettings run;
  const Dims& d = series.dims();
  json& j = run.common;
  j["tvray_settings"] = 1;  // the version of this record's layout
  j["dims"] = {d.x, d.y, d.z};
  j["spacing"] = vec3(series.spacing());
  // Which file axis each array axis reads, mirrored or not: --flip changes the pixels.
  const Orientation& o = series.orientation();
  j["orientation"] = {{"text", o.text()}, {"file_axis", o.file_axis}, {"flipped", o.flipped}};
  j["type"] = voxel_type_name(series.type());
  j["width"] = s.width;
  j["height"] = s.height;
  j["tf"] = {{"source", tf_source}, {"name", tf.name}, {"hash", tf_hash(tf)}};
  j["tf_range"] = {s.range.lo, s.range.hi};
  j["density"] = s.density;
  j["tf_scale"] = s.tf_scale;
  j["tf_offset"] = s.tf_offset;
  j["step"] = s.step;
  j["opacity_unit"] = s.opacity_unit;
  j["ert"] = s.ert_threshold;
  j["max_samples"] = s.max_samples;
  j["adaptive"] = adaptive_name(s.adaptive);
  if (s.adaptive != AdaptiveMode::Off) {
    j["adaptive_tolerance"] = s.adaptive_tolerance;
    j["adaptive_max_stride"] = s.adaptive_max_stride;
  }
  j["shade"] = shading_on(s.shade, tf.material);
  j["preintegrated"] = s.preintegrated;
  j["sampler"] = sampler;  // as asked: image and buffer samplers may round differently
  j["view"] = view;
  j["background"] = background ? json{(*background)[0], (*background)[1], (*background)[2]} : json("none");
  j["quality"] = quality;
  if (quality == "auto") j["quality_target"] = quality_target;
  return run;
}

json frame_settings(const RunSettings& run, const VolumeSeries& series, int i, const Camera& camera) {
  json j = run.common;
  const std::string& file = series.step_file(i);
  json input = {{"file", file}};
  // The file's size and modification time: a regenerated input is new data.
  struct stat st {};
  if (::stat(file.c_str(), &st) == 0) {
    input["bytes"] = uint64_t(st.st_size);
    input["mtime_ns"] = int64_t(st.st_mtim.tv_sec) * 1000000000 + int64_t(st.st_mtim.tv_nsec);
  }
  j["frame"] = {{"step", series.time_index(i)}, {"input", input}, {"camera", camera_json(camera)}};
  return j;
}

std::string differing_keys(const json& recorded, const json& wanted) {
  std::string keys;
  const auto add = [&keys](const std::string& k) { keys += (keys.empty() ? "" : ", ") + k; };
  for (const auto& [key, value] : wanted.items()) {
    if (!recorded.contains(key)) {
      add(key);
    } else if (key == "frame" && recorded[key].is_object() && value.is_object()) {
      for (const auto& [sub, v] : value.items())
        if (!recorded[key].contains(sub) || recorded[key][sub] != v) add(sub);
    } else if (recorded[key] != value) {
      add(key);
    }
  }
  for (const auto& [key, value] : recorded.items())
    if (!wanted.contains(key)) add(key);
  return keys;
}

FrameMatch compare_settings(const std::string& recorded, const json& wanted) {
  FrameMatch m;
  json stored;
  try {
    stored = json::parse(recorded);
  } catch (const json::exception&) {
    stored = nullptr;
  }
  if (!stored.is_object() || !stored.contains("tvray_settings")) {
    m.why = "no tvray settings recorded";
    return m;
  }
  m.same = stored == wanted;
  if (!m.same) m.why = differing_keys(stored, wanted);
  return m;
}

}  // namespace tvray
