/* The octree of thesis 4.1.1 over the emptiness grid, shared by
 * kernels/octree.cl, host/skip/octree/octree_build.cpp and the tests.
 *
 * Node codes (one uchar per node):
 *   TVRAY_OCT_EMPTY  no occupied cell in the node's box,
 *   TVRAY_OCT_FULL   every cell of the box exists (no padding) and is occupied,
 *   TVRAY_OCT_MIXED  anything else (only above the finest level).
 *
 * Layout: a complete array of 8^D + 8^(D-1) + ... + 1 nodes. Level L (side
 * 2^L nodes, L = 0 the root, L = D the finest with one node per emptiness
 * cell) starts at tvray_octree_level_offset(L) = (8^L - 1) / 7. Within a level
 * nodes are in Morton order: the position of node (x, y, z) is the bit
 * interleave ... z1 y1 x1 z0 y0 x0 (bit 0 of the position is x). So the 8
 * children of node m of level L are contiguous, positions 8m + c of level L+1,
 * child bit 0 = x, bit 1 = y, bit 2 = z (Morton order), and the parent of
 * position p is p >> 3.
 *
 * A grid of cells that is not 2^D per axis is padded up to 2^D cells per axis
 * (D = ceil(log2(max cells per axis)), 0 for a single cell) with EMPTY cells.
 * Indices are 64-bit: D <= 21 keeps a Morton code in 63 bits. */
#ifndef TVRAY_OCTREE_H
#define TVRAY_OCTREE_H
#include "tvray_compat.h"

#define TVRAY_OCT_EMPTY 0
#define TVRAY_OCT_FULL 1
#define TVRAY_OCT_MIXED 2
#define TVRAY_OCT_MAX_DEPTH 21

#ifdef __OPENCL_VERSION__
typedef ulong tvray_oct_index;
#else
typedef uint64_t tvray_oct_index;
#endif

/* First index of level L (0 <= L <= 21): (8^L - 1) / 7 = 1 + 8 + ... + 8^(L-1). */
TVRAY_INLINE tvray_oct_index tvray_octree_level_offset(int level) {
  return ((((tvray_oct_index)1) << (3 * level)) - 1) / 7;
}

/* Nodes on level L (8^L) and in a tree of depth D (levels 0..D). */
TVRAY_INLINE tvray_oct_index tvray_octree_level_size(int level) { return ((tvray_oct_index)1) << (3 * level); }
/* 8 * offset(D) + 1 = (8^(D+1) - 1) / 7, without 8^(D+1) (it overflows at D = 21). */
TVRAY_INLINE tvray_oct_index tvray_octree_node_count(int depth) {
  return (tvray_octree_level_offset(depth) << 3) + 1;
}

/* Spreads the low 21 bits of v to every third bit (bit i -> bit 3i). */
TVRAY_INLINE tvray_oct_index tvray_morton_spread(tvray_u32 v) {
  tvray_oct_index x = (tvray_oct_index)(v & 0x1fffffu);
  x = (x | (x << 32)) & (tvray_oct_index)0x1f00000000ffffULL;
  x = (x | (x << 16)) & (tvray_oct_index)0x1f0000ff0000ffULL;
  x = (x | (x << 8)) & (tvray_oct_index)0x100f00f00f00f00fULL;
  x = (x | (x << 4)) & (tvray_oct_index)0x10c30c30c30c30c3ULL;
  x = (x | (x << 2)) & (tvray_oct_index)0x1249249249249249ULL;
  return x;
}

/* The inverse: gathers every third bit (bit 3i -> bit i). */
TVRAY_INLINE tvray_u32 tvray_morton_compact(tvray_oct_index x) {
  x &= (tvray_oct_index)0x1249249249249249ULL;
  x = (x | (x >> 2)) & (tvray_oct_index)0x10c30c30c30c30c3ULL;
  x = (x | (x >> 4)) & (tvray_oct_index)0x100f00f00f00f00fULL;
  x = (x | (x >> 8)) & (tvray_oct_index)0x1f0000ff0000ffULL;
  x = (x | (x >> 16)) & (tvray_oct_index)0x1f00000000ffffULL;
  x = (x | (x >> 32)) & (tvray_oct_index)0x1fffffULL;
  return (tvray_u32)x;
}

/* Morton position of (x, y, z) within a level (x in bit 0). */
TVRAY_INLINE tvray_oct_index tvray_morton_encode(tvray_u32 x, tvray_u32 y, tvray_u32 z) {
  return tvray_morton_spread(x) | (tvray_morton_spread(y) << 1) | (tvray_morton_spread(z) << 2);
}

TVRAY_INLINE void tvray_morton_decode(tvray_oct_index m, TVRAY_PRIVATE tvray_u32* x, TVRAY_PRIVATE tvray_u32* y,
                                      TVRAY_PRIVATE tvray_u32* z) {
  *x = tvray_morton_compact(m);
  *y = tvray_morton_compact(m >> 1);
  *z = tvray_morton_compact(m >> 2);
}

/* Array index of node (x, y, z) of level L, each coordinate in [0, 2^L). */
TVRAY_INLINE tvray_oct_index tvray_octree_node_index(int level, tvray_u32 x, tvray_u32 y, tvray_u32 z) {
  return tvray_octree_level_offset(level) + tvray_morton_encode(x, y, z);
}

/* Array index of child c (bit 0 = x, 1 = y, 2 = z: the child at
 * (2x + (c & 1), 2y + ((c >> 1) & 1), 2z + (c >> 2))) of the node at array
 * index `node` on level L. */
TVRAY_INLINE tvray_oct_index tvray_octree_child(int level, tvray_oct_index node, int c) {
  const tvray_oct_index pos = node - tvray_octree_level_offset(level);
  return tvray_octree_level_offset(level + 1) + (pos << 3) + (tvray_oct_index)c;
}

/* Array index of the parent of the node at array index `node` on level L > 0. */
TVRAY_INLINE tvray_oct_index tvray_octree_parent(int level, tvray_oct_index node) {
  const tvray_oct_index pos = node - tvray_octree_level_offset(level);
  return tvray_octree_level_offset(level - 1) + (pos >> 3);
}

/* The node code from its 8 children's codes. */
TVRAY_INLINE tvray_u8 tvray_octree_combine(const TVRAY_GLOBAL tvray_u8* children) {
  int empty = 0, full = 0;
  for (int c = 0; c < 8; ++c) {
    empty += children[c] == TVRAY_OCT_EMPTY;
    full += children[c] == TVRAY_OCT_FULL;
  }
  return empty == 8 ? (tvray_u8)TVRAY_OCT_EMPTY : full == 8 ? (tvray_u8)TVRAY_OCT_FULL : (tvray_u8)TVRAY_OCT_MIXED;
}

#endif /* TVRAY_OCTREE_H */
