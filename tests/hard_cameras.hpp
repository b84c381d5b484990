#pragma once
// The hard cameras every exactness test renders with (test_skip,
// test_kd_adapt).
#include <algorithm>
#include <cmath>
#include <random>
#include <vector>

#include "tvray/render/camera.hpp"
#include "tvray/render/renderer.hpp"
#include "tvray/volume/volume.hpp"

namespace tvray::test {

// `count` cameras (the list below, then random orbits up to >= 200): axis-parallel orthographic views whose pixel centres lie on
// cell planes and box faces, perspective views down the axes and diagonals
// (+-0 direction components, rays through cell corners), cameras inside the
// volume and in its empty interior, and random orbits.
inline std::vector<Camera> hard_cameras(const Volume& volume, int count, int pixels, std::mt19937& rng) {
  std::vector<Camera> cams;
  const VolumeBox box = volume_box(volume.dims, volume.spacing);
  const double ext = std::max({box.max[0], box.max[1], box.max[2]});
  const Vec3d axes[6] = {{1, 0, 0}, {-1, 0, 0}, {0, 1, 0}, {0, -1, 0}, {0, 0, 1}, {0, 0, -1}};
  for (const Vec3d& a : axes) {
    for (double scale : {ext * pixels / (pixels - 1.0), ext, 0.37 * ext}) {
      Camera c;
      c.eye = {3 * a[0], 3 * a[1], 3 * a[2]};
      c.up = a[2] != 0 ? Vec3d{0, 1, 0} : Vec3d{0, 0, 1};
      c.orthographic = true;
      c.parallel_scale = scale;
      cams.push_back(c);
    }
    Camera p;
    p.eye = {3 * a[0], 3 * a[1], 3 * a[2]};
    p.up = a[2] != 0 ? Vec3d{0, 1, 0} : Vec3d{0, 0, 1};
    cams.push_back(p);
  }
  for (double sx : {-1.0, 1.0})
    for (double sy : {-1.0, 1.0})
      for (double sz : {-1.0, 1.0}) {
        Camera c;
        c.eye = {2.5 * sx, 2.5 * sy, 2.5 * sz};
        cams.push_back(c);
        c.orthographic = true;
        c.parallel_scale = ext;
        cams.push_back(c);
      }
  std::uniform_real_distribution<double> u(-1, 1);
  for (int i = 0; i < 30; ++i) {  // inside the box, looking anywhere
    Camera c;
    c.eye = {0.9 * box.max[0] * u(rng), 0.9 * box.max[1] * u(rng), 0.9 * box.max[2] * u(rng)};
    if (i < 4) c.eye = {0.01 * i, -0.02 * i, 0.0};  // near the centre (the shell's empty inside)
    c.target = {c.eye[0] + u(rng), c.eye[1] + u(rng), c.eye[2] + u(rng)};
    c.fov_deg = 60;
    cams.push_back(c);
  }
  for (int i = 0; i < 10; ++i) {  // grazing: on a face plane, looking along it
    Camera c;
    const double zf = box.max[2];
    c.eye = {2.5, 0.3 * u(rng), i % 2 ? zf : -zf};
    c.target = {0, 0.3 * u(rng), c.eye[2]};
    c.fov_deg = 20;
    cams.push_back(c);
  }
  while (int(cams.size()) < count) {
    const double az = 180 * u(rng), el = 89 * u(rng);
    cams.push_back(Camera::orbit(az, el, 2.2 + 2 * std::fabs(u(rng)), 20 + 20 * std::fabs(u(rng)), cams.size() % 4 == 0));
  }
  cams.resize(size_t(count));
  return cams;
}

}  // namespace tvray::test
