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
