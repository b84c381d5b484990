#pragma once
// Synthetic data the project generates itself, so the demo and the tests
// need no downloads.
#include <cstdint>

#include "tvray/volume.hpp"

namespace tvray {

struct BlobsParams {
  Dims dims{96, 96, 96};
  int steps = 8;
  uint32_t seed = 1;
};

// Step `step` of an analytic field of soft Gaussian blobs that move on smooth
// paths and grow over the series, uint8, in [0,255], with empty space between them.
// Deterministic for a seed on every platform; throws tvray::Error for a step
// outside [0, steps) or empty dims.
Volume generate_blobs_step(const BlobsParams& p, int step);

}  // namespace tvray
