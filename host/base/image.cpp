#include "tvray/base/image.hpp"

#include "kernels/tvray_display.h"

namespace tvray {

std::vector<uint8_t> display_rgb8(const Image& image, const float background[3]) {
  const size_t n = image.rgba.size() / 4;
  std::vector<uint8_t> rgb(n * 3);
  for (size_t i = 0; i < n; ++i) {
    const float* px = &image.rgba[i * 4];
    const float t = 1.0f - tvray_display_alpha(px[3]);
    for (int c = 0; c < 3; ++c) rgb[i * 3 + c] = tvray_display_byte(px[c], t * background[c]);
  }
  return rgb;
}

std::vector<uint8_t> display_rgba8(const Image& image) {
  const size_t n = image.rgba.size() / 4;
  std::vector<uint8_t> rgba(n * 4);
  for (size_t i = 0; i < n; ++i) {
    const float* px = &image.rgba[i * 4];
    const float a = tvray_display_alpha(px[3]);
    for (int c = 0; c < 3; ++c) rgba[i * 4 + c] = a > 0.0f ? tvray_display_byte(px[c] / a, 0.0f) : 0;
    rgba[i * 4 + 3] = tvray_display_byte(a, 0.0f);
  }
  return rgba;
}

}  // namespace tvray
