/* Ray casting with empty-space skipping: the naive renderer's ray, lattice
 * and compositing loop (kernels/tvray_composite_loop.h), fed only the
 * intervals a traversal of kernels/tvray_ess.h reports as possibly non-empty.
 * Build options: the sampler's (see tvray_sampler.h) and
 *   -DTVRAY_ESS_MODE=1 octree-restart   2 octree-stack
 *                    3 kd-restart       4 kd-backtrack   5 kd-stack
 *                    6 macrocell DDA    7 distance-map leap
 * and -DTVRAY_ESS_INLINE for the thesis's compositing schedule (see below),
 * or -DTVRAY_ESS_GROUP=N for group sampling (N items a work-group; below).
 * The structure comes as bytes (octree codes, kd nodes of node_stride bytes,
 * cell occupancy or cell distances); kd modes walk MIXED leaves cell by cell
 * over cells_occ when mixed_dda is set. Per pixel the kernel also writes the
 * nodes or cells visited and the empty and filled boxes met (debug views). */
#define TVRAY_REAL float
#include "tvray_render_params.h"
#include "tvray_render_math.h"
#include "tvray_shade.h"
#include "tvray_sampler.h"
#include "tvray_composite_loop.h"

#ifndef TVRAY_ESS_MODE
#error "define TVRAY_ESS_MODE (1..7)"
#endif

typedef struct tvray_ess_visitor {
  tvray_shade s;
  tvray_vec3 o, d;
  float t_entry;
  int k_next, samples, status;
  int reads; /* the ray's chain of sample reads: batches (group sampling: rounds until it ends) */
  tvray_rgba acc;
  uint empty_boxes, filled_boxes;
  int have_run;       /* deferred schedule: a run of filled intervals is pending */
  float run_t0, run_t1;
} tvray_ess_visitor;

#define TVRAY_ESS_VISITOR_PARAMS TVRAY_VOLUME_PARAM, TVRAY_TF_SPACE const float *tf, __private tvray_ess_visitor *v
#define TVRAY_ESS_VISITOR_ARGS TVRAY_VOLUME_ARG, tf, v

/* Two schedules, the same samples in the same order, so the same image:
 * - deferred (default; the "while-while" form of GPU ray tracers): the
 *   visitor only gathers the next run of contiguous filled intervals and
 *   stops the traversal at the empty box after it; the kernel composites the
 *   run and resumes the traversal at the run's end (the stack traversals
 *   from the stack they left, the others from the root). The rays of a SIMD
 *   group then sample together instead of one after another inside the
 *   traversal.
 * - -DTVRAY_ESS_INLINE, the thesis's: every filled interval is composited
 *   inside the traversal loop. */
inline int tvray_ess_visit(TVRAY_ESS_VISITOR_PARAMS, float t0, float t1, int filled) {
  if (!filled) {
#ifndef TVRAY_ESS_INLINE
    if (v->have_run) return 1; /* revisited when the traversal resumes: not counted now */
#endif
    ++v->empty_boxes;
    return 0;
  }
  ++v->filled_boxes;
#ifdef TVRAY_ESS_TRAVERSAL_ONLY /* developer: time the traversal alone (the image is not the naive one) */
  return 0;
#endif
#ifndef TVRAY_ESS_INLINE
  if (!v->have_run) v->run_t0 = t0;
  v->run_t1 = t1;
  v->have_run = 1;
  return 0;
#else
  const int before = v->samples;
  v->status = tvray_composite_interval(TVRAY_VOLUME_ARG, tf, &v->s, v->o, v->d, v->t_entry, t0, t1, &v->k_next,
                                       &v->acc, &v->samples);
  v->reads += tvray_interval_reads(v->samples - before);
  return v->status != TVRAY_RAY_OPEN;
#endif
}

/* The work-group's stacks interleaved (see TVRAY_ESS_SLOT): entry i of
 * work-item l at stacks[i * group size + l]. */
#define TVRAY_ESS_STACK_STRIDE ((int)(get_local_size(0) * get_local_size(1)))
#include "tvray_ess.h"

/* One traversal of the structure from T_FROM to t1, per TVRAY_ESS_MODE. */
#if TVRAY_ESS_MODE == 1
#define TVRAY_ESS_TRAVERSE(T_FROM) \
  traversal = tvray_octree_restart(structure, depth, cells, &r, (T_FROM), t1, &visited, TVRAY_ESS_VISITOR_ARGS);
#elif TVRAY_ESS_MODE == 2
#define TVRAY_ESS_TRAVERSE(T_FROM) \
  traversal = tvray_octree_stack(structure, depth, cells, &r, (T_FROM), t1, stack, stack_capacity, &sp, &visited, \
      TVRAY_ESS_VISITOR_ARGS);
#elif TVRAY_ESS_MODE == 3
#define TVRAY_ESS_TRAVERSE(T_FROM) \
  traversal = tvray_kd_restart(structure, node_stride, depth, mixed_occ, cells, &r, (T_FROM), t1, &visited, \
      TVRAY_ESS_VISITOR_ARGS);
#elif TVRAY_ESS_MODE == 4
#define TVRAY_ESS_TRAVERSE(T_FROM) \
  traversal = tvray_kd_backtrack(structure, node_stride, depth, mixed_occ, cells, &r, (T_FROM), t1, &visited, \
      TVRAY_ESS_VISITOR_ARGS);
#elif TVRAY_ESS_MODE == 5
#define TVRAY_ESS_TRAVERSE(T_FROM) \
  traversal = tvray_kd_stack(structure, node_stride, depth, mixed_occ, cells, &r, (T_FROM), t1, stack, \
      stack_capacity, &sp, &visited, TVRAY_ESS_VISITOR_ARGS);
#elif TVRAY_ESS_MODE == 6
#define TVRAY_ESS_TRAVERSE(T_FROM) \
  traversal = tvray_macrocell_dda(structure, cells, &r, (T_FROM), t1, &visited, TVRAY_ESS_VISITOR_ARGS);
#elif TVRAY_ESS_MODE == 7
#define TVRAY_ESS_TRAVERSE(T_FROM) \
  traversal = tvray_distmap_leap(structure, cells, &r, (T_FROM), t1, &visited, TVRAY_ESS_VISITOR_ARGS);
#else
#error "unknown TVRAY_ESS_MODE"
#endif

#if defined(TVRAY_ESS_GROUP) && !defined(TVRAY_ESS_INLINE)
/* Group sampling (developer option of the deferred schedule, -DTVRAY_ESS_GROUP=N
 * with N the work-group's size): in rounds, each ray finds its next run of
 * filled intervals, the work-group's items together read the samples of all
 * pending runs (TVRAY_SAMPLE_BATCH slots an item, shared out evenly among the
 * rays that still have runs), and each ray blends its own samples in lattice
 * order with tvray_blend_sample. A long ray whose neighbours have finished
 * gets its samples read by them in parallel, which shortens its chain of
 * dependent reads (README.md, "The longest ray"); the samples and their order
 * are the ones of tvray_composite_interval, so the image is the same. */
#define TVRAY_ESS_GROUPED 1
#define TVRAY_ESS_GROUP_SLOTS (TVRAY_ESS_GROUP * TVRAY_SAMPLE_BATCH)

/* Inclusive prefix sum of the items' x over the work-group (Hillis-Steele,
 * ping-pong between a and b; every item calls it). Returns the buffer that
 * holds the sums, valid until an item next writes a or b. */
inline __local int* tvray_group_scan(__local int* a, __local int* b, int lid, int x) {
  a[lid] = x;
  barrier(CLK_LOCAL_MEM_FENCE);
  for (int offset = 1; offset < TVRAY_ESS_GROUP; offset <<= 1) {
    b[lid] = a[lid] + (lid >= offset ? a[lid - offset] : 0);
    barrier(CLK_LOCAL_MEM_FENCE);
    __local int* swap = a;
    a = b;
    b = swap;
  }
  return a;
}
#endif

/* restrict on the read-only inputs lets NVIDIA's compiler load them through
 * the read-only data cache (ld.global.nc); structure and cells_occ may be one
 * buffer, which restrict allows since neither is written. */
__kernel void render_ess(const tvray_render_params p, TVRAY_VOLUME_PARAM, TVRAY_TF_SPACE const float* restrict tf,
                         __global float4* restrict image, __global uint* restrict samples_per_pixel,
                         __global uint4* restrict counts_per_pixel, __global uint* bound_hits,
                         __global const uchar* restrict structure, int node_stride, int cells_x, int cells_y,
                         int cells_z, int cell_size, int depth, __local tvray_ess_stack_entry* stacks,
                         int stack_capacity, __global const uchar* restrict cells_occ, int mixed_dda) {
  const int px = (int)get_global_id(0), py = (int)get_global_id(1);
  const int lid = (int)(get_local_id(1) * get_local_size(0) + get_local_id(0));
  __local tvray_ess_stack_entry* stack = stacks + lid;
#ifdef TVRAY_ESS_GROUPED
  /* Every item takes part in the rounds' barriers, also past the image. */
  __local float group_ray[7][TVRAY_ESS_GROUP]; /* a pending run's ray: o, d, t_entry */
  __local int group_k[TVRAY_ESS_GROUP];        /* and its first lattice index this round */
  __local int group_scan[2][TVRAY_ESS_GROUP];
  __local float group_value[TVRAY_ESS_GROUP_SLOTS];
  __local float4 group_colour[TVRAY_ESS_GROUP_SLOTS];
  const int in_image = px < p.width && py < p.height;
#else
  if (px >= p.width || py >= p.height) return;
  const int in_image = 1;
#endif

  tvray_ess_visitor visitor;
  __private tvray_ess_visitor* v = &visitor;
  v->s = tvray_shade_from_params(&p);
  tvray_camera_ray(tvray_make_vec3(p.eye[0], p.eye[1], p.eye[2]),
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
  uint visited = 0;
  int traversal = TVRAY_ESS_DONE;
  int sp = 0; /* stack traversals: the depth a stopped walk resumes from */

  float t0 = 0.0f, t1 = 0.0f;
  const int hit = in_image && tvray_intersect_box(v->o, v->d, v->s.box_min,
                                                  tvray_make_vec3(p.box_max[0], p.box_max[1], p.box_max[2]), &t0, &t1);
  v->t_entry = fmax(t0, 0.0f);
  const float o[3] = {v->o.x, v->o.y, v->o.z}, d[3] = {v->d.x, v->d.y, v->d.z};
  const float cells_per_unit[3] = {p.voxels_per_unit[0] / (float)cell_size, p.voxels_per_unit[1] / (float)cell_size,
                                   p.voxels_per_unit[2] / (float)cell_size};
  const tvray_cell_ray r = tvray_make_cell_ray(o, d, p.box_min, cells_per_unit);
  const int cells[3] = {cells_x, cells_y, cells_z};
  __global const uchar* mixed_occ = mixed_dda ? cells_occ : 0;
  float t_from = v->t_entry;
  int runs = tvray_ess_box_bound(cells); /* traversal calls left */
#if defined(TVRAY_ESS_INLINE)
  if (hit) TVRAY_ESS_TRAVERSE(v->t_entry);
#elif defined(TVRAY_ESS_GROUPED)
  int open = hit, pending = 0, k = 0, active_before = TVRAY_ESS_GROUP;
  /* The rounds' bound, the same for every item: a round takes a sample of a
   * ray's run, ends the run or walks to the next one. (A loop of barriers
   * needs one too: PoCL never leaves a for (;;) that holds barriers.) */
  const float bx = p.box_max[0] - p.box_min[0], by = p.box_max[1] - p.box_min[1], bz = p.box_max[2] - p.box_min[2];
  const float box_samples = sqrt(bx * bx + by * by + bz * bz) / v->s.step + 2.0f;
  const int round_bound = 2 * runs + 1 + (box_samples < 1.0e9f ? (int)box_samples : 1000000000);
  for (int round = 0; round < round_bound; ++round) {
    if (open) v->reads = round + 1; /* the rounds this ray keeps its work-group going */
    if (open && !pending) {
      if (runs-- <= 0) {
        traversal = TVRAY_ESS_BOUND_HIT;
        open = 0;
      } else {
        TVRAY_ESS_TRAVERSE(t_from);
        pending = open = v->have_run;
        v->have_run = 0;
        if (pending) k = tvray_interval_first(v->t_entry, v->s.step, v->run_t0, v->k_next);
      }
    }
    /* Slots asked for: the run's samples left, over-estimated by one so that
     * the sample past its end is usually read this round (the owner's exact
     * test decides), at most an even share of the slots among the rays that
     * had runs last round (never fewer now, so the slots suffice). */
    int want = 0;
    if (pending) {
      const float left = (v->run_t1 - tvray_lattice_t(v->t_entry, v->s.step, k)) / v->s.step;
      const int share = TVRAY_ESS_GROUP_SLOTS / active_before;
      want = left + 2.0f < (float)share ? (left > 0.0f ? (int)left + 2 : 1) : share;
      group_ray[0][lid] = v->o.x, group_ray[1][lid] = v->o.y, group_ray[2][lid] = v->o.z;
      group_ray[3][lid] = v->d.x, group_ray[4][lid] = v->d.y, group_ray[5][lid] = v->d.z;
      group_ray[6][lid] = v->t_entry;
      group_k[lid] = k;
    }
    /* One scan counts the rays with runs (high bits) and places their slots (low bits). */
    __local const int* scan = tvray_group_scan(group_scan[0], group_scan[1], lid, (pending << 16) | want);
    const int group_total = scan[TVRAY_ESS_GROUP - 1];
    if ((group_total >> 16) == 0) break; /* the same for every item */
    active_before = group_total >> 16;
    const int slots = group_total & 0xffff, first_slot = (scan[lid] & 0xffff) - want;
    /* Item lid reads slots lid + b * TVRAY_ESS_GROUP, b < TVRAY_SAMPLE_BATCH
     * (the shares keep slots <= TVRAY_ESS_GROUP_SLOTS), all reads in one
     * branch-free block so that their latencies overlap as in
     * tvray_composite_interval's batch (the owners' searches, which are
     * loops, come first); a slot past the last one re-reads the last and is
     * not stored. */
    if (lid < slots) {
      int owner[TVRAY_SAMPLE_BATCH], index[TVRAY_SAMPLE_BATCH];
      TVRAY_UNROLL
      for (int b = 0; b < TVRAY_SAMPLE_BATCH; ++b) {
        const int slot = min(lid + b * TVRAY_ESS_GROUP, slots - 1);
        int first = 0, hi = TVRAY_ESS_GROUP - 1; /* the first item whose slots end past this one */
        while (first < hi) {
          const int mid = (first + hi) >> 1;
          if ((scan[mid] & 0xffff) > slot) hi = mid; else first = mid + 1;
        }
        owner[b] = first;
        index[b] = group_k[first] + slot - (first > 0 ? scan[first - 1] & 0xffff : 0);
      }
      TVRAY_REAL value[TVRAY_SAMPLE_BATCH];
      TVRAY_UNROLL
      for (int b = 0; b < TVRAY_SAMPLE_BATCH; ++b) {
        const int i = owner[b];
        value[b] = tvray_lattice_value(TVRAY_VOLUME_ARG, &v->s,
                                       tvray_make_vec3(group_ray[0][i], group_ray[1][i], group_ray[2][i]),
                                       tvray_make_vec3(group_ray[3][i], group_ray[4][i], group_ray[5][i]),
                                       group_ray[6][i], index[b]);
      }
      tvray_rgba colour[TVRAY_SAMPLE_BATCH];
      TVRAY_UNROLL
      for (int b = 0; b < TVRAY_SAMPLE_BATCH; ++b) colour[b] = tvray_sample_colour(tf, &v->s, &value[b]);
      TVRAY_UNROLL
      for (int b = 0; b < TVRAY_SAMPLE_BATCH; ++b) {
        const int slot = lid + b * TVRAY_ESS_GROUP;
        if (slot < slots) {
          group_value[slot] = value[b];
          group_colour[slot] = (float4)(colour[b].r, colour[b].g, colour[b].b, colour[b].a);
        }
      }
    }
    barrier(CLK_LOCAL_MEM_FENCE);
    if (pending) { /* blend this round's samples of the run, as tvray_composite_interval does */
      int j = 0;
      for (; j < want; ++j) {
        v->k_next = k + j;
        if (!(tvray_lattice_t(v->t_entry, v->s.step, k + j) < v->run_t1)) break;
        const float4 c4 = group_colour[first_slot + j];
        tvray_rgba c;
        c.r = c4.x, c.g = c4.y, c.b = c4.z, c.a = c4.w;
        v->status = tvray_blend_sample(&v->s, group_value[first_slot + j], c, &v->acc, &v->samples);
        if (v->status == TVRAY_RAY_BOUND_HIT) break;
        v->k_next = k + j + 1;
        if (v->status == TVRAY_RAY_TERMINATED) break;
      }
      if (v->status != TVRAY_RAY_OPEN) {
        open = pending = 0;
      } else if (j < want) { /* the run is done: the traversal resumes at its end, if it stopped there */
        pending = 0;
        open = traversal == TVRAY_ESS_STOPPED;
        t_from = v->run_t1;
      } else {
        k += want;
      }
    }
  }
  if (open) traversal = TVRAY_ESS_BOUND_HIT; /* the rounds' bound stopped it */
  if (traversal == TVRAY_ESS_STOPPED) traversal = TVRAY_ESS_DONE;
#else
  if (hit) {
    for (;; --runs) {
      if (runs <= 0) {
        traversal = TVRAY_ESS_BOUND_HIT;
        break;
      }
      TVRAY_ESS_TRAVERSE(t_from);
      if (!v->have_run) break;
      v->have_run = 0;
      const int before = v->samples;
      v->status = tvray_composite_interval(TVRAY_VOLUME_ARG, tf, &v->s, v->o, v->d, v->t_entry, v->run_t0, v->run_t1,
                                           &v->k_next, &v->acc, &v->samples);
      v->reads += tvray_interval_reads(v->samples - before);
      if (v->status != TVRAY_RAY_OPEN || traversal != TVRAY_ESS_STOPPED) break;
      t_from = v->run_t1;
    }
    if (traversal == TVRAY_ESS_STOPPED) traversal = TVRAY_ESS_DONE;
  }
#endif
  if (hit && (traversal == TVRAY_ESS_BOUND_HIT || v->status == TVRAY_RAY_BOUND_HIT)) atomic_inc(bound_hits);
  if (!in_image) return;
  const size_t pixel = (size_t)py * (size_t)p.width + (size_t)px;
  image[pixel] = (float4)(v->acc.r, v->acc.g, v->acc.b, v->acc.a);
  samples_per_pixel[pixel] = (uint)v->samples;
  counts_per_pixel[pixel] = (uint4)(visited, v->empty_boxes, v->filled_boxes, (uint)v->reads);
}
