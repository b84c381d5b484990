#pragma once
// What the device renderer and the reference renderer derive identically
// from (volume, camera, settings): one place, so they cannot drift apart.
#include "tvray/renderer.hpp"

namespace tvray {

// A sampler value's transfer-function coordinate, u = (v - origin) * to_tf
// (kernels/tvray_render_math.h, tvray_tf_coord): the series' range [lo, hi]
// onto [0, 1], then the transfer offset and scale of thesis 5.4,
// u = ((v - lo) / (hi - lo) - tf_offset) * tf_scale, folded in double.
struct TfCoordMap {
  double origin = 0, to_tf = 1;
  // For a sampler that returns v / norm (read_imagef of unorm/snorm data).
  TfCoordMap for_sampler(double norm) const { return {origin / norm, to_tf * norm}; }
};
TfCoordMap tf_coord_map(const RenderSettings& settings);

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

// The OpenCL C type that holds voxels of `type` in a buffer: "uchar", ...
const char* cl_voxel_type(VoxelType type);

RenderSetup make_render_setup(const Dims& dims, const std::array<double, 3>& spacing, const Camera& camera,
                              const RenderSettings& settings);

}  // namespace tvray
