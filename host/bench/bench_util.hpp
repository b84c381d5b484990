#pragma once
// Small measures the benchmarks share (host/bench/structure_bench.cpp, bench_series.cpp, host/cli/bench/ranks_bench.cpp).
#include <algorithm>
#include <cmath>
#include <cstdint>
#include <cstring>
#include <vector>

#include "tvray/render/renderer.hpp"

namespace tvray {

inline double median(std::vector<double> v) {
  if (v.empty()) return 0;
  std::sort(v.begin(), v.end());
  return v.size() % 2 ? v[v.size() / 2] : 0.5 * (v[v.size() / 2 - 1] + v[v.size() / 2]);
}

// The most of a per-pixel count over the frame (keep_pixel_counts renders):
// of samples, the longest ray; of sample reads, the longest chain of them.
inline uint32_t frame_max(const std::vector<uint32_t>& per_pixel) {
  return per_pixel.empty() ? 0 : *std::max_element(per_pixel.begin(), per_pixel.end());
}

inline float max_abs_diff(const Image& a, const Image& b) {
  if (a.rgba.size() != b.rgba.size()) return INFINITY;
  float m = 0;
  for (size_t i = 0; i < a.rgba.size(); ++i) m = std::max(m, std::fabs(a.rgba[i] - b.rgba[i]));
  return m;
}

inline bool bitwise_equal(const Image& a, const Image& b) {
  return a.rgba.size() == b.rgba.size() &&
         std::memcmp(a.rgba.data(), b.rgba.data(), a.rgba.size() * sizeof(float)) == 0;
}

}  // namespace tvray
