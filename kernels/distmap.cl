/* Chebyshev distance map over the emptiness grid's occupancy (Deakin &
 * Knackstedt 2020), rebuilt per time step by three separable passes, one
 * launch each with one work-item per line (kernels/tvray_distmap.h has the
 * 1-D rules): distmap_x reads the occupancy and writes D_x into `out`,
 * distmap_y writes D_xy into a scratch buffer, distmap_z writes D back into
 * `out`. Every value is a uchar saturated at TVRAY_DM_SAT.
 *
 * Why three 1-D passes are exact for the L-infinity metric: with O the
 * occupied cells,
 *   D(p) = min_{q in O} max(|px-qx|, |py-qy|, |pz-qz|).
 * max(a, .) is monotone, so min_i max(a, b_i) = max(a, min_i b_i) (an empty
 * min being +inf). Grouping q by qz, then by qy within it:
 *   D(p) = min_qz max(|pz-qz|, min_qy max(|py-qy|, min_{qx: q in O} |px-qx|))
 * where the innermost min is D_x(px, qy, qz) (pass x), the middle one is
 *   D_xy(px, py, qz) = min_qy max(|py-qy|, D_x(px, qy, qz))   (pass y)
 * and the outer one is D(p) = min_qz max(|pz-qz|, D_xy(px, py, qz)) (pass z).
 *
 * Saturating each pass with C = TVRAY_DM_SAT is exact too: min(b, C) under
 * max(a, .) gives min(max(a, b), max(a, C)), so
 *   min_i max(a_i, min(b_i, C)) = min(min_i max(a_i, b_i), min_i max(a_i, C))
 * and the last term is C because a_i = |p - i| is 0 for i = p. By induction
 * over the passes the result is min(D, C), with every intermediate <= C. */
#include "tvray_distmap.h"

/* One work-item per row (y, z). */
__kernel void distmap_x(__global const uchar* occupied, __global uchar* out, int ncx, int ncy, int ncz) {
  const int y = (int)get_global_id(0), z = (int)get_global_id(1);
  if (y >= ncy || z >= ncz) return;
  const size_t row = ((size_t)z * (size_t)ncy + (size_t)y) * (size_t)ncx;
  tvray_dm_line_occupancy(occupied + row, out + row, 1, ncx);
}

/* One work-item per column (x, z); neighbouring work-items read neighbouring x. */
__kernel void distmap_y(__global const uchar* in, __global uchar* out, int ncx, int ncy, int ncz) {
  const int x = (int)get_global_id(0), z = (int)get_global_id(1);
  if (x >= ncx || z >= ncz) return;
  const size_t base = (size_t)z * (size_t)ncy * (size_t)ncx + (size_t)x;
  tvray_dm_line(in + base, out + base, (size_t)ncx, ncy);
}

/* One work-item per pillar (x, y). */
__kernel void distmap_z(__global const uchar* in, __global uchar* out, int ncx, int ncy, int ncz) {
  const int x = (int)get_global_id(0), y = (int)get_global_id(1);
  if (x >= ncx || y >= ncy) return;
  const size_t base = (size_t)y * (size_t)ncx + (size_t)x;
  tvray_dm_line(in + base, out + base, (size_t)ncx * (size_t)ncy, ncz);
}
