/* The 8-bit read-back of a frame (kernels/tvray_display.h): each pixel of
 * the premultiplied float image as three bytes over the background, what a
 * PNG holds, so a quarter of the bytes cross the bus and the host converts
 * nothing. `zero` is 0 at run time: xor-ing the product's bits with it keeps
 * any compiler from fusing the product into the sum. */
#pragma OPENCL FP_CONTRACT OFF
#include "tvray_display.h"

__kernel void display_rgb8(__global const float4* restrict image, __global uchar* restrict rgb, float r, float g,
                           float b, int zero, int pixels) {
  const int i = (int)get_global_id(0);
  if (i >= pixels) return;
  const float4 px = image[i];
  const float t = 1.0f - tvray_display_alpha(px.w);
  const float over_r = as_float(as_int(t * r) ^ zero);
  const float over_g = as_float(as_int(t * g) ^ zero);
  const float over_b = as_float(as_int(t * b) ^ zero);
  rgb[3 * i + 0] = tvray_display_byte(px.x, over_r);
  rgb[3 * i + 1] = tvray_display_byte(px.y, over_g);
  rgb[3 * i + 2] = tvray_display_byte(px.z, over_b);
}
