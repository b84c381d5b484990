#pragma once
// Which data values a transfer function is mapped onto (--tf-range), and the
// one note that tells the user.
#include <functional>
#include <optional>
#include <string>

#include "tvray/base/transfer_function.hpp"
#include "tvray/base/value_range.hpp"
#include "tvray/volume/sidecar_hints.hpp"

namespace tvray {

// How the stored values relate to physical ones: physical = stored * slope +
// intercept (DICOM's rescale; a CT stored as HU + 1024 has intercept -1024).
struct ValueUnits {
  double slope = 1, intercept = 0;
  std::string units;   // "HU" where known
  std::string source;  // where it comes from, for the note ("the sidecar", "--rescale-intercept")
  bool known() const { return !source.empty(); }
};
// --rescale-intercept (when given) over the sidecar's rescale or value_mapping.
ValueUnits value_units(const SidecarHints& hints, std::optional<double> rescale_intercept);

struct TfMapping {
  ValueRange range;  // RenderSettings::range
  std::string note;  // one sentence for `tvray: note:`
};
// `option`: "auto" (the TF's own positions where they are data values, else
// the data range), "data" (the data range, `data_range()`: --range),
// "preset" (the TF's positions; an error for a normalised TF) or LO:HI. A TF
// in physical units (the CT presets' HU) maps through `units` onto stored
// values. Throws tvray::Error naming --tf-range.
TfMapping tf_mapping(const std::string& option, const TransferFunction& tf, const std::string& tf_source,
                     const ValueUnits& units, const std::function<ValueRange()>& data_range,
                     const std::string& data_range_option);

}  // namespace tvray
