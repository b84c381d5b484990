/* Naive emission-absorption ray casting with early ray termination (thesis
 * 3.1, 5): every lattice sample inside the volume's box. The reference every
 * empty-space skipper must match bitwise. With -DTVRAY_ADAPTIVE the loop
 * takes strides (kernels/tvray_adaptive.h); stride_limits is the bounded
 * mode's per-cell limits (any buffer otherwise). */
#define TVRAY_REAL float
#include "tvray_render_params.h"
#include "tvray_band.h"
#include "tvray_render_math.h"
#include "tvray_shade.h"
#include "tvray_sampler.h"
#include "tvray_composite_loop.h"

__kernel void render_naive(const tvray_render_params p, TVRAY_VOLUME_PARAM, TVRAY_TF_SPACE const float* restrict tf,
                           __global float4* restrict image, __global uint* restrict samples_per_pixel,
                           __global uint* bound_hits, __global const uchar* restrict stride_limits) {
  int px = (int)get_global_id(0), py = tvray_band_row(&p); /* a launch is one band of the frame */
  if (px >= p.width || py >= p.height) return;

  tvray_shade s = tvray_shade_from_params(&p);
  s.stride_limits = stride_limits; /* read only with -DTVRAY_ADAPTIVE=2 */
  tvray_vec3 o, d;
  tvray_camera_ray(tvray_make_vec3(p.eye[0], p.eye[1], p.eye[2]), p.plane_distance,
                   tvray_make_vec3(p.forward[0], p.forward[1], p.forward[2]),
                   tvray_make_vec3(p.right[0], p.right[1], p.right[2]),
                   tvray_make_vec3(p.up[0], p.up[1], p.up[2]), p.orthographic, px, py, p.width, p.height, &o, &d);

  tvray_rgba acc = {0.0f, 0.0f, 0.0f, 0.0f};
  int samples = 0, k_next = 0;
  float t0, t1;
  if (tvray_intersect_box(o, d, s.box_min, tvray_make_vec3(p.box_max[0], p.box_max[1], p.box_max[2]), &t0, &t1)) {
    float t_entry = fmax(t0, 0.0f);
#ifdef TVRAY_PREINTEGRATED
    s.t_exit = t1;
#endif
    if (tvray_composite_interval(TVRAY_VOLUME_ARG, tf, &s, o, d, t_entry, t_entry, t1, &k_next, &acc, &samples) ==
        TVRAY_RAY_BOUND_HIT)
      atomic_inc(bound_hits);
  }
  image[py * p.width + px] = (float4)(acc.r, acc.g, acc.b, acc.a);
  samples_per_pixel[py * p.width + px] = (uint)samples;
}
