#pragma once
// The volume targets' shared step: open a series and load its first step,
// then check what came back against what the series said.
#include <cmath>

#include "tests/fuzz/fuzz_util.hpp"
#include "tvray/volume/volume.hpp"

namespace tvray::fuzz {

// Steps larger than this are opened but not loaded: a 1 KiB header may claim
// gigabytes of gzip data, and allocating them is not what is being tested.
constexpr uint64_t kMaxLoadBytes = uint64_t(16) << 20;

inline void open_and_load(const std::string& path) {
  expect_clean([&] {
    SeriesSpec spec;
    spec.path = path;
    VolumeSeries series = VolumeSeries::open(spec);
    const Dims d = series.dims();
    if (d.x == 0 || d.y == 0 || d.z == 0 || series.step_count() < 1) broken("empty series opened");
    for (double s : series.spacing())
      if (!std::isfinite(s) || s <= 0) broken("spacing not positive and finite");
    if (d.count() * voxel_size(series.type()) > kMaxLoadBytes) return;
    Volume v = series.load(0);
    if (v.dims != d || v.type != series.type() || v.bytes.size() != d.count() * voxel_size(v.type))
      broken("loaded step differs from the series");
    const ValueRange r = v.finite_range();
    if (!(r.lo <= r.hi)) broken("finite range inverted");
  });
}

}  // namespace tvray::fuzz
