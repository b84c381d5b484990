#include "tvray/skip/occupancy_window.hpp"

#include <algorithm>
#include <chrono>

#include "tvray/base/error.hpp"
#include "tvray/skip/classification.hpp"

namespace tvray {

OccupancyWindow::OccupancyWindow(ClContext& cl, int cell_size) : union_(cl, cell_size), scratch_(cl, cell_size) {}

double OccupancyWindow::fill(const VolumeSeries& series, const std::vector<int>& steps, size_t from, int count,
                             const TransferFunction& tf, const RenderSettings& settings, SamplerKind sampler) {
  if (from >= steps.size() || count < 1) throw Error("occupancy window: no step to cover");
  const auto t0 = std::chrono::steady_clock::now();
  const size_t end = std::min(steps.size(), from + size_t(count));
  for (size_t i = from; i < end; ++i) {
    EmptinessGrid& g = i == from ? union_ : scratch_;
    g.build(series.load(steps[i]));
    g.classify(tf, EmptinessMapping::from_settings(settings, g.type(), sampler));
    if (i != from) union_.unite(scratch_);
  }
  first_ = steps[from];
  last_ = steps[end - 1];
  ++generation_;
  return std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - t0).count();
}

}  // namespace tvray
