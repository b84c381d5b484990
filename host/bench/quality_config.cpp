// The names of renderer configurations in the quality report, and the data
// precision they may change (tvray/tools/quality.hpp).
#include <cmath>
#include <cstdlib>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <set>

#include "tvray/base/error.hpp"
#include "tvray/tools/quality.hpp"

namespace tvray {
namespace {

const char* const kKnownKeys =
    "step, sampler, structure, ert, precision, adaptive, adaptive_tolerance, adaptive_max_stride, shade, preintegrated";

double parse_number(const std::string& config, const std::string& key, const std::string& value) {
  char* end = nullptr;
  const double v = std::strtod(value.c_str(), &end);
  if (value.empty() || *end != 0 || !std::isfinite(v))
    throw Error("config '" + config + "': " + key + "=" + value + " is not a number");
  return v;
}

}  // namespace

QualityConfig parse_quality_config(const std::string& name) {
  QualityConfig c;
  c.name = name;
  if (name == "default") return c;
  if (name.empty()) throw Error("config '': empty name (use 'default' or key=value joined by '+')");
  std::set<std::string> seen;
  size_t begin = 0;
  while (begin <= name.size()) {
    size_t end = name.find('+', begin);
    if (end == std::string::npos) end = name.size();
    const std::string setting = name.substr(begin, end - begin);
    const size_t eq = setting.find('=');
    if (eq == std::string::npos || eq == 0)
      throw Error("config '" + name + "': '" + setting + "' is not key=value (keys: " + kKnownKeys + ")");
    const std::string key = setting.substr(0, eq), value = setting.substr(eq + 1);
    if (!seen.insert(key).second) throw Error("config '" + name + "': " + key + " given twice");
    if (key == "step") {
      c.step_factor = parse_number(name, key, value);
      if (!(c.step_factor > 0 && c.step_factor <= 1024))
        throw Error("config '" + name + "': step=" + value + " must be a factor in (0, 1024] of the default step");
    } else if (key == "sampler") {
      if (value != "image" && value != "buffer")
        throw Error("config '" + name + "': sampler=" + value + " (image or buffer)");
      c.sampler = parse_sampler(value);
    } else if (key == "structure") {
      SkipConfig s;
      try {
        s.structure = parse_structure(value);
      } catch (const Error& e) {
        throw Error("config '" + name + "': " + e.what());
      }
      if (s.structure == Structure::KdTree) s.max_depth = 24;  // the render command's default
      c.structure = normalized(s);
    } else if (key == "ert") {
      c.ert = parse_number(name, key, value);
      if (!(*c.ert > 0 && *c.ert <= 1)) throw Error("config '" + name + "': ert=" + value + " must be in (0, 1]");
    } else if (key == "precision") {
      if (value == "native")
        c.precision = DataPrecision::Native;
      else if (value == "16")
        c.precision = DataPrecision::Bits16;
      else if (value == "8")
        c.precision = DataPrecision::Bits8;
      else
        throw Error("config '" + name + "': precision=" + value + " (native, 16 or 8)");
    } else if (key == "adaptive") {
      if (value != "off" && value != "thesis" && value != "bounded")
        throw Error("config '" + name + "': adaptive=" + value + " (off, thesis or bounded)");
      c.adaptive = parse_adaptive(value);
    } else if (key == "adaptive_tolerance") {
      c.adaptive_tolerance = parse_number(name, key, value);
      if (!(*c.adaptive_tolerance >= 0))
        throw Error("config '" + name + "': adaptive_tolerance=" + value + " must be >= 0");
    } else if (key == "adaptive_max_stride") {
      const double n = parse_number(name, key, value);
      try {
        if (n != std::floor(n) || n < 1 || n > 64) throw Error("must be a power of two 1 .. 64");
        c.adaptive_max_stride = check_adaptive_max_stride(int(n));
      } catch (const Error& e) {
        throw Error("config '" + name + "': adaptive_max_stride=" + value + ": " + e.what());
      }
    } else if (key == "preintegrated") {
      if (value != "on" && value != "off")
        throw Error("config '" + name + "': preintegrated=" + value + " (on or off)");
      c.preintegrated = value == "on";
    } else if (key == "shade") {
      if (value != "on" && value != "off" && value != "auto")
        throw Error("config '" + name + "': shade=" + value + " (on, off or auto)");
      c.shade = parse_shading(value);
    } else {
      throw Error("config '" + name + "': unknown key '" + key + "' (keys: " + kKnownKeys + ")");
    }
    begin = end + 1;
  }
  return c;
}

std::vector<QualityConfig> parse_quality_configs(const std::string& list_or_file) {
  std::vector<std::string> names;
  namespace fs = std::filesystem;
  const bool is_file = list_or_file.size() > 5 && list_or_file.compare(list_or_file.size() - 5, 5, ".json") == 0;
  if (is_file) {
    std::ifstream in(list_or_file);
    if (!in) throw Error(list_or_file + ": cannot open the configuration list");
    nlohmann::json doc;
    try {
      doc = nlohmann::json::parse(in);
    } catch (const std::exception& e) {
      throw Error(list_or_file + ": malformed JSON: " + e.what());
    }
    if (doc.is_object() && doc.contains("configs")) doc = doc["configs"];
    if (!doc.is_array()) throw Error(list_or_file + ": expected a list of configuration names (or {\"configs\": [...]})");
    for (const auto& n : doc) {
      if (!n.is_string()) throw Error(list_or_file + ": every configuration must be a name string, got " + n.dump());
      names.push_back(n.get<std::string>());
    }
  } else {
    size_t begin = 0;
    while (begin <= list_or_file.size()) {
      size_t end = list_or_file.find(',', begin);
      if (end == std::string::npos) end = list_or_file.size();
      if (end > begin) names.push_back(list_or_file.substr(begin, end - begin));
      begin = end + 1;
    }
  }
  if (names.empty()) throw Error("quality configurations: none given");
  std::vector<QualityConfig> configs;
  std::set<std::string> seen;
  for (const std::string& n : names) {
    if (!seen.insert(n).second) throw Error("quality configurations: '" + n + "' given twice");
    configs.push_back(parse_quality_config(n));
  }
  return configs;
}

Volume quantized(const Volume& volume, DataPrecision precision, const ValueRange& range) {
  if (precision == DataPrecision::Native) return volume;
  const bool bits16 = precision == DataPrecision::Bits16;
  const double top = bits16 ? 65535.0 : 255.0;
  Volume q;
  q.dims = volume.dims;
  q.spacing = volume.spacing;
  q.source = volume.source;
  q.type = bits16 ? VoxelType::UInt16 : VoxelType::UInt8;
  const uint64_t n = volume.dims.count();
  q.bytes.resize(n * voxel_size(q.type));
  const double scale = range.hi > range.lo ? top / (range.hi - range.lo) : 0.0;
  for (uint64_t i = 0; i < n; ++i) {
    const double v = volume.value(i);
    const double code = std::isfinite(v) ? std::fmin(std::fmax(std::nearbyint((v - range.lo) * scale), 0.0), top) : 0.0;
    if (bits16) {
      const uint16_t c = uint16_t(code);
      std::memcpy(&q.bytes[2 * i], &c, 2);
    } else {
      q.bytes[i] = uint8_t(code);
    }
  }
  return q;
}

}  // namespace tvray
