/* kd-tree adaptation (thesis 4.4) and local rebuild (4.4.1): the next time
 * step's tree decided node by node from the previous step's tree at the same
 * slot, one adapt_depth launch per depth (kernels/kdtree.cl), the same
 * functions in the host reference (host/skip/kdtree/kdtree_host_reference.cpp) and the tests.
 *
 * A live node carries a mode (tvray_kd_live.mode). In TVRAY_KD_MODE_ADAPT it
 * reads the old node at its slot, old = (split_dim, split_plane) and, for an
 * old inner node, the codes of the old children:
 *
 *   old EMPTY leaf          -> EMPTY, unread (the thesis's flaw: what appears
 *                              there is skipped; counted as a violation).
 *                              TVRAY_KD_UPDATE_SAFE checks it in O(1) and,
 *                              if it is no longer empty, rebuilds it locally
 *   no occupied cell        -> EMPTY
 *   every cell occupied     -> FULL (CELL if one cell)
 *   max depth               -> MIXED, as the initial construction
 *   old leaf (filled)       -> FULL: a leaf never splits again
 *   old plane outside the   -> FULL (the thesis: the data drifted too far)
 *   new box on its axis
 *   both old children inner -> the old plane copied (both children adapt)
 *   else compute_newSplit   -> a plane on the old axis found by scanning
 *                              only `range` slabs each side of the old plane,
 *                              in the old children's context, or FULL
 *                              (tvray_kd_new_split)
 *
 * The axis never changes: it is kept, or the node becomes a leaf. A FULL node
 * of the adaptation that is not really full (fewer occupied cells than
 * cells) and has at least `local_min_cells` cells is, with
 * TVRAY_KD_UPDATE_LOCAL or _SAFE, decided by the initial construction
 * instead and its children are live in TVRAY_KD_MODE_REBUILD, where the
 * initial construction decides every node. TVRAY_KD_UPDATE_SAFE also checks
 * every EMPTY child that compute_newSplit claims beyond its scanned window,
 * in O(1), and rebuilds the node locally where the claim fails: it never
 * skips data. */
#ifndef TVRAY_KDTREE_ADAPT_H
#define TVRAY_KDTREE_ADAPT_H
#include "kdtree.h"

#define TVRAY_KD_UPDATE_ADAPT 0 /* thesis 4.4 */
#define TVRAY_KD_UPDATE_LOCAL 1 /* + local rebuild of too-big FULL nodes (4.4.1) */
#define TVRAY_KD_UPDATE_SAFE 2  /* + every old EMPTY leaf checked; never skips data */

/* Counters a build or an update accumulates (uint each), for the quality
 * measure of `--update auto` and the benchmark's violation count. */
#define TVRAY_KD_STAT_VIOLATIONS 0      /* occupied cells inside EMPTY leaves (each checked in O(1)) */
#define TVRAY_KD_STAT_FILLED_CELLS 1    /* cells inside FULL, CELL and MIXED leaves */
#define TVRAY_KD_STAT_FILLED_OCCUPIED 2 /* occupied cells among them */
#define TVRAY_KD_STAT_LOCAL_REBUILDS 3  /* nodes where a local rebuild started */
#define TVRAY_KD_STAT_NODES 4           /* nodes written: the tree's size */
#define TVRAY_KD_STAT_COUNT 5

/* compute_newSplit's interior case: the thickest run [*run_min, *run_max)
 * of empty slabs on axis k of [a, b) among the slabs within `range` of plane
 * p, that is slabs [max(lo, p - range), min(hi, p + range)); an empty run
 * [0, 0) if none is empty. Ties go to the earlier run, as in
 * compute_maxEmptySlabs. */
TVRAY_INLINE void tvray_kd_new_split_run(const TVRAY_GLOBAL tvray_u32* table, tvray_cell3 d, tvray_cell3 a,
                                         tvray_cell3 b, int k, int p, int range, TVRAY_PRIVATE int* run_min,
                                         TVRAY_PRIVATE int* run_max) {
  const int lo = tvray_kd_get(a, k), hi = tvray_kd_get(b, k);
  const int first = p - range > lo ? p - range : lo, last = p + range < hi ? p + range : hi;
  int axis = -1, start = -1;
  *run_min = 0;
  *run_max = 0;
  tvray_u32 below = tvray_kd_occupied_below(table, d, a, b, k, first);
  for (int i = first; i < last; ++i) {
    const tvray_u32 upto = tvray_kd_occupied_below(table, d, a, b, k, i + 1);
    tvray_kd_run_step(k, i, upto == below, &start, &axis, run_min, run_max);
    below = upto;
  }
}

/* compute_newSplit (thesis 4.4) on the old axis k of [a, b) from the old
 * plane p and the old children's codes. It scans only the slabs of the
 * window [ws, we) = [max(lo, p - range), min(hi, p + range)) ("the volume
 * might have a proper split plane outside of this range, but the algorithm
 * spares effort of searching beyond the scan range"), and keeps the old
 * children's context ("the search for a new split must consider the context
 * of the child nodes"):
 *   old left child EMPTY   -> split at the window's first non-empty slab f
 *                             (we if none), left EMPTY: [lo, f) is taken to
 *                             be empty though only [ws, f) was scanned
 *   old right child EMPTY  -> split after the window's last non-empty slab
 *                             (ws if none), right EMPTY, likewise
 *   neither                -> the thickest run of empty slabs in the window:
 *                             touching the box's lower (upper) end, split at
 *                             its other end with that child EMPTY; interior,
 *                             at its end nearer the box's centre; none, the
 *                             old plane kept
 * A plane that would not lie strictly inside the box gives split_dim FULL
 * (the thesis gives up). The EMPTY claim beyond the window is the thesis's
 * flaw: data that appears there, away from the old boundary (the
 * Rayleigh-Taylor droplet, fig 5.11), is skipped. */
TVRAY_INLINE tvray_kd_split tvray_kd_new_split(const TVRAY_GLOBAL tvray_u32* table, tvray_cell3 d, tvray_cell3 a,
                                               tvray_cell3 b, int k, int p, int range, int old_left, int old_right,
                                               tvray_u32 occupied) {
  tvray_kd_split s;
  s.split_dim = k;
  s.split_plane = p;
  s.left_empty = 0;
  s.right_empty = 0;
  s.occupied = occupied;
  const int lo = tvray_kd_get(a, k), hi = tvray_kd_get(b, k);
  const int ws = p - range > lo ? p - range : lo, we = p + range < hi ? p + range : hi;
  if (old_left == TVRAY_KD_EMPTY || old_right == TVRAY_KD_EMPTY) {
    const int left = old_left == TVRAY_KD_EMPTY;
    int c = left ? we : ws;
    if (left) {
      for (int i = ws; i < we; ++i)
        if (tvray_kd_occupied_below(table, d, a, b, k, i + 1) != tvray_kd_occupied_below(table, d, a, b, k, i)) {
          c = i;
          break;
        }
    } else {
      for (int i = we - 1; i >= ws; --i)
        if (tvray_kd_occupied_below(table, d, a, b, k, i + 1) != tvray_kd_occupied_below(table, d, a, b, k, i)) {
          c = i + 1;
          break;
        }
    }
    if (c <= lo || c >= hi) {
      s.split_dim = TVRAY_KD_FULL;
      s.split_plane = 0;
      return s;
    }
    s.split_plane = c;
    s.left_empty = left;
    s.right_empty = !left;
    return s;
  }
  int run_min, run_max;
  tvray_kd_new_split_run(table, d, a, b, k, p, range, &run_min, &run_max);
  if (run_max > run_min) tvray_kd_split_at_run(&s, lo, hi, run_min, run_max);
  return s;
}

/* The occupied cells inside the EMPTY children a split writes (0 for a
 * leaf): each split's claim checked in O(1), so that the violation counter
 * holds every EMPTY leaf of the tree, not only those adaptation keeps. */
TVRAY_INLINE tvray_u32 tvray_kd_empty_children_occupied(const TVRAY_GLOBAL tvray_u32* table, tvray_cell3 d,
                                                        tvray_cell3 a, tvray_cell3 b, tvray_kd_split s) {
  if (tvray_kd_is_leaf(s.split_dim) || (!s.left_empty && !s.right_empty)) return 0u;
  tvray_cell3 left_b, right_a;
  tvray_kd_child_boxes(a, b, s.split_dim, s.split_plane, &left_b, &right_a);
  return (s.left_empty ? tvray_count_occupied(table, d, a, left_b) : 0u) +
         (s.right_empty ? tvray_count_occupied(table, d, right_a, b) : 0u);
}

/* One node of the update: *mode is the live node's mode on entry and its
 * children's on return. *violations receives the occupied cells of an old
 * EMPTY leaf kept EMPTY (0 otherwise); *local_rebuild is 1 where a local
 * rebuild starts. old_left/old_right: the old children's split_dim (read
 * only for an old inner node). */
TVRAY_INLINE tvray_kd_split tvray_kd_decide_adapt_node(const TVRAY_GLOBAL tvray_u32* table, tvray_cell3 d,
                                                       tvray_cell3 a, tvray_cell3 b, int depth, int max_depth,
                                                       int old_dim, int old_plane, int old_left, int old_right,
                                                       int update, int range, tvray_u32 local_min_cells,
                                                       TVRAY_PRIVATE int* mode, TVRAY_PRIVATE tvray_u32* violations,
                                                       TVRAY_PRIVATE int* local_rebuild) {
  *violations = 0u;
  *local_rebuild = 0;
  if (*mode == TVRAY_KD_MODE_REBUILD) return tvray_kd_decide_summed(table, d, a, b, depth, max_depth);
  const tvray_u32 n = tvray_count_occupied(table, d, a, b), volume = tvray_kd_box_volume(a, b);
  tvray_kd_split s = tvray_kd_choose_split_plane(a, b, 0u, -1, 0, 0, depth, max_depth); /* EMPTY */
  s.occupied = n;
  if (old_dim == TVRAY_KD_EMPTY) {
    if (update != TVRAY_KD_UPDATE_SAFE || n == 0u) {
      *violations = n;
      return s;
    }
    *mode = TVRAY_KD_MODE_REBUILD;
    *local_rebuild = 1;
    return tvray_kd_decide_summed(table, d, a, b, depth, max_depth);
  }
  if (n == 0u || n == volume || depth >= max_depth)
    return tvray_kd_choose_split_plane(a, b, n, -1, 0, 0, depth, max_depth);
  int full = 1;
  if (!tvray_kd_is_leaf(old_dim) && old_plane > tvray_kd_get(a, old_dim) && old_plane < tvray_kd_get(b, old_dim)) {
    if (!tvray_kd_is_leaf(old_left) && !tvray_kd_is_leaf(old_right)) {
      s.split_dim = old_dim;
      s.split_plane = old_plane;
    } else {
      s = tvray_kd_new_split(table, d, a, b, old_dim, old_plane, range, old_left, old_right, n);
    }
    full = s.split_dim == TVRAY_KD_FULL;
  }
  if (!full) {
    /* safe: an EMPTY child claimed beyond the scanned window is checked; if
     * data appeared there, the node is rebuilt locally. */
    if (update == TVRAY_KD_UPDATE_SAFE && tvray_kd_empty_children_occupied(table, d, a, b, s) != 0u) {
      *mode = TVRAY_KD_MODE_REBUILD;
      *local_rebuild = 1;
      return tvray_kd_decide_summed(table, d, a, b, depth, max_depth);
    }
    return s;
  }
  if (update != TVRAY_KD_UPDATE_ADAPT && volume >= local_min_cells) {
    *mode = TVRAY_KD_MODE_REBUILD;
    *local_rebuild = 1;
    return tvray_kd_decide_summed(table, d, a, b, depth, max_depth);
  }
  s.split_dim = TVRAY_KD_FULL;
  s.split_plane = 0;
  return s;
}

/* tvray_kd_decide_adapt_node, with the EMPTY children its split writes
 * added to *violations. */
TVRAY_INLINE tvray_kd_split tvray_kd_decide_adapt(const TVRAY_GLOBAL tvray_u32* table, tvray_cell3 d, tvray_cell3 a,
                                                  tvray_cell3 b, int depth, int max_depth, int old_dim,
                                                  int old_plane, int old_left, int old_right, int update, int range,
                                                  tvray_u32 local_min_cells, TVRAY_PRIVATE int* mode,
                                                  TVRAY_PRIVATE tvray_u32* violations,
                                                  TVRAY_PRIVATE int* local_rebuild) {
  const tvray_kd_split s = tvray_kd_decide_adapt_node(table, d, a, b, depth, max_depth, old_dim, old_plane, old_left,
                                                      old_right, update, range, local_min_cells, mode, violations,
                                                      local_rebuild);
  *violations += tvray_kd_empty_children_occupied(table, d, a, b, s);
  return s;
}

/* What a decided node adds to the TVRAY_KD_STAT_* counters; `violations`:
 * the occupied cells of the node if it is an EMPTY leaf plus those of the
 * EMPTY children it writes. */
TVRAY_INLINE void tvray_kd_node_stats(tvray_kd_split s, tvray_cell3 a, tvray_cell3 b, tvray_u32 violations,
                                      int local_rebuild, TVRAY_PRIVATE tvray_u32* add) {
  const int filled = tvray_kd_is_filled(s.split_dim);
  add[TVRAY_KD_STAT_VIOLATIONS] = violations;
  add[TVRAY_KD_STAT_FILLED_CELLS] = filled ? tvray_kd_box_volume(a, b) : 0u;
  add[TVRAY_KD_STAT_FILLED_OCCUPIED] = filled ? s.occupied : 0u;
  add[TVRAY_KD_STAT_LOCAL_REBUILDS] = local_rebuild ? 1u : 0u;
  add[TVRAY_KD_STAT_NODES] = 1u + (tvray_kd_is_leaf(s.split_dim) ? 0u : (tvray_u32)(s.left_empty + s.right_empty));
}

#endif /* TVRAY_KDTREE_ADAPT_H */
