/* The value histogram of one step (tvray::ValueHistogram): each work-group
 * counts its voxels into bins in local memory with local atomics, then adds
 * its non-zero bins to the global counts, so the global atomics number
 * bins x groups, not voxels. Slots as kernels/tvray_histogram.h. Build
 * options: -DTVRAY_VOXEL_T=uchar|ushort|short|float, and
 * -DTVRAY_HISTOGRAM_FLOAT=1 for float. One launch counts at most 2^31
 * voxels, so neither the 32-bit counts nor the index overflow. */
#include "tvray_histogram.h"

#ifndef TVRAY_VOXEL_T
#error "define TVRAY_VOXEL_T (uchar, ushort, short or float)"
#endif

__kernel void value_histogram(__global const TVRAY_VOXEL_T* restrict voxels, ulong first, uint count, float lo_f,
                              float scale, int lo_i, int width, int bins, __global uint* restrict slots,
                              __local uint* restrict local_slots) {
  const int slot_count = bins + 2;
  for (int s = (int)get_local_id(0); s < slot_count; s += (int)get_local_size(0)) local_slots[s] = 0;
  barrier(CLK_LOCAL_MEM_FENCE);
  for (uint i = (uint)get_global_id(0); i < count; i += (uint)get_global_size(0)) {
    const TVRAY_VOXEL_T v = voxels[first + i];
#if TVRAY_HISTOGRAM_FLOAT
    const int s = tvray_histogram_slot_float((float)v, lo_f, scale, bins);
#else
    const int s = tvray_histogram_slot_int((int)v, lo_i, width, bins);
#endif
    atomic_inc(&local_slots[s]);
  }
  barrier(CLK_LOCAL_MEM_FENCE);
  for (int s = (int)get_local_id(0); s < slot_count; s += (int)get_local_size(0))
    if (local_slots[s] != 0) atomic_add(&slots[s], local_slots[s]);
}
