/* Voxel generation for `tvray generate` (host/generate/generator.cpp): one kernel
 * per data set. The host computes everything that depends on time and on the
 * seed (tube positions, primitive frames, mode amplitudes) in double precision
 * and passes it in small float tables; a kernel only evaluates closed forms at
 * its voxels, so every voxel is independent of the launch shape and a seed
 * gives the same bytes on the same device.
 *
 * The data-set kernels are written for GEN_VW voxels along x per work item
 * (OpenCL vector types): a per-voxel loop over tubes or primitives defeats
 * PoCL's work-group vectoriser, explicit vectors do not. Work item (gx, y, gz)
 * owns voxels x = gx * GEN_VW + lane of row (y, z0 + gz) of the slab; the
 * output slab is out[(gz * Y + y) * X + x]. Positions are in "box units":
 * voxel centre (i + 0.5) / M with M the largest dimension, so the longest
 * axis spans [0, 1] and voxels are cubes. */

typedef struct {
  int x, y, z;      /* volume dims */
  int z0, nz;       /* slab */
  int tile;         /* tile edge in voxels for the per-tile lists (a multiple of GEN_VW) */
  int tiles_x, tiles_y;
  float inv_m;      /* 1 / max(dims) */
  uint seed;
  float t;          /* normalised time of the step in [0, 1] */
  float f[21];      /* per-data-set scalars, see each kernel */
} gen_params;

#define GEN_PI 3.14159265358979f

#ifndef GEN_VW
#define GEN_VW 8
#endif
#if GEN_VW == 16
typedef float16 vf;
typedef int16 vi;
typedef uint16 vu;
typedef uchar16 vuc;
#define GEN_LANES ((vf)(0.5f, 1.5f, 2.5f, 3.5f, 4.5f, 5.5f, 6.5f, 7.5f, 8.5f, 9.5f, 10.5f, 11.5f, 12.5f, 13.5f, 14.5f, 15.5f))
#define GEN_LANE_INT ((vi)(0, 1, 2, 3, 4, 5, 6, 7, 8, 9, 10, 11, 12, 13, 14, 15))
#define gen_vstore_f vstore16
#define gen_vstore_uc vstore16
#define gen_as_vu as_uint16
#define gen_to_vi convert_int16
#define gen_to_vf convert_float16
#define gen_to_vi_rte convert_int16_rte
#define gen_to_vuc_sat convert_uchar16_sat
#elif GEN_VW == 8
typedef float8 vf;
typedef int8 vi;
typedef uint8 vu;
typedef uchar8 vuc;
#define GEN_LANES ((vf)(0.5f, 1.5f, 2.5f, 3.5f, 4.5f, 5.5f, 6.5f, 7.5f))
#define GEN_LANE_INT ((vi)(0, 1, 2, 3, 4, 5, 6, 7))
#define gen_vstore_f vstore8
#define gen_vstore_uc vstore8
#define gen_as_vu as_uint8
#define gen_to_vi convert_int8
#define gen_to_vf convert_float8
#define gen_to_vi_rte convert_int8_rte
#define gen_to_vuc_sat convert_uchar8_sat
#else
#error "GEN_VW must be 8 or 16"
#endif

/* ------------------------------------------------------------ hashing/noise */

/* lowbias32 (Chris Wellons): a well mixed 32-bit integer hash. */
inline vu gen_hash(vu x) {
  x ^= x >> 16;
  x *= 0x7feb352dU;
  x ^= x >> 15;
  x *= 0x846ca68bU;
  x ^= x >> 16;
  return x;
}

inline uint gen_hash1(uint x) {
  x ^= x >> 16;
  x *= 0x7feb352dU;
  x ^= x >> 15;
  x *= 0x846ca68bU;
  x ^= x >> 16;
  return x;
}

inline vu gen_hash3(vi x, vi y, vi z, uint seed_hash) {
  return gen_hash(gen_as_vu(x) ^ gen_hash(gen_as_vu(y) ^ gen_hash(gen_as_vu(z) ^ (vu)seed_hash)));
}

/* Perlin's improved-noise gradient set (12 cube edges, 16 entries). */
inline vf gen_grad(vu h, vf x, vf y, vf z) {
  h &= (vu)15u;
  const vf u = select(y, x, h < (vu)8u);
  const vf v = select(select(z, x, (h == (vu)12u) | (h == (vu)14u)), y, h < (vu)4u);
  return select(u, -u, (h & (vu)1u) != (vu)0u) + select(v, -v, (h & (vu)2u) != (vu)0u);
}

inline vf gen_fade(vf t) { return t * t * t * (t * (t * 6.0f - 15.0f) + 10.0f); }

/* Gradient noise on the integer lattice with hashed gradients, clamped to
 * [-1, 1] (the bound the host relies on). */
vf gen_noise(vf px, vf py, vf pz, uint seed) {
  const uint sh = gen_hash1(seed);
  const vf flx = floor(px), fly = floor(py), flz = floor(pz);
  const vi ix = gen_to_vi(flx), iy = gen_to_vi(fly), iz = gen_to_vi(flz);
  const vf fx = px - flx, fy = py - fly, fz = pz - flz;
  const vf u = gen_fade(fx), v = gen_fade(fy), w = gen_fade(fz);
  const vi one = (vi)1;
  const vf n000 = gen_grad(gen_hash3(ix, iy, iz, sh), fx, fy, fz);
  const vf n100 = gen_grad(gen_hash3(ix + one, iy, iz, sh), fx - 1.0f, fy, fz);
  const vf n010 = gen_grad(gen_hash3(ix, iy + one, iz, sh), fx, fy - 1.0f, fz);
  const vf n110 = gen_grad(gen_hash3(ix + one, iy + one, iz, sh), fx - 1.0f, fy - 1.0f, fz);
  const vf n001 = gen_grad(gen_hash3(ix, iy, iz + one, sh), fx, fy, fz - 1.0f);
  const vf n101 = gen_grad(gen_hash3(ix + one, iy, iz + one, sh), fx - 1.0f, fy, fz - 1.0f);
  const vf n011 = gen_grad(gen_hash3(ix, iy + one, iz + one, sh), fx, fy - 1.0f, fz - 1.0f);
  const vf n111 = gen_grad(gen_hash3(ix + one, iy + one, iz + one, sh), fx - 1.0f, fy - 1.0f, fz - 1.0f);
  const vf x00 = mix(n000, n100, u), x10 = mix(n010, n110, u);
  const vf x01 = mix(n001, n101, u), x11 = mix(n011, n111, u);
  const vf y0 = mix(x00, x10, v), y1 = mix(x01, x11, v);
  return clamp(mix(y0, y1, w), -1.0f, 1.0f);
}

/* Fractal sum of `octaves` noises (gain 1/2, lacunarity ~2), normalised by the
 * sum of the gains, so it stays in [-1, 1]. */
vf gen_fbm(vf px, vf py, vf pz, int octaves, uint seed) {
  vf sum = (vf)0.0f;
  float amp = 1.0f, norm = 0.0f;
  for (int o = 0; o < octaves; ++o) {
    sum += amp * gen_noise(px, py, pz, seed + (uint)o * 0x9E3779B9u);
    norm += amp;
    amp *= 0.5f;
    px = px * 2.03f + 17.1f;
    py = py * 2.03f + 5.3f;
    pz = pz * 2.03f + 11.7f;
  }
  return clamp(sum / norm, -1.0f, 1.0f);
}

inline vf gen_smooth01(vf t) {
  t = clamp(t, 0.0f, 1.0f);
  return t * t * (3.0f - 2.0f * t);
}

/* The work item's voxels: first x, row, slab-relative z, output index. */
#define GEN_PROLOGUE                                                        \
  const int x0 = (int)get_global_id(0) * GEN_VW, y = get_global_id(1);      \
  const int gz = get_global_id(2);                                          \
  if (x0 >= p.x || y >= p.y || gz >= p.nz) return;                          \
  const int z = p.z0 + gz;                                                  \
  const size_t out_index = ((size_t)gz * p.y + y) * p.x + x0;               \
  const vf px = ((float)x0 + GEN_LANES) * p.inv_m;                          \
  const float py = ((float)y + 0.5f) * p.inv_m, pz = ((float)z + 0.5f) * p.inv_m;

inline void gen_store_f(__global float* out, size_t index, int x0, int nx, vf v) {
  if (x0 + GEN_VW <= nx) {
    gen_vstore_f(v, 0, out + index);
  } else {
    float tmp[GEN_VW];
    gen_vstore_f(v, 0, tmp);
    for (int i = 0; i < nx - x0; ++i) out[index + i] = tmp[i];
  }
}

inline void gen_store_uc(__global uchar* out, size_t index, int x0, int nx, vuc v) {
  if (x0 + GEN_VW <= nx) {
    gen_vstore_uc(v, 0, out + index);
  } else {
    uchar tmp[GEN_VW];
    gen_vstore_uc(v, 0, tmp);
    for (int i = 0; i < nx - x0; ++i) out[index + i] = tmp[i];
  }
}

/* ---------------------------------------------------------------- lambda2 */

/* Middle eigenvalue of the symmetric matrices [a b c; b d e; c e f] by the
 * trigonometric method (Smith 1961); diagonal (and numerically q*I) matrices
 * take the median of the diagonal instead. */
vf gen_middle_eigenvalue(vf a, vf b, vf c, vf d, vf e, vf f) {
  const vf p1 = b * b + c * c + e * e;
  const vf q = (a + d + f) / 3.0f;
  const vf da = a - q, dd = d - q, df = f - q;
  const vf p2 = da * da + dd * dd + df * df + 2.0f * p1;
  const vf median = fmax(fmin(a, d), fmin(fmax(a, d), f));
  const vi diagonal = (p1 == 0.0f) | (p2 <= 1e-30f);
  const vf pp = sqrt(select(p2, (vf)6.0f, diagonal) / 6.0f);
  const vf inv = 1.0f / pp;
  const vf ba = da * inv, bb = b * inv, bc = c * inv, bd = dd * inv, be = e * inv, bf = df * inv;
  const vf det = ba * (bd * bf - be * be) - bb * (bb * bf - be * bc) + bc * (bb * be - bd * bc);
  const vf r = clamp(0.5f * det, -1.0f, 1.0f);
  const vf phi = acos(r) / 3.0f;
  const vf e1 = q + 2.0f * pp * cos(phi);                          /* largest */
  const vf e3 = q + 2.0f * pp * cos(phi + 2.0f * GEN_PI / 3.0f);   /* smallest */
  return select(3.0f * q - e1 - e3, median, diagonal);
}

/* tubes: 12 floats each: point on the axis (3), unit axis (3), core radius^2,
 * rotation-rate scale K (the stored value at the core of a lone tube is K^2),
 * window start/end in s = rho^2 / rc^2, half length l and taper length tau
 * along the axis from the point: the tube's velocity is multiplied by
 * T(xi) = smooth((l - |xi|) / tau), xi = (x - point) . axis (a tube that is
 * still growing out of its parent; l = 1e30 for a full line).
 * tile_range[t] = (first, count) into tile_items for tile t.
 * f[0]: output scale. Output: max(-lambda2, 0) * f[0], float. */
__kernel void gen_lambda2(gen_params p, __global float* out, __global const float* tubes,
                          __global const int2* tile_range, __global const int* tile_items) {
  GEN_PROLOGUE
  const int tile = ((z / p.tile) * p.tiles_y + y / p.tile) * p.tiles_x + x0 / p.tile;
  const int2 range = tile_range[tile];

  /* Velocity gradient J[i][j] = du_i/dx_j, summed over the tubes near the tile. */
  vf j00 = 0, j01 = 0, j02 = 0, j10 = 0, j11 = 0, j12 = 0, j20 = 0, j21 = 0, j22 = 0;
  for (int k = 0; k < range.y; ++k) {
    __global const float* tb = tubes + 12 * tile_items[range.x + k];
    const float ax = tb[3], ay = tb[4], az = tb[5];
    const float rc2 = tb[6], K = tb[7], s1 = tb[8], s2 = tb[9], half_len = tb[10], tau = tb[11];
    const vf dx = px - tb[0];
    const float dy = py - tb[1], dz = pz - tb[2];
    const vf xi = dx * ax + (dy * ay + dz * az);
    const vf dpx = dx - xi * ax, dpy = dy - xi * ay, dpz = dz - xi * az;  /* from the axis */
    const vf s = (dpx * dpx + dpy * dpy + dpz * dpz) / rc2;
    if (all(s >= s2)) continue;
    /* Taper along the axis, T and dT/dxi. */
    const vf tv = clamp((half_len - fabs(xi)) / tau, 0.0f, 1.0f);
    if (all(tv <= 0.0f)) continue;
    const vf T = tv * tv * (3.0f - 2.0f * tv);
    const vf Tp = select((vf)1.0f, (vf)-1.0f, xi > 0.0f) * 6.0f * tv * (1.0f - tv) / tau;
    /* Lamb-Oseen: u = g(rho) (a x d), g = K h(s) w(s), h = (1 - e^-s) / s,
     * w a smooth window 1 -> 0 over [s1, s2]; so
     * J = g [a]x + (g'/rho) (a x d) dp^T with g'/rho = (2K/rc^2)(h' w + h w'). */
    const vf es = exp(-s);
    const vi small = s < 1e-3f;
    const vf h = select((1.0f - es) / s, 1.0f - 0.5f * s + s * s / 6.0f, small);
    const vf hp = select((es * (1.0f + s) - 1.0f) / (s * s), -0.5f + s / 3.0f, small);
    const vf wu = clamp((s - s1) / (s2 - s1), 0.0f, 1.0f);
    const vf w = 1.0f - wu * wu * (3.0f - 2.0f * wu);
    const vf wp = -6.0f * wu * (1.0f - wu) / (s2 - s1);
    const vf g0 = K * h * w;
    const vf g = g0 * T;
    const vf G = 2.0f * K / rc2 * (hp * w + h * wp) * T;
    const vf gt = g0 * Tp;
    /* a x d */
    const vf adx = ay * dz - az * dy, ady = az * dx - ax * dz, adz = ax * dy - ay * dx;
    j01 += -g * az; j02 += g * ay;
    j10 += g * az;  j12 += -g * ax;
    j20 += -g * ay; j21 += g * ax;
    /* (g'/rho) (a x d) dp^T + g0 T' (a x d) a^T */
    const vf ex = G * dpx + gt * ax, ey = G * dpy + gt * ay, ez = G * dpz + gt * az;
    j00 += adx * ex; j01 += adx * ey; j02 += adx * ez;
    j10 += ady * ex; j11 += ady * ey; j12 += ady * ez;
    j20 += adz * ex; j21 += adz * ey; j22 += adz * ez;
  }
  /* S = (J + J^T)/2, W = (J - J^T)/2, M = S^2 + W^2 (symmetric). */
  const vf s00 = j00, s11 = j11, s22 = j22;
  const vf s01 = 0.5f * (j01 + j10), s02 = 0.5f * (j02 + j20), s12 = 0.5f * (j12 + j21);
  const vf w01 = 0.5f * (j01 - j10), w02 = 0.5f * (j02 - j20), w12 = 0.5f * (j12 - j21);
  /* S^2 + W^2 with W = [0 w01 w02; -w01 0 w12; -w02 -w12 0] */
  const vf m00 = s00 * s00 + s01 * s01 + s02 * s02 - w01 * w01 - w02 * w02;
  const vf m11 = s01 * s01 + s11 * s11 + s12 * s12 - w01 * w01 - w12 * w12;
  const vf m22 = s02 * s02 + s12 * s12 + s22 * s22 - w02 * w02 - w12 * w12;
  const vf m01 = s00 * s01 + s01 * s11 + s02 * s12 - w02 * w12;
  const vf m02 = s00 * s02 + s01 * s12 + s02 * s22 + w01 * w12;
  const vf m12 = s01 * s02 + s11 * s12 + s12 * s22 - w01 * w02;
  const vf l2 = gen_middle_eigenvalue(m00, m01, m02, m11, m12, m22);
  gen_store_f(out, out_index, x0, p.x, select((vf)0.0f, -l2 * p.f[0], l2 < 0.0f));
}

/* -------------------------------------------------------------- supernova */

/* R = R0 (1 + amp clamp(1.6 fbm(dir), -1, 1)) lies in R0 (1 -+ amp).
 * f[0..2] centre, f[3] R0, f[4] boundary amplitude (fraction of R0),
 * f[5] boundary noise frequency, f[6..8] boundary noise offset (time drift),
 * f[9] edge width, f[10] interior frequency, f[11..13] interior offset.
 * density = edge(R(dir, t) - r) * core(r) * (0.25 + 0.75 T), 0 outside R. */
__kernel void gen_supernova(gen_params p, __global float* out) {
  GEN_PROLOGUE
  const vf dx = px - p.f[0];
  const float dy = py - p.f[1], dz = pz - p.f[2];
  const vf r = sqrt(dx * dx + (dy * dy + dz * dz));
  const float R0 = p.f[3], amp = p.f[4], width = p.f[9];
  vf value = (vf)0.0f;
  if (any(r < R0 * (1.0f + amp))) {
    vf R = (vf)R0;
    const vi band = r > R0 * (1.0f - amp) - width;
    if (any(band)) {
      /* Only near the boundary does the radius function matter. */
      const vf inv_r = select((vf)0.0f, 1.0f / r, r > 0.0f);
      const vf ux = select(dx * inv_r, (vf)0.0f, r <= 0.0f);
      const vf uy = dy * inv_r, uz = select(dz * inv_r, (vf)1.0f, r <= 0.0f);
      const vf n = gen_fbm(ux * p.f[5] + p.f[6], uy * p.f[5] + p.f[7], uz * p.f[5] + p.f[8], 5, p.seed);
      R = select(R, R0 * (1.0f + amp * clamp(1.6f * n, -1.0f, 1.0f)), band);
    }
    const vi inside = r < R;
    if (any(inside)) {
      const vf edge = gen_smooth01((R - r) / width);
      const vf qx = px * p.f[10] + p.f[11];
      const float qy = py * p.f[10] + p.f[12], qz = pz * p.f[10] + p.f[13];
      const vf n = gen_fbm(qx, (vf)qy, (vf)qz, 4, p.seed ^ 0x51ed270bu);
      const vf ridge =
          1.0f - fabs(gen_fbm(qx * 0.5f + 3.3f, (vf)(qy * 0.5f + 1.7f), (vf)(qz * 0.5f + 9.1f), 3, p.seed ^ 0x2c1b3c6du));
      const vf T = clamp(0.3f * (0.5f + 0.5f * n) + 0.7f * ridge * ridge, 0.0f, 1.0f);
      const vf core = 1.0f - 0.5f * r / (R0 * (1.0f + amp));  /* denser towards the centre */
      value = select((vf)0.0f, edge * core * (0.25f + 0.75f * T), inside);
    }
  }
  gen_store_f(out, out_index, x0, p.x, value);
}

/* -------------------------------------------------------- rayleigh-taylor */

/* modes: 6 floats each: kx, ky, phase x, phase y, weight (normalised so the
 * weights' absolute values sum to 1), spare. f[0] mode count, f[1] interface
 * height z0, f[2] bubble height H_b, f[3] spike depth H_s, f[4] layer
 * half-thickness delta, f[5] noise frequency, f[6..8] noise offset,
 * f[9] droplet on (0/1), f[10..12] droplet centre, f[13] droplet radius.
 * Heavy-fluid fraction c = smooth((xi + 1) / 2), xi = (z - eta + 0.5 delta N) / delta;
 * output 4 c (1 - c), and inside the droplet 4 c_d (1 - c_d) with
 * c_d = 0.5 (1 - (r/R)^2)^2 (a blob of mixed fluid). */
__kernel void gen_rayleigh_taylor(gen_params p, __global float* out, __global const float* modes) {
  GEN_PROLOGUE
  const int n_modes = (int)p.f[0];
  vf S = (vf)0.0f;
  for (int k = 0; k < n_modes; ++k) {
    __global const float* m = modes + 6 * k;
    S += m[4] * cos(m[0] * px + m[2]) * cos(m[1] * py + m[3]);
  }
  S = clamp(S, -1.0f, 1.0f);
  /* Broad bubbles (light fluid rising, S > 0), narrow spikes (S < 0). */
  const vf shape = select(-S * S, sqrt(fmax(S, 0.0f)) * S / (S + 0.25f) * 1.25f, S > 0.0f);
  const vf eta = p.f[1] + select(p.f[3] * shape, p.f[2] * shape, shape > 0.0f);
  const float delta = p.f[4];
  vf value = (vf)0.0f;
  const vf dz = pz - eta;
  const vi layer = fabs(dz) < 1.5f * delta;
  if (any(layer)) {
    const vf N = gen_fbm(px * p.f[5] + p.f[6], (vf)(py * p.f[5] + p.f[7]), (vf)(pz * p.f[5] + p.f[8]), 4, p.seed);
    const vf xi = (dz + 0.5f * delta * N) / delta;
    const vf c = gen_smooth01(0.5f * (xi + 1.0f));
    value = select((vf)0.0f, 4.0f * c * (1.0f - c), layer);
  }
  if (p.f[9] > 0.0f) {
    const vf dcx = px - p.f[10];
    const float dcy = py - p.f[11], dcz = pz - p.f[12];
    const vf q = (dcx * dcx + (dcy * dcy + dcz * dcz)) / (p.f[13] * p.f[13]);
    const vf cd = 0.5f * (1.0f - q) * (1.0f - q);
    value = select(value, fmax(value, 4.0f * cd * (1.0f - cd)), q < 1.0f);
  }
  gen_store_f(out, out_index, x0, p.x, value);
}

/* ----------------------------------------------------------------- flower */

/* prims: 20 floats each; [0] type, [1] value (0..255), then per type:
 *  sheet (1): [2..4] origin O, [5..7] U (length), [8..10] V (width),
 *             [11..13] W (normal), [14] length L, [15] half width, [16] cu,
 *             [17] cv, [18] half thickness, [19] vein count;
 *  tube (2):  [2..4] A, [5..7] B, [8] outer radius, [9] inner radius (0: solid);
 *  ball (3):  [2..4] centre, [5] outer radius, [6] inner radius (0: solid),
 *             [7] lowest z kept (cut-off plane, box units).
 * Voxel value: the largest value of the primitives it is inside (a sheet's
 * value is lowered up to 20% between its veins), with a small hashed texture
 * (micro-CT noise) and at least 96; exactly 0 in air. uchar. */
__kernel void gen_flower(gen_params p, __global uchar* out, __global const float* prims,
                         __global const int2* tile_range, __global const int* tile_items) {
  GEN_PROLOGUE
  const int tile = ((z / p.tile) * p.tiles_y + y / p.tile) * p.tiles_x + x0 / p.tile;
  const int2 range = tile_range[tile];
  vf best = (vf)0.0f;
  for (int k = 0; k < range.y; ++k) {
    __global const float* pr = prims + 20 * tile_items[range.x + k];
    const int type = (int)pr[0];
    const float val = pr[1];
    if (type == 1) {
      const vf dx = px - pr[2];
      const float dy = py - pr[3], dz = pz - pr[4];
      const vf lu = dx * pr[5] + (dy * pr[6] + dz * pr[7]);
      const float L = pr[14];
      vi in = (lu >= 0.0f) & (lu <= L);
      if (!any(in)) continue;
      const vf su = clamp(lu / L, 0.0f, 1.0f);
      const vf lv = dx * pr[8] + (dy * pr[9] + dz * pr[10]);
      /* Outline: narrow base, widest past the middle, pointed tip, finely serrated. */
      const vf hw = pr[15] * pow(fmax(sin(GEN_PI * su), 1e-6f), 0.6f) * (1.0f - 0.35f * su * su) *
                    (1.0f + 0.06f * sin(60.0f * su));
      in &= fabs(lv) <= hw;
      if (!any(in)) continue;
      const vf lw = dx * pr[11] + (dy * pr[12] + dz * pr[13]);
      const float cu = pr[16], cv = pr[17];
      const vf ripple = 0.012f * L * sin(9.0f * su) * lv / pr[15];
      const vf f = cu * lu * lu + cv * lv * lv + ripple;
      const vf gu = 2.0f * cu * lu, gv = 2.0f * cv * lv;
      const vf dist = fabs(lw - f) * rsqrt(1.0f + gu * gu + gv * gv);
      /* Veins: the sheet is a little thicker and denser along them. */
      const vf cs = cos(GEN_PI * pr[19] * 0.5f * lv / hw);
      const vf c2 = cs * cs, c4 = c2 * c2, c8 = c4 * c4;
      const vf vein = c8 * c8;
      in &= dist <= pr[18] * (1.0f + 0.6f * vein);
      best = select(best, fmax(best, val * (0.8f + 0.2f * vein)), in);
    } else if (type == 2) {
      const float ax = pr[2], ay = pr[3], az = pr[4];
      const float bx = pr[5] - ax, by = pr[6] - ay, bz = pr[7] - az;
      const vf apx = px - ax;
      const float apy = py - ay, apz = pz - az;
      const vf h = clamp((apx * bx + (apy * by + apz * bz)) / (bx * bx + by * by + bz * bz), 0.0f, 1.0f);
      const vf ex = apx - h * bx, ey = apy - h * by, ez = apz - h * bz;
      const vf d2 = ex * ex + ey * ey + ez * ez;
      const vi in = (d2 <= pr[8] * pr[8]) & (d2 >= pr[9] * pr[9]);
      best = select(best, fmax(best, (vf)val), in);
    } else if (type == 3) {
      const vf dx = px - pr[2];
      const float dy = py - pr[3], dz = pz - pr[4];
      const vf d2 = dx * dx + (dy * dy + dz * dz);
      const vi in = (d2 <= pr[5] * pr[5]) & (d2 >= pr[6] * pr[6]) & (vi)(pz >= pr[7] ? -1 : 0);
      best = select(best, fmax(best, (vf)val), in);
    }
  }
  vuc v = (vuc)0;
  if (any(best > 0.0f)) {
    const vi xs = x0 + GEN_LANE_INT;
    const vi noise = gen_to_vi(gen_hash3(xs, (vi)y, (vi)z, gen_hash1(p.seed)) & (vu)31u) - 16;
    const vi level = clamp(gen_to_vi(best + 0.5f) + noise, 96, 255);
    v = gen_to_vuc_sat(select((vi)0, level, best > 0.0f));
  }
  gen_store_uc(out, out_index, x0, p.x, v);
}

/* ------------------------------------------------------- analytic volumes */

/* i[0] kind: 0 empty, 1 full, 2 sphere shell / solid sphere (i[1..3] centre,
 * i[4] r_in^2 (exclusive; -1 for solid), i[5] r_out^2 (inclusive)), 3 single
 * voxel (i[1..3]), 4 checkerboard of i[1]^3 blocks (odd block parity is set),
 * 5 slab (i[1] <= z < i[2]). Integer arithmetic only, value 255 or 0. */
__kernel void gen_analytic(gen_params p, __global uchar* out, int8 i) {
  GEN_PROLOGUE
  const vi xs = x0 + GEN_LANE_INT;
  vi on = (vi)0;
  switch (i.s0) {
    case 1:
      on = (vi)-1;
      break;
    case 2: {
      /* Unsigned lanes, not long vectors (PoCL warns of their ABI on CPUs
       * without AVX-512). |dx| clamped to 65535 and the saturating sum are
       * exact below 2^32 and stay above every int radius^2 beyond it. */
      const vu ax = min(abs_diff(xs, (vi)i.s1), (vu)65535u);
      const long dy = (long)y - i.s2, dz = (long)z - i.s3;
      const vu d2 = add_sat(ax * ax, (vu)(uint)min(dy * dy + dz * dz, (long)UINT_MAX));
      const vi beyond_inner = i.s4 < 0 ? (vi)-1 : d2 > (vu)(uint)i.s4;
      on = beyond_inner & (d2 <= (vu)(uint)i.s5);
      break;
    }
    case 3:
      on = (xs == i.s1) & (vi)(y == i.s2 && z == i.s3 ? -1 : 0);
      break;
    case 4:
      on = ((xs / i.s1 + (y / i.s1 + z / i.s1)) & 1) == 1;
      break;
    case 5:
      on = (vi)(z >= i.s1 && z < i.s2 ? -1 : 0);
      break;
    default:
      break;
  }
  gen_store_uc(out, out_index, x0, p.x, gen_to_vuc_sat(select((vi)0, (vi)255, on)));
}
