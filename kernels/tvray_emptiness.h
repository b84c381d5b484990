/* Emptiness grid rules shared by kernels/emptiness.cl and the host
 * (TransferFunction::max_alpha, EmptinessGrid, tests), thesis 4.1:
 *   - which table entries a linear TF lookup over [u0, u1] can blend,
 *   - the O(1) count of occupied cells in a cell box from the 3-D summed table.
 * Float arithmetic on purpose (explicit casts), so that C, C++ and OpenCL C
 * compute the same indices as tvray_tf_lookup with TVRAY_REAL = float. */
#ifndef TVRAY_EMPTINESS_H
#define TVRAY_EMPTINESS_H
#include "tvray_compat.h"

/* Cell coordinates or cell-grid dims (ints, no vector types: shared layout). */
typedef struct tvray_cell3 {
  tvray_i32 x, y, z;
} tvray_cell3;

TVRAY_INLINE tvray_cell3 tvray_make_cell3(tvray_i32 x, tvray_i32 y, tvray_i32 z) {
  tvray_cell3 c;
  c.x = x;
  c.y = y;
  c.z = z;
  return c;
}

/* The lower table entry tvray_tf_lookup reads for u (NaN reads entry 0). */
TVRAY_INLINE int tvray_tf_entry(float u, int n) {
  float c = (float)fmin(fmax(u, 0.0f), 1.0f);
  float x = c * (float)(n - 1);
  return (int)floor(x);
}

/* Entries [*lo, *hi] a lookup of any u in [u0, u1] (either order) may blend:
 * floor(x0) .. floor(x1) + 1. NaN bounds say nothing, so the whole table. */
TVRAY_INLINE void tvray_tf_entry_range(float u0, float u1, int n, TVRAY_PRIVATE int* lo, TVRAY_PRIVATE int* hi) {
  if (!(u0 == u0) || !(u1 == u1)) {
    *lo = 0;
    *hi = n - 1;
    return;
  }
  if (u0 > u1) {
    float t = u0;
    u0 = u1;
    u1 = t;
  }
  *lo = tvray_tf_entry(u0, n);
  int h = tvray_tf_entry(u1, n) + 1;
  *hi = h < n - 1 ? h : n - 1;
}

/* Inclusive summed table S over a grid of dims d, x fastest; terms outside
 * the grid (an index of -1) are 0. */
TVRAY_INLINE tvray_u32 tvray_summed_at(const TVRAY_GLOBAL tvray_u32* table, tvray_cell3 d, int x, int y, int z) {
  if (x < 0 || y < 0 || z < 0) return 0u;
  return table[((size_t)z * (size_t)d.y + (size_t)y) * (size_t)d.x + (size_t)x];
}

/* Occupied cells in the half-open cell box [a, b), by inclusion-exclusion
 * over the 8 corners. Unsigned wrap-around cancels, so the result is exact
 * whenever the true count fits 32 bits. The box is clipped to the grid; an
 * empty box counts 0. */
TVRAY_INLINE tvray_u32 tvray_count_occupied(const TVRAY_GLOBAL tvray_u32* table, tvray_cell3 d, tvray_cell3 a,
                                            tvray_cell3 b) {
  int ax = a.x < 0 ? 0 : a.x, ay = a.y < 0 ? 0 : a.y, az = a.z < 0 ? 0 : a.z;
  int bx = b.x > d.x ? d.x : b.x, by = b.y > d.y ? d.y : b.y, bz = b.z > d.z ? d.z : b.z;
  if (ax >= bx || ay >= by || az >= bz) return 0u;
  int x0 = ax - 1, y0 = ay - 1, z0 = az - 1, x1 = bx - 1, y1 = by - 1, z1 = bz - 1;
  tvray_u32 s = tvray_summed_at(table, d, x1, y1, z1);
  s -= tvray_summed_at(table, d, x0, y1, z1);
  s -= tvray_summed_at(table, d, x1, y0, z1);
  s -= tvray_summed_at(table, d, x1, y1, z0);
  s += tvray_summed_at(table, d, x0, y0, z1);
  s += tvray_summed_at(table, d, x0, y1, z0);
  s += tvray_summed_at(table, d, x1, y0, z0);
  s -= tvray_summed_at(table, d, x0, y0, z0);
  return s;
}

#endif /* TVRAY_EMPTINESS_H */
