#pragma once
// --range of render, bench and quality (host/cli/options/range_option.cpp):
// auto (the series' min-max), LO:HI, or P%:Q%, percentiles of the
// non-background values counted on the device (tvray/volume/value_histogram.hpp).
#include <functional>
#include <string>

#include "tvray/base/value_range.hpp"
#include "tvray/device/opencl.hpp"
#include "tvray/volume/volume.hpp"

namespace tvray {

struct RangeRequest {
  enum class Kind { Auto, Values, Percentiles } kind = Kind::Auto;
  double lo = 0, hi = 1;  // Values: LO and HI; Percentiles: P and Q
};

// "auto", "LO:HI" with LO < HI, or "P%:Q%" with 0 <= P < Q <= 100;
// throws tvray::Error naming --range.
RangeRequest parse_range_request(const std::string& text);

// The value range a request gives over every step of `series`. Auto scans
// its min-max; P%:Q% also counts its histogram on the device `make_device`
// opens (only then: LO:HI and auto need none).
ValueRange resolve_range(const RangeRequest& request, const VolumeSeries& series,
                         const std::function<ClContext()>& make_device);

}  // namespace tvray
