/* Parameters of one render launch, passed by value to the kernels.
 * Only 4-byte scalars and arrays of them (no float3: 16 bytes in OpenCL C),
 * so host and device agree on the layout; tests check it on the device. */
#ifndef TVRAY_RENDER_PARAMS_H
#define TVRAY_RENDER_PARAMS_H
#include "tvray_compat.h"

typedef struct tvray_render_params {
  float eye[3];            /* 12B (0)   centre of the plane the rays start on: eye + plane_distance forward */
  float forward[3];        /* 12B (12)  view direction (unit) */
  float right[3];          /* 12B (24)  scaled by the half width of the view */
  float up[3];             /* 12B (36)  scaled by the half height of the view */
  float box_min[3];        /* 12B (48)  the volume's box in world space */
  float box_max[3];        /* 12B (60) */
  float voxels_per_unit[3];/* 12B (72)  dims / (box_max - box_min) */
  float step;              /*  4B (84)  distance between lattice samples (world units) */
  float ert_threshold;     /*  4B (88)  early ray termination opacity */
  float opacity_exponent;  /*  4B (92)  step / opacity_unit: alpha' = 1 - (1 - alpha)^e */
  float density;           /*  4B (96)  opacity scale (thesis 5.4) */
  float value_origin;      /*  4B (100) u = (sample - value_origin) * value_to_tf, see tvray_tf_coord */
  float value_to_tf;       /*  4B (104) */
  tvray_i32 dims[3];       /* 12B (108) voxels per axis */
  tvray_i32 width;         /*  4B (120) image size */
  tvray_i32 height;        /*  4B (124) */
  tvray_i32 tf_size;       /*  4B (128) transfer-function entries */
  tvray_i32 orthographic;  /*  4B (132) 0: perspective, 1: orthographic */
  tvray_i32 max_samples;   /*  4B (136) loop bound per ray; hitting it is counted */
  float plane_distance;    /*  4B (140) distance of that plane ahead of the camera (see tvray_camera_ray) */
  tvray_i32 max_stride;    /*  4B (144) adaptive sampling: the largest stride in lattice steps (1: off) */
  tvray_i32 stride_cell_size; /* 4B (148) bounded: voxels per cell edge of the stride limits */
  tvray_i32 stride_cells[3];  /* 12B (152) bounded: cells per axis of the stride limits */
  float adaptive_tolerance;   /*  4B (164) thesis: scans this close count as identical */
  float ambient;           /*  4B (168) Blinn-Phong material (tvray_lighting.h), read */
  float diffuse;           /*  4B (172) only by programs built with -DTVRAY_LIGHTING */
  float specular;          /*  4B (176) */
  float specular_power;    /*  4B (180) */
  tvray_i32 band_group;    /*  4B (184) row bands: the launch's first work-group row in band order (tvray_band.h) */
  tvray_i32 band_scatter;  /*  4B (188) row bands: band order -> the frame's work-group rows (tvray_band.h) */
} tvray_render_params;     /* 192B */

#endif /* TVRAY_RENDER_PARAMS_H */
