/* The kd-tree of thesis 4.2, built top-down one depth per launch (listings
 * 4.1/4.2; kernels/kdtree.h has the layout and the rules). The host keeps a
 * list of the live nodes of the current depth (undecided: slot and box),
 * launches construct_depth over exactly those, reads back next_count (4
 * bytes) and launches the next depth over the children appended to `next`.
 * Build options: -DTVRAY_KD_SLAB_SCAN selects the thesis's cell scan
 * (occupied is read), else the summed-table search (summed is read).
 * construct_depth_group decides the same nodes with the summed table, a
 * work-group per node: for the first depths, where a GPU would otherwise run
 * a handful of work-items each looping over hundreds of slabs. */
#include "kdtree_adapt.h"

/* Writes the decided node and its known-EMPTY children, and appends the
 * others to `next` (in `mode`) through the atomic counter. */
inline void tvray_kd_emit(tvray_kd_live node, tvray_kd_split s, int mode, int layouts,
                          __global tvray_kd_node_box8* box8, __global tvray_kd_node_compact2* compact2,
                          __global tvray_kd_live* next, __global uint* next_count) {
  tvray_kd_live children[2];
  const int n = tvray_kd_write_node(node, s, layouts, box8, compact2, children);
  if (n == 0) return;
  const uint at = atomic_add(next_count, (uint)n);
  for (int c = 0; c < n; ++c) {
    children[c].mode = (uchar)mode;
    next[at + (uint)c] = children[c];
  }
}

/* Adds a decided node's TVRAY_KD_STAT_* counts (stats: TVRAY_KD_STAT_COUNT uints). */
inline void tvray_kd_add_stats(__global uint* stats, tvray_kd_split s, tvray_kd_live node, uint violations,
                               int local_rebuild) {
  tvray_cell3 a, b;
  tvray_kd_live_box(node, &a, &b);
  uint add[TVRAY_KD_STAT_COUNT];
  tvray_kd_node_stats(s, a, b, violations, local_rebuild, add);
  for (int k = 0; k < TVRAY_KD_STAT_COUNT; ++k)
    if (add[k] != 0u) atomic_add(&stats[k], add[k]);
}

/* One work-item per live node (the global size may be rounded up): decides
 * the node (a leaf code or a split), writes it into the arrays named by
 * `layouts` (TVRAY_KD_LAYOUT_* bits), writes children already known EMPTY,
 * and appends the others to `next` through the atomic counter. */
__kernel void construct_depth(__global const uchar* occupied, __global const uint* summed, int ncx, int ncy, int ncz,
                              __global const tvray_kd_live* live, uint live_count, __global tvray_kd_live* next,
                              __global uint* next_count, int depth, int max_depth, int layouts,
                              __global tvray_kd_node_box8* box8, __global tvray_kd_node_compact2* compact2,
                              __global uint* stats) {
  const uint i = (uint)get_global_id(0);
  if (i >= live_count) return;
  const tvray_kd_live node = live[i];
  const tvray_cell3 d = tvray_make_cell3(ncx, ncy, ncz);
  tvray_cell3 a, b;
  tvray_kd_live_box(node, &a, &b);
#ifdef TVRAY_KD_SLAB_SCAN
  const tvray_kd_split s = tvray_kd_decide_scan(occupied, d, a, b, depth, max_depth);
  const uint violations = 0u; /* checked with the summed table only */
#else
  const tvray_kd_split s = tvray_kd_decide_summed(summed, d, a, b, depth, max_depth);
  const uint violations = tvray_kd_empty_children_occupied(summed, d, a, b, s);
#endif
  tvray_kd_add_stats(stats, s, node, violations, 0);
  tvray_kd_emit(node, s, TVRAY_KD_MODE_ADAPT, layouts, box8, compact2, next, next_count);
}

#ifndef TVRAY_KD_SLAB_SCAN
/* A work-group per live node (the host launches live_count groups): its
 * work-items ask the summed table for the occupied cells below each slab
 * plane (tvray_kd_occupied_below), then flag the slabs whose two planes
 * agree, then work-item 0 runs compute_maxEmptySlabs over the flags and
 * decides the node as construct_depth does. construct_depth's arguments
 * (occupied is not read). */
__kernel void construct_depth_group(__global const uchar* occupied, __global const uint* summed, int ncx, int ncy,
                                    int ncz, __global const tvray_kd_live* live, uint live_count,
                                    __global tvray_kd_live* next,
                                    __global uint* next_count, int depth, int max_depth, int layouts,
                                    __global tvray_kd_node_box8* box8, __global tvray_kd_node_compact2* compact2,
                                    __global uint* stats) {
  __local uint below[3 * TVRAY_KD_MAX_CELLS + 3];
  __local uchar empty[3 * TVRAY_KD_MAX_CELLS];
  const uint g = (uint)get_group_id(0);
  if (g >= live_count) return; /* the whole group */
  const tvray_kd_live node = live[g];
  const tvray_cell3 d = tvray_make_cell3(ncx, ncy, ncz);
  tvray_cell3 a, b;
  tvray_kd_live_box(node, &a, &b);
  const tvray_u32 n = tvray_count_occupied(summed, d, a, b);
  /* As tvray_kd_max_empty_slabs_summed: a full box has no empty slab to ask for. */
  const int slabs = depth < max_depth && n != tvray_kd_box_volume(a, b) ? tvray_kd_slab_count(a, b) : 0;
  const int planes = slabs > 0 ? slabs + 3 : 0;
  for (int j = (int)get_local_id(0); j < planes; j += (int)get_local_size(0)) {
    int k, c;
    tvray_kd_plane_of(a, b, j, &k, &c);
    below[j] = tvray_kd_occupied_below(summed, d, a, b, k, c);
  }
  barrier(CLK_LOCAL_MEM_FENCE);
  for (int j = (int)get_local_id(0); j < slabs; j += (int)get_local_size(0)) {
    int k, i;
    tvray_kd_slab_of(a, b, j, &k, &i);
    empty[j] = (uchar)(below[j + k + 1] == below[j + k]);
  }
  barrier(CLK_LOCAL_MEM_FENCE);
  if (get_local_id(0) != 0) return;
  int axis = -1, run_min = 0, run_max = 0;
  if (slabs > 0) tvray_kd_thickest_run(empty, a, b, &axis, &run_min, &run_max);
  const tvray_kd_split s = tvray_kd_choose_split_plane(a, b, n, axis, run_min, run_max, depth, max_depth);
  tvray_kd_add_stats(stats, s, node, tvray_kd_empty_children_occupied(summed, d, a, b, s), 0);
  tvray_kd_emit(node, s, TVRAY_KD_MODE_ADAPT, layouts, box8, compact2, next, next_count);
}

/* Thesis 4.4/4.4.1 (kernels/kdtree_adapt.h): one work-item per live node of
 * the new tree, decided from the old tree's node at the same slot (old:
 * compact2 nodes of the previous step) or, in a local rebuild's subtree, by
 * the initial construction; writes and appends as construct_depth, the
 * children inheriting the node's mode. */
__kernel void adapt_depth(__global const uint* summed, int ncx, int ncy, int ncz, __global const tvray_kd_live* live,
                          uint live_count, __global tvray_kd_live* next, __global uint* next_count, int depth,
                          int max_depth, int layouts, __global tvray_kd_node_box8* box8,
                          __global tvray_kd_node_compact2* compact2, __global uint* stats,
                          __global const tvray_kd_node_compact2* old, int update, int range, uint local_min_cells) {
  const uint i = (uint)get_global_id(0);
  if (i >= live_count) return;
  const tvray_kd_live node = live[i];
  const tvray_cell3 d = tvray_make_cell3(ncx, ncy, ncz);
  tvray_cell3 a, b;
  tvray_kd_live_box(node, &a, &b);
  int mode = node.mode, old_dim = TVRAY_KD_UNUSED, old_plane = 0, old_left = TVRAY_KD_UNUSED,
      old_right = TVRAY_KD_UNUSED;
  if (mode == TVRAY_KD_MODE_ADAPT) {
    const tvray_kd_node_compact2 o = old[node.slot];
    old_dim = o.split_dim;
    old_plane = o.split_plane;
    if (!tvray_kd_is_leaf(old_dim)) {
      old_left = old[tvray_kd_left(node.slot)].split_dim;
      old_right = old[tvray_kd_right(node.slot)].split_dim;
    }
  }
  uint violations;
  int local_rebuild;
  const tvray_kd_split s = tvray_kd_decide_adapt(summed, d, a, b, depth, max_depth, old_dim, old_plane, old_left,
                                                 old_right, update, range, local_min_cells, &mode, &violations,
                                                 &local_rebuild);
  tvray_kd_add_stats(stats, s, node, violations, local_rebuild);
  tvray_kd_emit(node, s, mode, layouts, box8, compact2, next, next_count);
}
#endif
