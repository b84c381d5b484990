/* What a PNG pixel is: the premultiplied colour over the background, each
 * channel clamped to [0, 1] and rounded to 8 bits, half away from zero; a NaN
 * colour shows the background, a NaN alpha counts as transparent. The host's
 * PNG writer (host/io/image_io.cpp) and the device's 8-bit read-back
 * (kernels/display.cl) share these, so a PNG holds the same bytes either way.
 * The caller computes `over` = (1 - alpha) * background itself and passes it
 * in: a compiler that fuses that product into the sum (an FMA, which OpenCL
 * C allows and NVIDIA's compiler does across statements) would round once
 * where the host rounds twice. */
#ifndef TVRAY_DISPLAY_H
#define TVRAY_DISPLAY_H

#include "tvray_compat.h"

#ifdef __OPENCL_VERSION__
#define TVRAY_ROUND_HALF_AWAY(x) round(x)
#else
#define TVRAY_ROUND_HALF_AWAY(x) roundf(x)
#endif

TVRAY_INLINE float tvray_display_alpha(float a) {
  if (!(a >= 0.0f)) a = 0.0f; /* NaN counts as transparent */
  if (a > 1.0f) a = 1.0f;
  return a;
}

TVRAY_INLINE tvray_u8 tvray_display_byte(float colour, float over) {
  const float c = colour != colour ? 0.0f : colour; /* a NaN sample shows the background */
  float v = c + over;
  if (!(v > 0.0f)) v = 0.0f;
  if (v > 1.0f) v = 1.0f;
  return (tvray_u8)TVRAY_ROUND_HALF_AWAY(v * 255.0f);
}

#endif
