// Comma lists and image sizes of the command line (host/cli/options/option_values.hpp).
#include "host/cli/options/option_values.hpp"

#include <algorithm>
#include <sstream>

#include "tvray/base/error.hpp"

namespace tvray {

namespace {

constexpr int kMaxImageSide = 16384;

// Digits only, at most kMaxImageSide; sscanf("%d") would take signs, spaces and
// wrap values past INT_MAX around (4294967297x16 read as 1x16).
bool parse_side(const std::string& s, int& out) {
  if (s.empty()) return false;
  int v = 0;
  for (char c : s) {
    if (c < '0' || c > '9') return false;
    v = std::min(v * 10 + (c - '0'), kMaxImageSide + 1);  // saturates: too large stays too large
  }
  if (v < 1 || v > kMaxImageSide) return false;
  out = v;
  return true;
}

}  // namespace

std::vector<std::string> split_list(const std::string& text) {
  std::vector<std::string> out;
  std::stringstream ss(text);
  std::string item;
  while (std::getline(ss, item, ','))
    if (!item.empty()) out.push_back(item);
  return out;
}

std::pair<int, int> parse_image_size(const std::string& text, const std::string& option) {
  const size_t x = text.find('x');
  int w = 0, h = 0;
  if (x == std::string::npos || !parse_side(text.substr(0, x), w) || !parse_side(text.substr(x + 1), h))
    throw Error(option + ": expected WxH with 1.." + std::to_string(kMaxImageSide) + ", got '" + text + "'");
  return {w, h};
}

std::vector<std::pair<int, int>> parse_sizes(const std::string& list) {
  std::vector<std::pair<int, int>> sizes;
  for (const std::string& size : split_list(list)) sizes.push_back(parse_image_size(size, "--sizes"));
  if (sizes.empty()) throw Error("--sizes: no image size given");
  return sizes;
}

}  // namespace tvray
