#include "host/cli/options/range_option.hpp"

#include <cmath>
#include <cstdio>

#include "host/cli/options/series_options.hpp"
#include "tvray/base/error.hpp"
#include "tvray/volume/value_histogram.hpp"

namespace tvray {

RangeRequest parse_range_request(const std::string& text) {
  RangeRequest r;
  if (text == "auto") return r;
  if (text.find('%') == std::string::npos) {
    const ValueRange v = parse_range(text);
    r.kind = RangeRequest::Kind::Values;
    r.lo = v.lo;
    r.hi = v.hi;
    return r;
  }
  r.kind = RangeRequest::Kind::Percentiles;
  char tail = 0;
  int end = 0;
  // %n after the last '%': the whole text was read, nothing trails it.
  const bool read = std::sscanf(text.c_str(), "%lf%%:%lf%%%n%c", &r.lo, &r.hi, &end, &tail) == 2 &&
                    size_t(end) == text.size();
  if (!read || !std::isfinite(r.lo) || !std::isfinite(r.hi) || !(r.lo >= 0 && r.lo < r.hi && r.hi <= 100))
    throw Error("--range: expected P%:Q% with 0 <= P < Q <= 100, got '" + text + "'");
  return r;
}

ValueRange resolve_range(const RangeRequest& request, const VolumeSeries& series,
                         const std::function<ClContext()>& make_device) {
  if (request.kind == RangeRequest::Kind::Values) return {request.lo, request.hi};
  const ValueRange scanned = series.scan_range();
  if (request.kind == RangeRequest::Kind::Auto) return scanned;
  ClContext cl = make_device();
  try {
    return series_histogram(cl, series, scanned).percentile_range(request.lo, request.hi);
  } catch (const Error& e) {
    throw Error(std::string("--range: ") + e.what());
  }
}

}  // namespace tvray
