// Camera JSON: an accepted camera gives a finite frame (camera_frame may still
// refuse it with a tvray::Error, as the CLI checks before rendering).
#include <cmath>

#include "tests/fuzz/fuzz_util.hpp"
#include "tvray/render/camera.hpp"

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  using namespace tvray::fuzz;
  const std::string text(reinterpret_cast<const char*>(data), size);
  expect_clean([&] {
    const tvray::Camera cam = tvray::Camera::from_json_text(text, "fuzz");
    const tvray::CameraFrame f = tvray::camera_frame(cam, 16, 9);
    for (const tvray::Vec3d& v : {f.eye, f.forward, f.right, f.up})
      for (double c : v)
        if (!std::isfinite(c)) broken("camera frame not finite");
    const tvray::Camera turned = cam.orbited(37);
    tvray::camera_frame(turned, 16, 9);
  });
  return 0;
}
