/* The device sampler: one interface, two paths, chosen at program build time.
 *   TVRAY_SAMPLER_IMAGE:  image3d_t with a linear, clamp-to-edge sampler in
 *                         unnormalised coordinates (voxel centres at i + 0.5,
 *                         as OpenCL's linear filter defines them).
 *   otherwise (buffer):   manual trilinear reads from a buffer of TVRAY_VOXEL_T
 *                         (uchar, ushort, short or float), the data kept at its
 *                         own width, linear, (TVRAY_BRICKED) in 8^3 bricks or
 *                         (TVRAY_PADDED) inside a one-voxel border.
 *                         Faster than images on PoCL (measured).
 * Both return the raw sampler value; value_scale/value_offset in the shade map
 * it to the transfer function's range (the image path returns unorm/snorm
 * values for integer data). */
#ifdef TVRAY_SAMPLER_IMAGE

#define TVRAY_VOLUME_PARAM __read_only image3d_t volume
#define TVRAY_VOLUME_ARG volume

__constant sampler_t tvray_linear_sampler = CLK_NORMALIZED_COORDS_FALSE | CLK_ADDRESS_CLAMP_TO_EDGE | CLK_FILTER_LINEAR;

TVRAY_INLINE float tvray_sample(TVRAY_VOLUME_PARAM, const __private tvray_shade* s, tvray_vec3 c) {
  return read_imagef(volume, tvray_linear_sampler, (float4)(c.x, c.y, c.z, 0.0f)).x;
}

#else

#ifndef TVRAY_VOXEL_T
#error "define TVRAY_VOXEL_T (uchar, ushort, short or float) for the buffer sampler"
#endif
/* Voxel offsets in 32 bits on CPUs where the volume (padded: with its border)
 * has fewer than 2^32 voxels (the host sets TVRAY_VOXEL_INDEX32): PoCL's
 * vectorised 64-bit index products were a large part of every sample
 * (docs/performance.md). */
#ifdef TVRAY_VOXEL_INDEX32
typedef uint tvray_voxel_index;
#define TVRAY_PADDED_INDEX uint
#else
typedef size_t tvray_voxel_index;
#endif
#include "tvray_layout.h"
/* 1 for float voxels, whose neighbours may differ by more than FLT_MAX
 * (tvray_trilerp); the host sets it with TVRAY_VOXEL_T=float. */
#ifndef TVRAY_FLOAT_VOXELS
#define TVRAY_FLOAT_VOXELS 0
#endif
#define TVRAY_VOLUME_PARAM __global const TVRAY_VOXEL_T* restrict volume
#define TVRAY_VOLUME_ARG volume

#ifdef TVRAY_PADDED
/* The padded layout (tvray_layout.h): the coordinate is clamped instead of
 * the two indices, and the stencil is read at fixed offsets from one base.
 * The value is the clamped linear layout's bit for bit: outside [1/2, n - 1/2]
 * an axis's two stencil voxels there are the same edge voxel, and
 * lerp(a, a, w) = a for any w. Float voxels clamp to the box [0, n], so the
 * stencil may start in the border (lower index -1 or upper index n, copies
 * of the edge). Integer voxels clamp to [1/2, n - 1/2]: then c - 1/2 >= 0 and
 * truncation is floor (no compare); at the lower clamp the weight is 0 and
 * lerp(a, b, 0) = a + 0 (b - a) = a exactly because b - a is finite, which
 * float voxels (inf, NaN) do not promise; at the upper clamp the weight is 0
 * on the border copy. tests/test_render.cpp checks all layouts bitwise. */
TVRAY_INLINE float tvray_sample(TVRAY_VOLUME_PARAM, const __private tvray_shade* s, tvray_vec3 c) {
  int x0, y0, z0;
  float wx, wy, wz;
#if TVRAY_FLOAT_VOXELS
  tvray_stencil_axis(fmin(fmax(c.x, 0.0f), (float)s->nx), &x0, &wx);
  tvray_stencil_axis(fmin(fmax(c.y, 0.0f), (float)s->ny), &y0, &wy);
  tvray_stencil_axis(fmin(fmax(c.z, 0.0f), (float)s->nz), &z0, &wz);
#else
  const float fx = fmin(fmax(c.x, 0.5f), (float)s->nx - 0.5f) - 0.5f;
  const float fy = fmin(fmax(c.y, 0.5f), (float)s->ny - 0.5f) - 0.5f;
  const float fz = fmin(fmax(c.z, 0.5f), (float)s->nz - 0.5f) - 0.5f;
  x0 = (int)fx, y0 = (int)fy, z0 = (int)fz;
  wx = fx - (float)x0, wy = fy - (float)y0, wz = fz - (float)z0;
#endif
  const tvray_voxel_index sy = (tvray_voxel_index)(s->nx + 2),
                          sz = (tvray_voxel_index)(s->nx + 2) * (tvray_voxel_index)(s->ny + 2);
  __global const TVRAY_VOXEL_T* p = volume + tvray_padded_offset(x0, y0, z0, s->nx, s->ny);
  float v[8];
  v[0] = (float)p[0];
  v[1] = (float)p[1];
  v[2] = (float)p[sy];
  v[3] = (float)p[sy + 1];
  v[4] = (float)p[sz];
  v[5] = (float)p[sz + 1];
  v[6] = (float)p[sy + sz];
  v[7] = (float)p[sy + sz + 1];
  return tvray_trilerp(v, wx, wy, wz, TVRAY_FLOAT_VOXELS);
}

#if !TVRAY_FLOAT_VOXELS && defined(TVRAY_VOXEL_INDEX32)
/* Four samples at once, lane j the coordinate (cx.j, cy.j, cz.j): the
 * padded integer path of tvray_sample lane by lane (the same clamps,
 * truncation and lerps, each lane correctly rounded as the scalar ops are),
 * so every lane is tvray_sample's value bit for bit. The compositing loop
 * reads its batch of four samples through it (TVRAY_VECTOR_SAMPLES,
 * tvray_composite_loop.h): PoCL runs the coordinate and blend arithmetic on
 * 4-wide registers, the 32 reads stay scalar. */
#define TVRAY_HAVE_SAMPLE4 1
#define TVRAY_VOXEL2_T_(t) t##2
#define TVRAY_VOXEL2_T__(t) TVRAY_VOXEL2_T_(t)
#define TVRAY_VOXEL2_T TVRAY_VOXEL2_T__(TVRAY_VOXEL_T)
/* Where tvray_sample4 reads: the padded offsets of the four stencils' first
 * voxels and the trilinear weights. */
typedef struct tvray_stencils4 {
  uint4 off;
  float4 wx, wy, wz;
} tvray_stencils4;

TVRAY_INLINE tvray_stencils4 tvray_locate_stencils4(const __private tvray_shade* s, float4 cx, float4 cy, float4 cz) {
  const float4 fx = fmin(fmax(cx, 0.5f), (float)s->nx - 0.5f) - 0.5f;
  const float4 fy = fmin(fmax(cy, 0.5f), (float)s->ny - 0.5f) - 0.5f;
  const float4 fz = fmin(fmax(cz, 0.5f), (float)s->nz - 0.5f) - 0.5f;
  const int4 x0 = convert_int4_rtz(fx), y0 = convert_int4_rtz(fy), z0 = convert_int4_rtz(fz);
  tvray_stencils4 st;
  st.wx = fx - convert_float4(x0);
  st.wy = fy - convert_float4(y0);
  st.wz = fz - convert_float4(z0);
  st.off = (convert_uint4(z0 + 1) * (uint)(s->ny + 2) + convert_uint4(y0 + 1)) * (uint)(s->nx + 2) +
           convert_uint4(x0 + 1);
  return st;
}

TVRAY_INLINE float4 tvray_read_stencils4(TVRAY_VOLUME_PARAM, const __private tvray_shade* s, tvray_stencils4 st) {
  const tvray_voxel_index sy = (tvray_voxel_index)(s->nx + 2),
                          sz = (tvray_voxel_index)(s->nx + 2) * (tvray_voxel_index)(s->ny + 2);
#define TVRAY_STENCIL4_(lane)                                                                          \
  do {                                                                                                 \
    __global const TVRAY_VOXEL_T* q = volume + st.off.lane;                                            \
    const TVRAY_VOXEL2_T r00 = vload2(0, q), r10 = vload2(0, q + sy), r01 = vload2(0, q + sz),          \
                         r11 = vload2(0, q + sy + sz);                                                 \
    v000.lane = (float)r00.x, v100.lane = (float)r00.y, v010.lane = (float)r10.x;                      \
    v110.lane = (float)r10.y, v001.lane = (float)r01.x, v101.lane = (float)r01.y;                      \
    v011.lane = (float)r11.x, v111.lane = (float)r11.y;                                                \
  } while (0)
  float4 v000, v100, v010, v110, v001, v101, v011, v111;
  TVRAY_STENCIL4_(s0);
  TVRAY_STENCIL4_(s1);
  TVRAY_STENCIL4_(s2);
  TVRAY_STENCIL4_(s3);
#undef TVRAY_STENCIL4_
  /* tvray_trilerp's blends in its order; a + w (b - a) is tvray_lerp's one expression */
#define TVRAY_LERP4_(a, b, w) ((a) + (w) * ((b) - (a)))
  const float4 b0 = TVRAY_LERP4_(TVRAY_LERP4_(v000, v100, st.wx), TVRAY_LERP4_(v010, v110, st.wx), st.wy);
  const float4 b1 = TVRAY_LERP4_(TVRAY_LERP4_(v001, v101, st.wx), TVRAY_LERP4_(v011, v111, st.wx), st.wy);
  return TVRAY_LERP4_(b0, b1, st.wz);
#undef TVRAY_LERP4_
}

TVRAY_INLINE float4 tvray_sample4(TVRAY_VOLUME_PARAM, const __private tvray_shade* s, float4 cx, float4 cy,
                                  float4 cz) {
  return tvray_read_stencils4(TVRAY_VOLUME_ARG, s, tvray_locate_stencils4(s, cx, cy, cz));
}
#endif
#else
TVRAY_INLINE float tvray_sample(TVRAY_VOLUME_PARAM, const __private tvray_shade* s, tvray_vec3 c) {
  int x0, x1, y0, y1, z0, z1;
  float wx, wy, wz;
  tvray_trilinear_axis(c.x, s->nx, &x0, &x1, &wx);
  tvray_trilinear_axis(c.y, s->ny, &y0, &y1, &wy);
  tvray_trilinear_axis(c.z, s->nz, &z0, &z1, &wz);
  float v[8];
#ifdef TVRAY_BRICKED
  const int bx = (s->nx + 7) >> 3, by = (s->ny + 7) >> 3;
  v[0] = (float)volume[tvray_bricked_offset(x0, y0, z0, bx, by)];
  v[1] = (float)volume[tvray_bricked_offset(x1, y0, z0, bx, by)];
  v[2] = (float)volume[tvray_bricked_offset(x0, y1, z0, bx, by)];
  v[3] = (float)volume[tvray_bricked_offset(x1, y1, z0, bx, by)];
  v[4] = (float)volume[tvray_bricked_offset(x0, y0, z1, bx, by)];
  v[5] = (float)volume[tvray_bricked_offset(x1, y0, z1, bx, by)];
  v[6] = (float)volume[tvray_bricked_offset(x0, y1, z1, bx, by)];
  v[7] = (float)volume[tvray_bricked_offset(x1, y1, z1, bx, by)];
#else
  const tvray_voxel_index sy = (tvray_voxel_index)s->nx, sz = (tvray_voxel_index)s->nx * (tvray_voxel_index)s->ny;
  const tvray_voxel_index r00 = (tvray_voxel_index)y0 * sy + (tvray_voxel_index)z0 * sz,
                          r10 = (tvray_voxel_index)y1 * sy + (tvray_voxel_index)z0 * sz,
                          r01 = (tvray_voxel_index)y0 * sy + (tvray_voxel_index)z1 * sz,
                          r11 = (tvray_voxel_index)y1 * sy + (tvray_voxel_index)z1 * sz;
  v[0] = (float)volume[r00 + x0];
  v[1] = (float)volume[r00 + x1];
  v[2] = (float)volume[r10 + x0];
  v[3] = (float)volume[r10 + x1];
  v[4] = (float)volume[r01 + x0];
  v[5] = (float)volume[r01 + x1];
  v[6] = (float)volume[r11 + x0];
  v[7] = (float)volume[r11 + x1];
#endif
  return tvray_trilerp(v, wx, wy, wz, TVRAY_FLOAT_VOXELS);
}
#endif /* TVRAY_PADDED */

#endif
