/* The image row of a work-item of a frame launched in row bands
 * (host/render/frame_bands.hpp). A launch holds the work-group rows
 * band_group, band_group + 1, ... in band order; band order visits the
 * frame's work-group rows scattered (row g * band_scatter modulo their
 * count, a permutation: the host takes band_scatter coprime with the count),
 * so every band samples the whole frame and takes the time its size
 * predicts, empty sky and dense middle alike. A frame of one band has
 * band_group 0 and band_scatter 1: the launch's own rows. OpenCL C only. */
#ifndef TVRAY_BAND_H
#define TVRAY_BAND_H
#include "tvray_render_params.h"

TVRAY_INLINE int tvray_band_row(const TVRAY_PRIVATE tvray_render_params* p) {
  /* Frame order (one band; the same rows as below with band_scatter 1) without the division. */
  if (p->band_scatter == 1) return (int)get_global_id(1) + p->band_group * (int)get_local_size(1);
  const uint h = (uint)get_local_size(1);
  const uint groups = ((uint)p->height + h - 1) / h;
  const uint g = ((uint)p->band_group + (uint)get_group_id(1)) * (uint)p->band_scatter % groups;
  return (int)(g * h + (uint)get_local_id(1));
}

#endif /* TVRAY_BAND_H */
