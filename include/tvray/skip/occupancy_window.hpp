#pragma once
// `--update window:K`, the baseline of Open VKL's temporal volumes (one
// structure conservative over a window of steps): the per-cell union of the
// occupancy of K consecutive steps, each read, uploaded, scanned and
// classified exactly as the step's own grid, so that one kd-tree built over
// it skips no data of any of them.
#include <cstdint>
#include <vector>

#include "tvray/base/render_settings.hpp"
#include "tvray/base/transfer_function.hpp"
#include "tvray/device/opencl.hpp"
#include "tvray/skip/emptiness_grid.hpp"
#include "tvray/volume/volume.hpp"

namespace tvray {

class OccupancyWindow {
 public:
  OccupancyWindow(ClContext& cl, int cell_size);
  // The union over steps[from .. from + count) (clipped to the list) of
  // `series` under the renderer's mapping for `sampler`. Returns host ms.
  double fill(const VolumeSeries& series, const std::vector<int>& steps, size_t from, int count,
              const TransferFunction& tf, const RenderSettings& settings, SamplerKind sampler);
  const EmptinessGrid& grid() const { return union_; }
  // Changes with every fill: a structure built over the window knows
  // whether it is current.
  uint64_t generation() const { return generation_; }
  // Series indices covered by the last fill: [first, last].
  int first() const { return first_; }
  int last() const { return last_; }

 private:
  EmptinessGrid union_, scratch_;
  uint64_t generation_ = 0;
  int first_ = -1, last_ = -1;
};

}  // namespace tvray
