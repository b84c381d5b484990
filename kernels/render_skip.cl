/* Ray casting with empty-space skipping: the naive renderer's ray, lattice
 * and compositing loop (kernels/tvray_composite_loop.h), fed only the
 * intervals a traversal of kernels/tvray_skip.h reports as possibly non-empty.
 * Build options: the sampler's (see tvray_sampler.h) and
 * -DTVRAY_SKIP_METHOD=<one of kernels/tvray_skip_method.h>, the structure
 * and traversal. The structure comes as bytes (octree codes, kd nodes of
 * node_stride bytes, cell occupancy or cell distances); kd methods walk
 * MIXED leaves cell by cell over cells_occ when mixed_dda is set. Per pixel
 * the kernel also writes the nodes or cells visited and the empty and filled
 * boxes met (debug views).
 * With -DTVRAY_ADAPTIVE each run is composited with strides, restarted at
 * stride 1 and never striding past the run's end: strides line up with the
 * runs, not with the naive ray's, so the image is not bitwise the adaptive
 * naive one (both stay within the adaptive error of the fixed-step image;
 * tests/test_adaptive.cpp measures it). */
#define TVRAY_REAL float
#include "tvray_render_params.h"
#include "tvray_band.h"
#include "tvray_skip_params.h"
#include "tvray_render_math.h"
#include "tvray_shade.h"
#include "tvray_sampler.h"
#include "tvray_composite_loop.h"
#include "tvray_skip_method.h"

#ifndef TVRAY_SKIP_METHOD
#error "define TVRAY_SKIP_METHOD (kernels/tvray_skip_method.h)"
#endif

typedef struct tvray_skip_visitor {
  tvray_shade s;
  tvray_vec3 o, d;
  float t_entry;
  int k_next, samples, status;
  int reads; /* the ray's chain of dependent sample reads, in batches */
  tvray_rgba acc;
  uint empty_boxes, filled_boxes;
  int have_run;       /* a run of filled intervals is pending */
  float run_t0, run_t1;
} tvray_skip_visitor;

#define TVRAY_SKIP_VISITOR_PARAMS TVRAY_VOLUME_PARAM, TVRAY_TF_SPACE const float *tf, __private tvray_skip_visitor *v
#define TVRAY_SKIP_VISITOR_ARGS TVRAY_VOLUME_ARG, tf, v

/* The interval iterator's visitor: the traversal reports boxes in ray order;
 * the visitor gathers the next run of contiguous filled ones and stops the
 * traversal at the empty box after it. The kernel composites the run and
 * resumes the traversal at the run's end (the stack traversals from the
 * stack they left, the others from the root): the "while-while" form of GPU
 * ray tracers, in which the rays of a SIMD group sample together instead of
 * one after another inside the traversal. */
inline int tvray_skip_visit(TVRAY_SKIP_VISITOR_PARAMS, float t0, float t1, int filled) {
  if (!filled) {
    if (v->have_run) return 1; /* revisited when the traversal resumes: not counted now */
    ++v->empty_boxes;
    return 0;
  }
  ++v->filled_boxes;
  if (!v->have_run) v->run_t0 = t0;
  v->run_t1 = t1;
  v->have_run = 1;
  return 0;
}

/* The work-group's stacks interleaved (see TVRAY_SKIP_SLOT): entry i of
 * work-item l at stacks[i * group size + l]. */
#define TVRAY_SKIP_STACK_STRIDE ((int)(get_local_size(0) * get_local_size(1)))
#include "tvray_skip.h"

/* The structure's interval iterator: where its traversal stands on the ray
 * (for the stack traversals, the stack and the depth a stopped walk resumes
 * from) and tvray_skip_next, which walks on from t_from and leaves the next
 * run of non-empty intervals in the visitor (have_run, run_t0..run_t1), or
 * none. One iterator per TVRAY_SKIP_METHOD over the traversals of
 * tvray_skip.h; the one compositing loop of render_skip consumes its runs. */
typedef struct tvray_skip_iter {
  __global const uchar* structure;
  __global const uchar* mixed_occ; /* kd methods: cell occupancy to walk MIXED leaves, or 0 */
  __local tvray_skip_stack_entry* stack;
  int node_stride, depth, stack_capacity;
  int cells[3];
  tvray_cell_ray r;
  float t1;      /* the ray's exit from the box */
  int sp;        /* stack traversals: the depth a stopped walk resumes from */
  uint visited;  /* nodes or cells visited */
  int status;    /* TVRAY_SKIP_DONE, _STOPPED (at the empty box after a run) or _BOUND_HIT */
} tvray_skip_iter;

TVRAY_INLINE void tvray_skip_next(__private tvray_skip_iter* it, float t_from, TVRAY_SKIP_VISITOR_PARAMS) {
  /* The counter and the stack depth as locals, whose address stays inside
   * the inlined walk: through `it` PoCL kept them in memory, a load and a
   * store per node. */
  uint visited = it->visited;
  int sp = it->sp;
#if TVRAY_SKIP_METHOD == TVRAY_SKIP_OCTREE_RESTART
  it->status = tvray_octree_restart(it->structure, it->depth, it->cells, &it->r, t_from, it->t1, &visited,
                                    TVRAY_SKIP_VISITOR_ARGS);
#elif TVRAY_SKIP_METHOD == TVRAY_SKIP_OCTREE_STACK
  it->status = tvray_octree_stack(it->structure, it->depth, it->cells, &it->r, t_from, it->t1, it->stack,
                                  it->stack_capacity, &sp, &visited, TVRAY_SKIP_VISITOR_ARGS);
#elif TVRAY_SKIP_METHOD == TVRAY_SKIP_KD_RESTART
  it->status = tvray_kd_restart(it->structure, it->node_stride, it->depth, it->mixed_occ, it->cells, &it->r, t_from,
                                it->t1, &visited, TVRAY_SKIP_VISITOR_ARGS);
#elif TVRAY_SKIP_METHOD == TVRAY_SKIP_KD_BACKTRACK
  it->status = tvray_kd_backtrack(it->structure, it->node_stride, it->depth, it->mixed_occ, it->cells, &it->r,
                                  t_from, it->t1, &visited, TVRAY_SKIP_VISITOR_ARGS);
#elif TVRAY_SKIP_METHOD == TVRAY_SKIP_KD_STACK
  it->status = tvray_kd_stack(it->structure, it->node_stride, it->depth, it->mixed_occ, it->cells, &it->r, t_from,
                              it->t1, it->stack, it->stack_capacity, &sp, &visited, TVRAY_SKIP_VISITOR_ARGS);
#elif TVRAY_SKIP_METHOD == TVRAY_SKIP_MACROCELL_DDA
  it->status = tvray_macrocell_dda(it->structure, it->cells, &it->r, t_from, it->t1, &visited,
                                   TVRAY_SKIP_VISITOR_ARGS);
#elif TVRAY_SKIP_METHOD == TVRAY_SKIP_DISTMAP_LEAP
  it->status = tvray_distmap_leap(it->structure, it->cells, &it->r, t_from, it->t1, &visited,
                                  TVRAY_SKIP_VISITOR_ARGS);
#else
#error "unknown TVRAY_SKIP_METHOD"
#endif
  it->visited = visited;
  it->sp = sp;
}

/* restrict on the read-only inputs lets NVIDIA's compiler load them through
 * the read-only data cache (ld.global.nc); structure and cells_occ may be one
 * buffer, which restrict allows since neither is written. */
__kernel void render_skip(const tvray_render_params p, TVRAY_VOLUME_PARAM, TVRAY_TF_SPACE const float* restrict tf,
                         __global float4* restrict image, __global uint* restrict samples_per_pixel,
                         __global uint4* restrict counts_per_pixel, __global uint* bound_hits,
                         __global const uchar* restrict structure, const tvray_skip_params sk,
                         __local tvray_skip_stack_entry* stacks, __global const uchar* restrict cells_occ,
                         __global const uchar* restrict stride_limits, __global const uchar* restrict sample_mask) {
  const int px = (int)get_global_id(0), py = tvray_band_row(&p); /* a launch is one band of the frame */
  const int lid = (int)(get_local_id(1) * get_local_size(0) + get_local_id(0));
  if (px >= p.width || py >= p.height) return;

  tvray_skip_visitor visitor;
  __private tvray_skip_visitor* v = &visitor;
  v->s = tvray_shade_from_params(&p);
  v->s.stride_limits = stride_limits; /* read only with -DTVRAY_ADAPTIVE=2 */
#ifdef TVRAY_SAMPLE_MASK
  v->s.sample_mask = sample_mask;
#endif
  tvray_camera_ray(tvray_make_vec3(p.eye[0], p.eye[1], p.eye[2]), p.plane_distance,
                   tvray_make_vec3(p.forward[0], p.forward[1], p.forward[2]),
                   tvray_make_vec3(p.right[0], p.right[1], p.right[2]),
                   tvray_make_vec3(p.up[0], p.up[1], p.up[2]), p.orthographic, px, py, p.width, p.height, &v->o,
                   &v->d);
  v->acc.r = v->acc.g = v->acc.b = v->acc.a = 0.0f;
  v->k_next = 0;
  v->samples = 0;
  v->reads = 0;
  v->status = TVRAY_RAY_OPEN;
  v->empty_boxes = v->filled_boxes = 0;
  v->have_run = 0;

  float t0 = 0.0f, t1 = 0.0f;
  const int hit = tvray_intersect_box(v->o, v->d, v->s.box_min,
                                      tvray_make_vec3(p.box_max[0], p.box_max[1], p.box_max[2]), &t0, &t1);
  v->t_entry = fmax(t0, 0.0f);
#ifdef TVRAY_PREINTEGRATED
  v->s.t_exit = t1;
#endif
  const float o[3] = {v->o.x, v->o.y, v->o.z}, d[3] = {v->d.x, v->d.y, v->d.z};
  const float cells_per_unit[3] = {p.voxels_per_unit[0] / (float)sk.cell_size,
                                   p.voxels_per_unit[1] / (float)sk.cell_size,
                                   p.voxels_per_unit[2] / (float)sk.cell_size};
  tvray_skip_iter it;
  it.structure = structure;
  it.mixed_occ = sk.mixed_dda ? cells_occ : 0;
  it.stack = stacks + lid;
  it.node_stride = sk.node_stride;
  it.depth = sk.depth;
  it.stack_capacity = sk.stack_capacity;
  it.cells[0] = sk.cells[0];
  it.cells[1] = sk.cells[1];
  it.cells[2] = sk.cells[2];
  it.r = tvray_make_cell_ray(o, d, p.box_min, cells_per_unit);
  it.t1 = t1;
  it.sp = 0;
  it.visited = 0;
  it.status = TVRAY_SKIP_DONE;
  float t_from = v->t_entry;
  int runs = tvray_skip_box_bound(it.cells); /* iterator calls left */
  if (hit) {
    for (;; --runs) {
      if (runs <= 0) {
        it.status = TVRAY_SKIP_BOUND_HIT;
        break;
      }
      tvray_skip_next(&it, t_from, TVRAY_SKIP_VISITOR_ARGS);
      if (!v->have_run) break;
      v->have_run = 0;
      const int before = v->samples;
      v->status = tvray_composite_interval(TVRAY_VOLUME_ARG, tf, &v->s, v->o, v->d, v->t_entry, v->run_t0, v->run_t1,
                                           &v->k_next, &v->acc, &v->samples);
      v->reads += tvray_interval_reads(v->samples - before);
      if (v->status != TVRAY_RAY_OPEN || it.status != TVRAY_SKIP_STOPPED) break;
      t_from = v->run_t1;
    }
    if (it.status == TVRAY_SKIP_STOPPED) it.status = TVRAY_SKIP_DONE;
  }
  if (hit && (it.status == TVRAY_SKIP_BOUND_HIT || v->status == TVRAY_RAY_BOUND_HIT)) atomic_inc(bound_hits);
  const size_t pixel = (size_t)py * (size_t)p.width + (size_t)px;
  image[pixel] = (float4)(v->acc.r, v->acc.g, v->acc.b, v->acc.a);
  samples_per_pixel[pixel] = (uint)v->samples;
  counts_per_pixel[pixel] = (uint4)(it.visited, v->empty_boxes, v->filled_boxes, (uint)v->reads);
}
