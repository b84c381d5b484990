// Hard cases of numerical stability (issue 25, item 7): the device renderer
// against the double-precision reference, each case with a stated bound on
// the largest per-channel difference, no NaN or Inf pixel, the per-ray sample
// bound hit only where a case means to, and equal sample counts where the
// float and double lattices must coincide.
//
// Where a bound is "measured", it is the PoCL value times a margin (noted);
// where it is "analytic", the derivation is in the case's comment. Every case
// prints its measured error, so a bound can be re-derived on another device.
#include <catch2/catch.hpp>

#include <cfloat>
#include <climits>
#include <cstdio>
#include <limits>

#include "device_test_util.hpp"
#include "host/base/kernel_math.hpp"
#include "host/render/render_setup.hpp"
#include "render_test_util.hpp"

using namespace tvray;
using namespace tvray::test;

namespace {

constexpr double kFloatEps = 1.0 / (1 << 24);  // unit roundoff of float

// What a case expects of the sample counts and the per-ray bound.
struct Expect {
  double bound = 0;             // max abs per channel, buffer sampler
  double image_bound = -1;      // same for the image sampler; < 0: not rendered with images
  // The largest jump of u between neighbouring voxels: an image filter whose
  // weights err by e_w moves a sample's u by up to 3 e_w of it, and a pixel by
  // about 10 times that (as in test_render), which the image bound grows by.
  double jump_u = 1;
  uint64_t max_sample_diff = 0;  // |device - reference| samples (0: equal lattices)
  uint64_t bound_hits = 0;      // rays the per-ray sample bound stops (device and reference)
};

uint64_t nonfinite_pixels(const Image& img) {
  uint64_t n = 0;
  for (size_t p = 0; p < img.rgba.size(); p += 4)
    n += !(std::isfinite(img.rgba[p]) && std::isfinite(img.rgba[p + 1]) && std::isfinite(img.rgba[p + 2]) &&
           std::isfinite(img.rgba[p + 3]));
  return n;
}

// Renders one case on the device (buffer sampler, and image where expected
// and supported) and with the reference; checks it as `expect` says and
// returns the buffer sampler's image.
Image check_case(const std::string& name, const Volume& vol, const TransferFunction& tf, const Camera& cam,
                 const RenderSettings& st, const Expect& expect) {
  uint64_t ref_samples = 0, ref_bound_hits = 0;
  const Image want = render_reference(vol, tf, cam, st, &ref_samples, &ref_bound_hits);
  CHECK(nonfinite_pixels(want) == 0);
  CHECK(ref_bound_hits == expect.bound_hits);
  Image buffer_image;
  std::vector<SamplerKind> samplers = {SamplerKind::Buffer};
  if (expect.image_bound >= 0 && device().info().image_support) samplers.push_back(SamplerKind::Image);
  for (SamplerKind sk : samplers) {
    Renderer r(device(), sk);
    r.upload(vol);
    r.set_transfer_function(tf);
    FrameStats fs;
    const Image got = r.render(cam, st, &fs);
    static const double e_w = device().info().image_support ? linear_filter_weight_error(device()) : 0.0;
    const double bound = sk == SamplerKind::Image ? expect.image_bound + 10 * 3 * e_w * expect.jump_u : expect.bound;
    const ImageError e = image_error(got, want, bound);
    const uint64_t sample_diff = fs.samples > ref_samples ? fs.samples - ref_samples : ref_samples - fs.samples;
    std::printf("| %-34s | %-6s | %9.3g | %9.3g %9.3g %9.3g %9.3g | %10llu | %10llu | %4llu |\n", name.c_str(),
                sampler_name(sk), bound, e.max_abs[0], e.max_abs[1], e.max_abs[2], e.max_abs[3],
                (unsigned long long)fs.samples, (unsigned long long)ref_samples,
                (unsigned long long)fs.bound_hits);
    INFO(name << " " << sampler_name(sk) << ": max abs RGBA " << e.max_abs[0] << " " << e.max_abs[1] << " "
              << e.max_abs[2] << " " << e.max_abs[3] << " (bound " << bound << "), samples " << fs.samples
              << " vs " << ref_samples << ", bound hits " << fs.bound_hits);
    CHECK(nonfinite_pixels(got) == 0);
    const bool ok = e.worst_max_abs() <= bound;
    if (!ok) save_failure("stability_" + name + "_" + sampler_name(sk), got, want);
    CHECK(ok);
    CHECK(fs.bound_hits == expect.bound_hits);
    CHECK(sample_diff <= expect.max_sample_diff);
    if (sk == SamplerKind::Buffer) buffer_image = got;
  }
  return buffer_image;
}

// An orthographic camera looking down -x at the box's centre, its view just
// the box's y-z face (so every pixel's ray crosses the whole x extent).
Camera down_x(const Volume& vol) {
  const VolumeBox box = volume_box(vol.dims, vol.spacing);
  Camera c;
  c.eye = {3, 0, 0};
  c.target = {0, 0, 0};
  c.up = {0, 0, 1};
  c.orthographic = true;
  c.parallel_scale = std::min(box.max[1], box.max[2]);
  return c;
}

// A table whose alpha is alpha_low * u below u = 0.5 and rises linearly from
// there to alpha_high at u = 1; colour (u, 0.5, 1 - u).
TransferFunction two_level_tf(float alpha_low, float alpha_high) {
  TransferFunction tf = ramp_tf(1.0f);
  for (int i = 0; i < TransferFunction::kTableSize; ++i) {
    const float u = float(i) / (TransferFunction::kTableSize - 1);
    tf.table[i][3] = u <= 0.5f ? alpha_low * u : alpha_low * 0.5f + (alpha_high - alpha_low * 0.5f) * (2 * u - 1);
  }
  return tf;
}

// A smooth float volume (values in about [-1, 2]) for camera and shape cases.
Volume smooth_volume(Dims dims) {
  return make_volume<float>(dims, VoxelType::Float32, [](double x, double y, double z) {
    return std::sin(5 * x) * std::cos(4 * y) + z + 0.3 * std::sin(7 * z);
  });
}

void print_header(const char* what) {
  std::printf("%s\n| %-34s | %-6s | %9s | %-39s | %10s | %10s | %4s |\n", what, "case", "sampler", "bound",
              "max abs R G B A", "samples", "ref", "hits");
}

}  // namespace

TEST_CASE("a ray of 1e5 samples along a 4096-long axis keeps its lattice", "[stability][lattice]") {
  print_header("long ray");
  // 4096 x 2 x 2 float voxels: a low-opacity sawtooth (period 16 voxels, u in
  // [0, 0.5]) and one bright slab at x = 5, six voxels before the exit (the
  // rays run down x).
  // Step 2e-5 over the length 2: exactly 100000 samples per ray (the last at
  // 2 - 1e-5, far from the exit in float and double). Had t_k been
  // accumulated in float (t += step, each add rounding by up to half an ulp
  // of t, 1.2e-7 near t = 2, 0.6 % of the step, the same way every time), the
  // count would be off by hundreds: the exact count and the direct check of
  // t_k below catch that (a lattice stretched by 0.3 % takes 299 samples
  // fewer per ray, and moves the image by only ~6e-4, within the bound).
  // Bound (analytic): a position errs by <= ~8 u (|o| + |t| <= 4; the rays
  // start just before the box) = 5e-7 world = 1e-3 voxel, which moves u by <= 1e-3 in the slab's flanks, so each
  // of its ~50 samples' opacity by <= 0.5 * 0.2 * 1e-3 (exponent 0.2): 5e-3
  // in all; the sawtooth's 1e5 low-opacity blends add <= 2 n u = 1.2e-2 of
  // float rounding (see the compositing case): bound 2e-2. PoCL measures ~1e-5.
  Volume vol = make_volume<float>({4096, 2, 2}, VoxelType::Float32, [](double x, double, double) {
    const int i = int(x * 4096);
    return i == 5 ? 1.0 : 0.5 * (i % 16) / 15.0;
  });
  const TransferFunction tf = two_level_tf(1.4e-4f, 0.5f);
  RenderSettings st;
  st.width = st.height = 4;
  st.step = 2e-5;
  st.ert_threshold = 1.0;
  st.range = {0, 1};
  Expect ex;
  ex.bound = 2e-2;  // no image sampler: 4096 voxels exceed OpenCL's minimum 3-D image size, 2048
  const Camera cam = down_x(vol);
  check_case("long-ray-4096", vol, tf, cam, st, ex);
  uint64_t samples = 0;
  render_reference(vol, tf, cam, st, &samples);
  CHECK(samples == 16u * 100000u);
  // The float lattice itself: t_k from k, against double, over 1e5 samples
  // (from t_entry = 2, coarser ulps than the render's t_entry ~ 0).
  double worst = 0;
  for (int k = 0; k < 100000; ++k)
    worst = std::max(worst, std::fabs(double(f32::tvray_lattice_t(2.0f, float(st.step), k)) -
                                      f64::tvray_lattice_t(2.0, double(float(st.step)), k)));
  std::printf("lattice t_k float vs double over 1e5 samples: worst %.3g (bound 2 ulp(4) = 9.5e-7)\n", worst);
  CHECK(worst <= 2 * 4 * 2 * kFloatEps);
}

TEST_CASE("extreme anisotropy and extreme scales of the spacing", "[stability][spacing]") {
  print_header("spacing");
  // Bounds (measured): PoCL's worst is ~1e-6 away from an exit sample; 1e-4
  // leaves two orders of margin and still fails on any sample taken by one
  // side only (which moves a pixel by up to one sample's opacity, ~0.1).
  const TransferFunction tf = ramp_tf(0.2f);
  std::vector<std::pair<std::string, Camera>> cams = {{"persp", Camera::orbit(30, 20, 3.5)},
                                                      {"axis-x", Camera::orbit(0, 0, 3, 30, true)},
                                                      {"top", Camera::orbit(45, 89, 3.2)}};
  // The anisotropic volumes have 2 voxels along the long axis, so that the
  // box keeps a usual shape (32 x 32 x 100 units: voxels 50 times longer than
  // wide, 50 times fewer voxels per unit along z); the uniform scales keep the
  // 16 x 12 x 20 volume's box.
  Image unit_images[3];
  struct Spacing {
    const char* name;
    Dims dims;
    std::array<double, 3> spacing;
  };
  for (const Spacing& sp : {Spacing{"1:1:1", {16, 12, 20}, {1, 1, 1}}, Spacing{"1:1:50", {32, 32, 2}, {1, 1, 50}},
                            Spacing{"50:1:1", {2, 32, 32}, {50, 1, 1}},
                            Spacing{"1e-6", {16, 12, 20}, {1e-6, 1e-6, 1e-6}},
                            Spacing{"1e6", {16, 12, 20}, {1e6, 1e6, 1e6}}}) {
    Volume vol = smooth_volume(sp.dims);
    vol.spacing = sp.spacing;
    RenderSettings st;
    st.width = st.height = 24;
    st.range = vol.finite_range();
    Expect ex;
    ex.bound = 1e-4;
    ex.image_bound = 1e-3;
    ex.max_sample_diff = 2;  // a sample within rounding of an exit (checked by the bound too)
    for (int c = 0; c < 3; ++c) {
      const Image img = check_case(std::string("spacing-") + sp.name + "-" + cams[c].first, vol, tf, cams[c].second,
                                   st, ex);
      // A uniform scale of the spacing leaves the normalised box as it was.
      if (sp.spacing[0] == 1 && sp.spacing[2] == 1) unit_images[c] = img;
      if (sp.spacing[0] == sp.spacing[1] && sp.spacing[1] == sp.spacing[2] && sp.spacing[0] != 1) {
        INFO(sp.name << " " << cams[c].first);
        CHECK(image_error(img, unit_images[c], 0).worst_max_abs() <= ex.bound);
      }
    }
  }
}

TEST_CASE("values at float extremes, denormals and signed zeros", "[stability][values]") {
  print_header("values");
  // Bounds (analytic): no overflow, so the float sample is within a few ulps
  // of the double one relative to the range: u errs by ~1e-6, a pixel by
  // less than 1e-5 (ramp TF, opacity <= 0.3); 1e-4 with margin, and any
  // sample that overflows to inf or NaN (u = 1 or a skipped sample instead of
  // ~0.5) moves a pixel by ~0.1.
  const TransferFunction tf = ramp_tf(0.3f);
  RenderSettings st;
  st.width = st.height = 16;
  Expect ex;
  ex.bound = 1e-4;
  ex.image_bound = 1e-4;
  ex.max_sample_diff = 2;
  const float denorm = std::numeric_limits<float>::denorm_min(), fmin = FLT_MIN;
  const Camera cam = Camera::orbit(25, 15, 3.5);
  SECTION("+-FLT_MAX next to 0, denormals and +-0") {
    const float pattern[9] = {-FLT_MAX, FLT_MAX, 0.0f, -0.0f, denorm, -denorm, fmin / 3, 1.0f, -FLT_MAX / 2};
    Volume vol = make_volume<float>({9, 9, 9}, VoxelType::Float32, [&](double x, double y, double z) {
      return pattern[(int(x * 9) + 2 * int(y * 9) + 4 * int(z * 9)) % 9];
    });
    st.range = vol.finite_range();  // [-FLT_MAX, FLT_MAX]
    Expect buffer_only = ex;
    buffer_only.image_bound = -1;
    check_case("float-extremes", vol, tf, cam, st, buffer_only);
    // The image sampler's filter is the driver's, whose blend of -FLT_MAX and
    // FLT_MAX may overflow (PoCL's does): no bound on it, but no NaN pixel.
    if (device().info().image_support) {
      Renderer r(device(), SamplerKind::Image);
      r.upload(vol);
      r.set_transfer_function(tf);
      FrameStats fs;
      CHECK(nonfinite_pixels(r.render(cam, st, &fs)) == 0);
      CHECK(fs.bound_hits == 0);
    }
  }
  SECTION("denormal values under a range of a few FLT_MIN") {
    Volume vol = make_volume<float>({9, 9, 9}, VoxelType::Float32, [&](double x, double y, double z) {
      return double(fmin) * 0.125 * ((int(x * 9) + 3 * int(y * 9) + 5 * int(z * 9)) % 32);  // 0 .. 3.9 FLT_MIN
    });
    st.range = {0, 4 * double(fmin)};
    check_case("denormals", vol, tf, cam, st, ex);
  }
  SECTION("+0 and -0 only") {
    Volume vol = make_volume<float>({8, 8, 8}, VoxelType::Float32,
                                    [](double x, double y, double z) { return (int(x * 8 + y * 8 + z * 8) & 1) ? -0.0 : 0.0; });
    st.range = {-1, 1};  // both zeros map to u = 0.5 exactly
    check_case("signed-zeros", vol, tf, cam, st, ex);
    st.range = vol.finite_range();  // a constant series: u = 0
    check_case("signed-zeros-own-range", vol, constant_tf(1, 0.5f, 0.25f, 0.05f), cam, st, ex);
  }
}

TEST_CASE("a constant volume matches its closed form, a single bright voxel the reference", "[stability][values]") {
  print_header("constant and single voxel");
  // Constant: every ray down x takes the same n samples of opacity a, so
  // A = 1 - (1 - a)^n and C = rgb A (no ERT). Bound (analytic): float
  // compositing errs by <= 2 n u (see the compositing case) = 1e-5 for n = 80.
  {
    const Volume vol = make_volume<uint8_t>({16, 16, 16}, VoxelType::UInt8, [](double, double, double) { return 9; });
    const float a = 0.05f;
    RenderSettings st;
    st.width = st.height = 4;
    st.ert_threshold = 1.0;
    st.range = {0, 20};
    Expect ex;
    ex.bound = 2 * 80 * kFloatEps + 1e-6;
    ex.image_bound = ex.bound;
    const Image img = check_case("constant", vol, constant_tf(1, 0.5f, 0.25f, a), down_x(vol), st, ex);
    const int n = 80;  // step 2 / 80, path 2
    const double A = 1 - std::pow(1 - double(a), n);
    for (size_t p = 0; p < img.rgba.size(); p += 4) {
      CHECK(std::fabs(img.rgba[p + 3] - A) <= ex.bound);
      CHECK(std::fabs(img.rgba[p + 1] - 0.5 * A) <= ex.bound);
    }
  }
  // A single voxel of 255 in zeros, rays through its centre and beside it.
  // Bound (measured, PoCL ~1e-7): 1e-4.
  {
    const Volume vol = make_volume<uint8_t>({17, 17, 17}, VoxelType::UInt8, [](double x, double y, double z) {
      return (int(x * 17) == 8 && int(y * 17) == 8 && int(z * 17) == 8) ? 255 : 0;
    });
    RenderSettings st;
    st.width = st.height = 17;
    st.range = {0, 255};
    Expect ex;
    ex.bound = 1e-4;
    ex.image_bound = 1e-3;
    ex.max_sample_diff = 2;
    Camera axis = Camera::orbit(0, 0, 3, 30, true);
    axis.parallel_scale = 1;  // pixel centres on voxel centres
    check_case("single-voxel-axis", vol, ramp_tf(0.9f), axis, st, ex);
    check_case("single-voxel-persp", vol, ramp_tf(0.9f), Camera::orbit(33, 21, 2.5, 20), st, ex);
  }
}

TEST_CASE("a transfer-function spike narrower than one table entry", "[stability][tf]") {
  print_header("tf spike");
  // Only entry 700 of 1024 is opaque: a linear lookup sees a triangle of
  // half-width 1/1023 in u. The data's ramp crosses u in [0, 1] over 64
  // voxels, so the spike spans 0.125 voxel, less than one step (0.2 voxel):
  // most samples miss it and the rest sit on its flanks, where the opacity
  // changes by 1023 per unit of u. Bound (analytic): u errs by a few ulps of
  // itself, ~3e-7 (values ~0.7), so a flank sample's opacity by ~3e-4, and a
  // ray meets about one: 1e-3 with margin; a sample taken on one side only
  // would change a pixel by up to 1.
  TransferFunction tf = constant_tf(0, 0, 0, 0);
  tf.table[700] = {1.0f, 0.5f, 0.2f, 1.0f};
  const Volume vol = make_volume<float>({64, 8, 8}, VoxelType::Float32, [](double x, double y, double) {
    return x + 0.01 * y;
  });
  RenderSettings st;
  st.width = st.height = 24;
  st.ert_threshold = 1.0;
  st.range = vol.finite_range();
  Expect ex;
  ex.bound = 1e-3;
  ex.image_bound = 1e-2;
  check_case("tf-spike-persp", vol, tf, Camera::orbit(20, 10, 3), st, ex);
  check_case("tf-spike-axis-x", vol, tf, Camera::orbit(0, 0, 3, 30, true), st, ex);
}

TEST_CASE("opacity correction at strides 1/64 to 64 keeps opacities 1e-6 to 1", "[stability][opacity]") {
  print_header("opacity correction");
  // A constant medium: alpha' = 1 - (1 - a)^e per sample, and after n
  // samples A = 1 - (1 - alpha')^n, both in double here. Bound (analytic):
  // log1p and expm1 err by <= 3 ulps, so alpha' by ~4 u relative, and n = 40
  // blends add <= 2 n u of A: relative 1e-5 with margin. Evaluated as
  // 1 - pow(1 - a, e), a = 1e-6 at e = 1/64 gives alpha' = 0 (A = 0 instead
  // of 6e-7) and at e = 64 alpha' 1.3 % off.
  const Volume vol = make_volume<uint8_t>({8, 8, 8}, VoxelType::UInt8, [](double, double, double) { return 1; });
  const int n = 40;
  for (double alpha : {1e-6, 1e-3, 0.5, 1 - 1e-6, 1.0}) {
    for (double e : {1.0 / 64, 1.0, 2.0, 64.0}) {
      const float a = float(alpha);
      RenderSettings st;
      st.width = st.height = 2;
      st.ert_threshold = 1.0;
      st.range = {0, 2};
      st.step = 2.0 / n;
      st.opacity_unit = st.step / e;
      Renderer r(device(), SamplerKind::Buffer);
      r.upload(vol);
      r.set_transfer_function(constant_tf(1, 1, 1, a));
      FrameStats fs;
      const Image img = r.render(down_x(vol), st, &fs);
      const double corrected = -std::expm1(e * std::log1p(-double(a)));
      const double A = corrected == 1 ? 1.0 : -std::expm1(n * std::log1p(-corrected));
      const Image want = render_reference(vol, constant_tf(1, 1, 1, a), down_x(vol), st);
      double worst = 0, worst_ref = 0;
      for (size_t p = 0; p < img.rgba.size(); ++p) {
        worst = std::max(worst, std::fabs(img.rgba[p] - A) / A);
        worst_ref = std::max(worst_ref, std::fabs(want.rgba[p] - A) / A);
      }
      std::printf("alpha %-10.7g e %-8.5g alpha' %-12.6g A %-12.6g device rel err %.3g, reference %.3g\n", alpha, e,
                  corrected, A, worst, worst_ref);
      INFO("alpha " << alpha << " e " << e << " A " << A << " device " << img.rgba[3] << " reference "
                    << want.rgba[3]);
      // Every sample is taken unless the float opacity reaches 1 (ERT 1).
      if (img.rgba[3] < 1.0f) CHECK(fs.samples == 4u * n);
      CHECK(nonfinite_pixels(img) == 0);
      CHECK(worst <= 1e-5);
      CHECK(worst_ref <= 1e-6);  // double, whose only error is the image's float
    }
  }
}

TEST_CASE("16-bit data under a narrow window 1000-1100 of 0-65535", "[stability][window]") {
  print_header("16-bit window");
  // A uint16 ramp 900 .. 1200 along x (9.7 per voxel) with 0 and 65535 in
  // two corners, windowed to [1000, 1100]: u moves by 0.1 per voxel and
  // saturates outside. Bound (analytic): the value errs by a few ulps of
  // ~1e3 (6e-5 each), u by 6e-7, a pixel by well under 1e-5: 1e-4. The image
  // sampler reads unorm16 (v / 65535) and scales back by 655: its u errs by
  // ~1e-5 on top; with a GPU's 8-bit filter weights the value errs by up to
  // ~3 e_w * 9.7 per sample: 1e-2 leaves room for that (PoCL: ~1e-6).
  Volume vol = make_volume<uint16_t>({32, 16, 16}, VoxelType::UInt16, [](double x, double y, double z) {
    if (x < 0.02 && y < 0.04 && z < 0.04) return 0.0;
    if (x > 0.98 && y > 0.96 && z > 0.96) return 65535.0;
    return std::round(900 + 300 * x);
  });
  REQUIRE(vol.finite_range().lo == 0);
  REQUIRE(vol.finite_range().hi == 65535);
  RenderSettings st;
  st.width = st.height = 24;
  st.range = {1000, 1100};
  Expect ex;
  ex.bound = 1e-4;
  ex.image_bound = 1e-2;
  ex.max_sample_diff = 2;
  check_case("u16-window-persp", vol, ramp_tf(0.2f), Camera::orbit(35, 25, 3.2), st, ex);
  check_case("u16-window-axis-y", vol, ramp_tf(0.2f), Camera::orbit(90, 0, 3, 30, true), st, ex);
}

TEST_CASE("cameras on a face, on an edge, inside the volume and 1e4 box diagonals away", "[stability][camera]") {
  print_header("cameras");
  const Volume vol = smooth_volume({24, 24, 24});
  const TransferFunction tf = ramp_tf(0.2f);
  RenderSettings st;
  st.width = st.height = 24;
  st.range = vol.finite_range();
  // Near the box (bounds measured: PoCL ~1e-6; 1e-4 fails on any sample
  // taken by one side only).
  Expect near;
  near.bound = 1e-4;
  near.image_bound = 1e-3;
  near.max_sample_diff = 2;
  auto look = [](Vec3d eye, Vec3d target, double fov) {
    Camera c;
    c.eye = eye;
    c.target = target;
    c.up = {0.1, 0.2, 1};
    c.fov_deg = fov;
    return c;
  };
  check_case("eye-on-face-inward", vol, tf, look({1, 0.2, 0.1}, {0, 0, 0}, 60), st, near);
  check_case("eye-on-face-outward", vol, tf, look({1, 0.2, 0.1}, {2, 0.3, 0.2}, 60), st, near);
  check_case("eye-on-face-along", vol, tf, look({1, 0.2, 0.1}, {1, -0.8, 0.1}, 60), st, near);
  check_case("eye-on-edge", vol, tf, look({1, 1, 0.3}, {0, 0, 0}, 60), st, near);
  check_case("eye-on-corner", vol, tf, look({1, 1, 1}, {0, 0, 0}, 60), st, near);
  check_case("eye-inside", vol, tf, look({0.2, 0.1, 0.05}, {1, 0.3, 0.2}, 70), st, near);
  // 1e4 box diagonals away (the diagonal is 2 sqrt 3): the eye's float
  // coordinates (~2e4) have an ulp of 0.002 world units, 0.03 voxel, and so
  // would every sample's position and the lattice's t (~3.5e4) had the rays
  // started at the eye: the device was 0.05 off with 16 samples fewer
  // (PoCL). They start on a plane just before the box (RenderSetup), so the
  // same bound as near the box holds, and the same counts.
  const Expect far = near;
  const double d = 1e4 * 2 * std::sqrt(3.0);
  const double fov = 2 * std::atan(1.2 / d) * 180 / M_PI;
  check_case("far-persp", vol, tf, look({d / std::sqrt(3.0), d / std::sqrt(3.0), d / std::sqrt(3.0)}, {0, 0, 0}, fov),
             st, far);
  Camera ortho = look({0.6 * d, 0.8 * d, 0}, {0, 0, 0}, 30);
  ortho.orthographic = true;
  ortho.parallel_scale = 1.2;
  check_case("far-ortho", vol, tf, ortho, st, far);
}

TEST_CASE("compositing 1e4 samples in float against double", "[stability][composite]") {
  print_header("compositing");
  // A constant medium of opacity 1e-4 per sample, 1e4 samples per ray:
  // A = 1 - (1 - 1e-4)^1e4 = 0.632. Bound (analytic): each blend
  // A += (1 - A) alpha rounds by <= 2 u (two operations, values <= 1), and
  // the recurrence damps an earlier error by (1 - alpha) per sample, so the
  // total is <= 2 u sum_j (1 - alpha)^j <= 2 u min(n, 1/alpha) = 1.2e-3; the
  // colour channels are such sums too. Rounding to nearest is not that
  // correlated in practice (PoCL measures ~1e-5), but the bound is the one
  // stated by the analysis.
  const Volume vol = make_volume<uint8_t>({16, 16, 16}, VoxelType::UInt8, [](double, double, double) { return 5; });
  const TransferFunction tf = constant_tf(0.3f, 0.6f, 0.9f, 1e-4f);
  RenderSettings st;
  st.width = st.height = 4;
  st.ert_threshold = 1.0;
  st.range = {0, 10};
  st.step = 2e-4;
  st.opacity_unit = st.step;  // alpha' = alpha
  Expect ex;
  ex.bound = 2 * kFloatEps * 1e4;
  ex.image_bound = ex.bound;
  const Image img = check_case("composite-1e4", vol, tf, down_x(vol), st, ex);
  const double A = -std::expm1(1e4 * std::log1p(-double(1e-4f)));
  double worst = 0;
  for (size_t p = 0; p < img.rgba.size(); p += 4)
    worst = std::max({worst, std::fabs(img.rgba[p + 3] - A), std::fabs(img.rgba[p] - 0.3 * A)});
  std::printf("compositing 1e4 samples: device vs closed form %.3g (bound %.3g)\n", worst, ex.bound);
  CHECK(worst <= ex.bound);
  // The same rays stopped by a per-ray bound of 1000 samples: every ray is
  // counted as a bound hit, on the device and in the reference alike, and
  // the image is the first 1000 samples' opacity.
  st.max_samples = 1000;
  Expect hit = ex;
  hit.bound_hits = uint64_t(st.width) * st.height;
  hit.bound = hit.image_bound = 2 * kFloatEps * 1000;
  const Image cut = check_case("composite-bound-1000", vol, tf, down_x(vol), st, hit);
  const double A1000 = -std::expm1(1000 * std::log1p(-double(1e-4f)));
  CHECK(std::fabs(cut.rgba[3] - A1000) <= hit.bound);
}

TEST_CASE("the per-ray sample bound never overflows", "[stability][bound]") {
  // A tiny step makes diag / step exceed INT_MAX: the derived bound must
  // saturate, not wrap to a negative count that stops every ray at once.
  RenderSettings st;
  st.width = st.height = 1;
  st.step = 1e-12;
  const RenderSetup s = make_render_setup({8, 8, 8}, {1, 1, 1}, Camera::orbit(0, 0, 3), st);
  CHECK(s.max_samples == INT_MAX);
}
