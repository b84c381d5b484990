// Shading (--shade, kernels/tvray_lighting.h): Blinn-Phong with a headlight.
//  - with shading off the images are bitwise those of a TF without material
//    (and a CT preset with --shade off is bitwise the unshaded image);
//  - device against the double reference with shading on (sphere, ramp);
//  - closed form: a ramp along x seen along -x and at an angle theta has
//    |n.l| = cos theta, so every pixel is c' * alpha with
//    c' = c (ambient + diffuse cos theta) + specular cos^power theta;
//  - every skipping structure renders bitwise the naive image with shading on;
//  - no NaN with a zero gradient, at the border or next to NaN voxels;
//  - the TF JSON's material keys and their errors.
#include <catch2/catch.hpp>

#include <cmath>
#include <cstring>
#include <fstream>
#include <limits>
#include <random>
#include <string>
#include <vector>

#include "device_test_util.hpp"
#include "hard_cameras.hpp"
#include "render_test_util.hpp"
#include "tvray/base/error.hpp"
#include "tvray/skip/skipping.hpp"

using namespace tvray;
using namespace tvray::test;

namespace {

// Distinct from ParaView's defaults in every coefficient.
constexpr Material kLit = {true, 0.2, 0.5, 0.25, 8.0};

TransferFunction with_material(TransferFunction tf, const Material& m) {
  tf.material = m;
  return tf;
}

bool bitwise_equal(const Image& a, const Image& b) {
  return a.rgba.size() == b.rgba.size() && std::memcmp(a.rgba.data(), b.rgba.data(), a.rgba.size() * 4) == 0;
}

bool all_finite(const Image& img) {
  for (float v : img.rgba)
    if (!std::isfinite(v)) return false;
  return true;
}

RenderSettings settings_for(const Volume& vol, int w, int h, Shading shade) {
  RenderSettings st;
  st.width = w;
  st.height = h;
  st.range = vol.finite_range();
  st.shade = shade;
  return st;
}

// A smooth bump (zero gradient at its centre) and a linear ramp along x.
Volume sphere_volume() {
  return make_volume<uint16_t>({40, 36, 32}, VoxelType::UInt16, [](double x, double y, double z) {
    const double r2 = (x - .5) * (x - .5) + (y - .45) * (y - .45) + (z - .55) * (z - .55);
    return 4000.0 * std::exp(-r2 / 0.06);
  });
}
Volume ramp_volume(Dims dims) {
  return make_volume<float>(dims, VoxelType::Float32, [](double x, double, double) { return x; });
}

std::vector<Camera> some_cameras() {
  return {Camera::orbit(30, 20, 3.5), Camera::orbit(200, -35, 3.0), Camera::orbit(0, 0, 3, 30, true),
          Camera::orbit(90, 60, 2.5), Camera::orbit(137, 5, 1.2)};
}

std::string tmp_file(const std::string& name, const std::string& text) {
  const std::string path = std::string(TVRAY_TEST_TMP) + "/" + name;
  std::ofstream(path) << text;
  return path;
}

}  // namespace

TEST_CASE("shading off renders bitwise the image of a TF without material", "[shading][exact]") {
  const Volume vol = sphere_volume();
  const TransferFunction plain = ramp_tf(0.2f);
  Renderer r(device());
  r.upload(vol);
  for (const Camera& cam : some_cameras()) {
    r.set_transfer_function(plain);
    const Image unshaded = r.render(cam, settings_for(vol, 24, 20, Shading::Auto));
    // A material whose Shade is off changes nothing under auto, nor any material under off.
    r.set_transfer_function(with_material(plain, Material{false, 0.3, 0.4, 0.9, 3}));
    CHECK(bitwise_equal(r.render(cam, settings_for(vol, 24, 20, Shading::Auto)), unshaded));
    r.set_transfer_function(with_material(plain, kLit));
    CHECK(bitwise_equal(r.render(cam, settings_for(vol, 24, 20, Shading::Off)), unshaded));
    const Image shaded = r.render(cam, settings_for(vol, 24, 20, Shading::Auto));
    CHECK_FALSE(bitwise_equal(shaded, unshaded));
  }
  // The CT presets shade by default; --shade off is the unshaded preset.
  for (const char* name : {"ct-bone", "ct-skin"}) {
    INFO(name);
    const TransferFunction ct = TransferFunction::preset(name);
    CHECK(ct.material.shade);
    const Camera cam = Camera::orbit(40, 25, 3.5);
    RenderSettings st = settings_for(vol, 24, 20, Shading::Off);
    r.set_transfer_function(ct);
    const Image off = r.render(cam, st);
    r.set_transfer_function(with_material(ct, Material{}));
    st.shade = Shading::Auto;
    CHECK(bitwise_equal(off, r.render(cam, st)));
    r.set_transfer_function(ct);
    CHECK_FALSE(bitwise_equal(off, r.render(cam, st)));
  }
}

TEST_CASE("shaded device images match the double reference", "[shading][reference]") {
  // The bound, as in test_render's device-vs-reference test: the device
  // works in float, the reference in double. Positions, sample values and
  // the +-1 voxel differences differ by float rounding (~1e-6 of the
  // gradient), which moves |n.l| by ~1e-6 and the highlight, through
  // |n.l|^power, by power times that: ~1e-5 per sample, far below the 2e-3
  // "rare" threshold. A sample within rounding of the box exit or the ERT
  // threshold can still be taken on one side only: at most one sample's
  // opacity-weighted colour, <= alpha_max = 0.2 (max abs bound), in few
  // pixels; the RMSE stays near float rounding (<= 1e-4).
  const float alpha_max = 0.2f;
  const TransferFunction tf = with_material(ramp_tf(alpha_max), kLit);
  double worst_max_abs = 0, worst_rmse = 0;
  for (const Volume& vol : {sphere_volume(), ramp_volume({24, 20, 18})}) {
    Renderer r(device(), SamplerKind::Buffer);
    r.upload(vol);
    r.set_transfer_function(tf);
    for (const Camera& cam : some_cameras()) {
      const RenderSettings st = settings_for(vol, 40, 32, Shading::Auto);
      FrameStats fs;
      const Image got = r.render(cam, st, &fs);
      const Image want = render_reference(vol, tf, cam, st);
      const ImageError e = image_error(got, want, 2e-3);
      INFO("max abs " << e.worst_max_abs() << ", rmse " << e.worst_rmse() << ", fraction above 2e-3 "
                      << e.fraction_above);
      const bool ok = e.worst_max_abs() <= alpha_max && e.worst_rmse() <= 1e-4 && e.fraction_above <= 0.005;
      if (!ok) save_failure("shading_reference", got, want);
      CHECK(ok);
      CHECK(fs.bound_hits == 0);
      CHECK_FALSE(bitwise_equal(want, render_reference(vol, tf, cam, settings_for(vol, 40, 32, Shading::Off))));
      worst_max_abs = std::max(worst_max_abs, e.worst_max_abs());
      worst_rmse = std::max(worst_rmse, e.worst_rmse());
    }
  }
  std::printf("shaded device vs reference on %s: worst max abs %.3g, worst RMSE %.3g\n",
              device().info().name.c_str(), worst_max_abs, worst_rmse);
}

TEST_CASE("a ramp seen head-on and at an angle is lit in closed form", "[shading][analytic]") {
  // v = x: the gradient is +x everywhere (y and z differences are exactly 0,
  // also in the clamped border stencil), so for a ray of direction
  // -(cos t, sin t, 0) |n.l| = |n.h| = cos t. With a constant TF colour c
  // every sample has c' = c (A + D cos t) + S cos^P t and the same opacity,
  // so a pixel composites to c' * alpha (front to back: sum of w_i c' with
  // sum of w_i = alpha), and alpha is the unshaded one, bitwise.
  const Volume vol = ramp_volume({16, 16, 16});
  const float c[3] = {0.5f, 0.4f, 0.3f};
  const TransferFunction plain = constant_tf(c[0], c[1], c[2], 0.05f);
  const TransferFunction lit = with_material(plain, kLit);
  Renderer r(device());
  r.upload(vol);
  for (double theta_deg : {0.0, 30.0, 60.0}) {
    INFO("theta " << theta_deg);
    const double cos_t = std::cos(theta_deg * 3.14159265358979323846 / 180);
    const Camera cam = Camera::orbit(theta_deg, 0, 3, 30, true);
    const RenderSettings st = settings_for(vol, 16, 16, Shading::Auto);
    r.set_transfer_function(plain);
    const Image unshaded = r.render(cam, st);
    r.set_transfer_function(lit);
    const Image device_image = r.render(cam, st);
    const Image reference = render_reference(vol, lit, cam, st);
    int pixels = 0;
    for (size_t p = 0; p < device_image.rgba.size(); p += 4) {
      const float a = device_image.rgba[p + 3];
      REQUIRE(a == unshaded.rgba[p + 3]);
      if (a == 0) continue;
      ++pixels;
      for (int ch = 0; ch < 3; ++ch) {
        const double shaded = c[ch] * (kLit.ambient + kLit.diffuse * cos_t) + kLit.specular * std::pow(cos_t, kLit.specular_power);
        CHECK(device_image.rgba[p + ch] == Approx(shaded * a).margin(1e-5));
        CHECK(reference.rgba[p + ch] == Approx(shaded * reference.rgba[p + 3]).margin(1e-6));
      }
    }
    CHECK(pixels > 100);
  }
}

TEST_CASE("every skipping structure renders bitwise the naive image with shading on", "[shading][skip][exact]") {
  // Lighting reads +-1 voxel beyond a sample but only for samples that show,
  // which every structure composites; emptiness depends on opacity only.
  struct Scene {
    const char* name;
    Volume volume;
  };
  std::vector<Scene> scenes;
  scenes.push_back({"bump 40x36x32", sphere_volume()});
  scenes.push_back({"sphere shell 33^3", make_volume<uint8_t>({33, 33, 33}, VoxelType::UInt8, [](double x, double y, double z) {
                      const double r = std::sqrt((x - .5) * (x - .5) + (y - .5) * (y - .5) + (z - .5) * (z - .5));
                      return std::fabs(r - 0.33) < 0.08 ? 240.0 * (1 - std::fabs(r - 0.33) / 0.08) : 0.0;
                    })});
  // Transparent below 0.3 of the range: large empty regions.
  TransferFunction tf = with_material(ramp_tf(0.6f), kLit);
  for (int i = 0; i < TransferFunction::kTableSize; ++i)
    if (i < 0.3 * (TransferFunction::kTableSize - 1)) tf.table[size_t(i)][3] = 0.0f;
  std::vector<SkipConfig> configs;
  for (const SkipConfig& cfg : all_configs({24, 3}))
    if (cfg.structure != Structure::Naive && !(cfg.structure == Structure::KdTree && cfg.slab_search == SlabSearch::Scan))
      configs.push_back(cfg);
  std::vector<SamplerKind> samplers = {SamplerKind::Buffer};
  if (device().info().image_support) samplers.push_back(SamplerKind::Image);
  std::mt19937 rng(2025);
  uint64_t renders = 0, differing = 0, skipped = 0;
  const int W = 21, H = 21;
  for (const Scene& sc : scenes) {
    const RenderSettings st = settings_for(sc.volume, W, H, Shading::Auto);
    const std::vector<Camera> cams = hard_cameras(sc.volume, 16, W, rng);
    for (SamplerKind sampler : samplers) {
      Renderer r(device(), sampler);
      r.upload(sc.volume);
      r.set_transfer_function(tf);
      EmptySpaceSkipping structures(device(), 4);
      structures.build_grid(sc.volume);
      structures.classify(tf, st, r.sampler());
      std::vector<SkipView> views(configs.size());
      for (size_t k = 0; k < configs.size(); ++k) {
        structures.prepare(configs[k]);
        REQUIRE(structures.view(configs[k], views[k]));
      }
      for (size_t c = 0; c < cams.size(); ++c) {
        FrameStats naive_stats;
        const Image naive = r.render(cams[c], st, &naive_stats);
        REQUIRE(all_finite(naive));
        for (size_t k = 0; k < configs.size(); ++k) {
          FrameStats fs;
          const Image img = r.render(cams[c], st, &fs, &views[k]);
          ++renders;
          if (!bitwise_equal(img, naive) || fs.bound_hits != 0) {
            if (++differing <= 10)
              FAIL_CHECK(sc.name << ", " << sampler_name(r.sampler()) << ", " << configs[k].label() << ", camera " << c
                                 << " differs from naive (bound hits " << fs.bound_hits << ")");
          }
          skipped += naive_stats.samples - std::min(naive_stats.samples, fs.samples);
        }
      }
    }
  }
  std::printf("test_shading: %llu shaded skipping renders, %llu differ from naive; %llu samples skipped\n",
              (unsigned long long)renders, (unsigned long long)differing, (unsigned long long)skipped);
  CHECK(differing == 0);
  CHECK(skipped > 0);
}

TEST_CASE("shading gives no NaN: zero gradient, the border, NaN voxels", "[shading][hard]") {
  const float c[3] = {0.6f, 0.5f, 0.4f};
  const TransferFunction lit = with_material(constant_tf(c[0], c[1], c[2], 0.1f), kLit);
  Renderer r(device());
  SECTION("a constant volume has no gradient: lit as rgb (ambient + diffuse)") {
    const Volume vol = make_volume<float>({12, 10, 9}, VoxelType::Float32, [](double, double, double) { return 0.5; });
    r.upload(vol);
    r.set_transfer_function(lit);
    for (const Camera& cam : some_cameras()) {
      const RenderSettings st = settings_for(vol, 16, 16, Shading::Auto);
      const Image img = r.render(cam, st);
      const Image ref = render_reference(vol, lit, cam, st);
      REQUIRE(all_finite(img));
      REQUIRE(all_finite(ref));
      for (size_t p = 0; p < img.rgba.size(); p += 4)
        for (int ch = 0; ch < 3; ++ch) {
          CHECK(img.rgba[p + ch] == Approx(c[ch] * (kLit.ambient + kLit.diffuse) * img.rgba[p + 3]).margin(1e-5));
          CHECK(ref.rgba[p + ch] == Approx(c[ch] * (kLit.ambient + kLit.diffuse) * ref.rgba[p + 3]).margin(1e-6));
        }
    }
  }
  SECTION("values up to the border (clamped stencil) and NaN voxels stay finite") {
    std::mt19937 rng(7);
    std::uniform_real_distribution<double> u(0, 1);
    Volume vol = make_volume<float>({11, 9, 7}, VoxelType::Float32, [&](double, double, double) { return u(rng); });
    float* v = reinterpret_cast<float*>(vol.bytes.data());
    for (size_t i = 0; i < vol.dims.count(); i += 13) v[i] = std::numeric_limits<float>::quiet_NaN();
    v[0] = std::numeric_limits<float>::infinity();
    const TransferFunction ramp = with_material(ramp_tf(0.3f), kLit);
    r.upload(vol);
    r.set_transfer_function(ramp);
    std::vector<Camera> cams = some_cameras();
    cams.push_back(Camera::orbit(0, 0, 0.3));  // from inside the volume
    for (const Camera& cam : cams) {
      const RenderSettings st = settings_for(vol, 16, 16, Shading::On);
      CHECK(all_finite(r.render(cam, st)));
      CHECK(all_finite(render_reference(vol, ramp, cam, st)));
    }
  }
}

TEST_CASE("the TF JSON's material keys", "[shading][tf]") {
  const std::string head = R"({"Name": "m", "RGBPoints": [0, 0, 0, 0, 1, 1, 1, 1])";
  SECTION("ParaView's defaults without the keys") {
    const TransferFunction tf = TransferFunction::from_paraview_json(tmp_file("plain.json", head + "}"));
    CHECK_FALSE(tf.material.shade);
    CHECK(tf.material.ambient == 0.0);
    CHECK(tf.material.diffuse == 1.0);
    CHECK(tf.material.specular == 0.0);
    CHECK(tf.material.specular_power == 10.0);
  }
  SECTION("every key read") {
    const TransferFunction tf = TransferFunction::from_paraview_json(tmp_file(
        "lit.json", head + R"(, "Shade": true, "Ambient": 0.1, "Diffuse": 0.6, "Specular": 0.4, "SpecularPower": 50})"));
    CHECK(tf.material.shade);
    CHECK(tf.material.ambient == 0.1);
    CHECK(tf.material.diffuse == 0.6);
    CHECK(tf.material.specular == 0.4);
    CHECK(tf.material.specular_power == 50.0);
    CHECK(TransferFunction::from_paraview_json_text(head + R"(, "Shade": 1})", "int").material.shade);
    CHECK_FALSE(TransferFunction::from_paraview_json_text(head + R"(, "Shade": 0})", "int").material.shade);
  }
  SECTION("the CT presets' files carry the built-in material") {
    for (const char* name : {"ct-bone", "ct-skin"}) {
      const TransferFunction file =
          TransferFunction::from_paraview_json(std::string(TVRAY_SOURCE_KERNEL_DIR "/../data/tf/") + name + ".json");
      const Material& m = TransferFunction::preset(name).material;
      CHECK(file.material.shade == m.shade);
      CHECK(file.material.ambient == m.ambient);
      CHECK(file.material.diffuse == m.diffuse);
      CHECK(file.material.specular == m.specular);
      CHECK(file.material.specular_power == m.specular_power);
    }
  }
  SECTION("bad values: a one-line error naming the file and the key") {
    const std::vector<std::pair<std::string, std::string>> bad = {
        {R"("Ambient": -0.1)", "Ambient"},      {R"("Diffuse": "lots")", "Diffuse"},
        {R"("Specular": null)", "Specular"},    {R"("SpecularPower": -1)", "SpecularPower"},
        {R"("Shade": "yes")", "Shade"},         {R"("Shade": 2)", "Shade"},
        {R"("Ambient": [0.2])", "Ambient"}};
    for (const auto& [text, key] : bad) {
      INFO(text);
      const std::string path = tmp_file("bad.json", head + ", " + text + "}");
      try {
        TransferFunction::from_paraview_json(path);
        FAIL("accepted");
      } catch (const Error& e) {
        const std::string msg = e.what();
        CHECK(msg.find(path) != std::string::npos);
        CHECK(msg.find(key) != std::string::npos);
        CHECK(msg.find('\n') == std::string::npos);
      }
    }
  }
  SECTION("--shade values") {
    CHECK(parse_shading("on") == Shading::On);
    CHECK(parse_shading("off") == Shading::Off);
    CHECK(parse_shading("auto") == Shading::Auto);
    CHECK_THROWS_AS(parse_shading("yes"), Error);
    CHECK(shading_on(Shading::Auto, Material{true}));
    CHECK_FALSE(shading_on(Shading::Auto, Material{}));
    CHECK(shading_on(Shading::On, Material{}));
    CHECK_FALSE(shading_on(Shading::Off, Material{true}));
  }
}
