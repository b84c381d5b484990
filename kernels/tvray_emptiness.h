/* Emptiness grid layout shared by the kernels and the host, thesis 4.1: cell
 * coordinates and the O(1) count of occupied cells in a cell box from the
 * 3-D summed table. How a cell is classified is kernels/tvray_classify.h. */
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
