#pragma once
// What the device renderer and the reference renderer derive identically
// from (volume, camera, settings): one place, so they cannot drift apart.
#include "host/base/tf_coord_map.hpp"
#include "tvray/render/renderer.hpp"

namespace tvray {

struct RenderSetup {
  VolumeBox box;
  double voxels_per_unit[3];
  double step, opacity_exponent;
  TfCoordMap tf_coord;  // for raw voxel values; samplers that normalise use tf_coord.for_sampler(norm)
  int max_samples;
  CameraFrame frame;
  // Rays start on the plane ray_plane_distance ahead of the eye, centred at
  // ray_plane_centre: where the box's bounding sphere begins (or at the eye,
  // distance 0, where that is inside it), so that the float origins and t of a far
  // camera are as precise as the box's coordinates (kernels' tvray_camera_ray).
  Vec3d ray_plane_centre;
  double ray_plane_distance;
};

RenderSetup make_render_setup(const Dims& dims, const std::array<double, 3>& spacing, const Camera& camera,
                              const RenderSettings& settings);

}  // namespace tvray
