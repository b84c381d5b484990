// `--quality auto`: the cheapest candidate configuration that reaches the
// PSNR target on a probe frame (tvray/tools/quality.hpp).
#include <cmath>
#include <sstream>

#include "tvray/base/error.hpp"
#include "tvray/tools/quality.hpp"

namespace tvray {

std::vector<std::string> quality_auto_candidates(bool cpu, bool image_support, SamplerKind sampler) {
  std::vector<std::string> samplers = {""};
  // On GPUs the image sampler's filter is fast but has 8-bit weights: let the probe weigh it against buffers.
  if (!cpu && image_support && sampler == SamplerKind::Auto) samplers = {"sampler=image", "sampler=buffer"};
  std::vector<std::string> out;
  for (const std::string& s : samplers)
    for (const char* step : {"", "step=1.5", "step=2", "step=3", "step=4"})
      for (const char* ert : {"ert=0.95", "ert=0.99", "ert=0.996"}) {
        std::string name;
        for (const std::string& part : {s, std::string(step), std::string(ert)})
          if (!part.empty()) name += (name.empty() ? "" : "+") + part;
        out.push_back(name);
      }
  // The thesis's stride doubling (4.5) is lossy but may pass the target where a scene is homogeneous;
  // bounded strides give the fixed step's image where a skipper already removes the empty space.
  for (const std::string& s : samplers)
    for (const char* ert : {"ert=0.99", "ert=0.996"}) out.push_back((s.empty() ? "" : s + "+") + "adaptive=thesis+" + ert);
  // Pre-integrated segments at a longer step: where the TF has features narrower than a step's value change
  // (docs/quality.md), the one model that reaches the target at 2-4x the step.
  for (const std::string& s : samplers)
    for (const char* step : {"step=2", "step=4"})
      out.push_back((s.empty() ? "" : s + "+") + step + "+ert=0.99+preintegrated=on");
  return out;
}

RenderSettings quality_settings(const QualityConfig& config, const RenderSettings& base, const Dims& dims) {
  RenderSettings s = base;
  const double step = base.step > 0 ? base.step : default_step(dims);
  if (s.opacity_unit <= 0) s.opacity_unit = default_step(dims);  // the TF's opacity keeps its meaning
  s.step = step * config.step_factor;
  if (config.ert) s.ert_threshold = *config.ert;
  if (config.adaptive) s.adaptive = *config.adaptive;
  if (config.adaptive_tolerance) s.adaptive_tolerance = *config.adaptive_tolerance;
  if (config.adaptive_max_stride) s.adaptive_max_stride = *config.adaptive_max_stride;
  if (config.shade) s.shade = *config.shade;
  if (config.preintegrated) s.preintegrated = *config.preintegrated;
  return s;
}

QualityChoice choose_quality(ClContext& cl, const VolumeSeries& series, const TransferFunction& tf,
                             const RenderSettings& base, const Camera& camera, const QualityAutoSpec& spec) {
  if (!(spec.target_psnr_db > 0)) throw Error("quality auto: the target must be a PSNR in dB > 0");
  QualitySpec q;
  q.input = "probe";
  q.steps = {0};
  q.cameras = {camera};
  q.width = spec.probe_width;
  q.height = spec.probe_height;
  q.repeat = spec.repeat;
  q.sampler = spec.sampler;
  const std::vector<std::string> names =
      spec.candidates.empty() ? quality_auto_candidates(cl.is_cpu(), cl.info().image_support, spec.sampler)
                              : spec.candidates;
  for (const std::string& n : names) {
    QualityConfig c = parse_quality_config(n);
    if (c.precision != DataPrecision::Native || c.structure)
      throw Error("quality auto: candidate '" + n + "' changes the data or the structure, which it does not pick");
    q.configs.push_back(c);
  }
  QualityChoice best;
  best.report = bench_quality(cl, series, tf, base, q);
  const nlohmann::json& results = best.report["results"];
  int pick = -1;
  double best_psnr = -1;
  for (size_t i = 0; i < results.size(); ++i) {
    const nlohmann::json& r = results[i];
    const double psnr = r["psnr"].is_null() ? INFINITY : r["psnr"].get<double>();
    const double ms = r["render_ms"].get<double>();
    if (psnr >= spec.target_psnr_db) {
      if (!best.reached || ms < best.render_ms) {
        best.reached = true;
        best.render_ms = ms;
        best.psnr_db = psnr;
        pick = int(i);
      }
    } else if (!best.reached && psnr > best_psnr) {
      best_psnr = psnr;
      best.psnr_db = psnr;
      best.render_ms = ms;
      pick = int(i);
    }
  }
  best.config = q.configs.at(size_t(pick));
  return best;
}

}  // namespace tvray
