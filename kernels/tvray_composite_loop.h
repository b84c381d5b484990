/* The one compositing loop: samples the fixed lattice inside [t_begin, t_end)
 * and blends front to back. The naive renderer calls it once per ray with the
 * whole box; empty-space skippers call it once per non-empty interval.
 *
 * The includer defines, before including:
 *   TVRAY_REAL (and tvray_render_math.h, tvray_shade.h), TVRAY_VOLUME_PARAM / TVRAY_VOLUME_ARG (the volume argument), and
 *   TVRAY_REAL tvray_sample(TVRAY_VOLUME_PARAM, const tvray_shade* s, tvray_vec3 voxel_coord)
 * which returns the trilinear sample (NaN where the stencil touches a NaN voxel).
 * kernels/tvray_sampler.h does this for the device, host/core/reference_renderer.cpp
 * for the double-precision reference. No include guard, as for tvray_render_math.h. */

/* Samples read together (see the loop): a tuning knob that the host sets per
 * device and kernel (host/core/renderer.cpp); the same image for any value >= 1. */
#ifndef TVRAY_SAMPLE_BATCH
#define TVRAY_SAMPLE_BATCH 1
#endif

enum { TVRAY_RAY_OPEN = 0, TVRAY_RAY_TERMINATED = 1, TVRAY_RAY_BOUND_HIT = 2 };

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
  /* Contiguous intervals resume at k_next without the division of
   * tvray_lattice_first; both give the first k >= k_next with t_k >= t_begin. */
  int k = *k_next;
  if (tvray_lattice_t(t_entry, s->step, k) < t_begin) {
    k = tvray_lattice_first(t_entry, s->step, t_begin);
    if (k < *k_next) k = *k_next;
  }
  for (;; k += TVRAY_SAMPLE_BATCH) {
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
    for (int j = 0; j < TVRAY_SAMPLE_BATCH; ++j) {
      TVRAY_REAL t = tvray_lattice_t(t_entry, s->step, k + j);
      in_interval = t < t_end ? j + 1 : in_interval;
      tvray_vec3 c = tvray_voxel_coord(tvray_madd(o, t, d), s->box_min, s->voxels_per_unit);
      value[j] = tvray_sample(TVRAY_VOLUME_ARG, s, c);
    }
    tvray_rgba col[TVRAY_SAMPLE_BATCH];
    for (int j = 0; j < TVRAY_SAMPLE_BATCH; ++j) {
      value[j] = tvray_tf_coord(value[j], s->value_scale, s->value_offset, s->tf_offset, s->tf_scale);
      col[j] = tvray_tf_lookup(tf, s->tf_size, value[j] == value[j] ? value[j] : (TVRAY_REAL)0);
    }
    for (int j = 0; j < TVRAY_SAMPLE_BATCH; ++j) {
      *k_next = k + j;
      if (j >= in_interval) return TVRAY_RAY_OPEN;
      if (*samples >= s->max_samples) return TVRAY_RAY_BOUND_HIT;
      ++*samples;
      *k_next = k + j + 1;
      if (!(value[j] == value[j])) continue; /* non-finite voxels are transparent */
      TVRAY_REAL alpha = tvray_correct_opacity(col[j].a, s->density, s->opacity_exponent);
      if (alpha > (TVRAY_REAL)0) {
        tvray_composite(acc, col[j], alpha);
        if (acc->a >= s->ert_threshold) return TVRAY_RAY_TERMINATED;
      }
    }
  }
}
