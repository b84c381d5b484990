/* Writes the padded layout (kernels/tvray_layout.h) of a linear volume: one
 * work-item per padded voxel, each border voxel a copy of the nearest edge
 * voxel. Build options: -DTVRAY_VOXEL_T=uchar|ushort|short|float. */
#include "tvray_layout.h"

#ifndef TVRAY_VOXEL_T
#error "define TVRAY_VOXEL_T (uchar, ushort, short or float)"
#endif

__kernel void pad_volume(__global const TVRAY_VOXEL_T* restrict linear, __global TVRAY_VOXEL_T* restrict padded,
                         int nx, int ny, int nz) {
  const int x = (int)get_global_id(0) - 1, y = (int)get_global_id(1) - 1, z = (int)get_global_id(2) - 1;
  if (x > nx || y > ny || z > nz) return;
  const size_t src = ((size_t)tvray_padded_source(z, nz) * (size_t)ny + (size_t)tvray_padded_source(y, ny)) *
                         (size_t)nx +
                     (size_t)tvray_padded_source(x, nx);
  padded[tvray_padded_offset(x, y, z, nx, ny)] = linear[src];
}
