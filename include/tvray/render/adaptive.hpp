#pragma once
// Bounded adaptive sampling's per-cell stride limits (kernels/tvray_adaptive.h):
// the host side, shared by the step pipeline (device renders) and the
// double-precision reference.
#include <cstdint>
#include <vector>

#include "tvray/base/transfer_function.hpp"
#include "tvray/render/renderer.hpp"
#include "tvray/skip/classification.hpp"

namespace tvray {

// Per cell of `grid`, tvray_range_stride_limit: TVRAY_STRIDE_UNLIMITED where
// the classified sample varies by at most `tolerance` / 2 over the cell's
// values under `mapping`, else 1.
std::vector<uint8_t> cell_stride_limits(const CellGrid& grid, const TransferFunction& tf,
                                        const EmptinessMapping& mapping, double tolerance);

// The same from `volume`'s own cells of `cell_size` (host min/max with the
// apron, tvray::cell_min_max) under `settings`' buffer-sampler mapping and
// tolerance: what the double-precision reference and tests use. `cells`
// receives the grid's dims.
std::vector<uint8_t> cell_stride_limits(const Volume& volume, const TransferFunction& tf,
                                        const RenderSettings& settings, int cell_size, Dims* cells = nullptr);

class EmptinessGrid;
// Bounded adaptive sampling on the device: the limits of `grid`'s cells
// (read back; a few ten thousand cells) under `settings`, handed to
// `renderer` for its bounded renders (the step pipeline and the quality
// report do this after each grid build).
void bind_stride_limits(Renderer& renderer, const EmptinessGrid& grid, const TransferFunction& tf,
                        const RenderSettings& settings);

// Fraction of cells whose limit allows strides (for reports).
double strided_cell_fraction(const std::vector<uint8_t>& limits);

}  // namespace tvray
