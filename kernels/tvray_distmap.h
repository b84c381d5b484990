/* The Chebyshev distance map over the emptiness grid (the baseline of Deakin
 * & Knackstedt 2020), shared by kernels/distmap.cl, host/skip/distance_map/distance_map_build.cpp
 * and the tests: the saturation constant and the 1-D rules of the three
 * separable passes, each over one line of n cells `stride` elements apart.
 *
 * Value of a cell: 0 if occupied, else the L-infinity distance in cells to the
 * nearest occupied cell, saturated at TVRAY_DM_SAT (also when there is none).
 * Every pass saturates its output, which is exact (kernels/distmap.cl has the
 * argument), so intermediates fit a uchar too. */
#ifndef TVRAY_DISTMAP_H
#define TVRAY_DISTMAP_H
#include "tvray_compat.h"

#define TVRAY_DM_SAT 255
/* Ring size of tvray_dm_line's deque: more than the TVRAY_DM_SAT distinct
 * unsaturated values it can hold, a power of two for the index mask. */
#define TVRAY_DM_RING 256
/* Positions share a 32-bit deque entry with an 8-bit value: lines stay below
 * 2^24 cells. */
#define TVRAY_DM_MAX_LINE (1 << 24)

/* Pass x: for each cell of a line of occupancy (non-zero = occupied) the
 * distance along the line to the nearest occupied cell, saturated. Two sweeps,
 * O(n): distance since the last occupied cell to the left, then the minimum
 * with the one to the right. */
TVRAY_INLINE void tvray_dm_line_occupancy(const TVRAY_GLOBAL tvray_u8* occupied, TVRAY_GLOBAL tvray_u8* out,
                                          size_t stride, int n) {
  int d = TVRAY_DM_SAT;
  for (int j = 0; j < n; ++j) {
    const size_t at = (size_t)j * stride;
    d = occupied[at] ? 0 : d < TVRAY_DM_SAT ? d + 1 : TVRAY_DM_SAT;
    out[at] = (tvray_u8)d;
  }
  d = TVRAY_DM_SAT;
  for (int j = n - 1; j >= 0; --j) {
    const size_t at = (size_t)j * stride;
    d = occupied[at] ? 0 : d < TVRAY_DM_SAT ? d + 1 : TVRAY_DM_SAT;
    if (d < (int)out[at]) out[at] = (tvray_u8)d;
  }
}

/* One sweep of passes y and z over g = in[0 .. n-1] (`backward`: from the far
 * end). At position j (counted in the sweep's direction) it computes
 *   h(j) = min(TVRAY_DM_SAT, min over i <= j of max(j - i, g(i)))
 * and stores it (forward) or the minimum with what is stored (backward).
 *
 * Candidate i is worth max(j - i, g(i)): flat at g(i) while j - i < g(i), then
 * rising with slope 1. An older candidate with g >= a newer one's is never
 * better again, so the candidates kept form a deque with positions and values
 * both strictly increasing: at most TVRAY_DM_SAT entries (values below
 * TVRAY_DM_SAT; saturated ones never beat the saturation). Once the second
 * entry is rising, the bottom one is worse than it for good and goes. Then
 * every entry above the bottom is flat (an entry above a flat one is flat), so
 * h = min(value of the bottom, g of the second). Each position is pushed and
 * popped at most once: O(n). Entries pack (position << 8) | value. */
TVRAY_INLINE void tvray_dm_sweep(const TVRAY_GLOBAL tvray_u8* in, TVRAY_GLOBAL tvray_u8* out, size_t stride, int n,
                                 int backward) {
  tvray_u32 ring[TVRAY_DM_RING];
  const int mask = TVRAY_DM_RING - 1;
  int lo = 0, hi = 0; /* the deque is ring[lo .. hi-1], indices taken & mask */
  for (int j = 0; j < n; ++j) {
    const size_t at = (size_t)(backward ? n - 1 - j : j) * stride;
    const int g = (int)in[at];
    if (g < TVRAY_DM_SAT) {
      while (hi > lo && (int)(ring[(hi - 1) & mask] & 0xffu) >= g) --hi;
      ring[hi & mask] = ((tvray_u32)j << 8) | (tvray_u32)g;
      ++hi;
    }
    while (hi - lo >= 2) {
      const tvray_u32 e = ring[(lo + 1) & mask];
      if (j - (int)(e >> 8) < (int)(e & 0xffu)) break; /* the second entry is still flat */
      ++lo;
    }
    int h = TVRAY_DM_SAT;
    if (hi > lo) {
      const tvray_u32 e = ring[lo & mask];
      const int rise = j - (int)(e >> 8), flat = (int)(e & 0xffu);
      h = rise > flat ? rise : flat;
      if (hi - lo >= 2) {
        const int g1 = (int)(ring[(lo + 1) & mask] & 0xffu);
        if (g1 < h) h = g1;
      }
      if (h > TVRAY_DM_SAT) h = TVRAY_DM_SAT;
    }
    if (!backward || h < (int)out[at]) out[at] = (tvray_u8)h;
  }
}

/* Passes y and z: out[j] = min(TVRAY_DM_SAT, min over i of max(|j - i|, in[i]))
 * over one line, O(n); `in` and `out` must not overlap. */
TVRAY_INLINE void tvray_dm_line(const TVRAY_GLOBAL tvray_u8* in, TVRAY_GLOBAL tvray_u8* out, size_t stride, int n) {
  tvray_dm_sweep(in, out, stride, n, 0);
  tvray_dm_sweep(in, out, stride, n, 1);
}

#endif /* TVRAY_DISTMAP_H */
