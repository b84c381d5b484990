/* Ray casting math shared by the OpenCL kernels (float) and the C++ reference
 * renderer and tests (float and double): ray generation, robust ray-box test,
 * the fixed sample lattice, trilinear weights, transfer-function lookup,
 * opacity correction and front-to-back compositing (thesis eq. 3.12/3.13).
 *
 * Written generically over TVRAY_REAL, which the includer defines (OpenCL:
 * float). No include guard on purpose: C++ includes it once per precision,
 * each time inside its own namespace (see host/base/kernel_math.hpp). */
#include "tvray_compat.h"

#ifndef TVRAY_REAL
#error "define TVRAY_REAL before including tvray_render_math.h"
#endif

typedef struct tvray_vec3 {
  TVRAY_REAL x, y, z;
} tvray_vec3;

typedef struct tvray_rgba {
  TVRAY_REAL r, g, b, a;
} tvray_rgba;

TVRAY_INLINE tvray_vec3 tvray_make_vec3(TVRAY_REAL x, TVRAY_REAL y, TVRAY_REAL z) {
  tvray_vec3 v;
  v.x = x;
  v.y = y;
  v.z = z;
  return v;
}

/* a + s * b, the one vector operation the lattice needs. */
TVRAY_INLINE tvray_vec3 tvray_madd(tvray_vec3 a, TVRAY_REAL s, tvray_vec3 b) {
  return tvray_make_vec3(a.x + s * b.x, a.y + s * b.y, a.z + s * b.z);
}

TVRAY_INLINE TVRAY_REAL tvray_axis(tvray_vec3 v, int axis) {
  return axis == 0 ? v.x : (axis == 1 ? v.y : v.z);
}

/* The ray through the centre of pixel (px, py), row 0 at the top. right and
 * up are pre-scaled by the view's half extents (see tvray::CameraFrame).
 * Rays start on the plane plane_distance ahead of the eye along forward,
 * centred at plane_centre (the eye itself at distance 0): the host puts it
 * just in front of the volume (tvray::RenderSetup), so that a far camera's
 * origins and lattice parameters t keep the precision of the box's
 * coordinates. The direction is normalised: t is a distance. */
TVRAY_INLINE void tvray_camera_ray(tvray_vec3 plane_centre, TVRAY_REAL plane_distance, tvray_vec3 forward,
                                   tvray_vec3 right, tvray_vec3 up, int orthographic, int px, int py, int width, int height,
                                   TVRAY_PRIVATE tvray_vec3* origin, TVRAY_PRIVATE tvray_vec3* dir) {
  TVRAY_REAL sx = ((TVRAY_REAL)2 * ((TVRAY_REAL)px + (TVRAY_REAL)0.5)) / (TVRAY_REAL)width - (TVRAY_REAL)1;
  TVRAY_REAL sy = (TVRAY_REAL)1 - ((TVRAY_REAL)2 * ((TVRAY_REAL)py + (TVRAY_REAL)0.5)) / (TVRAY_REAL)height;
  tvray_vec3 offset = tvray_madd(tvray_madd(tvray_make_vec3(0, 0, 0), sx, right), sy, up);
  if (orthographic) {
    *origin = tvray_madd(plane_centre, (TVRAY_REAL)1, offset);
    *dir = forward;
  } else {
    /* eye + plane_distance (forward + offset): the ray's point on the plane */
    *origin = tvray_madd(plane_centre, plane_distance, offset);
    *dir = tvray_madd(forward, (TVRAY_REAL)1, offset);
  }
  /* Normalise so that t is a distance and the lattice step is in world units. */
  TVRAY_REAL len = sqrt(dir->x * dir->x + dir->y * dir->y + dir->z * dir->z);
  dir->x /= len;
  dir->y /= len;
  dir->z /= len;
}

/* Slab test of the ray against [bmin, bmax], IEEE-robust: a zero (or -0)
 * direction component is handled by a branch instead of 1/0 arithmetic, so
 * an origin lying on a slab plane never produces 0*inf = NaN. Returns 1 and
 * the parameter interval [t0, t1] (t0 may be negative) if the ray's line
 * meets the box with t1 >= 0. */
TVRAY_INLINE int tvray_intersect_box(tvray_vec3 o, tvray_vec3 d, tvray_vec3 bmin, tvray_vec3 bmax,
                                     TVRAY_PRIVATE TVRAY_REAL* t0, TVRAY_PRIVATE TVRAY_REAL* t1) {
  TVRAY_REAL lo = -INFINITY, hi = INFINITY;
  for (int axis = 0; axis < 3; ++axis) {
    TVRAY_REAL oa = tvray_axis(o, axis), da = tvray_axis(d, axis);
    TVRAY_REAL mn = tvray_axis(bmin, axis), mx = tvray_axis(bmax, axis);
    if (da == (TVRAY_REAL)0) {
      if (oa < mn || oa > mx) return 0;
      continue;
    }
    TVRAY_REAL inv = (TVRAY_REAL)1 / da;
    TVRAY_REAL ta = (mn - oa) * inv, tb = (mx - oa) * inv;
    lo = fmax(lo, fmin(ta, tb));
    hi = fmin(hi, fmax(ta, tb));
  }
  *t0 = lo;
  *t1 = hi;
  return lo <= hi && hi >= (TVRAY_REAL)0;
}

/* Sample k of a ray lies at t_entry + (k + 1/2) * step: computed from the
 * entry and k, never by accumulation, so any traversal that resumes mid-ray
 * lands on exactly the same samples (bitwise identical images). */
TVRAY_INLINE TVRAY_REAL tvray_lattice_t(TVRAY_REAL t_entry, TVRAY_REAL step, int k) {
  return t_entry + ((TVRAY_REAL)k + (TVRAY_REAL)0.5) * step;
}

/* floor(x) as an int for |x| < 2^31. On CPUs (the host sets
 * TVRAY_TRUNCATING_FLOOR) a truncation and a compare: PoCL's floor() is a
 * branchy software sequence that made up a large part of every sample
 * (docs/performance.md). GPUs keep floor(), one instruction there. */
TVRAY_INLINE int tvray_ifloor(TVRAY_REAL x) {
#ifdef TVRAY_TRUNCATING_FLOOR
  const int i = (int)x;
  return x < (TVRAY_REAL)i ? i - 1 : i;
#else
  return (int)floor(x);
#endif
}

/* First lattice index whose sample lies at or after t (for resuming). */
TVRAY_INLINE int tvray_lattice_first(TVRAY_REAL t_entry, TVRAY_REAL step, TVRAY_REAL t) {
  TVRAY_REAL kf = ceil((t - t_entry) / step - (TVRAY_REAL)0.5);
  int k = kf > (TVRAY_REAL)0 ? (int)kf : 0;
  /* Correct the rounding of the division so the rule holds exactly. */
  while (k > 0 && tvray_lattice_t(t_entry, step, k - 1) >= t) --k;
  while (tvray_lattice_t(t_entry, step, k) < t) ++k;
  return k;
}

/* The dependent reads of n lattice samples read batch at a time (the
 * compositing loop's TVRAY_SAMPLE_BATCH): a ray's chain of them. */
TVRAY_INLINE int tvray_batch_reads(int n, int batch) { return (n + batch - 1) / batch; }

/* Continuous voxel coordinate of world point p: voxel i covers [i, i+1) and
 * its centre is at i + 1/2. */
TVRAY_INLINE tvray_vec3 tvray_voxel_coord(tvray_vec3 p, tvray_vec3 box_min, tvray_vec3 voxels_per_unit) {
  return tvray_make_vec3((p.x - box_min.x) * voxels_per_unit.x, (p.y - box_min.y) * voxels_per_unit.y,
                         (p.z - box_min.z) * voxels_per_unit.z);
}


/* The unclamped trilinear stencil along one axis: voxel centres at i + 1/2,
 * so coordinate c blends voxels i and i + 1 with weight w on i + 1. */
TVRAY_INLINE void tvray_stencil_axis(TVRAY_REAL c, TVRAY_PRIVATE int* i, TVRAY_PRIVATE TVRAY_REAL* w) {
  const TVRAY_REAL f = c - (TVRAY_REAL)0.5;
  *i = tvray_ifloor(f);
  *w = f - (TVRAY_REAL)*i;
}

/* Trilinear stencil along one axis with clamp-to-edge: the two voxel indices
 * and the weight of the upper one. */
TVRAY_INLINE void tvray_trilinear_axis(TVRAY_REAL c, int n, TVRAY_PRIVATE int* i0, TVRAY_PRIVATE int* i1,
                                       TVRAY_PRIVATE TVRAY_REAL* w) {
  int i;
  tvray_stencil_axis(c, &i, w);
  *i0 = i < 0 ? 0 : (i > n - 1 ? n - 1 : i);
  *i1 = i + 1 < 0 ? 0 : (i + 1 > n - 1 ? n - 1 : i + 1);
}

TVRAY_INLINE TVRAY_REAL tvray_lerp(TVRAY_REAL a, TVRAY_REAL b, TVRAY_REAL w) {
  return a + w * (b - a);
}

/* tvray_lerp, unless b - a overflows (float voxels near -FLT_MAX and FLT_MAX
 * side by side, where it gives inf, or NaN at w = 0): then the blend
 * (1 - w) a + w b, whose terms cannot overflow. NaN stays NaN. */
TVRAY_INLINE TVRAY_REAL tvray_lerp_wide(TVRAY_REAL a, TVRAY_REAL b, TVRAY_REAL w) {
  const TVRAY_REAL d = b - a;
  return isfinite(d) ? a + w * d : ((TVRAY_REAL)1 - w) * a + w * b;
}

/* Trilinear blend of the 8 stencil values, v[z][y][x] flattened as 4z+2y+x,
 * with tvray_lerp_wide if wide (values whose differences may overflow: float
 * voxels), else tvray_lerp: the same bits wherever no difference overflows,
 * but a check per lerp costs up to 2x the render time on PoCL, and integer
 * voxels and double arithmetic cannot overflow. */
TVRAY_INLINE TVRAY_REAL tvray_trilerp(const TVRAY_PRIVATE TVRAY_REAL* v, TVRAY_REAL wx, TVRAY_REAL wy, TVRAY_REAL wz,
                                      int wide) {
#define TVRAY_LERP_(a, b, w) (wide ? tvray_lerp_wide(a, b, w) : tvray_lerp(a, b, w))
  TVRAY_REAL y0 = TVRAY_LERP_(TVRAY_LERP_(v[0], v[1], wx), TVRAY_LERP_(v[2], v[3], wx), wy);
  TVRAY_REAL y1 = TVRAY_LERP_(TVRAY_LERP_(v[4], v[5], wx), TVRAY_LERP_(v[6], v[7], wx), wy);
  return TVRAY_LERP_(y0, y1, wz);
#undef TVRAY_LERP_
}

/* The table's pairs on CPUs (TVRAY_TF_PAIRS, tvray_composite_loop.h;
 * written by host/render/renderer.cpp): after its n entries, per entry i
 * TVRAY_TF_PAIR_FLOATS floats, entry i and then entry i + 1 - entry i (0 at
 * the last entry). */
#define TVRAY_TF_PAIRS_AT(n) (4 * (n))
#define TVRAY_TF_PAIR_FLOATS 8

/* Entry i of an RGBA table. On the device one 16-byte read (the table is a
 * buffer of float4 entries, so aligned): divergent lookups in constant memory
 * serialise per read. */
TVRAY_INLINE tvray_rgba tvray_tf_read_entry(const TVRAY_TF_SPACE float* table, int i) {
  tvray_rgba e;
#ifdef __OPENCL_VERSION__
  const float4 v = ((const TVRAY_TF_SPACE float4*)table)[i];
  e.r = v.x, e.g = v.y, e.b = v.z, e.a = v.w;
#else
  e.r = table[4 * i + 0], e.g = table[4 * i + 1], e.b = table[4 * i + 2], e.a = table[4 * i + 3];
#endif
  return e;
}

/* Linear lookup in an RGBA table of n entries spanning u in [0, 1]. */
TVRAY_INLINE tvray_rgba tvray_tf_lookup(const TVRAY_TF_SPACE float* table, int n, TVRAY_REAL u) {
  TVRAY_REAL x = fmin(fmax(u, (TVRAY_REAL)0), (TVRAY_REAL)1) * (TVRAY_REAL)(n - 1);
  int i0 = (int)x; /* x >= 0: truncation is floor */
  int i1 = i0 + 1 < n ? i0 + 1 : n - 1;
  TVRAY_REAL w = x - (TVRAY_REAL)i0;
  const tvray_rgba e0 = tvray_tf_read_entry(table, i0), e1 = tvray_tf_read_entry(table, i1);
  tvray_rgba c;
  c.r = tvray_lerp(e0.r, e1.r, w);
  c.g = tvray_lerp(e0.g, e1.g, w);
  c.b = tvray_lerp(e0.b, e1.b, w);
  c.a = tvray_lerp(e0.a, e1.a, w);
  return c;
}

/* Opacity scaled by the density and corrected for the step size:
 * alpha' = 1 - (1 - alpha)^e with e = step / opacity_unit, evaluated as
 * -expm1(e * log1p(-alpha)): 1 - alpha rounds a small alpha away (in float
 * 1 - 1e-6 is off by 1.3 % of alpha, and pow(1 - 1e-6, 1/64) is 1), while log1p and
 * expm1 keep its relative precision at every exponent. */
TVRAY_INLINE TVRAY_REAL tvray_correct_opacity(TVRAY_REAL alpha, TVRAY_REAL density, TVRAY_REAL exponent) {
  TVRAY_REAL a = fmin(fmax(alpha * density, (TVRAY_REAL)0), (TVRAY_REAL)1);
  if (exponent == (TVRAY_REAL)1 || a == (TVRAY_REAL)0 || a == (TVRAY_REAL)1) return a;
  return -expm1(exponent * log1p(-a));
}

/* Transfer-function coordinate of a sampler value: u = (sample - origin) *
 * to_tf, where the host folds the series' range and the transfer offset and
 * scale (thesis 5.4) into origin and to_tf (host/render/render_setup.cpp). One
 * subtraction and one product, both correctly rounded and with nothing a
 * compiler may fuse, so the emptiness classification (kernels/emptiness.cl)
 * reproduces the renderer's coordinate bit for bit; a sample equal to the
 * origin maps to exactly 0. NaN stays NaN. Where sample - origin overflows
 * (a range as wide as [-FLT_MAX, FLT_MAX]: u would be inf, and inf * a
 * denormal-flushed to_tf NaN) the halves are subtracted instead, exact
 * scalings by 2 that round as the direct form would without the overflow. */
TVRAY_INLINE TVRAY_REAL tvray_tf_coord(TVRAY_REAL sample, TVRAY_REAL origin, TVRAY_REAL to_tf) {
  const TVRAY_REAL d = sample - origin;
#ifdef TVRAY_FINITE_SAMPLES
  return d * to_tf; /* the samples are finite (tvray_composite_loop.h): so is d */
#endif
  return isfinite(d) ? d * to_tf
                     : (sample * (TVRAY_REAL)0.5 - origin * (TVRAY_REAL)0.5) * (to_tf * (TVRAY_REAL)2);
}

/* Front-to-back emission-absorption, thesis eq. 3.12/3.13. */
TVRAY_INLINE void tvray_composite(TVRAY_PRIVATE tvray_rgba* acc, tvray_rgba c, TVRAY_REAL alpha) {
  TVRAY_REAL w = ((TVRAY_REAL)1 - acc->a) * alpha;
  acc->r += w * c.r;
  acc->g += w * c.g;
  acc->b += w * c.b;
  acc->a += w;
}
