/* The emptiness grid of thesis 4.1: per cell of cs^3 voxels the value range
 * a sample inside it can see, the cell's occupancy under the transfer
 * function, and a 3-D summed table of occupancy for O(1) box counts.
 * Build options: -DTVRAY_VOXEL_T=uchar|ushort|short|float (linear layout). */
/* No fused multiply-add: the TF coordinate must round exactly as the host
 * computes it (tests compare occupancy bit for bit). */
#pragma OPENCL FP_CONTRACT OFF

#define TVRAY_REAL float
#include "tvray_render_math.h"
#include "tvray_classify.h"

#ifndef TVRAY_VOXEL_T
#error "define TVRAY_VOXEL_T (uchar, ushort, short or float)"
#endif

/* One work-item per cell. A sample in cell i (voxel coordinates
 * [cs*i, cs*(i+1))) blends voxels cs*i-1 .. cs*(i+1) (clamped): the cell plus
 * a one-voxel apron. NaN voxels are transparent in the renderer and are
 * skipped; a cell of only those keeps min = +inf > max = -inf. Infinite
 * voxels count: a sample next to one can map to the table's last entry. */
__kernel void compute_cell_minmax(__global const TVRAY_VOXEL_T* volume, int nx, int ny, int nz, int cell_size,
                                  __global float* cell_min, __global float* cell_max) {
  const int cx = (int)get_global_id(0), cy = (int)get_global_id(1), cz = (int)get_global_id(2);
  const int ncx = (nx + cell_size - 1) / cell_size, ncy = (ny + cell_size - 1) / cell_size,
            ncz = (nz + cell_size - 1) / cell_size;
  if (cx >= ncx || cy >= ncy || cz >= ncz) return;
  const int x0 = max(cx * cell_size - 1, 0), x1 = min((cx + 1) * cell_size, nx - 1);
  const int y0 = max(cy * cell_size - 1, 0), y1 = min((cy + 1) * cell_size, ny - 1);
  const int z0 = max(cz * cell_size - 1, 0), z1 = min((cz + 1) * cell_size, nz - 1);
  float lo = INFINITY, hi = -INFINITY;
  for (int z = z0; z <= z1; ++z)
    for (int y = y0; y <= y1; ++y) {
      const size_t row = ((size_t)z * (size_t)ny + (size_t)y) * (size_t)nx;
      for (int x = x0; x <= x1; ++x) {
        const float v = (float)volume[row + (size_t)x];
        if (isnan(v)) continue;
        lo = fmin(lo, v);
        hi = fmax(hi, v);
      }
    }
  const size_t c = ((size_t)cz * (size_t)ncy + (size_t)cy) * (size_t)ncx + (size_t)cx;
  cell_min[c] = lo;
  cell_max[c] = hi;
}

/* The sample mask of the compositing loop (TVRAY_SAMPLE_MASK in
 * tvray_composite_loop.h) over a padded volume of integer voxels
 * (kernels/tvray_layout.h): one work-item per padded voxel p, which the
 * sampler reads as the first voxel of the stencil p .. p + (1, 1, 1). A
 * trilinear sample of integer voxels lies between the least and the
 * greatest of its 8 voxels, and tvray_cell_occupied of that range says
 * whether it can be visible. That rule only grows with the range, so for
 * each least value lo the host gives the least greatest value that makes
 * the range visible, first_visible[lo - value_min] (host/render/renderer.cpp;
 * INT_MAX if none): one compare per stencil. Voxels that start no stencil
 * (the far border) are marked 1. */
__kernel void classify_stencils(__global const TVRAY_VOXEL_T* padded, int nx, int ny, int nz,
                                __global const int* first_visible, int value_min, __global uchar* mask) {
  const int x = (int)get_global_id(0), y = (int)get_global_id(1), z = (int)get_global_id(2);
  const int px = nx + 2, py = ny + 2, pz = nz + 2;
  if (x >= px || y >= py || z >= pz) return;
  const size_t sy = (size_t)px, sz = (size_t)px * (size_t)py;
  const size_t base = (size_t)z * sz + (size_t)y * sy + (size_t)x;
  if (x + 1 >= px || y + 1 >= py || z + 1 >= pz) {
    mask[base] = 1;
    return;
  }
  __global const TVRAY_VOXEL_T* q = padded + base;
  const int a = (int)q[0], b = (int)q[1], c = (int)q[sy], d = (int)q[sy + 1];
  const int e = (int)q[sz], f = (int)q[sz + 1], g = (int)q[sz + sy], h = (int)q[sz + sy + 1];
  const int lo = min(min(min(a, b), min(c, d)), min(min(e, f), min(g, h)));
  const int hi = max(max(max(a, b), max(c, d)), max(max(e, f), max(g, h)));
  mask[base] = hi >= first_visible[lo - value_min] ? 1 : 0;
}

/* One work-item per cell: tvray_cell_occupied. */
__kernel void classify_cells(__global const float* cell_min, __global const float* cell_max, int cell_count,
                             __global const int* next_visible, int tf_size, float value_origin, float value_to_tf,
                             float spread_guard, float value_guard, float value_floor, float density,
                             __global uchar* occupied) {
  const int c = (int)get_global_id(0);
  if (c >= cell_count) return;
  occupied[c] = (uchar)tvray_cell_occupied(cell_min[c], cell_max[c], next_visible, tf_size, value_origin, value_to_tf,
                                           spread_guard, value_guard, value_floor, density);
}

/* The per-cell union of two occupancies (--update window:K). */
__kernel void unite_occupancy(__global uchar* occupied, __global const uchar* other, int cell_count) {
  const int i = (int)get_global_id(0);
  if (i < cell_count && other[i] != 0) occupied[i] = 1;
}

/* Inclusive 3-D prefix sums of occupancy, one separable pass per axis with
 * one work-item per line: x reads the occupancy, y and z work in place. */
__kernel void summed_table_x(__global const uchar* occupied, __global uint* table, int ncx, int ncy, int ncz) {
  const int y = (int)get_global_id(0), z = (int)get_global_id(1);
  if (y >= ncy || z >= ncz) return;
  const size_t row = ((size_t)z * (size_t)ncy + (size_t)y) * (size_t)ncx;
  uint s = 0;
  for (int x = 0; x < ncx; ++x) {
    s += occupied[row + (size_t)x];
    table[row + (size_t)x] = s;
  }
}

__kernel void summed_table_y(__global uint* table, int ncx, int ncy, int ncz) {
  const int x = (int)get_global_id(0), z = (int)get_global_id(1);
  if (x >= ncx || z >= ncz) return;
  const size_t base = (size_t)z * (size_t)ncy * (size_t)ncx + (size_t)x;
  uint s = 0;
  for (int y = 0; y < ncy; ++y) {
    const size_t i = base + (size_t)y * (size_t)ncx;
    s += table[i];
    table[i] = s;
  }
}

__kernel void summed_table_z(__global uint* table, int ncx, int ncy, int ncz) {
  const int x = (int)get_global_id(0), y = (int)get_global_id(1);
  if (x >= ncx || y >= ncy) return;
  const size_t base = (size_t)y * (size_t)ncx + (size_t)x, slice = (size_t)ncx * (size_t)ncy;
  uint s = 0;
  for (int z = 0; z < ncz; ++z) {
    const size_t i = base + (size_t)z * slice;
    s += table[i];
    table[i] = s;
  }
}
