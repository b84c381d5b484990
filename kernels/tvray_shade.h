/* Per-launch constants of the compositing loop, in the loop's precision.
 * Unguarded and generic over TVRAY_REAL like tvray_render_math.h. */

typedef struct tvray_shade {
  tvray_vec3 box_min;
  tvray_vec3 voxels_per_unit;
  TVRAY_REAL step, ert_threshold, opacity_exponent, density;
  TVRAY_REAL value_origin, value_to_tf;
#if defined(TVRAY_LIGHTING) || !defined(__OPENCL_VERSION__)
  /* The lighting material (tvray_lighting.h): only in shaded programs, so the
   * unshaded ones keep their ray state as it was; always on the host, whose
   * reference has one loop for both. */
  TVRAY_REAL ambient, diffuse, specular, specular_power;
#endif
#ifndef __OPENCL_VERSION__
  int lighting; /* the host reference's one loop lights samples only if set (tvray_lighting_on) */
  int preintegrated; /* the host reference's one loop blends pre-integrated segments if set */
#endif
#if defined(TVRAY_PREINTEGRATED) || !defined(__OPENCL_VERSION__)
  /* Pre-integrated segments (tvray_composite_preintegrated): the ray's exit
   * from the box, past which no segment ends; set per ray. */
  TVRAY_REAL t_exit;
#endif
  int nx, ny, nz, tf_size, max_samples;
  /* Adaptive sampling (kernels/tvray_adaptive.h). The device fixes the mode
   * at build time (-DTVRAY_ADAPTIVE); the host reference reads `adaptive`. */
  int adaptive, max_stride;
  TVRAY_REAL adaptive_tolerance;          /* thesis: scans this close are identical */
  int stride_cell_size, stride_cells[3];  /* bounded: the limits' grid */
  TVRAY_REAL cells_per_voxel;             /* bounded: 1 / stride_cell_size */
  const TVRAY_GLOBAL tvray_u8* stride_limits; /* bounded: per cell, tvray_range_stride_limit */
#ifdef TVRAY_SAMPLE_MASK
  const TVRAY_GLOBAL tvray_u8* sample_mask; /* per padded stencil: may a sample reading it show (composite loop) */
#endif
} tvray_shade;

#ifdef TVRAY_RENDER_PARAMS_H
/* The device's shade, unpacked from the launch parameters. */
TVRAY_INLINE tvray_shade tvray_shade_from_params(const TVRAY_PRIVATE tvray_render_params* p) {
  tvray_shade s;
  s.box_min = tvray_make_vec3(p->box_min[0], p->box_min[1], p->box_min[2]);
  s.voxels_per_unit = tvray_make_vec3(p->voxels_per_unit[0], p->voxels_per_unit[1], p->voxels_per_unit[2]);
  s.step = p->step;
  s.ert_threshold = p->ert_threshold;
  s.opacity_exponent = p->opacity_exponent;
  s.density = p->density;
  s.value_origin = p->value_origin;
  s.value_to_tf = p->value_to_tf;
#if defined(TVRAY_LIGHTING) || !defined(__OPENCL_VERSION__)
  s.ambient = p->ambient;
  s.diffuse = p->diffuse;
  s.specular = p->specular;
  s.specular_power = p->specular_power;
#endif
#ifndef __OPENCL_VERSION__
  s.lighting = 0;
  s.preintegrated = 0;
#endif
#if defined(TVRAY_PREINTEGRATED) || !defined(__OPENCL_VERSION__)
  s.t_exit = 0.0f; /* the kernel sets it per ray */
#endif
  s.nx = p->dims[0];
  s.ny = p->dims[1];
  s.nz = p->dims[2];
  s.tf_size = p->tf_size;
  s.max_samples = p->max_samples;
  s.adaptive = 0;
  s.max_stride = p->max_stride;
  s.adaptive_tolerance = p->adaptive_tolerance;
  s.stride_cell_size = p->stride_cell_size;
  s.stride_cells[0] = p->stride_cells[0];
  s.stride_cells[1] = p->stride_cells[1];
  s.stride_cells[2] = p->stride_cells[2];
  s.cells_per_voxel = 1.0f / (float)p->stride_cell_size;
  s.stride_limits = 0; /* the kernel sets its argument */
#ifdef TVRAY_SAMPLE_MASK
  s.sample_mask = 0; /* the kernel sets its argument */
#endif
  return s;
}
#endif
