/* Adaptive sampling (issue 25): where a ray may take a stride of several
 * lattice steps, one source of truth for the host (the pipeline and the
 * double-precision reference build the per-cell stride limits with it) and
 * the device (the compositing loop reads the limits, kernels/tvray_composite_loop.h).
 *
 * Thesis 4.5 doubled the ray stride while the scanned value stayed
 * identical and halved it when it changed; with a thin object inside a
 * region whose values look the same at both ends of a stride, that steps
 * over it (fig 5.12, lambda2). tvray's bounded mode takes a stride only
 * where the transfer function over the emptiness cells around the ray
 * (their [min, max], trilinear apron included, thesis 4.1) changes the
 * classified sample by at most a tolerance: whatever lies inside such a
 * cell, every sample the stride skips looks like the one it composites.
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

/* The stride limit of a ray segment whose samples all see voxel values in
 * [mn, mx]: unlimited where the classified sample varies by at most
 * `tolerance` over them, else 1. No finite value (mn > mx: only NaN voxels,
 * which are transparent): unlimited. */
TVRAY_INLINE int tvray_range_stride_limit(float mn, float mx, const TVRAY_GLOBAL float* table, int n, float origin,
                                          float to_tf, float density, float tolerance) {
  if (!(mn <= mx)) return TVRAY_STRIDE_UNLIMITED;
  const float u0 = tvray_tf_coord(mn, origin, to_tf), u1 = tvray_tf_coord(mx, origin, to_tf);
  return tvray_tf_variation(table, n, u0, u1, density) <= tolerance ? TVRAY_STRIDE_UNLIMITED : 1;
}

/* The stride limit of cell (cx, cy, cz) of a grid of ncx x ncy x ncz: over the union of the
 * value ranges of c and its 26 neighbours (cell ranges overlap by the apron,
 * so the union is one interval). The compositing loop looks up only the cell
 * of a stride's first sample k: a stride s spans s * step along the ray, and
 * tvray_stride_cap keeps s * step at most one cell edge, so every sample
 * from k to k + s lies in c or a neighbour of c (in no axis can the segment
 * cross more than one cell boundary), whose values this union covers. */
TVRAY_INLINE int tvray_cell_stride_limit(const TVRAY_GLOBAL float* cell_min, const TVRAY_GLOBAL float* cell_max,
                                         int ncx, int ncy, int ncz, int cx, int cy, int cz,
                                         const TVRAY_GLOBAL float* table, int n,
                                         float origin, float to_tf, float density, float tolerance) {
  float mn = INFINITY, mx = -INFINITY;
  for (int dz = -1; dz <= 1; ++dz)
    for (int dy = -1; dy <= 1; ++dy)
      for (int dx = -1; dx <= 1; ++dx) {
        const int x = cx + dx, y = cy + dy, z = cz + dz;
        if (x < 0 || y < 0 || z < 0 || x >= ncx || y >= ncy || z >= ncz) continue;
        const size_t i = ((size_t)z * (size_t)ncy + (size_t)y) * (size_t)ncx + (size_t)x;
        if (!(cell_min[i] <= cell_max[i])) continue; /* only NaN voxels */
        mn = (float)fmin(mn, cell_min[i]);
        mx = (float)fmax(mx, cell_max[i]);
      }
  return tvray_range_stride_limit(mn, mx, table, n, origin, to_tf, density, tolerance);
}

/* The largest stride the bounded mode may take: the requested power of two,
 * halved until stride * step fits one cell edge (cell_edge: the shortest
 * world-space edge of a cell), the condition tvray_cell_stride_limit's
 * argument needs. At least 1. */
TVRAY_INLINE int tvray_stride_cap(int requested, float step, float cell_edge) {
  int s = requested < 1 ? 1 : requested;
  while (s > 1 && (float)s * step > cell_edge) s >>= 1;
  return s;
}

#endif /* TVRAY_ADAPTIVE_H */
