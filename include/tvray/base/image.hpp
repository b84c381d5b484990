#pragma once
// What a render produces; writing it to a file is the io layer's job
// (tvray/io/image_io.hpp).
#include <vector>

namespace tvray {

// Premultiplied RGBA float, row 0 at the top.
struct Image {
  int width = 0, height = 0;
  std::vector<float> rgba;  // 4 * width * height
};

}  // namespace tvray
