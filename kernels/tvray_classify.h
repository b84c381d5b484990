/* How a cell of the emptiness grid is classified (thesis 4.1), shared by
 * kernels/emptiness.cl and the host (TransferFunction::max_alpha,
 * tvray::occupied_cells, tests):
 *   - which table entries a linear TF lookup over [u0, u1] gives a weight,
 *   - the values a sampler can return inside a cell,
 *   - the cell's occupancy.
 * Needs tvray_render_math.h with TVRAY_REAL = float before it (the host's
 * tvray::f32, host/base/kernel_math.hpp). Float arithmetic on purpose
 * (explicit casts), so that C++ and OpenCL C compute the same indices as
 * tvray_tf_lookup. */
#ifndef TVRAY_CLASSIFY_H
#define TVRAY_CLASSIFY_H

/* A lookup's table position x = clamp(u, 0, 1) * (n - 1), as tvray_tf_lookup
 * computes it: it blends entry floor(x) with weight 1 - w and entry
 * floor(x) + 1 with weight w = x - floor(x) (exact in float). */
TVRAY_INLINE float tvray_tf_position(float u, int n) {
  return (float)fmin(fmax(u, 0.0f), 1.0f) * (float)(n - 1);
}

/* Entries [*lo, *hi] to which a lookup of some u in [u0, u1] (either order)
 * gives a non-zero weight: floor(x0) .. floor(x1), and floor(x1) + 1 only if
 * x1 has a fractional part (at an exact table position the upper entry's
 * weight is exactly 0). The map from u to x is monotone in float, so the
 * ends decide. NaN bounds say nothing, so the whole table. */
TVRAY_INLINE void tvray_tf_entry_range(float u0, float u1, int n, TVRAY_PRIVATE int* lo, TVRAY_PRIVATE int* hi) {
  if (!(u0 == u0) || !(u1 == u1)) {
    *lo = 0;
    *hi = n - 1;
    return;
  }
  if (u0 > u1) {
    float t = u0;
    u0 = u1;
    u1 = t;
  }
  const float x0 = tvray_tf_position(u0, n), x1 = tvray_tf_position(u1, n);
  const float f1 = (float)floor(x1);
  *lo = (int)floor(x0);
  const int h = (int)f1 + (x1 > f1 ? 1 : 0);
  *hi = h < n - 1 ? h : n - 1;
}

/* Relative width of the guard band for samplers that do not return the
 * voxels' own floats: 2^-18, 64 float ulps, above the rounding of a
 * normalised read plus its filter and the coordinate map. */
#define TVRAY_SAMPLE_GUARD 3.814697265625e-06f

/* The values a sampler can return at a sample inside a cell whose voxels
 * (with the trilinear apron) span [*mn, *mx], widened in place:
 *   spread_guard: where mn < mx, relative to max |v|: float voxels, whose
 *                 lerp a + w (b - a) can round past b (integer voxels and a
 *                 cell of one value interpolate exactly: 0);
 *   value_guard:  relative to max |v| + |origin|: an image sampler's
 *                 normalised conversion and filter, and its own coordinate
 *                 map (0 for the buffer sampler; 0 still keeps a cell of
 *                 zeros exact when the origin is 0);
 *   value_floor:  the least value the sampler returns (snorm images clamp
 *                 -32768 to -32767; -INFINITY otherwise).
 * A cell of only NaN (mn > mx) stays as it is. */
TVRAY_INLINE void tvray_cell_sample_range(TVRAY_PRIVATE float* mn, TVRAY_PRIVATE float* mx, float origin,
                                          float spread_guard, float value_guard, float value_floor) {
  if (!(*mn <= *mx)) return;
  const float m = (float)fmax(fabs(*mn), fabs(*mx));
  float w = 0.0f;
  if (spread_guard > 0.0f && *mn < *mx) w += spread_guard * m;
  if (value_guard > 0.0f) w += value_guard * (m + (float)fabs(origin));
  if (w > 0.0f) {
    *mn -= w;
    *mx += w;
  }
  *mn = (float)fmax(*mn, value_floor);
  *mx = (float)fmax(*mx, value_floor);
}

/* The classification of one cell (thesis 4.1), shared by classify_cells and
 * the host (tvray::occupied_cells): occupied iff some value a sample in the
 * cell can take maps to a table entry with alpha > 0 that its lookup gives a
 * non-zero weight. The values are [mn, mx] as tvray_cell_sample_range
 * widens them for the renderer's sampler, mapped as the renderer maps
 * samples (tvray_tf_coord; to_tf < 0 reverses the order, which
 * tvray_tf_entry_range undoes). next_visible[i] is the first entry j >= i
 * with alpha > 0 (or n), so the test is O(1). density <= 0 (or NaN) makes
 * every opacity 0 (tvray_correct_opacity clamps); a cell of only NaN voxels
 * (mn > mx) is transparent. */
TVRAY_INLINE int tvray_cell_occupied(float mn, float mx, const TVRAY_GLOBAL tvray_i32* next_visible, int tf_size,
                                     float origin, float to_tf, float spread_guard, float value_guard,
                                     float value_floor, float density) {
  if (!(density > 0.0f) || !(mn <= mx)) return 0;
  tvray_cell_sample_range(&mn, &mx, origin, spread_guard, value_guard, value_floor);
  int lo, hi;
  tvray_tf_entry_range(tvray_tf_coord(mn, origin, to_tf), tvray_tf_coord(mx, origin, to_tf), tf_size, &lo, &hi);
  return next_visible[lo] <= hi ? 1 : 0;
}

#endif /* TVRAY_CLASSIFY_H */
