/* The one compositing loop: samples the fixed lattice inside [t_begin, t_end)
 * and blends front to back. The naive renderer calls it once per ray with the
 * whole box; empty-space skippers call it once per non-empty interval.
 *
 * The includer defines, before including:
 *   TVRAY_REAL (and tvray_render_math.h, tvray_shade.h), TVRAY_VOLUME_PARAM / TVRAY_VOLUME_ARG (the volume argument), and
 *   TVRAY_REAL tvray_sample(TVRAY_VOLUME_PARAM, const tvray_shade* s, tvray_vec3 voxel_coord)
 * which returns the trilinear sample (NaN where the stencil touches a NaN voxel).
 * With -DTVRAY_LIGHTING, samples that show are shaded (tvray_lighting.h).
 * kernels/tvray_sampler.h does this for the device, host/render/reference_renderer.cpp
 * for the double-precision reference. No include guard, as for tvray_render_math.h. */

/* Samples read together (see the loop): a tuning knob that the host sets per
 * device and kernel (host/render/renderer.cpp); the same image for any value >= 1. */
#ifndef TVRAY_SAMPLE_BATCH
#define TVRAY_SAMPLE_BATCH 1
#endif

/* -DTVRAY_FINITE_SAMPLES (the host sets it for integer voxels with a finite
 * value origin and to_tf): every sample and its TF coordinate is a number
 * (finite d = sample - origin times finite to_tf is never NaN), so the NaN
 * guards of the hot loop are compiled out: 12 % fewer instructions per naive
 * sample on PoCL (docs/performance.md). */
#ifdef TVRAY_FINITE_SAMPLES
#define TVRAY_IS_NUMBER(x) 1
#else
#define TVRAY_IS_NUMBER(x) ((x) == (x))
#endif

enum { TVRAY_RAY_OPEN = 0, TVRAY_RAY_TERMINATED = 1, TVRAY_RAY_BOUND_HIT = 2 };

/* Adaptive sampling (kernels/tvray_adaptive.h): the device fixes the mode at
 * build time (-DTVRAY_ADAPTIVE=1 thesis, 2 bounded; host/render/renderer.cpp),
 * so the fixed-step loop is compiled alone and stays as fast; the host
 * reference defines TVRAY_ADAPTIVE_MODE(s) as the shade's run-time mode. */
#ifndef TVRAY_ADAPTIVE_OFF
#define TVRAY_ADAPTIVE_OFF 0
#define TVRAY_ADAPTIVE_THESIS 1
#define TVRAY_ADAPTIVE_BOUNDED 2
#endif
#ifndef TVRAY_ADAPTIVE
#define TVRAY_ADAPTIVE TVRAY_ADAPTIVE_OFF
#endif
#ifndef TVRAY_ADAPTIVE_MODE
#define TVRAY_ADAPTIVE_MODE(s) TVRAY_ADAPTIVE
#endif

/* The value sampled at lattice index k of the ray o + t d (entered at t_entry). */
TVRAY_INLINE TVRAY_REAL tvray_lattice_value(TVRAY_VOLUME_PARAM, const TVRAY_PRIVATE tvray_shade* s, tvray_vec3 o,
                                            tvray_vec3 d, TVRAY_REAL t_entry, int k) {
  TVRAY_REAL t = tvray_lattice_t(t_entry, s->step, k);
  return tvray_sample(TVRAY_VOLUME_ARG, s, tvray_voxel_coord(tvray_madd(o, t, d), s->box_min, s->voxels_per_unit));
}

#ifdef TVRAY_LIGHTING
#include "tvray_lighting.h"

/* The voxel coordinate of lattice sample k, as tvray_lattice_value samples it. */
TVRAY_INLINE tvray_vec3 tvray_lattice_voxel(const TVRAY_PRIVATE tvray_shade* s, tvray_vec3 o, tvray_vec3 d,
                                            TVRAY_REAL t_entry, int k) {
  return tvray_voxel_coord(tvray_madd(o, tvray_lattice_t(t_entry, s->step, k), d), s->box_min, s->voxels_per_unit);
}
#endif

/* The transfer function's colour of a sampled value, which becomes its table
 * coordinate (NaN stays NaN: tvray_blend_sample skips it). */
TVRAY_INLINE tvray_rgba tvray_sample_colour(const TVRAY_TF_SPACE float* tf, const TVRAY_PRIVATE tvray_shade* s,
                                            TVRAY_PRIVATE TVRAY_REAL* value) {
  *value = tvray_tf_coord(*value, s->value_origin, s->value_to_tf);
  return tvray_tf_lookup(tf, s->tf_size, TVRAY_IS_NUMBER(*value) ? *value : (TVRAY_REAL)0);
}

/* The colour lattice sample k is blended with: with -DTVRAY_LIGHTING and the
 * shade's lighting on, lit (tvray_lighting.h). Only samples that show are
 * lit: empty ones cost nothing extra, and opacity, hence emptiness, is
 * unchanged. */
TVRAY_INLINE tvray_rgba tvray_blend_colour(TVRAY_VOLUME_PARAM, const TVRAY_PRIVATE tvray_shade* s, tvray_vec3 o,
                                           tvray_vec3 d, TVRAY_REAL t_entry, int k, TVRAY_REAL value, tvray_rgba col) {
#ifdef TVRAY_LIGHTING
  if (tvray_lighting_on(s) && col.a > (TVRAY_REAL)0 && value == value)
    return tvray_lit_colour(TVRAY_VOLUME_ARG, s, tvray_lattice_voxel(s, o, d, t_entry, k), d, col);
#endif
  return col;
}

/* -DTVRAY_SCALAR_SAMPLES keeps the scalar batch (a developer switch for
 * measuring: --build-options). Otherwise a device batch of four samples from
 * the padded integer sampler with finite TF coordinates (the CPU default) is
 * read and looked up four lanes at a time: each lane is the scalar path's
 * value and colour bit for bit (the same operations, each correctly rounded,
 * in separate statements where the scalar path has separate functions, so
 * no contraction differs); tests/test_render.cpp compares the layouts. */
#if defined(__OPENCL_VERSION__) && defined(TVRAY_HAVE_SAMPLE4) && defined(TVRAY_FINITE_SAMPLES) && \
    TVRAY_SAMPLE_BATCH == 4 && !defined(TVRAY_SCALAR_SAMPLES)
#define TVRAY_VECTOR_SAMPLES 1

/* tvray_lattice_t of lattice samples k .. k + 3. */
TVRAY_INLINE float4 tvray_lattice_t4(float t_entry, float step, int k) {
  return t_entry + (convert_float4((int4)(k) + (int4)(0, 1, 2, 3)) + 0.5f) * step;
}

/* The stencils tvray_lattice_value reads for the lattice samples at t (from
 * tvray_lattice_t4); tvray_read_stencils4 gives their values. */
TVRAY_INLINE tvray_stencils4 tvray_lattice_stencils4(const __private tvray_shade* s, tvray_vec3 o, tvray_vec3 d,
                                                     float4 t) {
  const float4 px = o.x + t * d.x, py = o.y + t * d.y, pz = o.z + t * d.z;
  const float4 cx = (px - s->box_min.x) * s->voxels_per_unit.x;
  const float4 cy = (py - s->box_min.y) * s->voxels_per_unit.y;
  const float4 cz = (pz - s->box_min.z) * s->voxels_per_unit.z;
  return tvray_locate_stencils4(s, cx, cy, cz);
}

/* -DTVRAY_SAMPLE_MASK (the host's choice for skipping kernels on CPUs,
 * host/render/renderer.cpp): s->sample_mask holds, at each stencil's padded
 * offset, whether a sample that reads it can be visible (kernels/
 * emptiness.cl, classify_stencils: tvray_cell_occupied of its 8 voxels). A
 * batch whose stencils are all transparent has alpha exactly 0 in every
 * lane, whose blends change nothing (tvray_blend_batch4): it is counted and
 * passed without reading the volume or the table. */
#ifdef TVRAY_SAMPLE_MASK
TVRAY_INLINE int tvray_stencils_visible4(const __private tvray_shade* s, uint4 off) {
  return (s->sample_mask[off.s0] | s->sample_mask[off.s1] | s->sample_mask[off.s2] | s->sample_mask[off.s3]) != 0;
}
#endif

/* tvray_sample_colour of four sampled values: their TF coordinates go to
 * value[], their colours to col[]. */
TVRAY_INLINE void tvray_sample_colours4(const TVRAY_TF_SPACE float* tf, const __private tvray_shade* s, float4 v,
                                        __private float* value, __private tvray_rgba* col) {
  const float4 dv = v - s->value_origin;
  const float4 u = dv * s->value_to_tf;
  const float4 x = fmin(fmax(u, 0.0f), 1.0f) * (float)(s->tf_size - 1);
  const int4 i0 = convert_int4_rtz(x);
  const float4 w = x - convert_float4(i0);
#ifdef TVRAY_TF_PAIRS
  /* -DTVRAY_TF_PAIRS (CPUs): the table's pairs (tvray_render_math.h), whose
   * difference is the host's float subtraction, as the one here would be (0
   * at the last entry, where i + 1 clamps to i): one base and no clamp per
   * lane, and e0 + w d is the lerp's own expression. */
  const uint4 b0 = convert_uint4(i0) * (uint)(TVRAY_TF_PAIR_FLOATS * sizeof(float));
  const TVRAY_TF_SPACE uchar* entries = (const TVRAY_TF_SPACE uchar*)(tf + TVRAY_TF_PAIRS_AT(s->tf_size));
#define TVRAY_COLOUR4_(j, lane)                                                  \
  do {                                                                         \
    const float4 e0 = *(const TVRAY_TF_SPACE float4*)(entries + b0.lane);      \
    const float4 de = *(const TVRAY_TF_SPACE float4*)(entries + b0.lane + 16); \
    const float4 c = e0 + w.lane * de;                                         \
    value[j] = u.lane;                                                         \
    col[j].r = c.x, col[j].g = c.y, col[j].b = c.z, col[j].a = c.w;            \
  } while (0)
#else
  const int4 i1 = min(i0 + 1, s->tf_size - 1);
  /* byte offsets of the entries, unsigned: no sign extension per read */
  const uint4 b0 = convert_uint4(i0) << 4, b1 = convert_uint4(i1) << 4;
  const TVRAY_TF_SPACE uchar* entries = (const TVRAY_TF_SPACE uchar*)tf;
#define TVRAY_COLOUR4_(j, lane)                                                 \
  do {                                                                        \
    const float4 e0 = *(const TVRAY_TF_SPACE float4*)(entries + b0.lane);     \
    const float4 e1 = *(const TVRAY_TF_SPACE float4*)(entries + b1.lane);     \
    const float4 c = e0 + w.lane * (e1 - e0);                                 \
    value[j] = u.lane;                                                        \
    col[j].r = c.x, col[j].g = c.y, col[j].b = c.z, col[j].a = c.w;           \
  } while (0)
#endif
  TVRAY_COLOUR4_(0, s0);
  TVRAY_COLOUR4_(1, s1);
  TVRAY_COLOUR4_(2, s2);
  TVRAY_COLOUR4_(3, s3);
#undef TVRAY_COLOUR4_
}
#endif

/* Counts one sample (value as tvray_sample_colour left it, colour col) and
 * blends it front to back into acc. Returns TVRAY_RAY_BOUND_HIT, without
 * counting it, if the per-ray sample bound stops the ray first, and
 * TVRAY_RAY_TERMINATED once the opacity reaches the early-termination
 * threshold. */
TVRAY_INLINE int tvray_blend_sample_at(const TVRAY_PRIVATE tvray_shade* s, TVRAY_REAL exponent, TVRAY_REAL value,
                                       tvray_rgba col, TVRAY_PRIVATE tvray_rgba* acc, TVRAY_PRIVATE int* samples) {
  if (*samples >= s->max_samples) return TVRAY_RAY_BOUND_HIT;
  ++*samples;
  if (!TVRAY_IS_NUMBER(value)) return TVRAY_RAY_OPEN; /* non-finite voxels are transparent */
  const TVRAY_REAL alpha = tvray_correct_opacity(col.a, s->density, exponent);
#ifdef TVRAY_CPU_DEVICE
  /* CPUs: blended at alpha 0 too, where it adds exact zeros (w = (1 - acc.a)
   * 0 = 0 and the table's colours are finite): acc is unchanged bit for bit,
   * and the hot loop has no branch on a sample's opacity, which CPUs
   * mispredict at every edge of an object. Termination still needs alpha >
   * 0 (a threshold <= 0 ends a ray at its first visible sample, not its
   * first sample). Not on GPUs: NVIDIA's compiler fuses a product into a
   * later statement's sum where it sees fit, and the straight-line blend
   * let it fuse differently in the naive and the skipping kernels (1 ulp
   * apart, tests/test_skip.cpp on an H100); PoCL fuses only within one
   * expression, as OpenCL C's FP_CONTRACT says. */
  tvray_composite(acc, col, alpha);
  return ((alpha > (TVRAY_REAL)0) & (acc->a >= s->ert_threshold)) ? TVRAY_RAY_TERMINATED : TVRAY_RAY_OPEN;
#else
  if (alpha > (TVRAY_REAL)0) {
    tvray_composite(acc, col, alpha);
    if (acc->a >= s->ert_threshold) return TVRAY_RAY_TERMINATED;
  }
  return TVRAY_RAY_OPEN;
#endif
}

#if defined(TVRAY_VECTOR_SAMPLES) && defined(TVRAY_CPU_DEVICE)
/* tvray_blend_sample_at for the first n (1..4) samples of a batch, in order,
 * with one branch per batch instead of three per sample: the opacities are
 * corrected four at a time, a sample past the interval blends at alpha 0 (an
 * exact no-op, as above), and the first sample that ends the ray picks the
 * colour kept. Bit for bit the sequential blends: the same w, the colour's
 * fused acc + w c, the opacity's acc + w. The caller checks the sample bound
 * first. Returns the samples taken in *taken. */
TVRAY_INLINE int tvray_blend_batch4(const __private tvray_shade* s, float exponent, const __private tvray_rgba* col,
                                    int n, __private tvray_rgba* acc, __private int* samples,
                                    __private int* taken) {
  float4 alpha;
  if (exponent == 1.0f) {
    alpha = fmin(fmax((float4)(col[0].a, col[1].a, col[2].a, col[3].a) * s->density, 0.0f), 1.0f);
  } else {
    alpha = (float4)(tvray_correct_opacity(col[0].a, s->density, exponent),
                     tvray_correct_opacity(col[1].a, s->density, exponent),
                     tvray_correct_opacity(col[2].a, s->density, exponent),
                     tvray_correct_opacity(col[3].a, s->density, exponent));
  }
  alpha = select((float4)(0.0f), alpha, (int4)(0, 1, 2, 3) < (int4)(n));
  /* The opacity is a scalar chain; the colour follows it, off the chain,
   * as the table's whole entry (its fourth lane, w times the entry's
   * opacity, is never read). */
  float4 rgb = (float4)(acc->r, acc->g, acc->b, 0.0f);
  float a = acc->a;
#define TVRAY_BLEND4_(j, lane)                                                                      \
  const float w##j = (1.0f - a) * alpha.lane;                                                        \
  const float4 rgb##j = fma((float4)(w##j), (float4)(col[j].r, col[j].g, col[j].b, col[j].a), rgb); \
  const float a##j = a + w##j;                                                                       \
  rgb = rgb##j;                                                                                      \
  a = a##j
  TVRAY_BLEND4_(0, s0);
  TVRAY_BLEND4_(1, s1);
  TVRAY_BLEND4_(2, s2);
  TVRAY_BLEND4_(3, s3);
#undef TVRAY_BLEND4_
  /* The opacity never falls (w >= 0), so a ray that the batch leaves below
   * the threshold ended at none of its samples: one test per batch. */
  int status = TVRAY_RAY_OPEN;
  if (a3 >= s->ert_threshold) {
    const int4 ends = (alpha > 0.0f) & ((float4)(a0, a1, a2, a3) >= s->ert_threshold);
    if (any(ends)) {
      const int j = ends.s0 ? 0 : ends.s1 ? 1 : ends.s2 ? 2 : 3;
      rgb = j == 0 ? rgb0 : j == 1 ? rgb1 : j == 2 ? rgb2 : rgb3;
      a = j == 0 ? a0 : j == 1 ? a1 : j == 2 ? a2 : a3;
      n = j + 1;
      status = TVRAY_RAY_TERMINATED;
    }
  }
  acc->r = rgb.x, acc->g = rgb.y, acc->b = rgb.z, acc->a = a;
  *samples += n;
  *taken = n;
  return status;
}
#endif

/* tvray_blend_sample_at with the shade's opacity exponent. */
TVRAY_INLINE int tvray_blend_sample(const TVRAY_PRIVATE tvray_shade* s, TVRAY_REAL value, tvray_rgba col,
                                    TVRAY_PRIVATE tvray_rgba* acc, TVRAY_PRIVATE int* samples) {
#ifdef TVRAY_CPU_DEVICE
  return tvray_blend_sample_at(s, s->opacity_exponent, value, col, acc, samples);
#else
  /* GPUs: this very code, as measured there before the CPUs' changes */
  if (*samples >= s->max_samples) return TVRAY_RAY_BOUND_HIT;
  ++*samples;
  if (!TVRAY_IS_NUMBER(value)) return TVRAY_RAY_OPEN; /* non-finite voxels are transparent */
  TVRAY_REAL alpha = tvray_correct_opacity(col.a, s->density, s->opacity_exponent);
  if (alpha > (TVRAY_REAL)0) {
    tvray_composite(acc, col, alpha);
    if (acc->a >= s->ert_threshold) return TVRAY_RAY_TERMINATED;
  }
  return TVRAY_RAY_OPEN;
#endif
}

/* The first lattice index k >= k_next with t_k >= t_begin. Contiguous
 * intervals resume at k_next without the division of tvray_lattice_first. */
TVRAY_INLINE int tvray_interval_first(TVRAY_REAL t_entry, TVRAY_REAL step, TVRAY_REAL t_begin, int k_next) {
  if (!(tvray_lattice_t(t_entry, step, k_next) < t_begin)) return k_next;
  const int k = tvray_lattice_first(t_entry, step, t_begin);
  return k < k_next ? k_next : k;
}

/* The batches tvray_composite_interval reads for the n samples it composites
 * in one call: every batch it reads composites at least its first sample
 * (unless the per-ray sample bound stops the ray), so a ray's chain of
 * dependent batch reads is the sum of this over its intervals. */
TVRAY_INLINE int tvray_interval_reads(int n) { return tvray_batch_reads(n, TVRAY_SAMPLE_BATCH); }

/* Blends a sample that stands for `stride` lattice steps of a medium like
 * it: alpha' = 1 - (1 - alpha)^(stride * exponent), which is exactly what
 * `stride` blends of the same sample give (the thesis repeated the blending
 * in a loop; one corrected blend is the closed form). At stride 1 this is
 * tvray_blend_sample's blend, bit for bit (exponent * 1 is exact). Not
 * counted here: the caller counts the scan. The closed form's 1 - alpha'
 * may round a little differently from the product of s factors. */
TVRAY_INLINE int tvray_blend_strided(const TVRAY_PRIVATE tvray_shade* s, TVRAY_REAL value, tvray_rgba col, int stride,
                                     TVRAY_PRIVATE tvray_rgba* acc) {
  if (!(value == value)) return TVRAY_RAY_OPEN; /* non-finite voxels are transparent */
  TVRAY_REAL alpha = tvray_correct_opacity(col.a, s->density, s->opacity_exponent * (TVRAY_REAL)stride);
  if (!(alpha > (TVRAY_REAL)0)) return TVRAY_RAY_OPEN;
  if (stride > 1 && (TVRAY_REAL)1 - ((TVRAY_REAL)1 - acc->a) * ((TVRAY_REAL)1 - alpha) >= s->ert_threshold) {
    /* The stride would end the ray: fixed steps would stop after the first
     * of its samples that reaches the threshold, so blend them one by one
     * (once per ray) instead of overshooting by up to a stride's opacity. */
    const TVRAY_REAL alpha1 = tvray_correct_opacity(col.a, s->density, s->opacity_exponent);
    for (int i = 0; i < stride; ++i) {
      tvray_composite(acc, col, alpha1);
      if (acc->a >= s->ert_threshold) return TVRAY_RAY_TERMINATED;
    }
    return TVRAY_RAY_OPEN;
  }
  tvray_composite(acc, col, alpha);
  if (acc->a >= s->ert_threshold) return TVRAY_RAY_TERMINATED;
  return TVRAY_RAY_OPEN;
}

/* Thesis mode's "identical" scans: classified samples (density-scaled
 * opacity, opacity-weighted colour, as tvray_tf_variation measures them)
 * within the tolerance; NaN samples are transparent. */
TVRAY_INLINE int tvray_scans_identical(const TVRAY_PRIVATE tvray_shade* s, TVRAY_REAL va, tvray_rgba a,
                                       TVRAY_REAL vb, tvray_rgba b) {
  const TVRAY_REAL one = (TVRAY_REAL)1, zero = (TVRAY_REAL)0;
  const TVRAY_REAL aa = va == va ? fmin(fmax(a.a * s->density, zero), one) : zero;
  const TVRAY_REAL ab = vb == vb ? fmin(fmax(b.a * s->density, zero), one) : zero;
  const TVRAY_REAL tol = s->adaptive_tolerance;
  return fabs(aa - ab) <= tol && fabs(aa * a.r - ab * b.r) <= tol && fabs(aa * a.g - ab * b.g) <= tol &&
         fabs(aa * a.b - ab * b.b) <= tol;
}

/* Bounded mode: the emptiness cell of lattice sample k (of the voxel it
 * lies in; samples outside the box clamp to its edge). The voxel centre
 * times 1 / cell size, truncated: no integer division (PoCL does not
 * vectorise it), and the centre lies 1/2 voxel from any cell boundary, far
 * beyond the product's rounding, so it is the voxel's cell exactly. */
TVRAY_INLINE void tvray_lattice_cell(const TVRAY_PRIVATE tvray_shade* s, tvray_vec3 o, tvray_vec3 d,
                                     TVRAY_REAL t_entry, int k, TVRAY_PRIVATE int* cell) {
  const tvray_vec3 c =
      tvray_voxel_coord(tvray_madd(o, tvray_lattice_t(t_entry, s->step, k), d), s->box_min, s->voxels_per_unit);
  const int v[3] = {tvray_ifloor(c.x), tvray_ifloor(c.y), tvray_ifloor(c.z)};
  const int n[3] = {s->nx, s->ny, s->nz};
  for (int a = 0; a < 3; ++a) {
    const int voxel = v[a] < 0 ? 0 : (v[a] > n[a] - 1 ? n[a] - 1 : v[a]);
    cell[a] = (int)(((TVRAY_REAL)voxel + (TVRAY_REAL)0.5) * s->cells_per_voxel);
  }
}

/* Bounded mode: the stride limit of cell c. */
TVRAY_INLINE int tvray_cell_limit(const TVRAY_PRIVATE tvray_shade* s, int x, int y, int z) {
  return (int)s->stride_limits[((size_t)z * (size_t)s->stride_cells[1] + (size_t)y) * (size_t)s->stride_cells[0] +
                               (size_t)x];
}

/* Bounded mode: whether a stride may go from the sample in cell `from` to
 * lattice sample k_to: every cell of the box between the two samples' cells
 * allows it (the argument is tvray_range_stride_limit's; the host caps the
 * stride at one cell edge, so the box has at most 2 cells per axis). */
TVRAY_INLINE int tvray_stride_allowed(const TVRAY_PRIVATE tvray_shade* s, tvray_vec3 o, tvray_vec3 d,
                                      TVRAY_REAL t_entry, const TVRAY_PRIVATE int* from, int k_to, int stride) {
  int to[3];
  tvray_lattice_cell(s, o, d, t_entry, k_to, to);
  const int x0 = from[0] < to[0] ? from[0] : to[0], x1 = from[0] < to[0] ? to[0] : from[0];
  const int y0 = from[1] < to[1] ? from[1] : to[1], y1 = from[1] < to[1] ? to[1] : from[1];
  const int z0 = from[2] < to[2] ? from[2] : to[2], z1 = from[2] < to[2] ? to[2] : from[2];
  for (int z = z0; z <= z1; ++z)
    for (int y = y0; y <= y1; ++y)
      for (int x = x0; x <= x1; ++x)
        if (tvray_cell_limit(s, x, y, z) < stride) return 0;
  return 1;
}

/* tvray_composite_interval with strides of several lattice steps; every
 * sample stays on the lattice (a stride s goes from sample k to k + s, whose
 * blend stands for samples k + 1 .. k + s). The interval's first sample is
 * blended at stride 1 (what lies before it is outside or, for a skipper,
 * empty); a stride never lands past t_end. Every scan is counted, the
 * discarded ones of thesis mode too, so `samples` is the work done.
 *   thesis:  the stride doubles (up to max_stride) after a scan identical to
 *            the previous one; a different scan at a stride > 1 is discarded,
 *            the ray stays where it was and the stride halves (thesis 4.5).
 *   bounded: the longest stride up to max_stride that every cell between
 *            its first and landing samples allows (tvray_stride_allowed),
 *            decided before the scan: no scan is ever discarded.
 * With max_stride 1 both take every sample in order and give the fixed-step
 * image bit for bit. The sample batch is not used: the next read depends on
 * the last. */
TVRAY_INLINE int tvray_composite_adaptive(TVRAY_VOLUME_PARAM, const TVRAY_TF_SPACE float* tf,
                                          const TVRAY_PRIVATE tvray_shade* s, tvray_vec3 o, tvray_vec3 d,
                                          TVRAY_REAL t_entry, TVRAY_REAL t_begin, TVRAY_REAL t_end,
                                          TVRAY_PRIVATE int* k_next, TVRAY_PRIVATE tvray_rgba* acc,
                                          TVRAY_PRIVATE int* samples) {
  const int bounded = TVRAY_ADAPTIVE_MODE(s) == TVRAY_ADAPTIVE_BOUNDED;
  int k = tvray_interval_first(t_entry, s->step, t_begin, *k_next);
  *k_next = k;
  if (!(tvray_lattice_t(t_entry, s->step, k) < t_end)) return TVRAY_RAY_OPEN;
  TVRAY_REAL last_value = tvray_lattice_value(TVRAY_VOLUME_ARG, s, o, d, t_entry, k);
  tvray_rgba last_col = tvray_sample_colour(tf, s, &last_value);
  int status = tvray_blend_sample(
      s, last_value, tvray_blend_colour(TVRAY_VOLUME_ARG, s, o, d, t_entry, k, last_value, last_col), acc, samples);
  if (status == TVRAY_RAY_BOUND_HIT) return status;
  *k_next = k + 1;
  if (status == TVRAY_RAY_TERMINATED) return status;
  int stride = 1; /* thesis: the stride the next scan tries */
  for (;;) {
    int try_stride = bounded ? s->max_stride : stride;
    while (try_stride > 1 && !(tvray_lattice_t(t_entry, s->step, k + try_stride) < t_end)) try_stride >>= 1;
    if (!(tvray_lattice_t(t_entry, s->step, k + try_stride) < t_end)) return TVRAY_RAY_OPEN;
    if (bounded && try_stride > 1) {
      int from[3];
      tvray_lattice_cell(s, o, d, t_entry, k, from);
      if (tvray_cell_limit(s, from[0], from[1], from[2]) < 2) /* one read where no stride can start */
        try_stride = 1;
      while (try_stride > 1 && !tvray_stride_allowed(s, o, d, t_entry, from, k + try_stride, try_stride))
        try_stride >>= 1;
    }
    if (*samples >= s->max_samples) return TVRAY_RAY_BOUND_HIT;
    ++*samples;
    TVRAY_REAL value = tvray_lattice_value(TVRAY_VOLUME_ARG, s, o, d, t_entry, k + try_stride);
    const tvray_rgba col = tvray_sample_colour(tf, s, &value);
    /* bounded is a build-time constant on the device: a ternary and a nested
     * test, not '&&' on a constant (compilers warn about that). */
    const int identical = bounded ? 0 : tvray_scans_identical(s, value, col, last_value, last_col);
    if (!bounded) {
      if (!identical && try_stride > 1) { /* discarded: retreat, halve */
        stride = try_stride >> 1;
        continue;
      }
    }
    status = tvray_blend_strided(
        s, value, tvray_blend_colour(TVRAY_VOLUME_ARG, s, o, d, t_entry, k + try_stride, value, col), try_stride, acc);
    k += try_stride;
    *k_next = k + 1;
    if (status == TVRAY_RAY_TERMINATED) return status;
    last_value = value;
    last_col = col;
    if (identical) stride = try_stride * 2 < s->max_stride ? try_stride * 2 : s->max_stride;
  }
}

/* Pre-integrated segments (kernels/tvray_preintegrate.h): the device fixes
 * them at build time (-DTVRAY_PREINTEGRATED, the table in `tf`); the host
 * reference defines TVRAY_PREINTEGRATED_ON(s) as the shade's run-time flag. */
#ifndef TVRAY_PREINTEGRATED_ON
#ifdef TVRAY_PREINTEGRATED
#define TVRAY_PREINTEGRATED_ON(s) 1
#else
#define TVRAY_PREINTEGRATED_ON(s) 0
#endif
#endif
#ifdef TVRAY_PREINTEGRATED
#include "tvray_preintegrate.h"

/* Counts segment k (from lattice sample k - 1 to k; TF coordinates u_front and
 * u_back, NaN where a sample touched a NaN voxel) and blends its
 * pre-integrated colour into acc. A NaN back makes the segment transparent,
 * as a NaN point sample is; a NaN front takes the back's value. Lit like a
 * sample at the segment's back (colour = premultiplied / opacity). Returns as
 * tvray_blend_sample. */
TVRAY_INLINE int tvray_blend_segment(TVRAY_VOLUME_PARAM, const TVRAY_TF_SPACE float* table,
                                     const TVRAY_PRIVATE tvray_shade* s, tvray_vec3 o, tvray_vec3 d,
                                     TVRAY_REAL t_entry, int k, TVRAY_REAL u_front, TVRAY_REAL u_back,
                                     TVRAY_PRIVATE tvray_rgba* acc, TVRAY_PRIVATE int* samples) {
  if (*samples >= s->max_samples) return TVRAY_RAY_BOUND_HIT;
  ++*samples;
  if (!(u_back == u_back)) return TVRAY_RAY_OPEN;
  tvray_rgba c = tvray_preint_lookup(table, s->tf_size, u_front == u_front ? u_front : u_back, u_back);
  if (!(c.a > (TVRAY_REAL)0)) return TVRAY_RAY_OPEN;
#ifdef TVRAY_LIGHTING
  if (tvray_lighting_on(s)) {
    tvray_rgba col = c;
    col.r = c.r / c.a, col.g = c.g / c.a, col.b = c.b / c.a;
    col = tvray_lit_colour(TVRAY_VOLUME_ARG, s, tvray_lattice_voxel(s, o, d, t_entry, k), d, col);
    c.r = col.r * c.a, c.g = col.g * c.a, c.b = col.b * c.a;
  }
#endif
  const TVRAY_REAL w = (TVRAY_REAL)1 - acc->a;
  acc->r += w * c.r;
  acc->g += w * c.g;
  acc->b += w * c.b;
  acc->a += w * c.a;
  return acc->a >= s->ert_threshold ? TVRAY_RAY_TERMINATED : TVRAY_RAY_OPEN;
}

/* tvray_composite_interval with pre-integrated segments. Segment k spans
 * [t_{k-1}, t_k]; the ray's first sample (k = 0) is a constant segment of its
 * own value. An interval [t_begin, t_end) composites every segment that
 * overlaps it not yet taken: from the first k >= *k_next with t_k >= t_begin
 * (reading sample k - 1 again for its front) through the first with
 * t_k >= t_end, the segment that leaves it, as long as t_k lies before the
 * ray's exit (s->t_exit). A segment never composited therefore lies wholly in
 * skipped (empty) space, where every value is one an empty cell holds, and
 * blends exactly 0: the image is the naive one, bit for bit. `samples`
 * counts segments, so it equals the point loop's count on the naive path. */
TVRAY_INLINE int tvray_composite_preintegrated(TVRAY_VOLUME_PARAM, const TVRAY_TF_SPACE float* table,
                                               const TVRAY_PRIVATE tvray_shade* s, tvray_vec3 o, tvray_vec3 d,
                                               TVRAY_REAL t_entry, TVRAY_REAL t_begin, TVRAY_REAL t_end,
                                               TVRAY_PRIVATE int* k_next, TVRAY_PRIVATE tvray_rgba* acc,
                                               TVRAY_PRIVATE int* samples) {
  int k = tvray_interval_first(t_entry, s->step, t_begin, *k_next);
  *k_next = k;
  if (!(tvray_lattice_t(t_entry, s->step, k) < s->t_exit)) return TVRAY_RAY_OPEN;
  TVRAY_REAL front = (TVRAY_REAL)0;
  if (k > 0)
    front = tvray_tf_coord(tvray_lattice_value(TVRAY_VOLUME_ARG, s, o, d, t_entry, k - 1), s->value_origin,
                           s->value_to_tf);
  for (;; ++k) {
    const TVRAY_REAL t = tvray_lattice_t(t_entry, s->step, k);
    *k_next = k;
    if (!(t < s->t_exit)) return TVRAY_RAY_OPEN;
    const TVRAY_REAL back =
        tvray_tf_coord(tvray_lattice_value(TVRAY_VOLUME_ARG, s, o, d, t_entry, k), s->value_origin, s->value_to_tf);
    if (k == 0) front = back;
    const int status = tvray_blend_segment(TVRAY_VOLUME_ARG, table, s, o, d, t_entry, k, front, back, acc, samples);
    if (status == TVRAY_RAY_BOUND_HIT) return status;
    *k_next = k + 1;
    if (status == TVRAY_RAY_TERMINATED || !(t < t_end)) return status;
    front = back;
  }
}
#endif

/* Composites lattice samples k >= *k_next with t_begin <= t_k < t_end and
 * leaves *k_next at the first sample not taken. Keeping k across calls means
 * a skipper may widen its intervals by a safety margin (a sample that lies in
 * empty space has alpha 0 and changes nothing) without ever compositing one
 * sample twice, so its image stays bitwise identical to the naive one.
 * Returns TVRAY_RAY_TERMINATED once the opacity reaches the early-termination
 * threshold, TVRAY_RAY_BOUND_HIT if the per-ray sample bound stops it
 * (counted by the caller), else TVRAY_RAY_OPEN. An adaptive mode hands the
 * interval to tvray_composite_adaptive. */
TVRAY_INLINE int tvray_composite_fixed(TVRAY_VOLUME_PARAM, const TVRAY_TF_SPACE float* tf,
                                       const TVRAY_PRIVATE tvray_shade* s, TVRAY_REAL exponent, tvray_vec3 o,
                                       tvray_vec3 d, TVRAY_REAL t_entry, TVRAY_REAL t_begin, TVRAY_REAL t_end,
                                       TVRAY_PRIVATE int* k_next, TVRAY_PRIVATE tvray_rgba* acc,
                                       TVRAY_PRIVATE int* samples) {
  for (int k = tvray_interval_first(t_entry, s->step, t_begin, *k_next);; k += TVRAY_SAMPLE_BATCH) {
    /* A batch of samples is read, then looked up in the transfer function,
     * before any is composited: reads that do not depend on each other and
     * sit in one branch-free block let a GPU overlap their latencies, so a
     * ray's chain of dependent reads, which bounds the longest ray and with
     * it a skipper's render time, gets shorter (README.md, "The longest ray").
     * Samples read past t_end or past the termination point are never
     * composited or counted; the sampler clamps their coordinates to the
     * volume and the lookup its index. */
    *k_next = k;
#ifdef TVRAY_VECTOR_SAMPLES
    TVRAY_REAL value[TVRAY_SAMPLE_BATCH];
    tvray_rgba col[TVRAY_SAMPLE_BATCH];
    const float4 t = tvray_lattice_t4(t_entry, s->step, k);
    /* lattice parameters grow with k (a correctly rounded fma of an
     * increasing k): the lanes before t_end are the first ones */
    const int4 before_end = isless(t, t_end);
    const int in_interval = -(before_end.s0 + before_end.s1 + before_end.s2 + before_end.s3);
    if (in_interval == 0) return TVRAY_RAY_OPEN; /* no read wasted on a whole batch */
    const tvray_stencils4 stencils = tvray_lattice_stencils4(s, o, d, t);
    /* the batch stays within the per-ray sample bound: no sample of it needs the bound's check */
    const int within_bound = *samples + in_interval <= s->max_samples;
    (void)within_bound; /* lit programs without a mask read it nowhere */
#ifdef TVRAY_SAMPLE_MASK
    if (within_bound && !tvray_stencils_visible4(s, stencils.off)) {
      *samples += in_interval;
      *k_next = k + in_interval;
      if (in_interval < TVRAY_SAMPLE_BATCH) return TVRAY_RAY_OPEN;
      continue;
    }
#endif
    tvray_sample_colours4(tf, s, tvray_read_stencils4(TVRAY_VOLUME_ARG, s, stencils), value, col);
#if defined(TVRAY_CPU_DEVICE) && !defined(TVRAY_LIGHTING)
    if (within_bound) {
      int taken;
      const int status = tvray_blend_batch4(s, exponent, col, in_interval, acc, samples, &taken);
      *k_next = k + taken;
      if (status != TVRAY_RAY_OPEN || in_interval < TVRAY_SAMPLE_BATCH) return status;
      continue;
    }
#endif
#else
    if (!(tvray_lattice_t(t_entry, s->step, k) < t_end)) return TVRAY_RAY_OPEN; /* no read wasted on a whole batch */
    TVRAY_REAL value[TVRAY_SAMPLE_BATCH];
    int in_interval = 0;
    TVRAY_UNROLL
    for (int j = 0; j < TVRAY_SAMPLE_BATCH; ++j) {
      in_interval = tvray_lattice_t(t_entry, s->step, k + j) < t_end ? j + 1 : in_interval;
      value[j] = tvray_lattice_value(TVRAY_VOLUME_ARG, s, o, d, t_entry, k + j);
    }
    tvray_rgba col[TVRAY_SAMPLE_BATCH];
    TVRAY_UNROLL
    for (int j = 0; j < TVRAY_SAMPLE_BATCH; ++j) col[j] = tvray_sample_colour(tf, s, &value[j]);
#endif
    TVRAY_UNROLL
    for (int j = 0; j < TVRAY_SAMPLE_BATCH; ++j) {
      *k_next = k + j;
      if (j >= in_interval) return TVRAY_RAY_OPEN;
      col[j] = tvray_blend_colour(TVRAY_VOLUME_ARG, s, o, d, t_entry, k + j, value[j], col[j]);
#ifdef TVRAY_CPU_DEVICE
      const int status = tvray_blend_sample_at(s, exponent, value[j], col[j], acc, samples);
#else
      const int status = tvray_blend_sample(s, value[j], col[j], acc, samples);
#endif
      if (status == TVRAY_RAY_BOUND_HIT) return status;
      *k_next = k + j + 1;
      if (status == TVRAY_RAY_TERMINATED) return status;
    }
  }
}

TVRAY_INLINE int tvray_composite_interval(TVRAY_VOLUME_PARAM, const TVRAY_TF_SPACE float* tf,
                                          const TVRAY_PRIVATE tvray_shade* s, tvray_vec3 o, tvray_vec3 d,
                                          TVRAY_REAL t_entry, TVRAY_REAL t_begin, TVRAY_REAL t_end,
                                          TVRAY_PRIVATE int* k_next, TVRAY_PRIVATE tvray_rgba* acc,
                                          TVRAY_PRIVATE int* samples) {
#ifdef TVRAY_PREINTEGRATED
  if (TVRAY_PREINTEGRATED_ON(s))
    return tvray_composite_preintegrated(TVRAY_VOLUME_ARG, tf, s, o, d, t_entry, t_begin, t_end, k_next, acc, samples);
#endif
  if (TVRAY_ADAPTIVE_MODE(s) != TVRAY_ADAPTIVE_OFF)
    return tvray_composite_adaptive(TVRAY_VOLUME_ARG, tf, s, o, d, t_entry, t_begin, t_end, k_next, acc, samples);
  /* The loop works on copies: PoCL maps every address space to one memory,
   * so for its compiler a store through acc may alias the volume or the
   * table, and it kept the colour and counts in memory, stored per sample.
   * Locals whose address stays inside the inlined loop live in registers
   * (3 % fewer instructions per skipping frame). */
  tvray_rgba a = *acc;
  int n = *samples, kn = *k_next;
#ifdef TVRAY_CPU_DEVICE
  /* CPUs: the common exponent 1 (a step equal to the opacity unit, the
   * default) gets a loop of its own in which the opacity correction folds
   * away: the check per sample cost 4 instructions on PoCL. The same
   * arithmetic. Not on GPUs, whose compiler may fuse two copies of a loop
   * differently (see tvray_blend_sample_at). */
  const int status =
      s->opacity_exponent == (TVRAY_REAL)1
          ? tvray_composite_fixed(TVRAY_VOLUME_ARG, tf, s, (TVRAY_REAL)1, o, d, t_entry, t_begin, t_end, &kn, &a, &n)
          : tvray_composite_fixed(TVRAY_VOLUME_ARG, tf, s, s->opacity_exponent, o, d, t_entry, t_begin, t_end, &kn,
                                  &a, &n);
#else
  const int status =
      tvray_composite_fixed(TVRAY_VOLUME_ARG, tf, s, s->opacity_exponent, o, d, t_entry, t_begin, t_end, &kn, &a, &n);
#endif
  *acc = a;
  *samples = n;
  *k_next = kn;
  return status;
}
