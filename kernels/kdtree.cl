/* The kd-tree of thesis 4.2, built top-down one depth per launch (listings
 * 4.1/4.2; kernels/kdtree.h has the layout and the rules). The host keeps a
 * list of the live nodes of the current depth (undecided: slot and box),
 * launches construct_depth over exactly those, reads back next_count (4
 * bytes) and launches the next depth over the children appended to `next`.
 * Build options: -DTVRAY_KD_SLAB_SCAN selects the thesis's cell scan
 * (occupied is read), else the summed-table search (summed is read). */
#include "kdtree.h"

/* One work-item per live node (the global size may be rounded up): decides
 * the node (a leaf code or a split), writes it into the arrays named by
 * `layouts` (TVRAY_KD_LAYOUT_* bits), writes children already known EMPTY,
 * and appends the others to `next` through the atomic counter. */
__kernel void construct_depth(__global const uchar* occupied, __global const uint* summed, int ncx, int ncy, int ncz,
                              __global const tvray_kd_live* live, uint live_count, __global tvray_kd_live* next,
                              __global uint* next_count, int depth, int max_depth, int layouts,
                              __global tvray_kd_node_box8* box8, __global tvray_kd_node_compact2* compact2) {
  const uint i = (uint)get_global_id(0);
  if (i >= live_count) return;
  const tvray_kd_live node = live[i];
  const tvray_cell3 d = tvray_make_cell3(ncx, ncy, ncz);
  tvray_cell3 a, b;
  tvray_kd_live_box(node, &a, &b);
#ifdef TVRAY_KD_SLAB_SCAN
  const tvray_kd_split s = tvray_kd_decide_scan(occupied, d, a, b, depth, max_depth);
#else
  const tvray_kd_split s = tvray_kd_decide_summed(summed, d, a, b, depth, max_depth);
#endif
  tvray_kd_live children[2];
  const int n = tvray_kd_write_node(node, s, layouts, box8, compact2, children);
  if (n == 0) return;
  const uint at = atomic_add(next_count, (uint)n);
  for (int c = 0; c < n; ++c) next[at + (uint)c] = children[c];
}
