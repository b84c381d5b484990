// The quality report's measures against closed forms, its configuration
// names, the data precision it re-quantises to, and the report end to end on
// a small volume against the double-precision reference.
#include <catch2/catch.hpp>

#include <cmath>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <map>

#include "device_test_util.hpp"
#include "render_test_util.hpp"
#include "tvray/base/error.hpp"
#include "tvray/tools/image_metrics.hpp"
#include "tvray/tools/quality.hpp"

using namespace tvray;

namespace {

Image flat_image(int w, int h, float r, float g, float b, float a) {
  Image img;
  img.width = w;
  img.height = h;
  img.rgba.resize(size_t(w) * h * 4);
  for (size_t p = 0; p < size_t(w) * h; ++p) {
    img.rgba[4 * p + 0] = r;
    img.rgba[4 * p + 1] = g;
    img.rgba[4 * p + 2] = b;
    img.rgba[4 * p + 3] = a;
  }
  return img;
}

// A smooth image with structure (SSIM's variances are not all zero).
Image wave_image(int w, int h) {
  Image img = flat_image(w, h, 0, 0, 0, 1);
  for (int y = 0; y < h; ++y)
    for (int x = 0; x < w; ++x)
      for (int c = 0; c < 3; ++c)
        img.rgba[(size_t(y) * w + x) * 4 + c] = float(0.5 + 0.4 * std::sin(0.3 * x + 0.2 * y + c));
  return img;
}

}  // namespace

TEST_CASE("image metrics: identical images, a constant offset, thresholds, NaN", "[quality][metrics]") {
  const Image ref = wave_image(40, 30);
  SECTION("identical") {
    const ImageMetrics m = compare_images(ref, ref);
    CHECK(std::isinf(m.psnr));
    CHECK(m.mse == 0);
    CHECK(m.ssim == Approx(1.0).epsilon(1e-12));
    CHECK(m.max_abs_any == 0);
    CHECK(m.frac_over_1 == 0);
    CHECK(m.nan_pixels == 0);
  }
  SECTION("a constant offset d on R, G, B: MSE d^2, PSNR -20 log10 d; A untouched") {
    const double d = 0.01;
    Image img = ref;
    for (size_t p = 0; p < img.rgba.size() / 4; ++p)
      for (int c = 0; c < 3; ++c) img.rgba[4 * p + c] = float(ref.rgba[4 * p + c] + d);
    const ImageMetrics m = compare_images(img, ref);
    CHECK(m.mse == Approx(d * d).epsilon(1e-4));  // float storage of the offset
    CHECK(m.psnr == Approx(-20 * std::log10(d)).epsilon(1e-4));
    for (int c = 0; c < 3; ++c) CHECK(m.max_abs[c] == Approx(d).epsilon(1e-3));
    CHECK(m.max_abs[3] == 0);
    CHECK(m.frac_over_1 == 1.0);  // 0.01 > 1/255
    CHECK(m.frac_over_4 == 0.0);  // 0.01 < 4/255
    // A pure offset changes only SSIM's luminance term: (2 mx my + C1) / (mx^2 + my^2 + C1) < 1.
    CHECK(m.ssim < 1.0);
    CHECK(m.ssim > 0.99);
  }
  SECTION("SSIM of constant images is the luminance term alone") {
    const Image a = flat_image(16, 16, 0.2f, 0.2f, 0.2f, 1), b = flat_image(16, 16, 0.3f, 0.3f, 0.3f, 1);
    const double mx = 0.2f, my = 0.3f, c1 = 1e-4;
    CHECK(ssim_channel(a, b, 0) == Approx((2 * mx * my + c1) / (mx * mx + my * my + c1)).epsilon(1e-9));
    // Below the 11x11 window the whole image is one window: the same closed form.
    const Image sa = flat_image(5, 5, 0.2f, 0.2f, 0.2f, 1), sb = flat_image(5, 5, 0.3f, 0.3f, 0.3f, 1);
    CHECK(ssim_channel(sa, sb, 0) == Approx(ssim_channel(a, b, 0)).epsilon(1e-9));
  }
  SECTION("the thresholds count pixels, each by its worst channel, alpha included") {
    Image img = ref;
    img.rgba[3] += 2.0f / 255;            // pixel 0: alpha off by 2/255
    img.rgba[4 * 7 + 1] += 5.0f / 255;    // pixel 7: green off by 5/255
    const ImageMetrics m = compare_images(img, ref);
    const double pixels = 40.0 * 30;
    CHECK(m.frac_over_1 == Approx(2 / pixels));
    CHECK(m.frac_over_4 == Approx(1 / pixels));
    CHECK(m.max_abs[3] == Approx(2.0 / 255).epsilon(1e-4));
    CHECK(m.max_abs[1] == Approx(5.0 / 255).epsilon(1e-4));
  }
  SECTION("a NaN pixel counts as maximal error") {
    Image img = ref;
    img.rgba[4 * 3 + 0] = NAN;
    const ImageMetrics m = compare_images(img, ref);
    CHECK(m.nan_pixels == 1);
    CHECK(m.max_abs[0] == 1.0);
    CHECK(std::isfinite(m.psnr));
    CHECK(std::isfinite(m.ssim));
  }
  SECTION("noise lowers SSIM and PSNR monotonically") {
    Image small = ref, large = ref;
    for (size_t i = 0; i < ref.rgba.size(); ++i) {
      if (i % 4 == 3) continue;
      const float n = ((i * 2654435761u) % 1000) / 1000.0f - 0.5f;
      small.rgba[i] += 0.01f * n;
      large.rgba[i] += 0.1f * n;
    }
    const ImageMetrics ms = compare_images(small, ref), ml = compare_images(large, ref);
    CHECK(ms.psnr > ml.psnr + 15);  // 10x the noise: 20 dB
    CHECK(ms.ssim > ml.ssim);
  }
  SECTION("sizes must agree") { CHECK_THROWS_AS(compare_images(wave_image(4, 4), wave_image(4, 5)), Error); }
}

TEST_CASE("quality configurations are named by the settings that differ from the defaults", "[quality][config]") {
  const QualityConfig d = parse_quality_config("default");
  CHECK(d.step_factor == 1);
  CHECK_FALSE(d.sampler);
  CHECK_FALSE(d.structure);
  CHECK_FALSE(d.ert);
  CHECK(d.precision == DataPrecision::Native);

  const QualityConfig c = parse_quality_config("sampler=image+step=2+structure=kdtree+ert=0.99+precision=8");
  CHECK(c.name == "sampler=image+step=2+structure=kdtree+ert=0.99+precision=8");
  CHECK(c.step_factor == 2);
  REQUIRE(c.sampler);
  CHECK(*c.sampler == SamplerKind::Image);
  REQUIRE(c.structure);
  CHECK(c.structure->structure == Structure::KdTree);
  CHECK(c.structure->max_depth == 24);
  CHECK(*c.ert == 0.99);
  CHECK(c.precision == DataPrecision::Bits8);
  CHECK(parse_quality_config("step=0.5").step_factor == 0.5);
  CHECK(parse_quality_config("structure=naive").structure->structure == Structure::Naive);
  const QualityConfig a = parse_quality_config("adaptive=bounded+adaptive_tolerance=0.01+adaptive_max_stride=16+shade=on");
  CHECK(*a.adaptive == AdaptiveMode::Bounded);
  CHECK(*a.adaptive_tolerance == 0.01);
  CHECK(*a.adaptive_max_stride == 16);
  CHECK(*a.shade == Shading::On);
  const RenderSettings as = quality_settings(a, RenderSettings{}, Dims{10, 10, 10});
  CHECK(as.adaptive == AdaptiveMode::Bounded);
  CHECK(as.adaptive_max_stride == 16);
  CHECK(as.shade == Shading::On);
  CHECK(as.step == Approx(default_step(Dims{10, 10, 10})));

  auto rejects = [](const std::string& name, const std::string& needle) {
    INFO(name);
    try {
      parse_quality_config(name);
      FAIL("accepted " << name);
    } catch (const Error& e) {
      CHECK_THAT(std::string(e.what()), Catch::Contains(needle));
    }
  };
  rejects("step=0", "step=0");
  rejects("step=-1", "step=-1");
  rejects("step=abc", "not a number");
  rejects("step=2+step=3", "given twice");
  rejects("sampler=texture", "image or buffer");
  rejects("structure=bvh", "bvh");
  rejects("ert=1.5", "(0, 1]");
  rejects("precision=12", "native, 16 or 8");
  rejects("shading=on", "unknown key 'shading'");
  rejects("adaptive=fast", "off, thesis or bounded");
  rejects("adaptive_max_stride=3", "power of two");
  rejects("adaptive_max_stride=2.5", "power of two");
  rejects("adaptive_tolerance=-1", ">= 0");
  rejects("shade=yes", "on, off or auto");
  rejects("step", "not key=value");
  rejects("", "empty");
  rejects("step=2+", "not key=value");

  const auto list = parse_quality_configs("default,step=2,,sampler=buffer");
  REQUIRE(list.size() == 3);
  CHECK(list[1].step_factor == 2);
  CHECK_THROWS_AS(parse_quality_configs("default,default"), Error);
  CHECK_THROWS_AS(parse_quality_configs(","), Error);

  const std::string file = std::string(TVRAY_TEST_TMP) + "/configs.json";
  std::ofstream(file) << R"({"configs": ["default", "step=4"]})";
  const auto from_file = parse_quality_configs(file);
  REQUIRE(from_file.size() == 2);
  CHECK(from_file[1].step_factor == 4);
  std::ofstream(file) << R"(["default", 3])";
  CHECK_THROWS_WITH(parse_quality_configs(file), Catch::Contains("configs.json"));
}

TEST_CASE("quantized maps the value range onto 8 or 16 bits, rounding to nearest", "[quality][precision]") {
  Volume v;
  v.dims = {5, 1, 1};
  v.type = VoxelType::Float32;
  const float values[5] = {-1.0f, 0.0f, 1.0f, 0.5f + 0.6f / 255, NAN};
  v.bytes.resize(sizeof values);
  std::memcpy(v.bytes.data(), values, sizeof values);
  const ValueRange range{0.0, 1.0};
  const Volume q8 = quantized(v, DataPrecision::Bits8, range);
  CHECK(q8.type == VoxelType::UInt8);
  CHECK(q8.dims == v.dims);
  CHECK(q8.value(0) == 0);    // below the range: clamped
  CHECK(q8.value(1) == 0);
  CHECK(q8.value(2) == 255);
  CHECK(q8.value(3) == 128);  // 127.5 + 0.6 rounds up
  CHECK(q8.value(4) == 0);    // NaN
  const Volume q16 = quantized(v, DataPrecision::Bits16, range);
  CHECK(q16.type == VoxelType::UInt16);
  CHECK(q16.value(2) == 65535);
  CHECK(q16.value(3) == std::nearbyint((0.5 + 0.6 / 255) * 65535));
  const Volume same = quantized(v, DataPrecision::Native, range);
  CHECK(same.bytes == v.bytes);
}

TEST_CASE("the quality report measures each configuration against the double reference", "[quality][report]") {
  namespace fs = std::filesystem;
  // An opaque ball in 0..255 (so 8-bit precision is the data itself): early
  // termination at 0.95 leaves up to 5 % of its colour out.
  const Volume ball = test::make_volume<uint8_t>({24, 24, 24}, VoxelType::UInt8, [](double x, double y, double z) {
    const double r = std::sqrt((x - .5) * (x - .5) + (y - .5) * (y - .5) + (z - .5) * (z - .5));
    return r < 0.06 ? 255.0 : r < 0.4 ? 255.0 * (0.4 - r) / 0.4 : 0.0;
  });
  const std::string path = std::string(TVRAY_TEST_TMP) + "/ball_24x24x24_uint8.raw";
  write_raw_with_sidecar({ball}, path);
  SeriesSpec ss;
  ss.path = path;
  const VolumeSeries series = VolumeSeries::open(ss);
  const TransferFunction tf = test::ramp_tf(1.0f);
  RenderSettings base;
  base.range = series.scan_range();
  REQUIRE(base.range.lo == 0);
  REQUIRE(base.range.hi == 255);

  QualitySpec spec;
  spec.input = path;
  spec.steps = {0};
  spec.cameras = {Camera::orbit(30, 20, 3.5), Camera::orbit(150, -10, 3.0)};
  for (const char* name :
       {"default", "structure=naive", "precision=8", "step=0.5", "ert=0.95", "ert=1", "sampler=buffer+step=4",
        "adaptive=bounded+structure=naive", "adaptive=thesis", "shade=on"})
    spec.configs.push_back(parse_quality_config(name));
  spec.width = 32;
  spec.height = 24;
  spec.cell_size = 4;  // the corner cells are empty: bounded strides there
  spec.repeat = 1;
  std::map<std::string, Image> images;
  QualityListener listener;
  listener.image = [&](const std::string& name, const Image& img) { images[name] = img; };
  const nlohmann::json doc = bench_quality(device(), series, tf, base, spec, listener);

  const nlohmann::json& ref = doc["reference"];
  CHECK(ref["converged"] == true);
  REQUIRE(ref["convergence"].size() >= 1);
  CHECK(ref["factor"].get<int>() >= 4);
  CHECK(ref["step"].get<double>() == Approx(doc["default_step"].get<double>() / ref["factor"].get<int>()));
  std::map<std::string, nlohmann::json> r;
  for (const auto& row : doc["results"]) r[row["config"]] = row;
  REQUIRE(r.size() == spec.configs.size());
  for (const auto& [name, row] : r) {
    INFO(name);
    CHECK(row["frames"].size() == 2);
    CHECK(row["nan_pixels"] == 0);
    CHECK(row["bound_hits"] == 0);
    CHECK(row["render_ms"].get<double>() > 0);
    CHECK(row["ssim"].get<double>() > 0.9);
    CHECK(images.count(name));
    CHECK(images.count(name + ".error"));
  }
  CHECK(images.count("reference"));
  // Skipping is lossless and 8 bits are this data's own: the same error to the last bit.
  for (const char* same : {"structure=naive", "precision=8"}) {
    INFO(same);
    CHECK(r[same]["psnr"] == r["default"]["psnr"]);
    CHECK(r[same]["max_abs"] == r["default"]["max_abs"]);
  }
  CHECK(r["precision=8"]["samples"] == r["default"]["samples"]);
  CHECK(r["structure=naive"]["samples"].get<double>() > r["default"]["samples"].get<double>());  // empty corners skipped
  // Early termination at 0.95 (the thesis's) leaves out up to 5 % of an opaque
  // ray's colour: the largest error on an opaque ball. The default (0.99) at
  // most 1 %; without termination only the step and float remain.
  CHECK(r["ert=0.95"]["max_abs_any"].get<double>() > 0.02);
  CHECK(r["ert=0.95"]["max_abs_any"].get<double>() <= 0.05 + 1e-3);
  CHECK(r["default"]["max_abs_any"].get<double>() <= 0.01 + 1e-3);
  CHECK(r["default"]["psnr"].get<double>() > r["ert=0.95"]["psnr"].get<double>() + 6);
  CHECK(r["ert=1"]["psnr"].get<double>() > r["ert=0.95"]["psnr"].get<double>() + 10);
  CHECK(r["ert=1"]["max_abs_any"].get<double>() < 0.01);
  // Half the step, twice the samples (within the rays' entry rounding).
  CHECK(r["step=0.5"]["samples"].get<double>() == Approx(2 * r["default"]["samples"].get<double>()).epsilon(0.05));
  CHECK(r["sampler=buffer+step=4"]["step"].get<double>() == Approx(4 * doc["default_step"].get<double>()));
  CHECK(r["sampler=buffer+step=4"]["sampler"] == "buffer");
  // Adaptive sampling within its tolerance on the ball's smooth ramp, with fewer samples.
  CHECK(r["adaptive=bounded+structure=naive"]["adaptive"] == "bounded");
  CHECK(r["adaptive=bounded+structure=naive"]["samples"].get<double>() < r["structure=naive"]["samples"].get<double>());
  CHECK(r["adaptive=bounded+structure=naive"]["psnr"].get<double>() > 40);
  CHECK(r["adaptive=thesis"]["psnr"].get<double>() > 30);
  // A shaded configuration is measured against a shaded reference: as close as the unshaded default.
  CHECK(r["shade=on"]["shaded"] == true);
  CHECK(r["default"]["shaded"] == false);
  CHECK(r["shade=on"]["psnr"].get<double>() > 40);
  CHECK(compare_images(images["shade=on"], images["default"]).max_abs_any > 0.05);  // lighting did change the image
}
