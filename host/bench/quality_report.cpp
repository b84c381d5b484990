// tvray::bench_quality: every configuration of the quality report and the
// double-precision reference on the same steps and cameras, in one process
// (tvray/tools/quality.hpp).
#include <cmath>
#include <map>
#include <memory>

#include "host/bench/bench_util.hpp"
#include "tvray/base/error.hpp"
#include "tvray/render/adaptive.hpp"
#include "tvray/tools/quality.hpp"

namespace tvray {

using nlohmann::json;

namespace {

// PSNR of identical images is +inf, which JSON cannot hold: null, and the
// report says "identical".
json psnr_json(double psnr) { return std::isfinite(psnr) ? json(psnr) : json(nullptr); }

json metrics_json(const ImageMetrics& m) {
  return {{"psnr", psnr_json(m.psnr)},
          {"identical", !std::isfinite(m.psnr)},
          {"ssim", m.ssim},
          {"max_abs", {m.max_abs[0], m.max_abs[1], m.max_abs[2], m.max_abs[3]}},
          {"max_abs_any", m.max_abs_any},
          {"mean_abs", m.mean_abs},
          {"mse", m.mse},
          {"frac_over_1", m.frac_over_1},
          {"frac_over_4", m.frac_over_4},
          {"nan_pixels", m.nan_pixels}};
}

// The worst of each measure over a configuration's frames.
void worsen(ImageMetrics& worst, const ImageMetrics& m, bool first) {
  if (first) {
    worst = m;
    return;
  }
  worst.mse = std::max(worst.mse, m.mse);
  worst.psnr = std::min(worst.psnr, m.psnr);
  worst.ssim = std::min(worst.ssim, m.ssim);
  for (int c = 0; c < 4; ++c) worst.max_abs[c] = std::max(worst.max_abs[c], m.max_abs[c]);
  worst.max_abs_any = std::max(worst.max_abs_any, m.max_abs_any);
  worst.mean_abs = std::max(worst.mean_abs, m.mean_abs);
  worst.frac_over_1 = std::max(worst.frac_over_1, m.frac_over_1);
  worst.frac_over_4 = std::max(worst.frac_over_4, m.frac_over_4);
  worst.nan_pixels = std::max(worst.nan_pixels, m.nan_pixels);
}

// A renderer per sampler, and what it holds: the (step, precision) whose
// voxels it has, so configurations that share them upload once.
struct SamplerSlot {
  std::unique_ptr<Renderer> renderer;
  std::unique_ptr<EmptySpaceSkipping> structures;
  int step = -1;
  DataPrecision precision = DataPrecision::Native;
};

struct ConfigTotals {
  double render_ms = 0, samples = 0;
  uint64_t bound_hits = 0;
  ImageMetrics worst;
  json frames = json::array();
  std::string sampler, structure;
};

}  // namespace

json bench_quality(ClContext& cl, const VolumeSeries& series, const TransferFunction& tf, const RenderSettings& base,
                   const QualitySpec& spec, const QualityListener& listener) {
  if (spec.repeat < 1) throw Error("quality report: repeat must be >= 1");
  if (spec.cameras.empty()) throw Error("quality: no camera");
  if (spec.configs.empty()) throw Error("quality: no configuration");
  if (spec.steps.empty()) throw Error("quality: no step");
  if (spec.reference_factor < 1 || spec.reference_factor > spec.max_reference_factor)
    throw Error("quality report: the reference factor must be 1 .. " + std::to_string(spec.max_reference_factor));
  const Dims dims = series.dims();
  RenderSettings st = base;
  st.width = spec.width;
  st.height = spec.height;
  const double base_step = base.step > 0 ? base.step : default_step(dims);
  if (st.opacity_unit <= 0) st.opacity_unit = default_step(dims);  // fixed, whatever the step
  const uint32_t cs = uint32_t(spec.cell_size);
  const Dims cells{(dims.x + cs - 1) / cs, (dims.y + cs - 1) / cs, (dims.z + cs - 1) / cs};
  const SkipConfig auto_structure = normalized(auto_config(cl.is_cpu(), cells));

  auto settings_of = [&](const QualityConfig& c) {
    RenderSettings s = quality_settings(c, st, dims);
    if (c.precision == DataPrecision::Bits16) s.range = {0, 65535};
    if (c.precision == DataPrecision::Bits8) s.range = {0, 255};
    return s;
  };
  // The truth: no early termination (a ray stops only at opacity exactly 1,
  // where nothing behind it adds anything), every lattice sample, the finer
  // step. Shading changes the model, not its accuracy, so there is a
  // reference for lit and one for unlit configurations.
  auto reference_settings = [&](int factor, bool lit) {
    RenderSettings s = st;
    s.step = base_step / factor;
    s.ert_threshold = 1.0;
    s.adaptive = AdaptiveMode::Off;
    s.preintegrated = false;  // point samples at the fine step: the integral itself
    s.shade = lit ? Shading::On : Shading::Off;
    return s;
  };
  auto lit_of = [&](const QualityConfig& c) { return shading_on(settings_of(c).shade, tf.material); };
  const bool base_lit = lit_of(QualityConfig{});

  std::map<SamplerKind, SamplerSlot> slots;
  auto slot_of = [&](SamplerKind kind) -> SamplerSlot& {
    SamplerSlot& s = slots[kind];
    if (!s.renderer) {
      s.renderer = std::make_unique<Renderer>(cl, kind);
      s.renderer->set_transfer_function(tf);
      s.structures = std::make_unique<EmptySpaceSkipping>(cl, spec.cell_size);
    }
    return s;
  };
  // One configuration's image of a frame: a warm-up render (kept), then
  // `repeat` timed ones; the median ms.
  struct Rendered {
    Image image;
    FrameStats stats;
    double ms = 0;
  };
  std::map<DataPrecision, Volume> volumes;  // the current step's, per precision
  int volumes_step = -1;
  auto render_config = [&](const QualityConfig& c, int step, const Camera& cam, ConfigTotals* totals) {
    if (volumes_step != step) {
      volumes.clear();
      volumes_step = step;
    }
    if (!volumes.count(DataPrecision::Native)) volumes[DataPrecision::Native] = series.load(step);
    if (!volumes.count(c.precision))
      volumes[c.precision] = quantized(volumes[DataPrecision::Native], c.precision, st.range);
    const Volume& vol = volumes[c.precision];
    const RenderSettings s = settings_of(c);
    SamplerSlot& slot = slot_of(c.sampler.value_or(spec.sampler));
    if (slot.step != step || slot.precision != c.precision) {
      slot.renderer->upload(vol);
      slot.structures->build_grid(vol);
      slot.step = step;
      slot.precision = c.precision;
    }
    if (s.adaptive == AdaptiveMode::Bounded) bind_stride_limits(*slot.renderer, slot.structures->grid(), tf, s);
    const SkipConfig structure = c.structure.value_or(auto_structure);
    SkipView view;
    const SkipView* skip = nullptr;
    if (structure.structure != Structure::Naive) {
      // Classification depends on the settings (range, density): redone per configuration.
      slot.structures->classify(tf, s, slot.renderer->sampler());
      slot.structures->prepare(structure, true);
      slot.structures->view(structure, view);
      skip = &view;
    }
    Rendered r;
    r.image = slot.renderer->render(cam, s, &r.stats, skip);
    std::vector<double> ms;
    for (int k = 0; k < spec.repeat; ++k) {
      FrameStats fs;
      slot.renderer->render(cam, s, &fs, skip);
      ms.push_back(fs.render_ms);
    }
    r.ms = median(ms);
    if (totals) {
      totals->sampler = sampler_name(slot.renderer->sampler());
      totals->structure = structure.label();
    }
    return r;
  };

  if (listener.started)
    listener.started({{"input", spec.input},
                      {"device", cl.info().name},
                      {"width", st.width},
                      {"height", st.height},
                      {"steps", spec.steps.size()},
                      {"cameras", spec.cameras.size()},
                      {"configurations", spec.configs.size()}});

  // The reference's step: halved until the default's PSNR on the first
  // frame moves by less than convergence_db.
  const Volume first = series.load(spec.steps[0]);
  const Rendered first_default = render_config(QualityConfig{}, spec.steps[0], spec.cameras[0], nullptr);
  int factor = spec.reference_factor;
  Image ref = render_reference(first, tf, spec.cameras[0], reference_settings(factor, base_lit));
  json convergence = json::array();
  bool converged = false;
  while (factor * 2 <= spec.max_reference_factor) {
    Image finer = render_reference(first, tf, spec.cameras[0], reference_settings(factor * 2, base_lit));
    const ImageMetrics at = compare_images(first_default.image, ref), at_finer = compare_images(first_default.image, finer);
    const ImageMetrics ref_vs_finer = compare_images(ref, finer);
    const double change = std::isfinite(at.psnr) && std::isfinite(at_finer.psnr) ? std::fabs(at.psnr - at_finer.psnr)
                          : std::isfinite(at.psnr) == std::isfinite(at_finer.psnr) ? 0.0
                                                                                    : INFINITY;
    json row = {{"factor", factor},
                {"step", base_step / factor},
                {"finer_factor", factor * 2},
                {"default_psnr", psnr_json(at.psnr)},
                {"default_psnr_finer", psnr_json(at_finer.psnr)},
                {"psnr_change_db", std::isfinite(change) ? json(change) : json(nullptr)},
                {"reference_vs_finer_psnr", psnr_json(ref_vs_finer.psnr)},
                {"reference_vs_finer_max_abs", ref_vs_finer.max_abs_any}};
    convergence.push_back(row);
    if (listener.reference) listener.reference(row);
    if (change < spec.convergence_db) {
      converged = true;
      break;
    }
    factor *= 2;
    ref = std::move(finer);
  }
  const RenderSettings ref_settings = reference_settings(factor, base_lit);
  if (listener.image) listener.image("reference", ref);

  std::vector<ConfigTotals> totals(spec.configs.size());
  const double frames = double(spec.steps.size() * spec.cameras.size());
  bool first_frame = true;
  for (int step : spec.steps) {
    const Volume native = series.load(step);
    for (size_t ci = 0; ci < spec.cameras.size(); ++ci) {
      std::map<bool, Image> frame_refs;  // lit or not
      if (first_frame) frame_refs[base_lit] = ref;
      for (size_t k = 0; k < spec.configs.size(); ++k) {
        const QualityConfig& c = spec.configs[k];
        const bool lit = lit_of(c);
        if (!frame_refs.count(lit))
          frame_refs[lit] = render_reference(native, tf, spec.cameras[ci], reference_settings(factor, lit));
        const Image& frame_ref = frame_refs[lit];
        ConfigTotals& t = totals[k];
        const Rendered r = render_config(c, step, spec.cameras[ci], &t);
        const ImageMetrics m = compare_images(r.image, frame_ref);
        worsen(t.worst, m, first_frame);
        t.render_ms += r.ms / frames;
        t.samples += double(r.stats.samples) / frames;
        t.bound_hits += r.stats.bound_hits;
        json f = metrics_json(m);
        f["step"] = series.time_index(step);
        f["camera"] = ci;
        f["render_ms"] = r.ms;
        f["samples"] = r.stats.samples;
        t.frames.push_back(f);
        if (first_frame && listener.image) {
          listener.image(c.name, r.image);
          Image diff = r.image;
          for (size_t i = 0; i < diff.rgba.size(); ++i) diff.rgba[i] = std::fabs(r.image.rgba[i] - frame_ref.rgba[i]);
          listener.image(c.name + ".error", diff);
        }
      }
      first_frame = false;
    }
  }

  json results = json::array();
  for (size_t k = 0; k < spec.configs.size(); ++k) {
    const ConfigTotals& t = totals[k];
    json r = {{"config", spec.configs[k].name},
              {"render_ms", t.render_ms},
              {"samples", t.samples},
              {"bound_hits", t.bound_hits},
              {"sampler", t.sampler},
              {"structure", t.structure},
              {"step", settings_of(spec.configs[k]).step},
              {"adaptive", adaptive_name(settings_of(spec.configs[k]).adaptive)},
              {"shaded", lit_of(spec.configs[k])}};
    r.update(metrics_json(t.worst));
    r["frames"] = t.frames;
    results.push_back(r);
    if (listener.result) listener.result(r);
  }
  json tf_json = {{"name", tf.name}, {"entries", tf.table.size()}};
  return {{"input", spec.input},
          {"dims", to_string(dims)},
          {"type", voxel_type_name(series.type())},
          {"device", cl.info().name},
          {"platform", cl.info().platform},
          {"width", st.width},
          {"height", st.height},
          {"steps", [&] {
             json s = json::array();
             for (int i : spec.steps) s.push_back(series.time_index(i));
             return s;
           }()},
          {"cameras", spec.cameras.size()},
          {"repeat", spec.repeat},
          {"default_step", base_step},
          {"default_structure", auto_structure.label()},
          {"transfer_function", tf_json},
          {"aggregate", "each metric the worst over the frames; render_ms and samples the mean per frame"},
          {"reference",
           {{"renderer", "double-precision host reference, no early termination"},
            {"factor", factor},
            {"step", ref_settings.step},
            {"converged", converged},
            {"convergence_db", spec.convergence_db},
            {"convergence", convergence}}},
          {"results", results}};
}

}  // namespace tvray
