#pragma once
// What a render produces; writing it to a file is the io layer's job
// (tvray/io/image_io.hpp).
#include <cstdint>
#include <string>
#include <vector>

namespace tvray {

// Premultiplied RGBA float, row 0 at the top; or, where the renderer was
// asked for display bytes instead (a PNG's), those alone.
struct Image {
  int width = 0, height = 0;
  std::vector<float> rgba;  // 4 * width * height (empty when only rgb8 was read back)
  // 3 * width * height bytes: rgba over `display_background`, clamped and
  // rounded as a PNG holds them (kernels/tvray_display.h).
  std::vector<uint8_t> rgb8;
  float display_background[3] = {0, 0, 0};
  // What made the frame (tvray render's settings JSON): the file's
  // ImageDescription, a .raw frame's sidecar "description".
  std::string description;
};

// The display bytes of `image` (its rgba) over `background`, 3 per pixel, as
// a PNG holds them: what kernels/display.cl makes on the device, computed on
// the host (kernels/tvray_display.h, one definition for both).
std::vector<uint8_t> display_rgb8(const Image& image, const float background[3]);
// The display bytes with alpha, 4 per pixel, as a PNG with an alpha channel
// holds them: straight (not premultiplied) colour, each channel rounded as
// display_rgb8 rounds (kernels/tvray_display.h); a transparent pixel is 0,0,0,0.
std::vector<uint8_t> display_rgba8(const Image& image);

}  // namespace tvray
