/* Writes sizeof/offsetof of the shared structs as the device compiler lays
 * them out; tests/test_render.cpp compares them with the host compiler's. */
#include "tvray_render_params.h"
#include "tvray_skip_params.h"

#define TVRAY_OFFSET(type, field) ((uint)(size_t)&(((type*)0)->field))

__kernel void layout_probe(__global uint* out) {
  out[0] = (uint)sizeof(tvray_render_params);
  out[1] = TVRAY_OFFSET(tvray_render_params, eye);
  out[2] = TVRAY_OFFSET(tvray_render_params, forward);
  out[3] = TVRAY_OFFSET(tvray_render_params, box_min);
  out[4] = TVRAY_OFFSET(tvray_render_params, voxels_per_unit);
  out[5] = TVRAY_OFFSET(tvray_render_params, step);
  out[6] = TVRAY_OFFSET(tvray_render_params, value_to_tf);
  out[7] = TVRAY_OFFSET(tvray_render_params, dims);
  out[8] = TVRAY_OFFSET(tvray_render_params, width);
  out[9] = TVRAY_OFFSET(tvray_render_params, max_samples);
  out[10] = TVRAY_OFFSET(tvray_render_params, band_group);
  out[11] = TVRAY_OFFSET(tvray_render_params, plane_distance);
  out[12] = TVRAY_OFFSET(tvray_render_params, ambient);
  out[13] = TVRAY_OFFSET(tvray_render_params, specular_power);
  out[14] = (uint)sizeof(tvray_skip_params);
  out[15] = TVRAY_OFFSET(tvray_skip_params, cells);
  out[16] = TVRAY_OFFSET(tvray_skip_params, mixed_dda);
}
