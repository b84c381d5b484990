// Pre-integrated transfer function (--preintegrated, kernels/tvray_preintegrate.h):
//  - the table in closed form: a constant TF gives the point model's sample
//    at every entry (also with density), a linear opacity ramp the integral
//    of its extinction, entries over transparent TF entries exactly 0, the
//    opacity the same front to back and back to front;
//  - a constant volume composites as the point model does;
//  - device against the double reference (smooth and sharp TFs);
//  - a TF spike narrower than one step's value change: against the fine
//    double reference, pre-integrated segments at 4x the step beat point
//    samples at the default step;
//  - every skipping structure renders bitwise the naive image with
//    pre-integration (test_skip's scenes, the classification's edges included);
//  - errors: with adaptive sampling, bad configuration values.
#include <catch2/catch.hpp>

#include <array>
#include <cstring>
#include <cmath>
#include <cstdio>
#include <functional>
#include <random>
#include <vector>

#include "device_test_util.hpp"
#include "render_test_util.hpp"
#include "skip_bitwise.hpp"
#include "tvray/base/error.hpp"
#include "tvray/render/preintegration.hpp"
#include "tvray/skip/skipping.hpp"
#include "tvray/tools/image_metrics.hpp"
#include "tvray/tools/quality.hpp"

using namespace tvray;
using namespace tvray::test;

namespace {

TransferFunction table_tf(int n, const std::function<std::array<float, 4>(int)>& entry) {
  TransferFunction tf;
  tf.name = "test-table";
  tf.table.resize(size_t(n));
  for (int i = 0; i < n; ++i) tf.table[size_t(i)] = entry(i);
  return tf;
}

// The integral of -ln(1 - A x) over x in [0, X].
double ramp_extinction(double A, double X) { return (A * X + (1 - A * X) * std::log1p(-A * X)) / A; }

bool all_finite(const Image& img) {
  for (float v : img.rgba)
    if (!std::isfinite(v)) return false;
  return true;
}

Volume ramp_volume(Dims dims) {
  return make_volume<float>(dims, VoxelType::Float32, [](double x, double, double) { return x; });
}

RenderSettings settings_for(const Volume& vol, int w, int h, bool preintegrated) {
  RenderSettings st;
  st.width = w;
  st.height = h;
  st.range = vol.finite_range();
  st.preintegrated = preintegrated;
  return st;
}

// Opacity 0 except a spike of `width` entries of opacity `alpha` at `at`
// (colour orange there, blue elsewhere, so a colour error shows too).
TransferFunction spike_tf(int n, int at, int width, float alpha) {
  return table_tf(n, [&](int i) -> std::array<float, 4> {
    if (i >= at && i < at + width) return {1.0f, 0.6f, 0.1f, alpha};
    return {0.1f, 0.3f, 1.0f, 0.0f};
  });
}

}  // namespace

TEST_CASE("the pre-integrated table in closed form", "[preint][table]") {
  const int n = 33;
  SECTION("a constant transfer function is the point model's sample at every entry") {
    const TransferFunction tf = table_tf(n, [](int) { return std::array<float, 4>{0.5f, 0.4f, 0.3f, 0.3f}; });
    for (double density : {1.0, 2.0}) {
      for (double e : {0.25, 1.0, 3.0}) {
        const auto table = preintegrated_table(tf, density, e);
        const double alpha = 1 - std::pow(1 - 0.3 * density, e);
        for (int i = 0; i < n; ++i)
          for (int j = 0; j < n; ++j) {
            const auto& t = table[size_t(i) * n + j];
            INFO("density " << density << ", exponent " << e << ", entry (" << i << ", " << j << ")");
            REQUIRE(t[3] == Approx(alpha).margin(1e-6));
            REQUIRE(t[0] == Approx(0.5 * alpha).margin(1e-6));
            REQUIRE(t[2] == Approx(0.3 * alpha).margin(1e-6));
          }
      }
    }
  }
  SECTION("a linear opacity ramp: the opacity of its extinction integral") {
    const double A = 0.8;
    const TransferFunction tf = table_tf(n, [&](int i) {
      return std::array<float, 4>{1.0f, 1.0f, 1.0f, float(A * i / (n - 1))};
    });
    for (double e : {0.5, 1.0, 2.0}) {
      const auto table = preintegrated_table(tf, 1.0, e);
      // Front 0 to back X (either way round): depth e * G(X) / X.
      for (int j : {1, 8, 16, n - 1}) {
        const double X = double(j) / (n - 1);
        const double alpha = -std::expm1(-e * ramp_extinction(A, X) / X);
        INFO("exponent " << e << ", segment 0 .. " << j);
        CHECK(table[size_t(j)][3] == Approx(alpha).margin(2e-6));
        CHECK(table[size_t(j) * n][3] == Approx(alpha).margin(2e-6));
        // The white colour premultiplied is the opacity itself (no
        // attenuation of a colour that does not vary).
        CHECK(table[size_t(j)][0] == Approx(alpha).margin(2e-6));
      }
    }
  }
  SECTION("entries over transparent TF entries are exactly 0, the next one is not") {
    const TransferFunction tf = table_tf(n, [](int i) {
      return std::array<float, 4>{0.9f, 0.8f, 0.7f, i <= 10 ? 0.0f : 0.5f};
    });
    const auto table = preintegrated_table(tf, 1.0, 1.0);
    for (int i = 0; i <= 10; ++i)
      for (int j = 0; j <= 10; ++j)
        for (int c = 0; c < 4; ++c) REQUIRE(table[size_t(i) * n + j][size_t(c)] == 0.0f);
    CHECK(table[size_t(10) * n + 11][3] > 0.0f);
    CHECK(table[size_t(11) * n + 10][3] > 0.0f);
    CHECK(table[size_t(0) * n + 11][3] > 0.0f);
  }
  SECTION("the opacity is the same front to back and back to front") {
    std::mt19937 rng(7);
    std::uniform_real_distribution<float> u(0.0f, 0.95f);
    const TransferFunction tf = table_tf(n, [&](int) { return std::array<float, 4>{u(rng), u(rng), u(rng), u(rng)}; });
    const auto table = preintegrated_table(tf, 1.5, 0.7);
    for (int i = 0; i < n; ++i)
      for (int j = 0; j < n; ++j)
        REQUIRE(table[size_t(i) * n + j][3] == Approx(table[size_t(j) * n + i][3]).epsilon(1e-6));
  }
}

TEST_CASE("a constant volume composites as the point model", "[preint][analytic]") {
  // Every segment runs from a value to itself: table entry (i, i) is the
  // point model's sample, so the images agree to float rounding.
  const Volume vol = make_volume<uint8_t>({12, 10, 14}, VoxelType::UInt8, [](double, double, double) { return 77.0; });
  const TransferFunction tf = constant_tf(0.6f, 0.5f, 0.2f, 0.08f);
  Renderer r(device());
  r.upload(vol);
  r.set_transfer_function(tf);
  RenderSettings st = settings_for(vol, 24, 20, false);
  st.range = {0, 255};
  for (const Camera& cam : {Camera::orbit(30, 20, 3.5), Camera::orbit(0, 0, 3, 30, true)}) {
    const Image point = r.render(cam, st);
    RenderSettings pre = st;
    pre.preintegrated = true;
    FrameStats fs;
    const Image segments = r.render(cam, pre, &fs);
    const ImageError e = image_error(segments, point, 2e-6);
    INFO("max abs " << e.worst_max_abs());
    CHECK(e.worst_max_abs() <= 2e-6);
    CHECK(fs.bound_hits == 0);
  }
}

TEST_CASE("pre-integrated device images match the double reference", "[preint][reference]") {
  // As test_render's bound: float against double positions and values; a
  // sample within rounding of the box exit or the ERT threshold may be
  // taken on one side only (at most one segment's opacity, in few pixels).
  // The device builds its table in float, the reference in double.
  const int n = 256;
  const TransferFunction smooth = table_tf(n, [&](int i) {
    const float u = float(i) / (n - 1);
    return std::array<float, 4>{u, 0.5f, 1 - u, 0.2f * u};
  });
  const TransferFunction sharp = spike_tf(n, 140, 2, 0.6f);
  const Volume bump = make_volume<uint16_t>({40, 36, 32}, VoxelType::UInt16, [](double x, double y, double z) {
    const double r2 = (x - .5) * (x - .5) + (y - .45) * (y - .45) + (z - .55) * (z - .55);
    return 4000.0 * std::exp(-r2 / 0.06);
  });
  double worst_max_abs = 0, worst_rmse = 0;
  for (const TransferFunction* tf : {&smooth, &sharp}) {
    for (const Volume* vol : {&bump}) {
      Renderer r(device(), SamplerKind::Buffer);
      r.upload(*vol);
      r.set_transfer_function(*tf);
      for (const Camera& cam : {Camera::orbit(30, 20, 3.5), Camera::orbit(200, -35, 3.0)}) {
        const RenderSettings st = settings_for(*vol, 40, 32, true);
        FrameStats fs;
        const Image got = r.render(cam, st, &fs);
        const Image want = render_reference(*vol, *tf, cam, st);
        const ImageError e = image_error(got, want, 2e-3);
        INFO("max abs " << e.worst_max_abs() << ", rmse " << e.worst_rmse() << ", fraction above 2e-3 "
                        << e.fraction_above);
        const bool ok = all_finite(got) && e.worst_max_abs() <= 0.6 && e.worst_rmse() <= 1e-4 &&
                        e.fraction_above <= 0.005;
        if (!ok) save_failure("preintegration_reference", got, want);
        CHECK(ok);
        CHECK(fs.bound_hits == 0);
        CHECK(fs.samples > 0);
        worst_max_abs = std::max(worst_max_abs, e.worst_max_abs());
        worst_rmse = std::max(worst_rmse, e.worst_rmse());
      }
    }
  }
  std::printf("pre-integrated device vs reference on %s: worst max abs %.3g, worst RMSE %.3g\n",
              device().info().name.c_str(), worst_max_abs, worst_rmse);
}

TEST_CASE("a TF spike narrower than a step: pre-integration at 4x the step beats point samples", "[preint][error]") {
  // Values rise along x by ~6 table entries per default step, so a spike 2
  // entries wide falls between the samples of most rays: point sampling
  // sees it on some rays and not on others (banding), segments integrate it.
  const Volume vol = ramp_volume({64, 24, 24});
  const TransferFunction tf = spike_tf(TransferFunction::kTableSize, 500, 2, 0.9f);
  const Camera cam = Camera::orbit(25, 15, 3.2);
  RenderSettings st = settings_for(vol, 48, 48, false);
  st.opacity_unit = default_step(vol.dims);
  RenderSettings ref = st;
  ref.step = default_step(vol.dims) / 64;
  ref.ert_threshold = 1.0;
  const Image truth = render_reference(vol, tf, cam, ref);
  Renderer r(device());
  r.upload(vol);
  r.set_transfer_function(tf);
  auto psnr = [&](double step_factor, bool preintegrated) {
    RenderSettings s = st;
    s.step = default_step(vol.dims) * step_factor;
    s.preintegrated = preintegrated;
    return compare_images(r.render(cam, s), truth).psnr;
  };
  const double point_1 = psnr(1, false), point_4 = psnr(4, false);
  const double pre_1 = psnr(1, true), pre_4 = psnr(4, true);
  std::printf("spike PSNR against the reference: point samples %.1f dB (step x1), %.1f dB (x4); "
              "pre-integrated %.1f dB (x1), %.1f dB (x4)\n",
              point_1, point_4, pre_1, pre_4);
  CHECK(pre_4 > point_1 + 6);
  CHECK(pre_1 > point_1 + 10);
  CHECK(pre_1 >= 35);  // measured 38.3 dB: the table's bilinear lookup of the spike's edges
}

TEST_CASE("every skipping structure renders bitwise the naive image with pre-integration",
          "[preint][skip][exact]") {
  // A segment that no interval composites lies wholly in empty cells, whose
  // values the TF maps to opacity 0 through every table entry the lookup
  // weights: test_skip's scenes, made to hit the classification's edges too.
  // At the default step (0.2 voxels) the samples beside an interval's ends
  // lie within the empty neighbour's half-voxel apron, so the segments that
  // leave and enter intervals blend 0 anyway; at 8x the step (1.6 voxels)
  // they need not (the next test makes sure they do not).
  check_bitwise(SamplerKind::Buffer, 4, true, 1);
  check_bitwise(SamplerKind::Buffer, 8, true, 8);
  if (device().info().image_support) check_bitwise(SamplerKind::Image, 3, true, 8);
}

TEST_CASE("segments that enter and leave an interval: a step one voxel inside a non-empty cell",
          "[preint][skip][exact]") {
  // Cells of 4 voxels; voxels 9..14 along x are 255, the rest 0; opacity
  // 0.02 above half the range (so that rays come out of the slab). Cell 1 (voxels 4..7, apron 3..8) is empty, cell 2
  // (8..11) is not, yet its samples within half a voxel of x = 8 read only
  // zeros: at 7-9x the default step (1.4-1.8 voxels along x) the last
  // sample of an interval is often opaque and the next one, in the empty
  // cell, is not, so the segment between them (and, entering, the front read
  // again before the first sample) must be composited for the image to stay
  // naive's. Orthographic rays along x share their lattice positions, so the
  // factors are chosen to put them on both sides of the opaque band (either
  // rule dropped makes this fail).
  const Volume vol = make_volume<uint8_t>({24, 12, 12}, VoxelType::UInt8, [](double x, double, double) {
    const int v = int(x * 24);
    return v >= 9 && v <= 14 ? 255.0 : 0.0;
  });
  const TransferFunction tf = table_tf(TransferFunction::kTableSize, [](int i) -> std::array<float, 4> {
    return {0.9f, 0.5f, 0.2f, i >= TransferFunction::kTableSize / 2 ? 0.02f : 0.0f};  // rays leave the slab
  });
  std::vector<SkipConfig> configs;
  for (const SkipConfig& cfg : all_configs({24, 3}))
    if (cfg.structure != Structure::Naive && !(cfg.structure == Structure::KdTree && cfg.slab_search == SlabSearch::Scan))
      configs.push_back(cfg);
  std::mt19937 rng(99);
  const int W = 16, H = 16;
  std::vector<Camera> cams = hard_cameras(vol, 24, W, rng);
  for (double yaw : {0.0, 180.0, 7.0, 173.0, 45.0, 225.0}) cams.push_back(Camera::orbit(yaw, 3, 3, 30, true));
  uint64_t renders = 0, differing = 0, with_opacity = 0;
  for (double factor : {1.0, 7.1, 7.9, 8.7}) {
    RenderSettings st = settings_for(vol, W, H, true);
    st.range = {0, 255};
    st.opacity_unit = default_step(vol.dims);
    st.step = st.opacity_unit * factor;
    Renderer r(device(), SamplerKind::Buffer);
    r.upload(vol);
    r.set_transfer_function(tf);
    EmptySpaceSkipping structures(device(), 4);
    structures.build_grid(vol);
    structures.classify(tf, st, r.sampler());
    const auto occ = structures.grid().read_back().occupied;
    REQUIRE(occ[1] == 0);  // cell (1, 0, 0) is empty, (2, 0, 0) is not
    REQUIRE(occ[2] == 1);
    std::vector<SkipView> views(configs.size());
    for (size_t k = 0; k < configs.size(); ++k) {
      structures.prepare(configs[k]);
      REQUIRE(structures.view(configs[k], views[k]));
    }
    for (size_t c = 0; c < cams.size(); ++c) {
      const Image naive = r.render(cams[c], st);
      for (size_t p = 3; p < naive.rgba.size(); p += 4) with_opacity += naive.rgba[p] > 0;
      for (size_t k = 0; k < configs.size(); ++k) {
        FrameStats fs;
        const Image img = r.render(cams[c], st, &fs, &views[k]);
        ++renders;
        if (std::memcmp(img.rgba.data(), naive.rgba.data(), img.rgba.size() * sizeof(float)) != 0 ||
            fs.bound_hits != 0) {
          if (++differing <= 10)
            FAIL_CHECK("step x" << factor << ", " << configs[k].label() << ", camera " << c << " differs from naive");
        }
      }
    }
  }
  std::printf("test_preintegration: %llu renders at interval ends, %llu differ from naive\n",
              (unsigned long long)renders, (unsigned long long)differing);
  CHECK(differing == 0);
  CHECK(with_opacity > 0);
}

TEST_CASE("pre-integration errors", "[preint][errors]") {
  const Volume vol = ramp_volume({8, 8, 8});
  const TransferFunction tf = ramp_tf(0.5f);
  RenderSettings st = settings_for(vol, 8, 8, true);
  st.adaptive = AdaptiveMode::Thesis;
  Renderer r(device());
  r.upload(vol);
  r.set_transfer_function(tf);
  CHECK_THROWS_WITH(r.render(Camera::orbit(0, 0, 3), st), Catch::Contains("pre-integration") &&
                                                              Catch::Contains("adaptive sampling"));
  CHECK_THROWS_WITH(render_reference(vol, tf, Camera::orbit(0, 0, 3), st), Catch::Contains("pre-integration"));
  CHECK(parse_quality_config("preintegrated=on").preintegrated == true);
  CHECK(parse_quality_config("step=2+preintegrated=off").preintegrated == false);
  CHECK_THROWS_WITH(parse_quality_config("preintegrated=yes"), Catch::Contains("preintegrated=yes"));
}
