#include "tvray/volume/sidecar_hints.hpp"

#include <algorithm>
#include <filesystem>
#include <fstream>
#include <nlohmann/json.hpp>
#include <regex>

#include "host/volume/format.hpp"

namespace tvray {
namespace fs = std::filesystem;

namespace {

// Keys the readers and hints use.
const std::vector<std::string>& read_keys() {
  static const std::vector<std::string> keys = {
      "dims",       "dtype", "type",  "spacing",           "time_steps",        "endianness",    "endian",
      "bytes",      "file",  "flip",  "transfer_function", "rescale_intercept", "rescale_slope", "units",
      "value_mapping"};
  return keys;
}

// Keys that describe the data for people (tvray's writer and
// scripts/fetch-real-data.sh add some): not read, never warned about.
bool descriptive(const std::string& key) {
  static const std::vector<std::string> keys = {
      "layout", "value_range", "generator", "source", "description", "license", "licence", "axes", "notes", "note",
      "comment", "comments", "time", "title", "name", "author", "authors", "citation", "doi", "url", "history",
      "provenance", "created", "version", "emptiness", "spacing_note", "depth_m", "lon_first_last",
      "lat_first_last", "nifti_affine"};
  return std::find(keys.begin(), keys.end(), key) != keys.end() || key.rfind("x_", 0) == 0 || key.rfind("_", 0) == 0;
}

size_t edit_distance(const std::string& a, const std::string& b) {
  std::vector<size_t> row(b.size() + 1);
  for (size_t j = 0; j <= b.size(); ++j) row[j] = j;
  for (size_t i = 1; i <= a.size(); ++i) {
    size_t diagonal = row[0];
    row[0] = i;
    for (size_t j = 1; j <= b.size(); ++j) {
      const size_t up = row[j];
      row[j] = std::min({row[j] + 1, row[j - 1] + 1, diagonal + (a[i - 1] == b[j - 1] ? 0 : 1)});
      diagonal = up;
    }
  }
  return row[b.size()];
}

}  // namespace

SidecarHints sidecar_hints(const VolumeSeries& series) {
  SidecarHints h;
  if (series.step_count() == 0) return h;
  const std::string& data = series.step_file(0);
  const std::string path = detail::sidecar_path_for(data);
  std::error_code ec;
  if (path == data || !fs::is_regular_file(path, ec)) return h;
  std::ifstream in(path);
  const nlohmann::json j = nlohmann::json::parse(in, nullptr, false);
  if (!j.is_object()) return h;
  h.path = path;
  if (j.contains("transfer_function") && j["transfer_function"].is_string())
    h.transfer_function = j["transfer_function"].get<std::string>();
  if (j.contains("rescale_intercept") && j["rescale_intercept"].is_number())
    h.rescale_intercept = j["rescale_intercept"].get<double>();
  if (j.contains("rescale_slope") && j["rescale_slope"].is_number()) h.rescale_slope = j["rescale_slope"].get<double>();
  if (j.contains("units") && j["units"].is_string()) h.units = j["units"].get<std::string>();
  // "uint16 = HU + 1024": the stored value is the physical one plus an offset.
  if (!h.rescale_intercept && j.contains("value_mapping") && j["value_mapping"].is_string()) {
    static const std::regex offset(R"(=\s*([A-Za-z]+)\s*([+-])\s*([0-9]+(\.[0-9]+)?))");
    std::smatch m;
    const std::string text = j["value_mapping"].get<std::string>();
    if (std::regex_search(text, m, offset)) {
      const double v = std::stod(m[3].str());
      h.rescale_intercept = m[2].str() == "+" ? -v : v;
      if (h.units.empty()) h.units = m[1].str();
    }
  }
  for (const auto& [key, value] : j.items()) {
    if (descriptive(key) || std::find(read_keys().begin(), read_keys().end(), key) != read_keys().end()) continue;
    std::string entry = key;
    for (const std::string& known : read_keys())
      if (edit_distance(key, known) <= 2) {
        entry += " (" + known + "?)";
        break;
      }
    h.unread_keys.push_back(entry);
  }
  return h;
}

}  // namespace tvray
