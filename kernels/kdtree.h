/* The kd-tree of thesis 4.2 over the emptiness grid, shared by
 * kernels/kdtree.cl (construct_depth), kernels/kd_traverse.h (kd-restart,
 * kd-backtrack, kd-stack), host/skip/kdtree/kdtree_build.cpp and the tests.
 *
 * Layout (thesis fig 4.1): an implicit complete binary tree in one array,
 * top-down and left to right: the root is node 0, the children of node i are
 * 2i+1 (left, lower coordinates) and 2i+2 (right), depth d occupies indices
 * [2^d - 1, 2^(d+1) - 1). A tree of max depth D has 2^(D+1) - 1 slots; slots
 * below a leaf are neither written nor read (the host's read-back and the
 * host-built reference show them as TVRAY_KD_UNUSED).
 *
 * Coordinates are in cells of the emptiness grid; split planes lie on cell
 * boundaries, so a plane or a box corner is a small integer. The root box is
 * [0, cells) per axis. Both node structures of thesis 4.2.1 exist:
 *   box8     (8 bytes):  split_dim, split_plane, box_min[3], box_max_incl[3]
 *   compact2 (2 bytes):  split_dim, split_plane (the box is recomputed from
 *                        the root by following the index's path)
 * uchar planes and corners limit a kd-tree to 256 cells per axis.
 *
 * split_dim is 0, 1, 2 (x, y, z) for an inner node, else a leaf code. An
 * inner node's left child is [box_min, split_plane) on that axis, the right
 * child [split_plane, box_max). */
#ifndef TVRAY_KDTREE_H
#define TVRAY_KDTREE_H
#include "tvray_compat.h"
#include "tvray_emptiness.h"

#define TVRAY_KD_EMPTY 3   /* leaf: no occupied cell (thesis BOX_IS_EMPTY) */
#define TVRAY_KD_FULL 4    /* leaf: every cell occupied (thesis BOX_IS_FULL) */
#define TVRAY_KD_CELL 5    /* leaf: a single occupied cell that cannot be split (BOX_IS_CELL) */
#define TVRAY_KD_UNUSED 6  /* a slot below a leaf */
#define TVRAY_KD_MIXED 7   /* leaf: max depth reached with occupied and empty cells; the thesis
                              makes it FULL, and so does every traversal unless it is given the
                              grid to walk the leaf's cells (tvray_kd_leaf) */
#define TVRAY_KD_MAX_CELLS 256
#define TVRAY_KD_MAX_DEPTH 30

typedef struct tvray_kd_node_box8 {
  tvray_u8 split_dim, split_plane;
  tvray_u8 box_min[3];
  tvray_u8 box_max_incl[3]; /* box_max - 1: the exclusive corner can be 256 */
} tvray_kd_node_box8;

typedef struct tvray_kd_node_compact2 {
  tvray_u8 split_dim, split_plane;
} tvray_kd_node_compact2;

TVRAY_INLINE int tvray_kd_is_leaf(int split_dim) { return split_dim > 2; }
/* Leaves that may hold non-empty samples (thesis atomicBoundingBox). */
TVRAY_INLINE int tvray_kd_is_filled(int split_dim) {
  return split_dim == TVRAY_KD_FULL || split_dim == TVRAY_KD_CELL || split_dim == TVRAY_KD_MIXED;
}
TVRAY_INLINE tvray_u32 tvray_kd_left(tvray_u32 i) { return 2u * i + 1u; }
TVRAY_INLINE tvray_u32 tvray_kd_right(tvray_u32 i) { return 2u * i + 2u; }
TVRAY_INLINE tvray_u32 tvray_kd_parent(tvray_u32 i) { return (i - 1u) / 2u; }
TVRAY_INLINE int tvray_kd_is_left_child(tvray_u32 i) { return (i & 1u) == 1u; }
/* Slots of a tree of max depth D: 2^(D+1) - 1. */
TVRAY_INLINE tvray_u32 tvray_kd_slot_count(int max_depth) { return (2u << max_depth) - 1u; }
/* Depth of slot i: floor(log2(i + 1)). */
TVRAY_INLINE int tvray_kd_depth_of(tvray_u32 i) {
  int d = 0;
  for (tvray_u32 v = i + 1u; v > 1u; v >>= 1) ++d;
  return d;
}

/* ---- Construction (thesis 4.2, listings 4.1/4.2, figs 4.2/4.3) ----------
 * Pure functions shared by construct_depth (kernels/kdtree.cl), the host
 * reference build_kdtree_host (host/skip/kdtree/kdtree_build.cpp) and the tests. Boxes
 * are half-open cell boxes [a, b) inside the grid of dims d, with at most
 * TVRAY_KD_MAX_CELLS cells per axis. */

/* Which node arrays a build writes (bit mask). */
#define TVRAY_KD_LAYOUT_BOX8 1
#define TVRAY_KD_LAYOUT_COMPACT2 2

/* An undecided node of one depth, as construct_depth's live list holds it
 * (12 bytes, explicit padding: host and device layouts agree). `mode` is
 * adapt_depth's: TVRAY_KD_MODE_ADAPT (decided from the old node at the same
 * slot) or TVRAY_KD_MODE_REBUILD (the initial construction: a local rebuild's
 * subtree, thesis 4.4.1); construct_depth ignores it. */
typedef struct tvray_kd_live {
  tvray_u32 slot;
  tvray_u8 box_min[3];
  tvray_u8 box_max_incl[3];
  tvray_u8 mode;
  tvray_u8 pad;
} tvray_kd_live;

#define TVRAY_KD_MODE_ADAPT 0
#define TVRAY_KD_MODE_REBUILD 1

/* The decision for one node: an inner node (split_dim 0..2 at split_plane,
 * and whether a child is already known to be EMPTY) or a leaf code with
 * split_plane 0. */
typedef struct tvray_kd_split {
  int split_dim, split_plane;
  int left_empty, right_empty;
  tvray_u32 occupied; /* occupied cells of the node's box */
} tvray_kd_split;

TVRAY_INLINE int tvray_kd_get(tvray_cell3 c, int k) { return k == 0 ? c.x : k == 1 ? c.y : c.z; }
TVRAY_INLINE void tvray_kd_set(TVRAY_PRIVATE tvray_cell3* c, int k, int v) {
  if (k == 0)
    c->x = v;
  else if (k == 1)
    c->y = v;
  else
    c->z = v;
}
TVRAY_INLINE tvray_u32 tvray_kd_box_volume(tvray_cell3 a, tvray_cell3 b) {
  return (tvray_u32)(b.x - a.x) * (tvray_u32)(b.y - a.y) * (tvray_u32)(b.z - a.z);
}

/* A box [a, b) as uchar corners: min and inclusive max (the exclusive corner
 * can be 256), the form box8 nodes and live entries store. */
TVRAY_INLINE void tvray_kd_pack_box(tvray_cell3 a, tvray_cell3 b, TVRAY_PRIVATE tvray_u8* box_min,
                                    TVRAY_PRIVATE tvray_u8* box_max_incl) {
  box_min[0] = (tvray_u8)a.x;
  box_min[1] = (tvray_u8)a.y;
  box_min[2] = (tvray_u8)a.z;
  box_max_incl[0] = (tvray_u8)(b.x - 1);
  box_max_incl[1] = (tvray_u8)(b.y - 1);
  box_max_incl[2] = (tvray_u8)(b.z - 1);
}
TVRAY_INLINE void tvray_kd_unpack_box(const TVRAY_PRIVATE tvray_u8* box_min, const TVRAY_PRIVATE tvray_u8* box_max_incl,
                                      TVRAY_PRIVATE tvray_cell3* a, TVRAY_PRIVATE tvray_cell3* b) {
  *a = tvray_make_cell3(box_min[0], box_min[1], box_min[2]);
  *b = tvray_make_cell3(box_max_incl[0] + 1, box_max_incl[1] + 1, box_max_incl[2] + 1);
}

TVRAY_INLINE tvray_kd_node_box8 tvray_kd_make_box8(int split_dim, int split_plane, tvray_cell3 a, tvray_cell3 b) {
  tvray_kd_node_box8 n;
  n.split_dim = (tvray_u8)split_dim;
  n.split_plane = (tvray_u8)split_plane;
  tvray_kd_pack_box(a, b, n.box_min, n.box_max_incl);
  return n;
}
TVRAY_INLINE tvray_kd_node_compact2 tvray_kd_make_compact2(int split_dim, int split_plane) {
  tvray_kd_node_compact2 n;
  n.split_dim = (tvray_u8)split_dim;
  n.split_plane = (tvray_u8)split_plane;
  return n;
}
TVRAY_INLINE tvray_kd_live tvray_kd_make_live(tvray_u32 slot, tvray_cell3 a, tvray_cell3 b) {
  tvray_kd_live n;
  n.slot = slot;
  tvray_kd_pack_box(a, b, n.box_min, n.box_max_incl);
  n.mode = TVRAY_KD_MODE_ADAPT;
  n.pad = 0;
  return n;
}
/* [*a, *b) of a box8 node or a live entry. */
TVRAY_INLINE void tvray_kd_box8_box(tvray_kd_node_box8 n, TVRAY_PRIVATE tvray_cell3* a, TVRAY_PRIVATE tvray_cell3* b) {
  tvray_kd_unpack_box(n.box_min, n.box_max_incl, a, b);
}
TVRAY_INLINE void tvray_kd_live_box(tvray_kd_live n, TVRAY_PRIVATE tvray_cell3* a, TVRAY_PRIVATE tvray_cell3* b) {
  tvray_kd_unpack_box(n.box_min, n.box_max_incl, a, b);
}

/* The children of [a, b) split on axis dim at plane: left [a, *left_b),
 * right [*right_a, b). */
TVRAY_INLINE void tvray_kd_child_boxes(tvray_cell3 a, tvray_cell3 b, int dim, int plane,
                                       TVRAY_PRIVATE tvray_cell3* left_b, TVRAY_PRIVATE tvray_cell3* right_a) {
  *left_b = b;
  *right_a = a;
  tvray_kd_set(left_b, dim, plane);
  tvray_kd_set(right_a, dim, plane);
}

/* Occupancy query, baseline (thesis): visits every cell of [a, b) (clipped
 * to the grid) in the uchar occupancy grid, x fastest. The O(1) variant is
 * tvray_count_occupied over the summed table (tvray_emptiness.h). */
TVRAY_INLINE tvray_u32 tvray_kd_count_occupied_scan(const TVRAY_GLOBAL tvray_u8* occupied, tvray_cell3 d, tvray_cell3 a,
                                                    tvray_cell3 b) {
  int ax = a.x < 0 ? 0 : a.x, ay = a.y < 0 ? 0 : a.y, az = a.z < 0 ? 0 : a.z;
  int bx = b.x > d.x ? d.x : b.x, by = b.y > d.y ? d.y : b.y, bz = b.z > d.z ? d.z : b.z;
  tvray_u32 n = 0u;
  for (int z = az; z < bz; ++z)
    for (int y = ay; y < by; ++y) {
      const size_t row = ((size_t)z * (size_t)d.y + (size_t)y) * (size_t)d.x;
      for (int x = ax; x < bx; ++x) n += occupied[row + (size_t)x] != 0 ? 1u : 0u;
    }
  return n;
}

/* One step of the thickest-run search: slab i of axis k is empty or not.
 * *start is the first slab of the current run of empty slabs (-1: none).
 * Only a strictly thicker run replaces the best one, so with axes searched
 * x, y, z and slabs in increasing order, ties go to the lower axis, then to
 * the earlier run. */
TVRAY_INLINE void tvray_kd_run_step(int k, int i, int empty, TVRAY_PRIVATE int* start, TVRAY_PRIVATE int* axis,
                                    TVRAY_PRIVATE int* run_min, TVRAY_PRIVATE int* run_max) {
  if (!empty) {
    *start = -1;
    return;
  }
  if (*start < 0) *start = i;
  if (i + 1 - *start > *run_max - *run_min) {
    *axis = k;
    *run_min = *start;
    *run_max = i + 1;
  }
}

/* Thesis compute_maxEmptySlabs. A slab of [a, b) perpendicular to axis k is
 * the one-cell-thick box [i, i+1) on k (the box's extent on the other two
 * axes); it is empty if no occupied cell lies in it. Finds the thickest
 * contiguous run of empty slabs over the 3 axes, [*run_min, *run_max) on
 * axis *axis in cell coordinates (ties: lower axis, then earlier run);
 * *axis = -1 and an empty run [0, 0) if no slab is empty. Returns the number
 * of occupied cells in [a, b). Both searches give the same answer:
 *
 * scan (thesis): one visit of every cell of the box; an occupied cell marks
 * its x-, y- and z-slab non-empty in three 256-bit masks. Cost: the box's
 * cell count. */
TVRAY_INLINE tvray_u32 tvray_kd_max_empty_slabs_scan(const TVRAY_GLOBAL tvray_u8* occupied, tvray_cell3 d,
                                                     tvray_cell3 a, tvray_cell3 b, TVRAY_PRIVATE int* axis,
                                                     TVRAY_PRIVATE int* run_min, TVRAY_PRIVATE int* run_max) {
  tvray_u32 mask[3][TVRAY_KD_MAX_CELLS / 32];
  for (int k = 0; k < 3; ++k)
    for (int w = 0; w < TVRAY_KD_MAX_CELLS / 32; ++w) mask[k][w] = 0u;
  tvray_u32 n = 0u;
  for (int z = a.z; z < b.z; ++z)
    for (int y = a.y; y < b.y; ++y) {
      const size_t row = ((size_t)z * (size_t)d.y + (size_t)y) * (size_t)d.x;
      for (int x = a.x; x < b.x; ++x) {
        if (occupied[row + (size_t)x] == 0) continue;
        ++n;
        const int i = x - a.x, j = y - a.y, l = z - a.z;
        mask[0][i >> 5] |= 1u << (i & 31);
        mask[1][j >> 5] |= 1u << (j & 31);
        mask[2][l >> 5] |= 1u << (l & 31);
      }
    }
  *axis = -1;
  *run_min = 0;
  *run_max = 0;
  for (int k = 0; k < 3; ++k) {
    const int lo = tvray_kd_get(a, k), hi = tvray_kd_get(b, k);
    int start = -1;
    for (int i = lo; i < hi; ++i) {
      const int r = i - lo;
      tvray_kd_run_step(k, i, ((mask[k][r >> 5] >> (r & 31)) & 1u) == 0u, &start, axis, run_min, run_max);
    }
  }
  return n;
}

/* The occupied cells of [a, b) widened on axis k to [0, c): one summed-table
 * query whose four corners at index -1 on axis k read nothing. Slab i of axis
 * k is empty iff this count is the same for c = i and c = i + 1, so a walk
 * over the slabs costs four reads per slab, not the eight of a slab's own
 * box. */
TVRAY_INLINE tvray_u32 tvray_kd_occupied_below(const TVRAY_GLOBAL tvray_u32* table, tvray_cell3 d, tvray_cell3 a,
                                               tvray_cell3 b, int k, int c) {
  tvray_kd_set(&a, k, 0);
  tvray_kd_set(&b, k, c);
  return tvray_count_occupied(table, d, a, b);
}

/* summed: one tvray_kd_occupied_below per slab, O(extent) per axis. A box
 * with every cell occupied has no empty slab and skips the slab queries. */
TVRAY_INLINE tvray_u32 tvray_kd_max_empty_slabs_summed(const TVRAY_GLOBAL tvray_u32* table, tvray_cell3 d,
                                                       tvray_cell3 a, tvray_cell3 b, TVRAY_PRIVATE int* axis,
                                                       TVRAY_PRIVATE int* run_min, TVRAY_PRIVATE int* run_max) {
  const tvray_u32 n = tvray_count_occupied(table, d, a, b);
  *axis = -1;
  *run_min = 0;
  *run_max = 0;
  if (n == tvray_kd_box_volume(a, b)) return n;
  for (int k = 0; k < 3; ++k) {
    const int lo = tvray_kd_get(a, k), hi = tvray_kd_get(b, k);
    int start = -1;
    tvray_u32 below = tvray_kd_occupied_below(table, d, a, b, k, lo);
    for (int i = lo; i < hi; ++i) {
      const tvray_u32 upto = tvray_kd_occupied_below(table, d, a, b, k, i + 1);
      tvray_kd_run_step(k, i, upto == below, &start, axis, run_min, run_max);
      below = upto;
    }
  }
  return n;
}

/* The slabs of [a, b) numbered axis by axis (x slabs first, then y, z):
 * slab j is slab *i of axis *k. tvray_kd_slab_count gives how many. The
 * planes bounding them are numbered the same way, extent + 1 per axis, so
 * slab j of axis k lies between planes j + k and j + k + 1. */
TVRAY_INLINE int tvray_kd_slab_count(tvray_cell3 a, tvray_cell3 b) { return (b.x - a.x) + (b.y - a.y) + (b.z - a.z); }
/* Entry j of a list of [a, b)'s axes, each axis holding its extent plus
 * `extra` entries: axis *k, at position *p from a on that axis. Slabs are
 * extra = 0, planes extra = 1. */
TVRAY_INLINE void tvray_kd_axis_entry(tvray_cell3 a, tvray_cell3 b, int extra, int j, TVRAY_PRIVATE int* k,
                                      TVRAY_PRIVATE int* p) {
  int kk = 0;
  for (; kk < 2; ++kk) {
    const int entries = tvray_kd_get(b, kk) - tvray_kd_get(a, kk) + extra;
    if (j < entries) break;
    j -= entries;
  }
  *k = kk;
  *p = tvray_kd_get(a, kk) + j;
}
TVRAY_INLINE void tvray_kd_slab_of(tvray_cell3 a, tvray_cell3 b, int j, TVRAY_PRIVATE int* k, TVRAY_PRIVATE int* i) {
  tvray_kd_axis_entry(a, b, 0, j, k, i);
}
/* Plane j of [a, b) (numbered as above) is position *c of axis *k. */
TVRAY_INLINE void tvray_kd_plane_of(tvray_cell3 a, tvray_cell3 b, int j, TVRAY_PRIVATE int* k, TVRAY_PRIVATE int* c) {
  tvray_kd_axis_entry(a, b, 1, j, k, c);
}

/* compute_maxEmptySlabs over slab flags computed in parallel (empty[j] for
 * slab j as numbered above): the same run rule, in the same order, as the
 * two searches above, so every search builds the same tree. */
TVRAY_INLINE void tvray_kd_thickest_run(const TVRAY_LOCAL tvray_u8* empty, tvray_cell3 a, tvray_cell3 b,
                                        TVRAY_PRIVATE int* axis, TVRAY_PRIVATE int* run_min,
                                        TVRAY_PRIVATE int* run_max) {
  *axis = -1;
  *run_min = 0;
  *run_max = 0;
  int j = 0;
  for (int k = 0; k < 3; ++k) {
    const int lo = tvray_kd_get(a, k), hi = tvray_kd_get(b, k);
    int start = -1;
    for (int i = lo; i < hi; ++i, ++j) tvray_kd_run_step(k, i, empty[j] != 0, &start, axis, run_min, run_max);
  }
}

/* Cases 4-6 of chooseSplitPlane below: the plane of a split at the empty run
 * [run_min, run_max) of an axis spanning [lo, hi), and which child it makes
 * EMPTY (shared with compute_newSplit, kernels/kdtree_adapt.h). */
TVRAY_INLINE void tvray_kd_split_at_run(TVRAY_PRIVATE tvray_kd_split* s, int lo, int hi, int run_min, int run_max) {
  if (run_min == lo) {
    s->split_plane = run_max;
    s->left_empty = 1;
  } else if (run_max == hi) {
    s->split_plane = run_min;
    s->right_empty = 1;
  } else {
    /* Twice the distances to the centre (lo + hi) / 2, in integers. */
    const int dmin = 2 * run_min - (lo + hi), dmax = 2 * run_max - (lo + hi);
    s->split_plane = (dmax < 0 ? -dmax : dmax) < (dmin < 0 ? -dmin : dmin) ? run_max : run_min;
  }
}

/* Thesis chooseSplitPlane (figs 4.2, 4.3) for the node [a, b) at `depth`
 * holding `occupied` occupied cells, with the thickest empty run
 * [run_min, run_max) on `axis` (-1: none) from compute_maxEmptySlabs:
 *
 *   1. no occupied cell                      -> leaf EMPTY
 *   2. every cell occupied                   -> leaf FULL (CELL if 1 cell)
 *   3. depth == max_depth (mixed)            -> leaf MIXED (the thesis's
 *                                               FULL): it contains occupied
 *                                               and empty cells
 *   4. the run touches the lower boundary    -> split at run_max; the left
 *      (run_min == a[axis])                     child is EMPTY
 *   5. the run touches the upper boundary    -> split at run_min; the right
 *      (run_max == b[axis])                     child is EMPTY
 *   6. an interior run                       -> split at the run boundary
 *                                               nearer the node's centre
 *                                               (a+b)/2 on that axis (tie:
 *                                               run_min); neither child is
 *                                               known to be EMPTY
 *   7. no empty slab                         -> split the longest axis (tie:
 *                                               lower axis) at
 *                                               floor((min + max) / 2)
 * (A run cannot touch both boundaries: that is case 1. A thickest run is
 * maximal, so the slab beyond each end of an interior run is occupied: both
 * children of cases 6 and 7 contain occupied cells, as does the non-EMPTY
 * child of 4 and 5.) Every plane lies strictly inside the box on its axis.
 *
 * Worked examples on 2-D-like boxes (z extent 1; x-slab i = column i):
 *   4. box [0,8)x[0,4), occupied cells only in columns 3..7: the run is
 *      x [0,3) (thicker than any y run, which is 0) -> split x = 3, left
 *      [0,3) EMPTY, right [3,8) live.
 *   5. box [0,8)x[0,4), occupied only in columns 0..4: run x [5,8) ->
 *      split x = 5, right [5,8) EMPTY.
 *   6. box [0,10)x[0,2), occupied columns 0,1,2,9: run x [3,9), centre 5,
 *      |3-5| = 2 < |9-5| = 4 -> split x = 3 (run_min). Occupied columns
 *      0,7,8,9: run x [1,7), |1-5| = 4 > |7-5| = 2 -> split x = 7 (run_max).
 *      Occupied columns 0,9 of [0,10): run [1,9), |1-5| = |9-5| -> x = 1.
 *   7. box [0,4)x[0,4), occupied the diagonal (i,i): every row and column
 *      has an occupied cell, x and y are equally long -> split x = 2.
 *      Box [0,3)x[0,6) with the cells (0,0),(1,1),(2,2),(0,3),(1,4),(2,5):
 *      y is longest -> split y = 3. */
TVRAY_INLINE tvray_kd_split tvray_kd_choose_split_plane(tvray_cell3 a, tvray_cell3 b, tvray_u32 occupied, int axis,
                                                        int run_min, int run_max, int depth, int max_depth) {
  tvray_kd_split s;
  s.split_plane = 0;
  s.left_empty = 0;
  s.right_empty = 0;
  s.occupied = occupied;
  const tvray_u32 volume = tvray_kd_box_volume(a, b);
  if (occupied == 0u) {
    s.split_dim = TVRAY_KD_EMPTY;
    return s;
  }
  if (occupied == volume) {
    s.split_dim = volume == 1u ? TVRAY_KD_CELL : TVRAY_KD_FULL;
    return s;
  }
  if (depth >= max_depth) {
    s.split_dim = TVRAY_KD_MIXED;
    return s;
  }
  if (axis >= 0 && run_max > run_min) {
    s.split_dim = axis;
    tvray_kd_split_at_run(&s, tvray_kd_get(a, axis), tvray_kd_get(b, axis), run_min, run_max);
    return s;
  }
  int k = 0;
  for (int j = 1; j < 3; ++j)
    if (tvray_kd_get(b, j) - tvray_kd_get(a, j) > tvray_kd_get(b, k) - tvray_kd_get(a, k)) k = j;
  s.split_dim = k;
  s.split_plane = (tvray_kd_get(a, k) + tvray_kd_get(b, k)) / 2;
  return s;
}

/* One node's decision with either search; at max depth only the count is
 * needed (the node becomes a leaf whatever its slabs). */
TVRAY_INLINE tvray_kd_split tvray_kd_decide_scan(const TVRAY_GLOBAL tvray_u8* occupied, tvray_cell3 d, tvray_cell3 a,
                                                 tvray_cell3 b, int depth, int max_depth) {
  int axis = -1, run_min = 0, run_max = 0;
  const tvray_u32 n = depth >= max_depth ? tvray_kd_count_occupied_scan(occupied, d, a, b)
                                         : tvray_kd_max_empty_slabs_scan(occupied, d, a, b, &axis, &run_min, &run_max);
  return tvray_kd_choose_split_plane(a, b, n, axis, run_min, run_max, depth, max_depth);
}
TVRAY_INLINE tvray_kd_split tvray_kd_decide_summed(const TVRAY_GLOBAL tvray_u32* table, tvray_cell3 d, tvray_cell3 a,
                                                   tvray_cell3 b, int depth, int max_depth) {
  int axis = -1, run_min = 0, run_max = 0;
  const tvray_u32 n = depth >= max_depth ? tvray_count_occupied(table, d, a, b)
                                         : tvray_kd_max_empty_slabs_summed(table, d, a, b, &axis, &run_min, &run_max);
  return tvray_kd_choose_split_plane(a, b, n, axis, run_min, run_max, depth, max_depth);
}

/* Writes the decided node `live` into the arrays named by `layouts`
 * (TVRAY_KD_LAYOUT_* bits; the other pointer is not touched), and the
 * children the decision knows to be EMPTY as EMPTY leaves. Returns how many
 * children stay live (0, 1 or 2), stored in children[0..], left first. */
TVRAY_INLINE int tvray_kd_write_node(tvray_kd_live live, tvray_kd_split s, int layouts,
                                     TVRAY_GLOBAL tvray_kd_node_box8* box8,
                                     TVRAY_GLOBAL tvray_kd_node_compact2* compact2,
                                     TVRAY_PRIVATE tvray_kd_live* children) {
  tvray_cell3 a, b;
  tvray_kd_live_box(live, &a, &b);
  if (layouts & TVRAY_KD_LAYOUT_BOX8) box8[live.slot] = tvray_kd_make_box8(s.split_dim, s.split_plane, a, b);
  if (layouts & TVRAY_KD_LAYOUT_COMPACT2) compact2[live.slot] = tvray_kd_make_compact2(s.split_dim, s.split_plane);
  if (tvray_kd_is_leaf(s.split_dim)) return 0;
  tvray_cell3 left_b, right_a;
  tvray_kd_child_boxes(a, b, s.split_dim, s.split_plane, &left_b, &right_a);
  const tvray_u32 l = tvray_kd_left(live.slot), r = tvray_kd_right(live.slot);
  int n = 0;
  if (s.left_empty) {
    if (layouts & TVRAY_KD_LAYOUT_BOX8) box8[l] = tvray_kd_make_box8(TVRAY_KD_EMPTY, 0, a, left_b);
    if (layouts & TVRAY_KD_LAYOUT_COMPACT2) compact2[l] = tvray_kd_make_compact2(TVRAY_KD_EMPTY, 0);
  } else {
    children[n++] = tvray_kd_make_live(l, a, left_b);
  }
  if (s.right_empty) {
    if (layouts & TVRAY_KD_LAYOUT_BOX8) box8[r] = tvray_kd_make_box8(TVRAY_KD_EMPTY, 0, right_a, b);
    if (layouts & TVRAY_KD_LAYOUT_COMPACT2) compact2[r] = tvray_kd_make_compact2(TVRAY_KD_EMPTY, 0);
  } else {
    children[n++] = tvray_kd_make_live(r, right_a, b);
  }
  return n;
}

#endif /* TVRAY_KDTREE_H */
