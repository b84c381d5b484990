/* The pre-integrated transfer function's table (kernels/tvray_preintegrate.h),
 * one entry per work-item: entry (front i, back j) at i * n + j, premultiplied
 * colour and opacity of a segment of one step. `prefix` holds the prefix sums
 * of the pieces of the table `tf` at the render's density (the host computes
 * them, tvray_preint_piece); exponent = step / opacity_unit. Built once per
 * transfer function, density and step (host/render/renderer.cpp). */
#define TVRAY_REAL float
#include "tvray_render_math.h"
#include "tvray_preintegrate.h"

__kernel void preintegrate_table(TVRAY_TF_SPACE const float* restrict tf, __global const float* restrict prefix,
                                 const int n, const float density, const float exponent,
                                 __global float4* restrict table) {
  const int j = (int)get_global_id(0), i = (int)get_global_id(1);
  if (i >= n || j >= n) return;
  const tvray_rgba e = tvray_preint_entry(tf, prefix, i, j, density, exponent);
  table[(size_t)i * (size_t)n + (size_t)j] = (float4)(e.r, e.g, e.b, e.a);
}
