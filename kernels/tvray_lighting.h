/* Blinn-Phong shading of a volume sample with a headlight (ParaView's volume
 * "Shade" with Ambient / Diffuse / Specular / SpecularPower), shared by the
 * device kernels (float) and the double reference. The compositing loop
 * (tvray_composite_loop.h) calls tvray_lit_colour on every sample that shows
 * (table alpha > 0) when the program is built with -DTVRAY_LIGHTING; without
 * it nothing here is compiled in and the unshaded programs stay as they were.
 * Opacity is never touched, so emptiness, and with it bitwise-lossless
 * skipping, still depends on opacity only.
 *
 * Needs, from the includer: TVRAY_REAL, tvray_render_math.h, tvray_shade.h
 * and tvray_sample (see tvray_composite_loop.h). No include guard, as for
 * tvray_render_math.h (one instantiation per precision). */

/* Whether the loop lights its samples: always in a device program built
 * with -DTVRAY_LIGHTING (a compile-time 1); the double reference compiles one
 * loop for shaded and unshaded renders and decides per render. */
TVRAY_INLINE int tvray_lighting_on(const TVRAY_PRIVATE tvray_shade* s) {
#ifdef __OPENCL_VERSION__
  return 1;
#else
  return s->lighting;
#endif
}

/* |grad u| (transfer-function coordinate per world unit) below which a sample
 * counts as having no gradient and is lit without a normal. The box spans ~2
 * world units, so 1e-3 is a u change of ~0.002 across the whole volume:
 * visually flat, yet far above float noise in the differences (~1e-5 for
 * 16-bit data), so device and reference agree on which samples have one. */
#define TVRAY_LIGHTING_MIN_GRADIENT ((TVRAY_REAL)1e-3)

/* Gradient of the transfer-function coordinate u at voxel coordinate c in
 * world space: central differences of the trilinear sampler at +-1 voxel per
 * axis (as VTK's GPU ray caster steps one texel), scaled by voxels_per_unit
 * (anisotropic spacing) and value_to_tf (so the threshold above is in TF
 * units for any data type and sampler). +-1 rather than +-1/2 voxel: the
 * difference then spans two cells, which smooths the piecewise-linear
 * derivative of the trilinear interpolant instead of following its kinks.
 * At the border the sampler clamps the stencil (clamp-to-edge), so the
 * difference there is one-sided and finite. */
TVRAY_INLINE tvray_vec3 tvray_value_gradient(TVRAY_VOLUME_PARAM, const TVRAY_PRIVATE tvray_shade* s, tvray_vec3 c) {
  /* half the difference per voxel, in TF units (`half` is an OpenCL type) */
  const TVRAY_REAL half_to_tf = (TVRAY_REAL)0.5 * s->value_to_tf;
  const TVRAY_REAL dx = tvray_sample(TVRAY_VOLUME_ARG, s, tvray_make_vec3(c.x + (TVRAY_REAL)1, c.y, c.z)) -
                        tvray_sample(TVRAY_VOLUME_ARG, s, tvray_make_vec3(c.x - (TVRAY_REAL)1, c.y, c.z));
  const TVRAY_REAL dy = tvray_sample(TVRAY_VOLUME_ARG, s, tvray_make_vec3(c.x, c.y + (TVRAY_REAL)1, c.z)) -
                        tvray_sample(TVRAY_VOLUME_ARG, s, tvray_make_vec3(c.x, c.y - (TVRAY_REAL)1, c.z));
  const TVRAY_REAL dz = tvray_sample(TVRAY_VOLUME_ARG, s, tvray_make_vec3(c.x, c.y, c.z + (TVRAY_REAL)1)) -
                        tvray_sample(TVRAY_VOLUME_ARG, s, tvray_make_vec3(c.x, c.y, c.z - (TVRAY_REAL)1));
  return tvray_make_vec3(dx * half_to_tf * s->voxels_per_unit.x, dy * half_to_tf * s->voxels_per_unit.y,
                         dz * half_to_tf * s->voxels_per_unit.z);
}

/* The Blinn-Phong colour of a sample of table colour col at voxel coordinate
 * c on a ray of unit direction d, lit by a headlight: light and eye both lie
 * along -d, so the half vector equals the light direction and |n.h| = |n.l|.
 * The normal is -gradient/|gradient| (from high to low values); lighting is
 * two-sided (|n.l|), as ParaView lights volumes, so its sign does not matter.
 *   rgb' = rgb * (ambient + diffuse |n.l|) + specular |n.l|^power
 * The highlight is white (ParaView's default SpecularColor) and scaled by the
 * Specular coefficient only; compositing weights it by the sample's opacity
 * like the rest of its colour. rgb' is clamped to [0, 1] as VTK clamps the
 * shaded colour. Alpha is unchanged. Without a gradient (|grad u| below
 * TVRAY_LIGHTING_MIN_GRADIENT, or NaN where the stencil meets a NaN voxel) the
 * sample is lit as facing the light without a highlight: rgb (ambient + diffuse). */
TVRAY_INLINE tvray_rgba tvray_lit_colour(TVRAY_VOLUME_PARAM, const TVRAY_PRIVATE tvray_shade* s, tvray_vec3 c,
                                         tvray_vec3 d, tvray_rgba col) {
  const tvray_vec3 g = tvray_value_gradient(TVRAY_VOLUME_ARG, s, c);
  const TVRAY_REAL g2 = g.x * g.x + g.y * g.y + g.z * g.z;
  TVRAY_REAL diffuse = s->diffuse, highlight = (TVRAY_REAL)0;
  if (g2 > TVRAY_LIGHTING_MIN_GRADIENT * TVRAY_LIGHTING_MIN_GRADIENT) { /* false for NaN */
    /* n = -g/|g|, l = -d: |n.l| = |g.d| / |g| */
    const TVRAY_REAL n_dot_l = fmin(fabs(g.x * d.x + g.y * d.y + g.z * d.z) / sqrt(g2), (TVRAY_REAL)1);
    diffuse *= n_dot_l;
    highlight = s->specular > (TVRAY_REAL)0 ? s->specular * pow(n_dot_l, s->specular_power) : (TVRAY_REAL)0;
  }
  const TVRAY_REAL lit = s->ambient + diffuse;
  tvray_rgba out;
  out.r = fmin(fmax(col.r * lit + highlight, (TVRAY_REAL)0), (TVRAY_REAL)1);
  out.g = fmin(fmax(col.g * lit + highlight, (TVRAY_REAL)0), (TVRAY_REAL)1);
  out.b = fmin(fmax(col.b * lit + highlight, (TVRAY_REAL)0), (TVRAY_REAL)1);
  out.a = col.a;
  return out;
}
