// `tvray info INPUT`: dims, type, spacing, orientation, range, the percentiles
// of the non-background values (what --range P%:Q% takes), and per step the
// emptiness the skipping structures see (the device grid of the step pipeline).
#include <algorithm>
#include <cstdio>
#include <nlohmann/json.hpp>

#include "host/cli/command.hpp"
#include "host/cli/input_warnings.hpp"
#include "host/cli/options/tf_range.hpp"
#include "host/cli/options/device_options.hpp"
#include "host/cli/options/series_options.hpp"
#include "tvray/pipeline.hpp"
#include "tvray/skip/classification.hpp"
#include "tvray/skip/emptiness_grid.hpp"
#include "tvray/volume/value_histogram.hpp"

namespace tvray {
namespace {

using nlohmann::json;

// The percentiles info reports, and the bars of its coarse histogram.
constexpr double kInfoPercentiles[] = {0.5, 1, 5, 25, 50, 75, 95, 99, 99.5};
constexpr int kInfoHistogramBars = 32;

// The histogram's summary for --json: the background, the percentiles (each
// its bin's closed interval, as --range P%:Q% takes the low one's lo and the
// high one's hi) and a coarse histogram of the non-background values.
json histogram_summary(const ValueHistogram& h) {
  json percentiles = json::array();
  const bool any_finite = h.value_count() + h.background_count() > 0;  // else no percentiles
  for (double p : kInfoPercentiles) {
    if (!any_finite) break;
    const ValueRange r = h.percentile(p);
    percentiles.push_back({{"p", p}, {"lo", r.lo}, {"hi", r.hi}});
  }
  json bars = json::array();
  for (const HistogramBar& b : h.coarse(kInfoHistogramBars))
    bars.push_back({{"lo", b.values.lo}, {"hi", b.values.hi}, {"count", b.count}});
  const double voxels = double(std::max<uint64_t>(1, h.voxel_count()));
  return {{"background", {{"value", h.background()},
                          {"voxels", h.background_count()},
                          {"nonfinite", h.nonfinite_count()},
                          {"fraction", double(h.background_count() + h.nonfinite_count()) / voxels}}},
          {"values", h.value_count()},
          {"bins", h.bins().count},
          {"exact_bins", h.bins().exact()},
          {"percentiles", percentiles},
          {"histogram", bars}};
}

// One line: the background's share and the percentiles, the low ones by
// their bin's lower edge and the high ones by its upper edge (the same for
// exact bins).
std::string histogram_line(const ValueHistogram& h) {
  char buf[96];
  const double voxels = double(std::max<uint64_t>(1, h.voxel_count()));
  std::snprintf(buf, sizeof buf, "  non-background values (background %g%s: %.2f%% of voxels):", h.background(),
                h.nonfinite_count() ? " and non-finite" : "",
                100.0 * double(h.background_count() + h.nonfinite_count()) / voxels);
  std::string line = buf;
  if (h.value_count() + h.background_count() == 0) return line + " no finite voxels";
  for (double p : kInfoPercentiles) {
    const ValueRange r = h.percentile(p);
    std::snprintf(buf, sizeof buf, " p%g %g", p, p < 50 ? r.lo : r.hi);
    line += buf;
  }
  if (!h.bins().exact()) line += " (bin edges)";
  return line;
}

class InfoCommand : public Command {
 public:
  explicit InfoCommand(CLI::App& app)
      : Command(app.add_subcommand("info", "Describe a volume or series: dims, type, range, emptiness")) {
    series_.add(app_);
    app_->add_option("--tf", tf_, "Transfer function deciding emptiness (default: the sidecar's suggestion, else grayscale)");
    app_->add_option("--cell-size", cell_size_, "Emptiness cell size in voxels")->capture_default_str()
        ->check(CLI::Range(1, 256));
    app_->add_flag("--json", as_json_, "Print one JSON object");
    tf_range_.add(app_);
    device_.add(app_, false);
    app_->footer("Example:\n  tvray info data/generated/blobs_96x96x96x8_uint8.raw --tf blobs");
  }

  int run() override {
    VolumeSeries series = series_.open();
    const std::string tf_source = default_tf(tf_, series);
    const TransferFunction tf = TransferFunction::load(tf_source);
    print_input_warnings(sidecar_hints(series), tf);
    const ValueRange range = series.scan_range();
    // The empty cells are those under the TF as render maps it.
    const TfMapping tf_mapped = tf_range_.map(tf, tf_source, series, [&] { return range; }, "auto");
    json steps = json::array();
    std::vector<uint8_t> previous;
    // The renderer's device emptiness grid (thesis 4.1), through the step
    // pipeline: the cells info counts are the ones the skipping structures see
    // (the buffer sampler's exact classification).
    ClContext cl = device_.context();
    RenderSettings mapping;
    mapping.range = tf_mapped.range;
    PipelineOptions po;
    po.grid = true;
    po.cell_size = cell_size_;
    po.sampler = SamplerKind::Buffer;
    std::vector<int> all(size_t(series.step_count()));
    for (int i = 0; i < series.step_count(); ++i) all[size_t(i)] = i;
    StepPipeline pipeline(cl, series, all, tf, mapping, po);
    ValueHistogram histogram(HistogramBins::for_range(series.type(), range));
    while (pipeline.next()) {
      const int i = pipeline.index();
      const VolumeView& v = pipeline.volume();
      histogram.add_on_device(cl, v);
      const EmptinessGrid& grid = pipeline.skipping()->grid();
      const std::vector<uint8_t> occupied = grid.read_back().occupied;
      uint64_t occupied_count = 0;
      for (uint8_t o : occupied) occupied_count += o;
      const ValueRange r = v.finite_range();
      steps.push_back({{"step", series.time_index(i)},
                       {"file", series.step_file(i)},
                       {"min", r.lo},
                       {"max", r.hi},
                       {"nonfinite", v.nonfinite_count},
                       {"empty_fraction", 1.0 - double(occupied_count) / double(occupied.size())},
                       {"occupied_cells", occupied_count},
                       // The first step has no previous one: nothing counts as newly isolated.
                       {"isolated_new_cells", previous.empty() ? 0 : isolated_new_cells(previous, occupied, grid.cells())},
                       {"components", connected_components(occupied, grid.cells())}});
      previous = occupied;
    }
    const auto& sp = series.spacing();
    const Orientation& o = series.orientation();
    if (as_json_) {
      json j = {{"input", series_.input},
                {"dims", {series.dims().x, series.dims().y, series.dims().z}},
                {"type", voxel_type_name(series.type())},
                {"spacing", {sp[0], sp[1], sp[2]}},
                // Which way the array axes run (z is up): e.g. "x+R y+A z+S".
                {"orientation",
                 {{"text", o.text()},
                  {"from_header", o.from_header},
                  {"file_axis", o.file_axis},
                  {"flipped", o.flipped},
                  {"flip", o.flip},
                  {"note", o.note}}},
                {"time_steps", series.step_count()},
                {"range", {range.lo, range.hi}},
                {"value_histogram", histogram_summary(histogram)},
                {"cell_size", cell_size_},
                {"transfer_function", tf.name},
                {"steps", steps}};
      std::printf("%s\n", j.dump(2).c_str());
      return 0;
    }
    std::printf("%s\n  dims %s, %s, spacing %g,%g,%g, %d step(s), range %g..%g\n", series_.input.c_str(),
                to_string(series.dims()).c_str(), voxel_type_name(series.type()), sp[0], sp[1], sp[2],
                series.step_count(), range.lo, range.hi);
    std::printf("  orientation %s (z is up)\n", o.text().c_str());
    std::printf("%s\n", histogram_line(histogram).c_str());
    std::printf("  cells of %d^3 voxels (%s) under TF '%s':\n", cell_size_, to_string(
        Dims{(series.dims().x + cell_size_ - 1) / cell_size_, (series.dims().y + cell_size_ - 1) / cell_size_,
             (series.dims().z + cell_size_ - 1) / cell_size_}).c_str(), tf.name.c_str());
    for (auto& s : steps)
      std::printf("    step %4d: %6.2f%% empty, %llu occupied, %llu isolated new, %d component(s), values %g..%g%s\n",
                  s["step"].get<int>(), 100.0 * s["empty_fraction"].get<double>(),
                  (unsigned long long)s["occupied_cells"].get<uint64_t>(),
                  (unsigned long long)s["isolated_new_cells"].get<uint64_t>(), s["components"].get<int>(),
                  s["min"].get<double>(), s["max"].get<double>(),
                  s["nonfinite"].get<uint64_t>() ? (", " + std::to_string(s["nonfinite"].get<uint64_t>()) +
                                                    " non-finite").c_str()
                                                 : "");
    return 0;
  }

 private:
  SeriesOptions series_;
  DeviceOptions device_;
  TfRangeOptions tf_range_;
  std::string tf_;
  int cell_size_ = 8;
  bool as_json_ = false;
};

}  // namespace

std::unique_ptr<Command> make_info_command(CLI::App& app) { return std::make_unique<InfoCommand>(app); }

}  // namespace tvray
