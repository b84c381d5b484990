/* Memory layouts of a volume in a device buffer, shared with the host code
 * that reorders the voxels on upload (host/render/renderer.cpp).
 *   linear:  x fastest, then y, then z (as in the files).
 *   bricked: 8x8x8 bricks, bricks in x-fastest order, voxels within a brick
 *            x fastest; dims padded up to multiples of 8. Neighbouring
 *            samples of rays at any angle then share cache lines.
 *   padded:  linear over (nx + 2) x (ny + 2) x (nz + 2) voxels: the volume
 *            inside a border one voxel wide that repeats the nearest edge
 *            voxel (clamp-to-edge, written by kernels/pad_volume.cl). The
 *            sampler then reads its 2^3 stencil at fixed offsets from one
 *            base and clamps no index (faster on PoCL, docs/performance.md). */
#ifndef TVRAY_LAYOUT_H
#define TVRAY_LAYOUT_H
#include "tvray_compat.h"

#define TVRAY_BRICK 8

TVRAY_INLINE size_t tvray_bricked_offset(int x, int y, int z, int bricks_x, int bricks_y) {
  size_t brick = ((size_t)(z >> 3) * (size_t)bricks_y + (size_t)(y >> 3)) * (size_t)bricks_x + (size_t)(x >> 3);
  return brick * 512u + (size_t)((((z & 7) << 3) | (y & 7)) << 3 | (x & 7));
}

/* The offset of voxel (x, y, z), each in [-1, n], in the padded layout. The
 * includer may set TVRAY_PADDED_INDEX to a 32-bit type where the padded
 * volume has fewer than 2^32 voxels (the sampler does on CPUs). */
#ifndef TVRAY_PADDED_INDEX
#define TVRAY_PADDED_INDEX size_t
#endif
TVRAY_INLINE TVRAY_PADDED_INDEX tvray_padded_offset(int x, int y, int z, int nx, int ny) {
  return ((TVRAY_PADDED_INDEX)(z + 1) * (TVRAY_PADDED_INDEX)(ny + 2) + (TVRAY_PADDED_INDEX)(y + 1)) *
             (TVRAY_PADDED_INDEX)(nx + 2) +
         (TVRAY_PADDED_INDEX)(x + 1);
}

/* The voxel of the volume that padded voxel coordinate c in [-1, n] holds. */
TVRAY_INLINE int tvray_padded_source(int c, int n) { return c < 0 ? 0 : (c > n - 1 ? n - 1 : c); }

#endif /* TVRAY_LAYOUT_H */
