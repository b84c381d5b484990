#pragma once
// Which data values a transfer function is mapped onto (--tf-range), and the
// one note that tells the user.
#include <CLI/CLI.hpp>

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
  // A built-in normalised preset stretched over the data range, as tvray
  // always did: nothing the user needs told on every run (the stats say it).
  bool expected = false;
};
// `option`: "auto" (the TF's own positions where they are data values, else
// the data range), "data" (the data range, `data_range()`: --range),
// "preset" (the TF's positions; an error for a normalised TF) or LO:HI. A TF
// in physical units (the CT presets' HU) maps through `units` onto stored
// values. Throws tvray::Error naming --tf-range.
TfMapping tf_mapping(const std::string& option, const TransferFunction& tf, const std::string& tf_source,
                     const ValueUnits& units, const std::function<ValueRange()>& data_range,
                     const std::string& data_range_option);

// --tf-range and --rescale-intercept, the same on render, bench, quality and info.
struct TfRangeOptions {
  std::string tf_range = "auto";
  std::optional<double> rescale_intercept;
  void add(CLI::App* cmd);
  // The mapping for `tf` (named `tf_source`) on `series`; `data_range` gives
  // --range's values (given as `range_option`), asked only where they are used.
  TfMapping map(const TransferFunction& tf, const std::string& tf_source, const VolumeSeries& series,
                const std::function<ValueRange()>& data_range, const std::string& range_option) const;
};

}  // namespace tvray
