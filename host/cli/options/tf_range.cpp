#include "host/cli/options/tf_range.hpp"

#include <algorithm>
#include <cmath>
#include <cstdio>

#include "host/cli/options/number_checks.hpp"
#include "tvray/base/error.hpp"

namespace tvray {

namespace {

std::string number(double v) {
  char text[32];
  std::snprintf(text, sizeof text, "%.6g", v);
  return text;
}

std::string span(const ValueRange& r) { return number(r.lo) + ".." + number(r.hi); }

}  // namespace

ValueUnits value_units(const SidecarHints& hints, std::optional<double> rescale_intercept) {
  ValueUnits u;
  if (rescale_intercept) {
    u.intercept = *rescale_intercept;
    u.units = "HU";
    u.source = "--rescale-intercept";
    return u;
  }
  if (hints.rescale_intercept || hints.rescale_slope) {
    u.intercept = hints.rescale_intercept.value_or(0);
    u.slope = hints.rescale_slope.value_or(1);
    u.units = hints.units;
    u.source = hints.path;
  } else if (!hints.units.empty()) {
    u.units = hints.units;
    u.source = hints.path;
  }
  return u;
}

TfMapping tf_mapping(const std::string& option, const TransferFunction& tf, const std::string& tf_source,
                     const ValueUnits& units, const std::function<ValueRange()>& data_range,
                     const std::string& data_range_option) {
  TfMapping m;
  const std::string tf_name = "transfer function '" + tf_source + "'";
  // ParaView's own presets span [0, 1] or [-1, 1] and ParaView rescales
  // them to the data: auto does too (--tf-range preset keeps them).
  const bool preset_span = tf.positions && tf.units.empty() &&
                           ((tf.positions->lo == 0 && tf.positions->hi == 1) ||
                            (tf.positions->lo == -1 && tf.positions->hi == 1));
  // An explicit --range is what the TF spans, as it always was.
  const bool range_given = data_range_option != "auto";
  if (option == "data" || (option == "auto" && (!tf.positions || preset_span || range_given))) {
    m.range = data_range();
    m.note = tf_name + (!tf.positions ? " (normalised)" : preset_span ? " (a preset's span, " + span(*tf.positions) + ")" : "") +
             " stretched over the data range " + span(m.range) + " (--range " + data_range_option + ")";
    const std::vector<std::string> presets = TransferFunction::preset_names();
    m.expected = option == "auto" && !tf.positions &&
                 std::find(presets.begin(), presets.end(), tf_source) != presets.end();
    return m;
  }
  if (option == "preset" || option == "auto") {
    if (!tf.positions)
      throw Error("--tf-range preset: " + tf_name + " is normalised (its positions are no data values); use "
                  "--tf-range data or LO:HI");
    const ValueRange p = *tf.positions;
    // Positions in physical units (HU) onto stored values.
    if (!tf.units.empty() && units.known() && (units.slope != 1 || units.intercept != 0)) {
      if (!(units.slope != 0) || !std::isfinite(units.slope) || !std::isfinite(units.intercept))
        throw Error(units.source + ": rescale slope " + number(units.slope) + " and intercept " +
                    number(units.intercept) + " do not map " + tf.units + " to stored values");
      m.range = {(p.lo - units.intercept) / units.slope, (p.hi - units.intercept) / units.slope};
      if (m.range.lo > m.range.hi) std::swap(m.range.lo, m.range.hi);
      m.note = tf_name + " (" + tf.units + " " + span(p) + ") mapped onto stored values " + span(m.range) + " (" +
               tf.units + " = stored" + (units.slope != 1 ? " x " + number(units.slope) : "") +
               (units.intercept >= 0 ? " + " : " - ") + number(std::fabs(units.intercept)) + ", from " +
               units.source + ")";
      return m;
    }
    m.range = p;
    m.note = tf_name + " mapped onto its own positions, " + (tf.units.empty() ? "data values " : tf.units + " ") +
             span(p) + (tf.units.empty() || units.known() ? ""
                                                          : " (the data are taken to be in " + tf.units +
                                                                "; --rescale-intercept says otherwise, e.g. -1024 for "
                                                                "HU + 1024)");
    return m;
  }
  char tail = 0;
  if (std::sscanf(option.c_str(), "%lf:%lf%c", &m.range.lo, &m.range.hi, &tail) != 2 || !std::isfinite(m.range.lo) ||
      !std::isfinite(m.range.hi) || !(m.range.hi > m.range.lo))
    throw Error("--tf-range: expected auto, data, preset or LO:HI with LO < HI, got '" + option + "'");
  m.note = tf_name + " mapped onto " + span(m.range) + " (--tf-range)";
  return m;
}

void TfRangeOptions::add(CLI::App* cmd) {
  cmd->add_option("--tf-range", tf_range,
                  "Values the TF is mapped onto: auto (without --range: its own positions where they are data "
                  "values, as in a ParaView export or the CT presets' HU; else --range), data (--range), preset, or "
                  "LO:HI")
      ->capture_default_str();
  cmd->add_option("--rescale-intercept", rescale_intercept,
                  "HU = stored value + this, for the HU presets (default: the sidecar's rescale_intercept or "
                  "value_mapping; -1024 for CT stored as HU + 1024)")
      ->check(finite_number());
}

TfMapping TfRangeOptions::map(const TransferFunction& tf, const std::string& tf_source, const VolumeSeries& series,
                              const std::function<ValueRange()>& data_range, const std::string& range_option) const {
  return tf_mapping(tf_range, tf, tf_source, value_units(sidecar_hints(series), rescale_intercept), data_range,
                    range_option);
}

}  // namespace tvray
