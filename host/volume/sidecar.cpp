// The JSON sidecar NAME.json beside a raw file NAME.raw (dims, dtype, spacing,
// time_steps, endianness, bytes, file, flip), and a sidecar given as the volume itself.
#include "host/volume/format.hpp"

#include <cerrno>
#include <climits>
#include <cmath>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <nlohmann/json.hpp>
#include <sstream>

namespace tvray::detail {
namespace fs = std::filesystem;

namespace {

bool json_positive_int(const nlohmann::json& j, uint64_t& out) {
  if (j.is_number_unsigned()) {
    out = j.get<uint64_t>();
    return out > 0;
  }
  if (j.is_number_integer()) {
    int64_t v = j.get<int64_t>();
    out = uint64_t(v);
    return v > 0;
  }
  return false;
}

}  // namespace

std::string sidecar_path_for(const std::string& raw_path) {
  return fs::path(raw_path).replace_extension(".json").string();
}

Sidecar read_sidecar(const std::string& path) {
  Sidecar sc;
  sc.path = path;
  std::ifstream in(path, std::ios::binary);
  if (!in) fail(path + ": cannot open sidecar (" + std::strerror(errno) + ")");
  std::stringstream text;
  text << in.rdbuf();
  nlohmann::json j;
  try {
    j = nlohmann::json::parse(text.str());
  } catch (const nlohmann::json::exception& e) {
    fail(path + ": malformed JSON sidecar (" + e.what() + ")");
  }
  if (!j.is_object()) fail(path + ": malformed JSON sidecar (expected an object with dims, dtype, spacing, time_steps)");

  std::optional<uint64_t> fourth;
  if (j.contains("dims")) {
    const auto& d = j["dims"];
    uint64_t v[4] = {0, 0, 0, 0};
    bool ok = d.is_array() && (d.size() == 3 || d.size() == 4);
    for (size_t i = 0; ok && i < d.size(); ++i) ok = json_positive_int(d[i], v[i]) && v[i] <= UINT32_MAX;
    if (!ok) fail(path + ": 'dims' must be an array of 3 positive integers [x, y, z]");
    sc.dims = Dims{uint32_t(v[0]), uint32_t(v[1]), uint32_t(v[2])};
    check_dims(*sc.dims, path);
    if (d.size() == 4) fourth = v[3];
  }
  const char* type_key = j.contains("dtype") ? "dtype" : (j.contains("type") ? "type" : nullptr);
  if (type_key) {
    if (!j[type_key].is_string()) fail(path + ": '" + type_key + "' must be a string such as \"uint16\"");
    sc.type = parse_voxel_type(j[type_key].get<std::string>(), path);
  }
  if (j.contains("spacing")) {
    const auto& s = j["spacing"];
    bool ok = s.is_array() && s.size() == 3;
    std::array<double, 3> sp{};
    for (size_t i = 0; ok && i < 3; ++i) {
      ok = s[i].is_number();
      if (ok) sp[i] = s[i].get<double>();
      ok = ok && std::isfinite(sp[i]) && sp[i] > 0;
    }
    if (!ok) fail(path + ": 'spacing' must be an array of 3 positive numbers");
    sc.spacing = sp;
  }
  if (j.contains("time_steps")) {
    uint64_t t = 0;
    if (!json_positive_int(j["time_steps"], t) || t > uint64_t(INT_MAX))
      fail(path + ": 'time_steps' must be a positive integer");
    sc.steps = t;
  }
  if (fourth) {
    if (sc.steps && *sc.steps != *fourth)
      fail(path + ": 'dims' has " + std::to_string(*fourth) + " time steps but 'time_steps' says " +
           std::to_string(*sc.steps));
    if (*fourth > uint64_t(INT_MAX)) fail(path + ": too many time steps in 'dims'");
    sc.steps = fourth;
  }
  const char* endian_key = j.contains("endianness") ? "endianness" : (j.contains("endian") ? "endian" : nullptr);
  if (endian_key) {
    std::string e = j[endian_key].is_string() ? lower(j[endian_key].get<std::string>()) : "";
    if (e != "little" && e != "big") fail(path + ": '" + endian_key + "' must be \"little\" or \"big\"");
    sc.big_endian = e == "big";
  }
  if (j.contains("bytes")) {
    const auto& b = j["bytes"];
    if (!b.is_number_integer() || (b.is_number_integer() && !b.is_number_unsigned() && b.get<int64_t>() < 0))
      fail(path + ": 'bytes' must be a non-negative integer");
    sc.bytes = b.get<uint64_t>();
  }
  if (j.contains("file") && j["file"].is_string()) sc.file = j["file"].get<std::string>();
  if (j.contains("flip")) {
    // ["z"]: the data are stored with z mirrored (an ocean series with the surface at index 0).
    const auto& f = j["flip"];
    std::string axes;
    bool ok = f.is_array();
    for (size_t i = 0; ok && i < f.size(); ++i) {
      ok = f[i].is_string();
      if (ok) axes += (i ? "," : "") + f[i].get<std::string>();
    }
    if (!ok) fail(path + ": 'flip' must be an array of axis names such as [\"z\"]");
    if (!axes.empty()) sc.flip = parse_flip(axes, path + ": 'flip'");
  }
  return sc;
}

FileLayout describe_sidecar_file(const std::string& json_path, const SeriesSpec& spec) {
  file_size_of(json_path);
  Sidecar sc = read_sidecar(json_path);
  fs::path raw = sc.file.empty() ? fs::path(json_path).replace_extension(".raw")
                                 : fs::path(json_path).parent_path() / sc.file;
  if (!is_regular_file(raw.string())) fail(raw.string() + ": file not found (the data file of " + json_path + ")");
  return describe_raw(raw.string(), spec, json_path);
}

}  // namespace tvray::detail
