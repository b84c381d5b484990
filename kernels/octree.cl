/* The octree of thesis 4.1.1, built bottom-up from the emptiness grid's
 * occupancy (kernels/octree.h has the layout). The host launches
 * octree_leaves, then octree_level for L = D-1 down to 0 on the in-order
 * queue: each level reads only the one written by the launch before. */
#include "octree.h"

/* One work-item per finest node, in Morton order (so writes are contiguous):
 * the cell's occupancy as EMPTY/FULL, EMPTY for padding outside the grid. */
__kernel void octree_leaves(__global const uchar* occupied, int ncx, int ncy, int ncz, int depth,
                            __global uchar* nodes) {
  const tvray_oct_index m = (tvray_oct_index)get_global_id(0);
  if (m >= tvray_octree_level_size(depth)) return;
  uint x, y, z;
  tvray_morton_decode(m, &x, &y, &z);
  uchar code = TVRAY_OCT_EMPTY;
  if (x < (uint)ncx && y < (uint)ncy && z < (uint)ncz) {
    const size_t c = ((size_t)z * (size_t)ncy + (size_t)y) * (size_t)ncx + (size_t)x;
    code = occupied[c] ? TVRAY_OCT_FULL : TVRAY_OCT_EMPTY;
  }
  nodes[tvray_octree_level_offset(depth) + m] = code;
}

/* One work-item per node of level L: its 8 children, contiguous on level L+1. */
__kernel void octree_level(__global uchar* nodes, int level) {
  const tvray_oct_index m = (tvray_oct_index)get_global_id(0);
  if (m >= tvray_octree_level_size(level)) return;
  const __global uchar* children = nodes + tvray_octree_level_offset(level + 1) + (m << 3);
  nodes[tvray_octree_level_offset(level) + m] = tvray_octree_combine(children);
}
