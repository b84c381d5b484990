#include "host/render/render_setup.hpp"

#include <algorithm>
#include <climits>
#include <cmath>

#include "tvray/base/error.hpp"

namespace tvray {

VolumeBox volume_box(const Dims& dims, const std::array<double, 3>& spacing) {
  const double ext[3] = {dims.x * spacing[0], dims.y * spacing[1], dims.z * spacing[2]};
  const double longest = std::max({ext[0], ext[1], ext[2]});
  VolumeBox box;
  for (int a = 0; a < 3; ++a) {
    box.max[a] = ext[a] / longest;
    box.min[a] = -box.max[a];
  }
  return box;
}

double default_step(const Dims& dims) {
  // Thesis section 5: data_range / (5 x data_points_per_axis), range = 2.
  return 2.0 / (5.0 * double(std::max({dims.x, dims.y, dims.z})));
}

RenderSetup make_render_setup(const Dims& dims, const std::array<double, 3>& spacing, const Camera& camera,
                              const RenderSettings& settings) {
  if (settings.width <= 0 || settings.height <= 0) throw Error("image size must be positive");
  if (!(settings.step >= 0) || !(settings.opacity_unit >= 0)) throw Error("the step and the opacity unit must be >= 0");
  RenderSetup s;
  s.box = volume_box(dims, spacing);
  const uint32_t n[3] = {dims.x, dims.y, dims.z};
  for (int a = 0; a < 3; ++a) s.voxels_per_unit[a] = n[a] / (s.box.max[a] - s.box.min[a]);
  s.step = settings.step > 0 ? settings.step : default_step(dims);
  const double unit = settings.opacity_unit > 0 ? settings.opacity_unit : default_step(dims);
  s.opacity_exponent = s.step / unit;
  s.tf_coord = tf_coord_map(settings);
  double diag = 0;
  for (int a = 0; a < 3; ++a) diag += std::pow(s.box.max[a] - s.box.min[a], 2);
  // Saturated in double: a tiny step would overflow the int (a negative bound
  // stops every ray before its first sample).
  s.max_samples = settings.max_samples > 0
                      ? settings.max_samples
                      : int(std::min(std::ceil(std::sqrt(diag) / s.step) + 2, double(INT_MAX)));
  s.frame = camera_frame(camera, settings.width, settings.height);
  // Every point of the box (centred at 0) lies at least this far ahead of the
  // eye along forward: an eye 1e4 box diagonals away has an ulp of 0.004
  // world units, 0.05 voxel, which the samples would inherit.
  const double box_ahead = -(s.frame.eye[0] * s.frame.forward[0] + s.frame.eye[1] * s.frame.forward[1] +
                             s.frame.eye[2] * s.frame.forward[2]) -
                           std::sqrt(diag) / 2;
  s.ray_plane_distance = std::max(0.0, box_ahead);
  for (int a = 0; a < 3; ++a) s.ray_plane_centre[a] = s.frame.eye[a] + s.ray_plane_distance * s.frame.forward[a];
  return s;
}

}  // namespace tvray
