#include "host/render/frame_bands.hpp"

#include <algorithm>
#include <cmath>
#include <numeric>

namespace tvray {

uint64_t first_band_pixels(bool cpu) { return cpu ? 16384 : 4096ull * 4096; }

int band_scatter(size_t groups) {
  if (groups < 3 || groups > 65535) return 1;  // (groups - 1)^2 must fit 32 bits
  const long golden = std::lround(double(groups) * 0.6180339887);
  for (long d = 0; d < long(groups); ++d)  // outwards from the golden section; groups - 1 always qualifies
    for (long s : {golden + d, golden - d})
      if (s > 1 && s < long(groups) && std::gcd(size_t(s), groups) == 1) return int(s);
  return 1;
}

FrameBands::FrameBands(size_t width, size_t groups, size_t group_h, bool cpu, uint64_t forced_pixels,
                       double predicted_ms)
    : width_(std::max<size_t>(width, 1)), groups_(groups), group_h_(std::max<size_t>(group_h, 1)),
      fixed_(forced_pixels > 0) {
  const bool short_frame = !fixed_ && predicted_ms >= 0 && predicted_ms < kOneLaunchMs;
  groups_next_ = short_frame ? std::max<size_t>(groups_, 1)
                             : groups_for(double(fixed_ ? forced_pixels : first_band_pixels(cpu)));
  if (!last()) scatter_ = band_scatter(groups_);
}

// Whole work-group rows: at least one, at most the frame's.
size_t FrameBands::groups_for(double pixels) const {
  const double n = std::clamp(pixels / double(width_ * group_h_), 1.0, double(std::max<size_t>(groups_, 1)));
  return size_t(n);
}

void FrameBands::advance(double band_ms) {
  const size_t launched = groups_next_;
  first_ += launched;
  if (!fixed_) {
    // The rows the target time holds at the last band's speed; a band
    // whose time reads 0 grows by the cap.
    const double scale = band_ms > 0 ? std::min(kBandTargetMs / band_ms, kBandGrowth) : kBandGrowth;
    groups_next_ = groups_for(double(launched * width_ * group_h_) * scale);
  }
  groups_next_ = std::min(groups_next_, groups_ - std::min(first_, groups_));
}

}  // namespace tvray
