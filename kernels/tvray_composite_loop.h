/* The one compositing loop: samples the fixed lattice inside [t_begin, t_end)
 * and blends front to back. The naive renderer calls it once per ray with the
 * whole box; empty-space skippers call it once per non-empty interval.
 *
 * The includer defines, before including:
 *   TVRAY_REAL (and tvray_render_math.h, tvray_shade.h), TVRAY_VOLUME_PARAM / TVRAY_VOLUME_ARG (the volume argument), and
 *   TVRAY_REAL tvray_sample(TVRAY_VOLUME_PARAM, const tvray_shade* s, tvray_vec3 voxel_coord)
 * which returns the trilinear sample (NaN where the stencil touches a NaN voxel).
 * With -DTVRAY_LIGHTING, samples that show are shaded (tvray_lighting.h).
 * kernels/tvray_sampler.h does this for the device, host/core/reference_renderer.cpp
 * for the double-precision reference. No include guard, as for tvray_render_math.h. */

/* Samples read together (see the loop): a tuning knob that the host sets per
 * device and kernel (host/core/renderer.cpp); the same image for any value >= 1. */
#ifndef TVRAY_SAMPLE_BATCH
#define TVRAY_SAMPLE_BATCH 1
#endif

enum { TVRAY_RAY_OPEN = 0, TVRAY_RAY_TERMINATED = 1, TVRAY_RAY_BOUND_HIT = 2 };

/* The value sampled at lattice index k of the ray o + t d (entered at t_entry). */
TVRAY_INLINE TVRAY_REAL tvray_lattice_value(TVRAY_VOLUME_PARAM, const TVRAY_PRIVATE tvray_shade* s, tvray_vec3 o,
                                            tvray_vec3 d, TVRAY_REAL t_entry, int k) {
  TVRAY_REAL t = tvray_lattice_t(t_entry, s->step, k);
  return tvray_sample(TVRAY_VOLUME_ARG, s, tvray_voxel_coord(tvray_madd(o, t, d), s->box_min, s->voxels_per_unit));
}

#ifdef TVRAY_LIGHTING
#include "tvray_lighting.h"

/* The voxel coordinate of lattice sample k, as tvray_lattice_value samples it. */
TVRAY_INLINE tvray_vec3 tvray_lattice_voxel(const TVRAY_PRIVATE tvray_shade* s, tvray_vec3 o, tvray_vec3 d,
                                            TVRAY_REAL t_entry, int k) {
  return tvray_voxel_coord(tvray_madd(o, tvray_lattice_t(t_entry, s->step, k), d), s->box_min, s->voxels_per_unit);
}
#endif

/* The transfer function's colour of a sampled value, which becomes its table
 * coordinate (NaN stays NaN: tvray_blend_sample skips it). */
TVRAY_INLINE tvray_rgba tvray_sample_colour(const TVRAY_TF_SPACE float* tf, const TVRAY_PRIVATE tvray_shade* s,
                                            TVRAY_PRIVATE TVRAY_REAL* value) {
  *value = tvray_tf_coord(*value, s->value_origin, s->value_to_tf);
  return tvray_tf_lookup(tf, s->tf_size, *value == *value ? *value : (TVRAY_REAL)0);
}

/* Counts one sample (value as tvray_sample_colour left it, colour col) and
 * blends it front to back into acc. Returns TVRAY_RAY_BOUND_HIT, without
 * counting it, if the per-ray sample bound stops the ray first, and
 * TVRAY_RAY_TERMINATED once the opacity reaches the early-termination
 * threshold. */
TVRAY_INLINE int tvray_blend_sample(const TVRAY_PRIVATE tvray_shade* s, TVRAY_REAL value, tvray_rgba col,
                                    TVRAY_PRIVATE tvray_rgba* acc, TVRAY_PRIVATE int* samples) {
  if (*samples >= s->max_samples) return TVRAY_RAY_BOUND_HIT;
  ++*samples;
  if (!(value == value)) return TVRAY_RAY_OPEN; /* non-finite voxels are transparent */
  TVRAY_REAL alpha = tvray_correct_opacity(col.a, s->density, s->opacity_exponent);
  if (alpha > (TVRAY_REAL)0) {
    tvray_composite(acc, col, alpha);
    if (acc->a >= s->ert_threshold) return TVRAY_RAY_TERMINATED;
  }
  return TVRAY_RAY_OPEN;
}

/* The first lattice index k >= k_next with t_k >= t_begin. Contiguous
 * intervals resume at k_next without the division of tvray_lattice_first. */
TVRAY_INLINE int tvray_interval_first(TVRAY_REAL t_entry, TVRAY_REAL step, TVRAY_REAL t_begin, int k_next) {
  if (!(tvray_lattice_t(t_entry, step, k_next) < t_begin)) return k_next;
  const int k = tvray_lattice_first(t_entry, step, t_begin);
  return k < k_next ? k_next : k;
}

/* The batches tvray_composite_interval reads for the n samples it composites
 * in one call: every batch it reads composites at least its first sample
 * (unless the per-ray sample bound stops the ray), so a ray's chain of
 * dependent batch reads is the sum of this over its intervals. */
TVRAY_INLINE int tvray_interval_reads(int n) { return tvray_batch_reads(n, TVRAY_SAMPLE_BATCH); }

/* Composites lattice samples k >= *k_next with t_begin <= t_k < t_end and
 * leaves *k_next at the first sample not taken. Keeping k across calls means
 * a skipper may widen its intervals by a safety margin (a sample that lies in
 * empty space has alpha 0 and changes nothing) without ever compositing one
 * sample twice, so its image stays bitwise identical to the naive one.
 * Returns TVRAY_RAY_TERMINATED once the opacity reaches the early-termination
 * threshold, TVRAY_RAY_BOUND_HIT if the per-ray sample bound stops it
 * (counted by the caller), else TVRAY_RAY_OPEN. */
TVRAY_INLINE int tvray_composite_interval(TVRAY_VOLUME_PARAM, const TVRAY_TF_SPACE float* tf,
                                          const TVRAY_PRIVATE tvray_shade* s, tvray_vec3 o, tvray_vec3 d,
                                          TVRAY_REAL t_entry, TVRAY_REAL t_begin, TVRAY_REAL t_end,
                                          TVRAY_PRIVATE int* k_next, TVRAY_PRIVATE tvray_rgba* acc,
                                          TVRAY_PRIVATE int* samples) {
  for (int k = tvray_interval_first(t_entry, s->step, t_begin, *k_next);; k += TVRAY_SAMPLE_BATCH) {
    /* A batch of samples is read, then looked up in the transfer function,
     * before any is composited: reads that do not depend on each other and
     * sit in one branch-free block let a GPU overlap their latencies, so a
     * ray's chain of dependent reads, which bounds the longest ray and with
     * it a skipper's render time, gets shorter (README.md, "The longest ray").
     * Samples read past t_end or past the termination point are never
     * composited or counted; the sampler clamps their coordinates to the
     * volume and the lookup its index. */
    *k_next = k;
    if (!(tvray_lattice_t(t_entry, s->step, k) < t_end)) return TVRAY_RAY_OPEN; /* no read wasted on a whole batch */
    TVRAY_REAL value[TVRAY_SAMPLE_BATCH];
    int in_interval = 0;
    TVRAY_UNROLL
    for (int j = 0; j < TVRAY_SAMPLE_BATCH; ++j) {
      in_interval = tvray_lattice_t(t_entry, s->step, k + j) < t_end ? j + 1 : in_interval;
      value[j] = tvray_lattice_value(TVRAY_VOLUME_ARG, s, o, d, t_entry, k + j);
    }
    tvray_rgba col[TVRAY_SAMPLE_BATCH];
    TVRAY_UNROLL
    for (int j = 0; j < TVRAY_SAMPLE_BATCH; ++j) col[j] = tvray_sample_colour(tf, s, &value[j]);
    TVRAY_UNROLL
    for (int j = 0; j < TVRAY_SAMPLE_BATCH; ++j) {
      *k_next = k + j;
      if (j >= in_interval) return TVRAY_RAY_OPEN;
#ifdef TVRAY_LIGHTING
      /* Only samples that show are lit: empty ones cost nothing extra, and
       * opacity, hence emptiness, is unchanged. */
      if (tvray_lighting_on(s) && col[j].a > (TVRAY_REAL)0 && value[j] == value[j])
        col[j] = tvray_lit_colour(TVRAY_VOLUME_ARG, s, tvray_lattice_voxel(s, o, d, t_entry, k + j), d, col[j]);
#endif
      const int status = tvray_blend_sample(s, value[j], col[j], acc, samples);
      if (status == TVRAY_RAY_BOUND_HIT) return status;
      *k_next = k + j + 1;
      if (status == TVRAY_RAY_TERMINATED) return status;
    }
  }
}
