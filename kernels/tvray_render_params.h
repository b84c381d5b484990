/* Parameters of one render launch, passed by value to the kernels.
 * Only 4-byte scalars and arrays of them (no float3: 16 bytes in OpenCL C),
 * so host and device agree on the layout; tests check it on the device. */
#ifndef TVRAY_RENDER_PARAMS_H
#define TVRAY_RENDER_PARAMS_H
#include "tvray_compat.h"

typedef struct tvray_render_params {
  float eye[3];            /* 12B (0)   camera position, or centre of the ortho image plane */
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
  float ambient;           /*  4B (140) Blinn-Phong material (tvray_lighting.h), read */
  float diffuse;           /*  4B (144) only by programs built with -DTVRAY_LIGHTING */
  float specular;          /*  4B (148) */
  float specular_power;    /*  4B (152) */
  tvray_i32 pad[1];        /*  4B (156) to 160 bytes */
} tvray_render_params;     /* 160B */

#endif /* TVRAY_RENDER_PARAMS_H */
