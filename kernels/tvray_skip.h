/* Empty-space skipping traversals (thesis 4.3) and the two baselines, shared
 * by kernels/render_skip.cl and the host tests. Every traversal walks a ray
 * over [t_lo, t_hi] (the volume box's part of the ray, as the naive renderer
 * computes it) and reports consecutive intervals, each either inside empty
 * space or possibly non-empty ("filled"), to the includer's visitor:
 *
 *   TVRAY_SKIP_VISITOR_PARAMS   parameter list the traversals take last
 *   TVRAY_SKIP_VISITOR_ARGS     the matching argument list
 *   int tvray_skip_visit(TVRAY_SKIP_VISITOR_PARAMS, float t0, float t1, int filled)
 *                              returns non-zero to stop (ray terminated)
 *
 * (A macro pair, not a struct, because an OpenCL image cannot be a struct
 * member.) The renderer composites the lattice samples of filled intervals.
 *
 * Exactness. All traversals work in cell coordinates (cell i spans [i, i+1))
 * and decide everything parametrically from one function, tvray_plane_t: which
 * side of a plane the ray is on at t (tvray_side_right) and where it leaves a
 * box (tvray_box_exit). So a box's exit and the next box's choice use the very
 * same float value, t strictly advances at every step, and kd-restart,
 * kd-backtrack and kd-stack report the same intervals. Samples the renderer
 * skips lie in empty intervals up to float error (far below half a voxel), and
 * an empty cell's min/max includes the one-voxel apron the trilinear stencil
 * of any point within half a voxel of the cell reads, so each skipped sample
 * has alpha exactly 0: the image is bitwise the naive one.
 *
 * Robustness. A zero (or -0) direction component is decided by the origin
 * alone (no 0 * inf); box bounds on the root's boundary are never exits, so a
 * ray leaves through t_hi; every loop has a bound, and hitting one returns
 * TVRAY_SKIP_BOUND_HIT for the caller to count.
 *
 * Every loop over the three axes is unrolled (TVRAY_UNROLL): PoCL left the
 * DDA's per-axis arrays on the stack and looped over them at run time,
 * 10 % more instructions per frame for the macrocell DDA (docs/performance.md). */
#ifndef TVRAY_SKIP_H
#define TVRAY_SKIP_H
#include "tvray_compat.h"
#include "octree.h"
#include "kdtree.h"

#ifndef TVRAY_SKIP_VISITOR_PARAMS
#error "define TVRAY_SKIP_VISITOR_PARAMS, TVRAY_SKIP_VISITOR_ARGS and tvray_skip_visit before including tvray_skip.h"
#endif

enum { TVRAY_SKIP_DONE = 0, TVRAY_SKIP_STOPPED = 1, TVRAY_SKIP_BOUND_HIT = 2 };

/* A ray in cell coordinates: p(t) = o + t d, with the world ray's t. */
typedef struct tvray_cell_ray {
  float o[3], d[3], inv[3];
} tvray_cell_ray;

/* A stack entry: a node and the ray parameter where the ray leaves it. */
typedef struct tvray_skip_stack_entry {
  tvray_u32 node;
  float t_end;
} tvray_skip_stack_entry;

/* Entry i of a work-item's stack. The includer may interleave the stacks of
 * a work-group (entry i of every work-item side by side, stride = the group's
 * size), so that work-items at the same depth hit distinct local-memory
 * banks; the host tests use contiguous stacks. */
#ifndef TVRAY_SKIP_STACK_STRIDE
#define TVRAY_SKIP_STACK_STRIDE 1
#endif
#define TVRAY_SKIP_SLOT(stack, i) ((stack)[(i) * (TVRAY_SKIP_STACK_STRIDE)])

/* Pushes (node, t_end) on a traversal stack; 0 if it is full. */
TVRAY_INLINE int tvray_skip_push(TVRAY_LOCAL tvray_skip_stack_entry* stack, TVRAY_PRIVATE int* sp, int capacity,
                                tvray_u32 node, float t_end) {
  if (*sp >= capacity) return 0;
  TVRAY_SKIP_SLOT(stack, *sp).node = node;
  TVRAY_SKIP_SLOT(stack, *sp).t_end = t_end;
  ++*sp;
  return 1;
}

/* The cell-space ray of a world ray; cells_per_unit = voxels per unit / cell size. */
TVRAY_INLINE tvray_cell_ray tvray_make_cell_ray(const float o[3], const float d[3], const float box_min[3],
                                                const float cells_per_unit[3]) {
  tvray_cell_ray r;
  TVRAY_UNROLL
  for (int a = 0; a < 3; ++a) {
    r.o[a] = (o[a] - box_min[a]) * cells_per_unit[a];
    r.d[a] = d[a] * cells_per_unit[a];
    r.inv[a] = r.d[a] != 0.0f ? 1.0f / r.d[a] : 0.0f; /* never used where d == 0 */
  }
  return r;
}

/* One of x, y, z by a run-time axis a, and v[a] = x, by compare-and-select.
 * The kd traversals pick the axis a node splits at run time; indexing the ray
 * or a box by it would put them in a per-work-item stack frame (GPU local
 * memory) instead of registers. The values go in by value: selects of
 * pointers would do the same harm. */
TVRAY_INLINE float tvray_sel3f(float x, float y, float z, int a) { return a == 0 ? x : a == 1 ? y : z; }
/* Component a of one of the ray's arrays. On CPUs (the host sets
 * TVRAY_CPU_DEVICE) an indexed read from the stack frame, where the ray lives
 * anyway: PoCL's selects became branches on the node's axis, which the data
 * makes unpredictable. */
#ifdef TVRAY_CPU_DEVICE
#define TVRAY_RAY_AXIS(v, a) ((v)[a])
#else
#define TVRAY_RAY_AXIS(v, a) tvray_sel3f((v)[0], (v)[1], (v)[2], a)
#endif
TVRAY_INLINE int tvray_sel3i(int x, int y, int z, int a) { return a == 0 ? x : a == 1 ? y : z; }
TVRAY_INLINE void tvray_set3i(TVRAY_PRIVATE int* v, int a, int x) {
  TVRAY_UNROLL
  for (int k = 0; k < 3; ++k)
    if (k == a) v[k] = x;
}

/* The plane rule on one axis of the ray, o + t d with inv = 1 / d: where it
 * crosses the plane (only for d != 0), and whether at t it is on the upper
 * side (x >= plane); at the crossing itself it is on the side it moves into. */
TVRAY_INLINE float tvray_axis_plane_t(float o, float inv, float plane) { return (plane - o) * inv; }
TVRAY_INLINE int tvray_axis_side_right(float o, float d, float inv, float t, int plane) {
  if (d > 0.0f) return t >= tvray_axis_plane_t(o, inv, (float)plane);
  if (d < 0.0f) return t < tvray_axis_plane_t(o, inv, (float)plane);
  return o >= (float)plane;
}

/* The same on axis a of a cell-space ray. */
TVRAY_INLINE float tvray_plane_t(const TVRAY_PRIVATE tvray_cell_ray* r, int a, float plane) {
  return tvray_axis_plane_t(r->o[a], r->inv[a], plane);
}
TVRAY_INLINE int tvray_side_right(const TVRAY_PRIVATE tvray_cell_ray* r, int a, float t, int plane) {
  return tvray_axis_side_right(r->o[a], r->d[a], r->inv[a], t, plane);
}

/* Where the ray leaves the box [lo, hi) of cells through a face that is not
 * on the root box [0, root_hi); +inf if none (the caller clips to t_hi). */
TVRAY_INLINE float tvray_box_exit(const TVRAY_PRIVATE tvray_cell_ray* r, const TVRAY_PRIVATE int* lo,
                                  const TVRAY_PRIVATE int* hi, const TVRAY_PRIVATE int* root_hi) {
  float t = INFINITY;
  TVRAY_UNROLL
  for (int a = 0; a < 3; ++a) {
    if (r->d[a] > 0.0f && hi[a] < root_hi[a]) t = fmin(t, tvray_plane_t(r, a, (float)hi[a]));
    if (r->d[a] < 0.0f && lo[a] > 0) t = fmin(t, tvray_plane_t(r, a, (float)lo[a]));
  }
  return t;
}

/* Does the decision rule put the ray at t inside [lo, hi)? Faces on the root
 * box always count as inside. */
TVRAY_INLINE int tvray_inside_box(const TVRAY_PRIVATE tvray_cell_ray* r, float t, const TVRAY_PRIVATE int* lo,
                                  const TVRAY_PRIVATE int* hi, const TVRAY_PRIVATE int* root_hi) {
  TVRAY_UNROLL
  for (int a = 0; a < 3; ++a) {
    if (lo[a] > 0 && !tvray_side_right(r, a, t, lo[a])) return 0;
    if (hi[a] < root_hi[a] && tvray_side_right(r, a, t, hi[a])) return 0;
  }
  return 1;
}

/* The cell of a grid of n cells along axis a that the decision rule puts the
 * ray in at t (a start from the rounded position, corrected by the rule). */
TVRAY_INLINE int tvray_locate_cell(const TVRAY_PRIVATE tvray_cell_ray* r, int a, float t, int n) {
  float x = r->o[a] + t * r->d[a];
  x = fmin(fmax(x, 0.0f), (float)(n - 1)); /* also maps NaN to 0 */
  int c = (int)x;
  while (c > 0 && !tvray_side_right(r, a, t, c)) --c;
  while (c < n - 1 && tvray_side_right(r, a, t, c + 1)) ++c;
  return c;
}

/* A bound on the boxes any traversal meets along one ray of a grid. */
TVRAY_INLINE int tvray_skip_box_bound(const TVRAY_PRIVATE int* cells) {
  return 2 * (cells[0] + cells[1] + cells[2]) + 16;
}

/* ---- macrocell grid ------------------------------------------------------*/

/* Where the ray leaves cell c of a grid of n cells along axis a through a
 * face that is not on the root box; +inf if none. The same planes and the
 * same arithmetic as tvray_box_exit, so a DDA that keeps these per axis meets
 * exactly the boxes and parameters that recomputing them per cell would. */
TVRAY_INLINE float tvray_cell_exit(const TVRAY_PRIVATE tvray_cell_ray* r, int a, int c, int n) {
  if (r->d[a] > 0.0f && c + 1 < n) return tvray_plane_t(r, a, (float)(c + 1));
  if (r->d[a] < 0.0f && c > 0) return tvray_plane_t(r, a, (float)c);
  return INFINITY;
}

/* Macrocell-grid 3-D DDA (Amanatides & Woo, as Open VKL walks its macrocells):
 * cell by cell; each axis keeps the parameter of its next exit plane,
 * computed from the integer plane when the ray enters a new cell on that
 * axis (never by accumulated increments), and the cell's index moves with
 * it. cells_occ: one uchar per cell, x fastest. */
TVRAY_INLINE int tvray_macrocell_dda(const TVRAY_GLOBAL tvray_u8* cells_occ, const TVRAY_PRIVATE int* cells,
                                     const TVRAY_PRIVATE tvray_cell_ray* r, float t_lo, float t_hi,
                                     TVRAY_PRIVATE tvray_u32* visited, TVRAY_SKIP_VISITOR_PARAMS) {
  float t = t_lo;
  if (!(t_hi > t_lo)) return TVRAY_SKIP_DONE;
  int c[3];
  float exit_t[3];
  TVRAY_UNROLL
  for (int a = 0; a < 3; ++a) {
    c[a] = tvray_locate_cell(r, a, t, cells[a]);
    exit_t[a] = tvray_cell_exit(r, a, c[a], cells[a]);
  }
  /* int offsets: a grid has far fewer than 2^31 cells (a cell is 4^3 voxels or more) */
  const int stride[3] = {1, cells[0], cells[0] * cells[1]};
  int idx = (c[2] * cells[1] + c[1]) * cells[0] + c[0];
  for (int guard = tvray_skip_box_bound(cells); t < t_hi; --guard) {
    if (guard <= 0) return TVRAY_SKIP_BOUND_HIT;
    ++*visited;
    const float te = fmin(fmin(fmin(exit_t[0], exit_t[1]), exit_t[2]), t_hi);
    if (!(te > t)) return TVRAY_SKIP_BOUND_HIT;
    if (tvray_skip_visit(TVRAY_SKIP_VISITOR_ARGS, t, te, cells_occ[idx] != 0)) return TVRAY_SKIP_STOPPED;
    TVRAY_UNROLL
    for (int a = 0; a < 3; ++a) /* step every axis whose face the ray leaves through at te */
      if (exit_t[a] == te) {
        const int dir = r->d[a] > 0.0f ? 1 : -1;
        c[a] += dir;
        idx += dir * stride[a];
        exit_t[a] = tvray_cell_exit(r, a, c[a], cells[a]);
      }
    t = te;
  }
  return TVRAY_SKIP_DONE;
}

/* ---- kd-tree (thesis 4.3.1 - 4.3.3) --------------------------------------
 * nodes: the tree array as bytes, stride 8 (box8) or 2 (compact2);
 * mixed_occ: the grid's occupancy to walk MIXED leaves with, or 0. */

TVRAY_INLINE int tvray_kd_dim(const TVRAY_GLOBAL tvray_u8* nodes, int stride, tvray_u32 i) {
  return nodes[(size_t)i * (size_t)stride];
}
TVRAY_INLINE int tvray_kd_plane(const TVRAY_GLOBAL tvray_u8* nodes, int stride, tvray_u32 i) {
  return nodes[(size_t)i * (size_t)stride + 1];
}

/* Descends from node i with box [lo, hi) to the leaf holding the ray at t;
 * returns the leaf and leaves its box in lo/hi (read from the node for box8,
 * narrowed on the way down for compact2). -1 if the tree is deeper than
 * max_depth (a corrupt tree: the caller reports a bound hit). */
TVRAY_INLINE int tvray_kd_descend(const TVRAY_GLOBAL tvray_u8* nodes, int stride, int max_depth,
                                  const TVRAY_PRIVATE tvray_cell_ray* r, float t, TVRAY_PRIVATE tvray_u32* i,
                                  TVRAY_PRIVATE int* lo, TVRAY_PRIVATE int* hi, TVRAY_PRIVATE tvray_u32* visited) {
  for (int depth = tvray_kd_depth_of(*i); depth <= max_depth; ++depth) {
    const int dim = tvray_kd_dim(nodes, stride, *i);
    ++*visited;
    if (tvray_kd_is_leaf(dim)) {
      if (stride == 8) {
        const size_t b = (size_t)*i * 8u;
        TVRAY_UNROLL
        for (int a = 0; a < 3; ++a) {
          lo[a] = nodes[b + 2 + (size_t)a];
          hi[a] = nodes[b + 5 + (size_t)a] + 1;
        }
      }
      return dim;
    }
    const int p = tvray_kd_plane(nodes, stride, *i);
    const int right = tvray_axis_side_right(TVRAY_RAY_AXIS(r->o, dim), TVRAY_RAY_AXIS(r->d, dim),
                                            TVRAY_RAY_AXIS(r->inv, dim), t, p);
    if (right) /* not set3i(right ? lo : hi, ...): a select of pointers */
      tvray_set3i(lo, dim, p);
    else
      tvray_set3i(hi, dim, p);
    *i = right ? tvray_kd_right(*i) : tvray_kd_left(*i);
  }
  return -1;
}

/* A kd leaf's part [t, te] of the ray. A MIXED leaf (max depth reached with
 * empty cells inside) is composited whole, as the thesis does, unless the
 * grid's occupancy is given (mixed_occ != 0): then the macrocell DDA walks the
 * leaf's cells, so its empty cells are skipped too and a ray takes exactly
 * the lattice samples that lie in occupied cells. */
TVRAY_INLINE int tvray_kd_leaf(int dim, const TVRAY_GLOBAL tvray_u8* mixed_occ, const TVRAY_PRIVATE int* cells,
                               const TVRAY_PRIVATE tvray_cell_ray* r, float t, float te,
                               TVRAY_PRIVATE tvray_u32* visited, TVRAY_SKIP_VISITOR_PARAMS) {
  if (dim == TVRAY_KD_MIXED && mixed_occ)
    return tvray_macrocell_dda(mixed_occ, cells, r, t, te, visited, TVRAY_SKIP_VISITOR_ARGS);
  return tvray_skip_visit(TVRAY_SKIP_VISITOR_ARGS, t, te, tvray_kd_is_filled(dim)) ? TVRAY_SKIP_STOPPED : TVRAY_SKIP_DONE;
}

/* kd-restart (4.3.1): every next leaf is searched from the root. */
TVRAY_INLINE int tvray_kd_restart(const TVRAY_GLOBAL tvray_u8* nodes, int stride, int max_depth,
                                  const TVRAY_GLOBAL tvray_u8* mixed_occ, const TVRAY_PRIVATE int* cells,
                                  const TVRAY_PRIVATE tvray_cell_ray* r, float t_lo, float t_hi,
                                  TVRAY_PRIVATE tvray_u32* visited, TVRAY_SKIP_VISITOR_PARAMS) {
  float t = t_lo;
  for (int guard = tvray_skip_box_bound(cells); t < t_hi; --guard) {
    if (guard <= 0) return TVRAY_SKIP_BOUND_HIT;
    tvray_u32 i = 0;
    int lo[3] = {0, 0, 0}, hi[3] = {cells[0], cells[1], cells[2]};
    const int dim = tvray_kd_descend(nodes, stride, max_depth, r, t, &i, lo, hi, visited);
    if (dim < 0) return TVRAY_SKIP_BOUND_HIT;
    const float te = fmin(tvray_box_exit(r, lo, hi, cells), t_hi);
    if (!(te > t)) return TVRAY_SKIP_BOUND_HIT; /* cannot happen: exits lie strictly ahead */
    const int leaf = tvray_kd_leaf(dim, mixed_occ, cells, r, t, te, visited, TVRAY_SKIP_VISITOR_ARGS);
    if (leaf != TVRAY_SKIP_DONE) return leaf;
    t = te;
  }
  return TVRAY_SKIP_DONE;
}

/* The box of the parent of node i from the box of i (compact2, thesis fig
 * 4.4): only the bound at the parent's split plane changes, and its value is
 * the split of the nearest ancestor above that cut the same axis on the
 * parent's other side (or the root's face). */
TVRAY_INLINE void tvray_kd_expand_to_parent(const TVRAY_GLOBAL tvray_u8* nodes, int stride,
                                            const TVRAY_PRIVATE int* cells, tvray_u32 i, TVRAY_PRIVATE int* lo,
                                            TVRAY_PRIVATE int* hi) {
  const tvray_u32 p = tvray_kd_parent(i);
  const int a = tvray_kd_dim(nodes, stride, p);
  const int from_left = tvray_kd_is_left_child(i);
  int bound = from_left ? tvray_sel3i(cells[0], cells[1], cells[2], a) : 0;
  for (tvray_u32 q = p; q != 0u;) {
    const tvray_u32 up = tvray_kd_parent(q);
    if (tvray_kd_dim(nodes, stride, up) == a && tvray_kd_is_left_child(q) == from_left) {
      bound = tvray_kd_plane(nodes, stride, up);
      break;
    }
    q = up;
  }
  if (from_left)
    tvray_set3i(hi, a, bound);
  else
    tvray_set3i(lo, a, bound);
}

/* The box of inner node i: read (box8) or expanded from its child's box. */
TVRAY_INLINE void tvray_kd_parent_box(const TVRAY_GLOBAL tvray_u8* nodes, int stride, const TVRAY_PRIVATE int* cells,
                                      tvray_u32 child, TVRAY_PRIVATE int* lo, TVRAY_PRIVATE int* hi) {
  if (stride == 8) {
    const size_t b = (size_t)tvray_kd_parent(child) * 8u;
    TVRAY_UNROLL
    for (int a = 0; a < 3; ++a) {
      lo[a] = nodes[b + 2 + (size_t)a];
      hi[a] = nodes[b + 5 + (size_t)a] + 1;
    }
  } else {
    tvray_kd_expand_to_parent(nodes, stride, cells, child, lo, hi);
  }
}

/* kd-backtrack (4.3.2): after a leaf, climb to the nearest ancestor that
 * holds the ray's new position (kdUpTraversal), then descend from there. */
TVRAY_INLINE int tvray_kd_backtrack(const TVRAY_GLOBAL tvray_u8* nodes, int stride, int max_depth,
                                    const TVRAY_GLOBAL tvray_u8* mixed_occ, const TVRAY_PRIVATE int* cells,
                                    const TVRAY_PRIVATE tvray_cell_ray* r, float t_lo, float t_hi,
                                    TVRAY_PRIVATE tvray_u32* visited, TVRAY_SKIP_VISITOR_PARAMS) {
  float t = t_lo;
  tvray_u32 i = 0;
  int lo[3] = {0, 0, 0}, hi[3] = {cells[0], cells[1], cells[2]};
  for (int guard = tvray_skip_box_bound(cells); t < t_hi; --guard) {
    if (guard <= 0) return TVRAY_SKIP_BOUND_HIT;
    const int dim = tvray_kd_descend(nodes, stride, max_depth, r, t, &i, lo, hi, visited);
    if (dim < 0) return TVRAY_SKIP_BOUND_HIT;
    const float te = fmin(tvray_box_exit(r, lo, hi, cells), t_hi);
    if (!(te > t)) return TVRAY_SKIP_BOUND_HIT;
    const int leaf = tvray_kd_leaf(dim, mixed_occ, cells, r, t, te, visited, TVRAY_SKIP_VISITOR_ARGS);
    if (leaf != TVRAY_SKIP_DONE) return leaf;
    t = te;
    while (i != 0u) {
      tvray_kd_parent_box(nodes, stride, cells, i, lo, hi);
      i = tvray_kd_parent(i);
      ++*visited;
      if (tvray_inside_box(r, t, lo, hi, cells)) break;
    }
  }
  return TVRAY_SKIP_DONE;
}

/* Starts a stack traversal at the root, or resumes a stopped one: *sp_io is
 * the stack depth a traversal left when its visitor stopped it (its leaf put
 * back on top, so the resumed walk meets that leaf again from t_lo), 0 for a
 * fresh start over [t_lo, t_hi]. Returns 0 if there is nothing to walk. */
TVRAY_INLINE int tvray_skip_stack_begin(TVRAY_LOCAL tvray_skip_stack_entry* stack, TVRAY_PRIVATE int* sp, int capacity,
                                       float t_lo, float t_hi) {
  if (*sp > 0) return 1;
  return t_hi > t_lo && tvray_skip_push(stack, sp, capacity, 0u, t_hi);
}

/* kd-stack (4.3.3): the far child is pushed with the ray's exit from it; the
 * stack (capacity >= max_depth + 1) lives in local memory on the device.
 * *sp_io: see tvray_skip_stack_begin; left at the depth to resume from when the
 * visitor stops the walk, else 0. */
TVRAY_INLINE int tvray_kd_stack(const TVRAY_GLOBAL tvray_u8* nodes, int stride, int max_depth,
                                const TVRAY_GLOBAL tvray_u8* mixed_occ, const TVRAY_PRIVATE int* cells,
                                const TVRAY_PRIVATE tvray_cell_ray* r, float t_lo, float t_hi,
                                TVRAY_LOCAL tvray_skip_stack_entry* stack, int capacity, TVRAY_PRIVATE int* sp_io,
                                TVRAY_PRIVATE tvray_u32* visited, TVRAY_SKIP_VISITOR_PARAMS) {
  float t = t_lo;
  int sp = *sp_io;
  *sp_io = 0;
  if (!tvray_skip_stack_begin(stack, &sp, capacity, t_lo, t_hi)) return TVRAY_SKIP_DONE;
  int guard = tvray_skip_box_bound(cells) * (max_depth + 2);
  while (sp > 0) {
    --sp;
    tvray_u32 i = TVRAY_SKIP_SLOT(stack, sp).node;
    float t_end = TVRAY_SKIP_SLOT(stack, sp).t_end;
    if (!(t_end > t)) continue;
    for (;;) {
      if (--guard <= 0) return TVRAY_SKIP_BOUND_HIT;
      const int dim = tvray_kd_dim(nodes, stride, i);
      ++*visited;
      if (tvray_kd_is_leaf(dim)) {
        const int leaf = tvray_kd_leaf(dim, mixed_occ, cells, r, t, t_end, visited, TVRAY_SKIP_VISITOR_ARGS);
        if (leaf == TVRAY_SKIP_STOPPED && tvray_skip_push(stack, &sp, capacity, i, t_end)) *sp_io = sp;
        if (leaf != TVRAY_SKIP_DONE) return leaf;
        t = t_end;
        break;
      }
      const int p = tvray_kd_plane(nodes, stride, i);
      const float ro = TVRAY_RAY_AXIS(r->o, dim);
      const float rd = TVRAY_RAY_AXIS(r->d, dim);
      if (rd == 0.0f) {
        i = ro >= (float)p ? tvray_kd_right(i) : tvray_kd_left(i);
        continue;
      }
      const float tp = tvray_axis_plane_t(ro, TVRAY_RAY_AXIS(r->inv, dim), (float)p);
      const tvray_u32 near_child = rd > 0.0f ? tvray_kd_left(i) : tvray_kd_right(i);
      const tvray_u32 far_child = rd > 0.0f ? tvray_kd_right(i) : tvray_kd_left(i);
      if (tp >= t_end) {
        i = near_child;
      } else if (tp <= t) {
        i = far_child;
      } else {
        if (!tvray_skip_push(stack, &sp, capacity, far_child, t_end)) return TVRAY_SKIP_BOUND_HIT;
        i = near_child;
        t_end = tp;
      }
    }
  }
  return TVRAY_SKIP_DONE;
}

/* ---- octree (thesis 4.3.4, 4.3.5) -----------------------------------------
 * nodes: one code per node (kernels/octree.h), depth D, root box [0, 2^D)^3
 * over a grid of `cells` (the rest is EMPTY padding). */

/* The child side of a mid plane. Planes at or beyond the grid's face (the
 * padding) always give the lower side, so the octree is clipped to the grid
 * exactly as the kd-tree and the cell walks are: a ray on or just past a
 * face of the grid still sees the face's cells, as the naive sampler does. */
TVRAY_INLINE int tvray_octree_side(const TVRAY_PRIVATE tvray_cell_ray* r, int a, float t, int mid,
                                   const TVRAY_PRIVATE int* cells) {
  return mid < cells[a] ? tvray_side_right(r, a, t, mid) : 0;
}

/* octree-restart (4.3.4): descend from the root to the leaf at t, choosing
 * the child by the three mid planes. */
TVRAY_INLINE int tvray_octree_restart(const TVRAY_GLOBAL tvray_u8* nodes, int depth, const TVRAY_PRIVATE int* cells,
                                      const TVRAY_PRIVATE tvray_cell_ray* r, float t_lo, float t_hi,
                                      TVRAY_PRIVATE tvray_u32* visited, TVRAY_SKIP_VISITOR_PARAMS) {
  float t = t_lo;
  for (int guard = tvray_skip_box_bound(cells); t < t_hi; --guard) {
    if (guard <= 0) return TVRAY_SKIP_BOUND_HIT;
    tvray_oct_index node = 0;
    int level = 0, code = 0;
    int coord[3] = {0, 0, 0};
    for (;;) {
      code = nodes[node];
      ++*visited;
      if (code != TVRAY_OCT_MIXED || level >= depth) break;
      const int half_side = 1 << (depth - level - 1);
      int c = 0;
      TVRAY_UNROLL
      for (int a = 0; a < 3; ++a) {
        const int bit = tvray_octree_side(r, a, t, (2 * coord[a] + 1) * half_side, cells);
        coord[a] = 2 * coord[a] + bit;
        c |= bit << a;
      }
      node = tvray_octree_child(level, node, c);
      ++level;
    }
    const int size = 1 << (depth - level);
    int lo[3], hi[3];
    TVRAY_UNROLL
    for (int a = 0; a < 3; ++a) {
      lo[a] = coord[a] * size;
      hi[a] = lo[a] + size < cells[a] ? lo[a] + size : cells[a];
    }
    const float te = fmin(tvray_box_exit(r, lo, hi, cells), t_hi);
    if (!(te > t)) return TVRAY_SKIP_BOUND_HIT;
    if (tvray_skip_visit(TVRAY_SKIP_VISITOR_ARGS, t, te, code != TVRAY_OCT_EMPTY)) return TVRAY_SKIP_STOPPED;
    t = te;
  }
  return TVRAY_SKIP_DONE;
}

/* Level of the node at array index `node`. */
TVRAY_INLINE int tvray_octree_level_of(tvray_oct_index node) {
  int level = 0;
  while (tvray_octree_level_offset(level + 1) <= node) ++level;
  return level;
}

/* octree-stack (4.3.5): a mixed node's children that the ray meets, in the
 * order it meets them (the mid planes it crosses inside the node, sorted),
 * go on the stack with their exit parameters; capacity >= 3 D + 1. */
TVRAY_INLINE int tvray_octree_stack(const TVRAY_GLOBAL tvray_u8* nodes, int depth, const TVRAY_PRIVATE int* cells,
                                    const TVRAY_PRIVATE tvray_cell_ray* r, float t_lo, float t_hi,
                                    TVRAY_LOCAL tvray_skip_stack_entry* stack, int capacity, TVRAY_PRIVATE int* sp_io,
                                    TVRAY_PRIVATE tvray_u32* visited, TVRAY_SKIP_VISITOR_PARAMS) {
  float t = t_lo;
  int sp = *sp_io;
  *sp_io = 0;
  if (!tvray_skip_stack_begin(stack, &sp, capacity, t_lo, t_hi)) return TVRAY_SKIP_DONE;
  int guard = tvray_skip_box_bound(cells) * (depth + 2);
  while (sp > 0) {
    --sp;
    tvray_oct_index node = TVRAY_SKIP_SLOT(stack, sp).node;
    float t_end = TVRAY_SKIP_SLOT(stack, sp).t_end;
    if (!(t_end > t)) continue;
    int level = tvray_octree_level_of(node);
    tvray_u32 ux, uy, uz;
    tvray_morton_decode(node - tvray_octree_level_offset(level), &ux, &uy, &uz);
    int coord[3] = {(int)ux, (int)uy, (int)uz};
    for (;;) {
      if (--guard <= 0) return TVRAY_SKIP_BOUND_HIT;
      const int code = nodes[node];
      ++*visited;
      if (code != TVRAY_OCT_MIXED || level >= depth) {
        if (tvray_skip_visit(TVRAY_SKIP_VISITOR_ARGS, t, t_end, code != TVRAY_OCT_EMPTY)) {
          if (tvray_skip_push(stack, &sp, capacity, node, t_end)) *sp_io = sp;
          return TVRAY_SKIP_STOPPED;
        }
        t = t_end;
        break;
      }
      const int half_side = 1 << (depth - level - 1);
      int c = 0;
      float tm[3];
      TVRAY_UNROLL
      for (int a = 0; a < 3; ++a) {
        const int mid = (2 * coord[a] + 1) * half_side;
        c |= tvray_octree_side(r, a, t, mid, cells) << a;
        tm[a] = INFINITY;
        if (r->d[a] != 0.0f && mid < cells[a]) {
          const float tc = tvray_plane_t(r, a, (float)mid);
          if (t < tc && tc < t_end) tm[a] = tc; /* crossed inside: the child bit flips there */
        }
      }
      /* Sort the three crossings with their axis bits (compare-and-swap, as
       * the thesis sorts). Values are swapped, not indices, and the children
       * go straight to their stack slots: arrays indexed at run time would
       * live in a per-work-item stack frame on GPUs. */
      float t0 = tm[0], t1 = tm[1], t2 = tm[2];
      int m0 = 1, m1 = 2, m2 = 4;
      if (t1 < t0) { const float u = t0; t0 = t1; t1 = u; const int w = m0; m0 = m1; m1 = w; }
      if (t2 < t1) { const float u = t1; t1 = t2; t2 = u; const int w = m1; m1 = m2; m2 = w; }
      if (t1 < t0) { const float u = t0; t0 = t1; t1 = u; const int w = m0; m0 = m1; m1 = w; }
      /* The children in ray order: child k covers [start_k, start_k+1), equal
       * crossings flip together. The ray goes on into child 0; children
       * 1 .. n-1 go on the stack, child 1 on top (child k at base - k). */
      const int n = 1 + (t0 < INFINITY) + (t1 < INFINITY && t1 != t0) + (t2 < INFINITY && t2 != t1);
      if (sp + n - 1 > capacity) return TVRAY_SKIP_BOUND_HIT;
      const int base = sp + n - 1;
      int cur = c, k = 0; /* the child entered last */
      float first_end = t_end;
      TVRAY_UNROLL
      for (int j = 0; j < 3; ++j) {
        const float tc = j == 0 ? t0 : j == 1 ? t1 : t2;
        if (!(tc < INFINITY)) break;
        cur ^= j == 0 ? m0 : j == 1 ? m1 : m2;
        if (j > 0 && tc == (j == 1 ? t0 : t1)) { /* flips together with the previous crossing */
          TVRAY_SKIP_SLOT(stack, base - k).node = (tvray_u32)tvray_octree_child(level, node, cur);
          continue;
        }
        if (k == 0)
          first_end = tc;
        else
          TVRAY_SKIP_SLOT(stack, base - k).t_end = tc;
        ++k;
        TVRAY_SKIP_SLOT(stack, base - k).node = (tvray_u32)tvray_octree_child(level, node, cur);
      }
      if (k > 0) TVRAY_SKIP_SLOT(stack, base - k).t_end = t_end;
      sp = base;
      TVRAY_UNROLL
      for (int a = 0; a < 3; ++a) coord[a] = 2 * coord[a] + ((c >> a) & 1);
      node = tvray_octree_child(level, node, c);
      ++level;
      t_end = first_end;
    }
  }
  return TVRAY_SKIP_DONE;
}

/* ---- distance map ----------------------------------------------------------*/

/* Chebyshev distance-map leaping (Deakin & Knackstedt 2020): in an empty cell
 * of distance d the cube of cells within d - 1 is empty, so the ray leaves
 * that cube in one step. dist: one uchar per cell (0 = occupied). */
TVRAY_INLINE int tvray_distmap_leap(const TVRAY_GLOBAL tvray_u8* dist, const TVRAY_PRIVATE int* cells,
                                    const TVRAY_PRIVATE tvray_cell_ray* r, float t_lo, float t_hi,
                                    TVRAY_PRIVATE tvray_u32* visited, TVRAY_SKIP_VISITOR_PARAMS) {
  float t = t_lo;
  for (int guard = tvray_skip_box_bound(cells); t < t_hi; --guard) {
    if (guard <= 0) return TVRAY_SKIP_BOUND_HIT;
    ++*visited;
    int c[3];
    TVRAY_UNROLL
    for (int a = 0; a < 3; ++a) c[a] = tvray_locate_cell(r, a, t, cells[a]);
    const size_t idx = ((size_t)c[2] * (size_t)cells[1] + (size_t)c[1]) * (size_t)cells[0] + (size_t)c[0];
    const int radius = (int)dist[idx] - 1; /* -1 for an occupied cell: the cell itself */
    int lo[3], hi[3];
    TVRAY_UNROLL
    for (int a = 0; a < 3; ++a) {
      const int reach = radius > 0 ? radius : 0;
      lo[a] = c[a] - reach < 0 ? 0 : c[a] - reach;
      hi[a] = c[a] + reach + 1 > cells[a] ? cells[a] : c[a] + reach + 1;
    }
    const float te = fmin(tvray_box_exit(r, lo, hi, cells), t_hi);
    if (!(te > t)) return TVRAY_SKIP_BOUND_HIT;
    if (tvray_skip_visit(TVRAY_SKIP_VISITOR_ARGS, t, te, radius < 0)) return TVRAY_SKIP_STOPPED;
    t = te;
  }
  return TVRAY_SKIP_DONE;
}

#endif /* TVRAY_SKIP_H */
