#pragma once
// What the device renderer and the reference renderer derive identically
// from (volume, camera, settings): one place, so they cannot drift apart.
#include "tvray/renderer.hpp"

namespace tvray {

struct RenderSetup {
  VolumeBox box;
  double voxels_per_unit[3];
  double step, opacity_exponent;
  double value_scale, value_offset;  // for raw voxel values; samplers that normalise scale further
  int max_samples;
  CameraFrame frame;
};

// Raw voxel value v -> normalised TF coordinate v * scale + offset, mapping
// the series' range [lo, hi] onto [0, 1] (a constant series maps to 0).
void value_mapping(const ValueRange& range, double& scale, double& offset);

// The OpenCL C type that holds voxels of `type` in a buffer: "uchar", ...
const char* cl_voxel_type(VoxelType type);

RenderSetup make_render_setup(const Dims& dims, const std::array<double, 3>& spacing, const Camera& camera,
                              const RenderSettings& settings);

}  // namespace tvray
