/* Memory layouts of a volume in a device buffer, shared with the host code
 * that reorders the voxels on upload (host/core/renderer.cpp).
 *   linear:  x fastest, then y, then z (as in the files).
 *   bricked: 8x8x8 bricks, bricks in x-fastest order, voxels within a brick
 *            x fastest; dims padded up to multiples of 8. Neighbouring
 *            samples of rays at any angle then share cache lines. */
#ifndef TVRAY_LAYOUT_H
#define TVRAY_LAYOUT_H
#include "tvray_compat.h"

#define TVRAY_BRICK 8

TVRAY_INLINE size_t tvray_bricked_offset(int x, int y, int z, int bricks_x, int bricks_y) {
  size_t brick = ((size_t)(z >> 3) * (size_t)bricks_y + (size_t)(y >> 3)) * (size_t)bricks_x + (size_t)(x >> 3);
  return brick * 512u + (size_t)((((z & 7) << 3) | (y & 7)) << 3 | (x & 7));
}

#endif /* TVRAY_LAYOUT_H */
