/* What the skipping render kernel (render_skip.cl) is told of the structure
 * it walks, passed by value beside tvray_render_params. Only 4-byte scalars
 * and arrays of them, so host and device agree on the layout; tests check
 * it on the device (kernels/layout_probe.cl). */
#ifndef TVRAY_SKIP_PARAMS_H
#define TVRAY_SKIP_PARAMS_H
#include "tvray_compat.h"

typedef struct tvray_skip_params {
  tvray_i32 node_stride;    /*  4B (0)  kd nodes: 8 bytes (box8) or 2 (compact2) */
  tvray_i32 cells[3];       /* 12B (4)  cells per axis of the emptiness grid */
  tvray_i32 cell_size;      /*  4B (16) voxels per cell edge */
  tvray_i32 depth;          /*  4B (20) octree depth D or kd max depth */
  tvray_i32 stack_capacity; /*  4B (24) stack entries per work-item (stack traversals) */
  tvray_i32 mixed_dda;      /*  4B (28) kd: MIXED leaves walked by DDA over the cell occupancy */
} tvray_skip_params;        /* 32B */

#endif /* TVRAY_SKIP_PARAMS_H */
