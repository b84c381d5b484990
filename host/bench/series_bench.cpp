// tvray::bench_series: the kd-tree's update policies over a time series
// (thesis 5.2, 5.3), every policy and baseline on the same steps, cameras and
// device volume in one process.
#include <map>
#include <memory>

#include "host/bench/bench_util.hpp"
#include "tvray/base/error.hpp"
#include "tvray/pipeline.hpp"
#include "tvray/skip/occupancy_window.hpp"
#include "tvray/tools/bench.hpp"

namespace tvray {

using nlohmann::json;

namespace {

// One row's configuration: a kd policy, or a baseline rebuilt per step.
struct SeriesRow {
  SkipConfig config;
  std::unique_ptr<OccupancyWindow> window;  // window:K only
};

struct Rendered {
  double render_ms = 0, samples = 0, max_abs = 0;
  bool equal = true;
};

}  // namespace

json bench_series(ClContext& cl, const VolumeSeries& series, const TransferFunction& tf, const RenderSettings& base,
                  const SeriesBench& spec, const SeriesListener& listener) {
  if (spec.repeat < 1) throw Error("series bench: repeat must be >= 1");
  if (spec.cameras.empty()) throw Error("bench: no camera");
  if (spec.updates.empty()) throw Error("series bench: no update policy given");
  if (series.step_count() < 1) throw Error("bench: the series has no step");
  RenderSettings st = base;
  st.width = spec.width;
  st.height = spec.height;

  std::vector<int> steps;
  for (int i = 0; i < series.step_count(); ++i) steps.push_back(i);
  PipelineOptions po;
  po.sampler = spec.sampler;
  po.grid = true;
  po.cell_size = spec.cell_size;
  StepPipeline pipeline(cl, series, steps, tf, st, po);

  std::vector<SeriesRow> rows;
  for (const UpdatePolicy& u : spec.updates) {
    SeriesRow r;
    r.config = spec.kd;
    r.config.structure = Structure::KdTree;
    r.config.update = u;
    r.config = normalized(r.config);
    if (u.mode == UpdateMode::Window) r.window = std::make_unique<OccupancyWindow>(cl, spec.cell_size);
    rows.push_back(std::move(r));
  }
  SkipConfig dda;
  dda.structure = Structure::Macrocell;
  dda = normalized(dda);
  if (spec.baselines) {
    SkipConfig dist;
    dist.structure = Structure::DistMap;
    for (const SkipConfig& c : {dda, normalized(dist)}) {
      SeriesRow r;
      r.config = c;
      rows.push_back(std::move(r));
    }
  }
  json updates = json::array();
  for (const UpdatePolicy& u : spec.updates) updates.push_back(u.name());

  json out = json::array();
  bool started = false;
  for (size_t p = 0; pipeline.next(); ++p) {
    const StepTimes& t = pipeline.times();
    const int step = t.step;
    Renderer& renderer = pipeline.renderer();
    EmptySpaceSkipping& structures = *pipeline.skipping();
    if (!started) {
      started = true;
      if (listener.started)
        listener.started({{"input", spec.input},
                          {"steps", steps.size()},
                          {"updates", updates},
                          {"kd", normalized(spec.kd).label()},
                          {"cells", to_string(structures.grid().cells())},
                          {"device", cl.info().name}});
    }
    // Renders `view` (nullptr: naive) for every camera: the warm-up keeps
    // pixel counts (for the listener's view) and is compared with `reference`.
    auto render_all = [&](const SkipView* view, std::vector<Image>* keep, const std::vector<Image>* reference,
                          const json* row_for_view) {
      Rendered r;
      std::vector<double> per_cam;
      for (size_t c = 0; c < spec.cameras.size(); ++c) {
        FrameStats fs;
        fs.keep_pixel_counts = c == 0 && listener.view && row_for_view;
        const Image img = renderer.render(spec.cameras[c], st, &fs, view);
        if (fs.keep_pixel_counts) listener.view(*row_for_view, fs);
        if (reference) {
          r.equal = r.equal && bitwise_equal(img, (*reference)[c]);
          r.max_abs = std::max(r.max_abs, double(max_abs_diff(img, (*reference)[c])));
        }
        if (keep) keep->push_back(img);
        r.samples += double(fs.samples) / double(spec.cameras.size());
        fs.keep_pixel_counts = false;
        std::vector<double> ms;
        for (int k = 0; k < spec.repeat; ++k) {
          renderer.render(spec.cameras[c], st, &fs, view);
          ms.push_back(fs.render_ms);
        }
        per_cam.push_back(median(ms));
      }
      for (double m : per_cam) r.render_ms += m / double(per_cam.size());
      return r;
    };

    // The ideal count: the cell-exact DDA samples exactly the lattice
    // samples in occupied cells (bench_structures' definition).
    std::vector<Image> naive;
    json naive_row = {{"update", "rebuild"}, {"structure", "naive"}, {"step", step}};
    const Rendered nr = render_all(nullptr, &naive, nullptr, &naive_row);
    structures.prepare(dda);
    SkipView dda_view;
    structures.view(dda, dda_view);
    double ideal = 0;
    for (const Camera& cam : spec.cameras) {
      FrameStats fs;
      renderer.render(cam, st, &fs, &dda_view);
      ideal += double(fs.samples) / double(spec.cameras.size());
    }
    auto base_row = [&](const std::string& update, const std::string& structure) {
      return json{{"update", update},
                  {"structure", structure},
                  {"step", step},
                  {"upload_ms", t.upload_ms + t.layout_ms},
                  {"grid_ms", t.grid_ms},
                  {"ideal_samples", ideal}};
    };
    json row = base_row("rebuild", "naive");
    row.update({{"update_ms", 0.0},
                {"render_ms", nr.render_ms},
                {"samples", nr.samples},
                {"empty_leaf_violations", 0},
                {"bitwise_equal_naive", true},
                {"max_abs_diff_naive", 0.0},
                {"nodes", 0}});
    out.push_back(row);
    if (listener.row) listener.row(row);

    for (SeriesRow& r : rows) {
      const SkipConfig& c = r.config;
      const bool kd = c.structure == Structure::KdTree;
      double window_ms = 0;
      if (r.window) {
        if (p % size_t(c.update.window) == 0)
          window_ms = r.window->fill(series, steps, p, c.update.window, tf, st, renderer.sampler());
        structures.set_window(r.window.get());
      }
      const BuildReport br = structures.prepare(c);
      structures.set_window(nullptr);
      double update_ms = window_ms;
      json phases = json::object();
      for (const auto& ph : br.phases)
        if (ph.first != "minmax" && ph.first != "classify" && ph.first != "summed") {
          update_ms += ph.second;
          phases[ph.first] = ph.second;
        }
      if (r.window) phases["window"] = window_ms;
      SkipView view;
      structures.view(c, view);
      json entry = base_row(kd ? c.update.name() : "rebuild", c.label());
      entry["update_phases"] = phases;
      const Rendered rr = render_all(&view, nullptr, &naive, &entry);
      structures.record_render(c, rr.render_ms * double(spec.cameras.size()));  // one pass over the cameras
      entry.update({{"update_ms", update_ms},
                    {"render_ms", rr.render_ms},
                    {"samples", rr.samples},
                    {"bitwise_equal_naive", rr.equal},
                    {"max_abs_diff_naive", rr.max_abs}});
      if (br.has_kd_stats) {
        entry.update({{"empty_leaf_violations", br.kd_stats.violations},
                      {"nodes", br.kd_stats.nodes},
                      {"filled_cells", br.kd_stats.filled_cells},
                      {"filled_per_occupied", br.kd_stats.filled_per_occupied()},
                      {"local_rebuilds", br.kd_stats.local_rebuilds},
                      {"update_action", br.update_action},
                      {"kd_depth_ms", br.kd_depth_ms},
                      {"kd_live", br.kd_live}});
        if (!br.update_reason.empty()) entry["update_reason"] = br.update_reason;
      } else {
        entry.update({{"empty_leaf_violations", 0}, {"nodes", 0}});
      }
      out.push_back(entry);
      if (listener.row) listener.row(entry);
    }
    pipeline.finish_step();
  }
  const Dims& cells = pipeline.skipping() ? pipeline.skipping()->grid().cells() : Dims{0, 0, 0};
  return {{"input", spec.input},
          {"dims", to_string(series.dims())},
          {"type", voxel_type_name(series.type())},
          {"cells", to_string(cells)},
          {"cell_size", spec.cell_size},
          {"device", cl.info().name},
          {"sampler", sampler_name(pipeline.renderer().sampler())},
          {"width", st.width},
          {"height", st.height},
          {"repeat", spec.repeat},
          {"cameras", spec.cameras.size()},
          {"kd", normalized(spec.kd).label()},
          {"updates", updates},
          {"steps", steps.size()},
          {"series", out}};
}

}  // namespace tvray
