/* Adaptive sampling (issue 25): where a ray may take a stride of several
 * lattice steps, one source of truth for the host (the pipeline and the
 * double-precision reference build the per-cell stride limits with it) and
 * the device (the compositing loop reads the limits, kernels/tvray_composite_loop.h).
 *
 * Thesis 4.5 doubled the ray stride while the scanned value stayed
 * identical and halved it when it changed; with a thin object inside a
 * region whose values look the same at both ends of a stride, that steps
 * over it (fig 5.12, lambda2). tvray's bounded mode takes a stride only
 * where the transfer function over the emptiness cells the stride crosses
 * (their [min, max], trilinear apron included, thesis 4.1) changes the
 * classified sample by at most a tolerance: whatever lies inside those
 * cells, every sample the stride skips looks like the one it composites.
 *
 * Float arithmetic (as tvray_classify.h, which it needs before it); the
 * limits are a classification, computed once and read by both precisions. */
#ifndef TVRAY_ADAPTIVE_H
#define TVRAY_ADAPTIVE_H

#ifndef TVRAY_ADAPTIVE_OFF
#define TVRAY_ADAPTIVE_OFF 0
#define TVRAY_ADAPTIVE_THESIS 1
#define TVRAY_ADAPTIVE_BOUNDED 2
#endif

/* What a smooth cell allows: the loop takes min(limit, max stride). */
#define TVRAY_STRIDE_UNLIMITED 64

/* The least and largest of a*b over a in [a0, a1], b in [b0, b1]. */
TVRAY_INLINE void tvray_product_range(float a0, float a1, float b0, float b1, TVRAY_PRIVATE float* lo,
                                      TVRAY_PRIVATE float* hi) {
  const float p0 = a0 * b0, p1 = a0 * b1, p2 = a1 * b0, p3 = a1 * b1;
  *lo = (float)fmin(fmin(p0, p1), fmin(p2, p3));
  *hi = (float)fmax(fmax(p0, p1), fmax(p2, p3));
}

/* The largest change, over TF coordinates u in [u0, u1], of a classified
 * sample: its density-scaled opacity a = clamp(alpha * density, 0, 1) and its
 * opacity-weighted colour a * rgb (what compositing adds). A lookup blends
 * two neighbouring entries linearly, so a and each colour channel stay
 * within the [min, max] of the entries tvray_tf_entry_range names; a * c then
 * stays within the products of those ranges' ends. Not tight, but safe. */
TVRAY_INLINE float tvray_tf_variation(const TVRAY_GLOBAL float* table, int n, float u0, float u1, float density) {
  int lo = 0, hi = 0;
  tvray_tf_entry_range(u0, u1, n, &lo, &hi);
  float mn[4] = {INFINITY, INFINITY, INFINITY, INFINITY}, mx[4] = {-INFINITY, -INFINITY, -INFINITY, -INFINITY};
  for (int i = lo; i <= hi; ++i) {
    const float e[4] = {table[4 * i + 0], table[4 * i + 1], table[4 * i + 2],
                        (float)fmin(fmax(table[4 * i + 3] * density, 0.0f), 1.0f)};
    for (int c = 0; c < 4; ++c) {
      mn[c] = (float)fmin(mn[c], e[c]);
      mx[c] = (float)fmax(mx[c], e[c]);
    }
  }
  float variation = mx[3] - mn[3];
  for (int c = 0; c < 3; ++c) {
    float plo = 0.0f, phi = 0.0f;
    tvray_product_range(mn[3], mx[3], mn[c], mx[c], &plo, &phi);
    variation = (float)fmax(variation, phi - plo);
  }
  return variation;
}

/* The stride limit of a cell whose voxels (with the trilinear apron) span
 * [mn, mx]: unlimited where the classified sample varies by at most half
 * the tolerance over them, else 1. Why half: the compositing loop takes a
 * stride only if every cell in the box of cells between the stride's first
 * and landing samples allows it (tvray_stride_allowed in
 * kernels/tvray_composite_loop.h). The segment between them lies in the
 * axis-aligned box of its ends, and cell indices grow with the coordinate,
 * so every sample the stride skips lies in one of those cells. Those cells'
 * value ranges overlap pairwise (neighbours share their apron voxels: the
 * box spans at most two cells per axis, see tvray_stride_cap), so, in one
 * dimension, they share a common value v (Helly); each sample is within
 * tolerance/2 of v's classification, so any two, the skipped ones and the
 * one composited, are within the tolerance of each other.
 * A cell of only NaN voxels (mn > mx) has no such common value: limit 1
 * (NaN samples are transparent, the landing sample might not be). NaN
 * voxels inside a cell are not in its range: not bounded (rare). */
TVRAY_INLINE int tvray_range_stride_limit(float mn, float mx, const TVRAY_GLOBAL float* table, int n, float origin,
                                          float to_tf, float density, float tolerance) {
  if (!(mn <= mx)) return 1;
  const float u0 = tvray_tf_coord(mn, origin, to_tf), u1 = tvray_tf_coord(mx, origin, to_tf);
  return tvray_tf_variation(table, n, u0, u1, density) <= 0.5f * tolerance ? TVRAY_STRIDE_UNLIMITED : 1;
}

/* The largest stride the bounded mode may take: the requested power of two,
 * halved until stride * step fits one cell edge (cell_edge: the shortest
 * world-space edge of a cell). Then a stride's cell box spans at most two
 * cells per axis: at most 8 limits to read, and neighbouring cells, whose
 * ranges overlap, as tvray_range_stride_limit's argument needs. At least 1. */
TVRAY_INLINE int tvray_stride_cap(int requested, float step, float cell_edge) {
  int s = requested < 1 ? 1 : requested;
  while (s > 1 && (float)s * step > cell_edge) s >>= 1;
  return s;
}

#endif /* TVRAY_ADAPTIVE_H */
