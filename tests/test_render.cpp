// The device renderer against the double-precision reference renderer, and
// the shared ray-casting math against closed forms.
#include <catch2/catch.hpp>

#include <cstring>
#include <limits>
#include <random>

#include "device_test_util.hpp"
#include "host/base/kernel_math.hpp"
#include "kernels/tvray_skip_params.h"
#include "render_test_util.hpp"
#include "tvray/base/error.hpp"

using namespace tvray;
using namespace tvray::test;

namespace {

struct NamedCamera {
  const char* name;
  Camera cam;
};

std::vector<NamedCamera> test_cameras() {
  std::vector<NamedCamera> cams;
  cams.push_back({"orbit-persp", Camera::orbit(30, 20, 3.5)});
  cams.push_back({"axis-x-ortho", Camera::orbit(0, 0, 3, 30, true)});  // direction (-1, 0, 0): zero components
  cams.push_back({"top-persp", Camera::orbit(45, 89, 3.2)});
  Camera inside;
  inside.eye = {0.2, 0.1, 0.05};
  inside.target = {1.0, 0.3, 0.2};
  inside.fov_deg = 70;
  cams.push_back({"inside", inside});
  Camera face;  // orthographic rays lying in the box's face plane y = +max
  face.eye = {3, 1.0, 0};
  face.target = {0, 1.0, 0};
  face.orthographic = true;
  face.parallel_scale = 1.2;
  cams.push_back({"face-plane-ortho", face});
  return cams;
}

struct NamedVolume {
  const char* name;
  Volume vol;
};

std::vector<NamedVolume> test_volumes() {
  std::vector<NamedVolume> v;
  v.push_back({"constant", make_volume<uint8_t>({32, 32, 32}, VoxelType::UInt8, [](double, double, double) { return 128; })});
  v.push_back({"ramp-f32", make_volume<float>({32, 32, 32}, VoxelType::Float32,
                                              [](double x, double, double) { return -3.0 + 10.0 * x; })});
  v.push_back({"shell-u16", make_volume<uint16_t>({32, 32, 32}, VoxelType::UInt16, [](double x, double y, double z) {
                 double r = std::sqrt((x - .5) * (x - .5) + (y - .5) * (y - .5) + (z - .5) * (z - .5));
                 return std::fabs(r - 0.35) < 0.06 ? 60000 : 0;
               })});
  v.push_back({"single-voxel", make_volume<uint8_t>({17, 17, 17}, VoxelType::UInt8, [](double x, double y, double z) {
                 return (std::fabs(x - .5) < .03 && std::fabs(y - .5) < .03 && std::fabs(z - .5) < .03) ? 255 : 0;
               })});
  v.push_back({"checker-i16", make_volume<int16_t>({32, 32, 32}, VoxelType::Int16, [](double x, double y, double z) {
                 int c = int(x * 8) + int(y * 8) + int(z * 8);
                 return (c & 1) ? 1000 : -1000;
               })});
  Volume aniso = make_volume<float>({24, 16, 40}, VoxelType::Float32,
                                    [](double x, double y, double z) { return std::sin(6 * x) * std::cos(5 * y) + z; });
  aniso.spacing = {1.0, 1.5, 0.5};
  v.push_back({"aniso-f32", aniso});
  return v;
}

}  // namespace

TEST_CASE("shared structs have the same layout on host and device", "[layout]") {
  cl_int err = CL_SUCCESS;
  cl::Kernel k(device().program("layout_probe.cl"), "layout_probe", &err);
  REQUIRE(err == CL_SUCCESS);
  cl::Buffer out(device().context(), CL_MEM_WRITE_ONLY, 17 * sizeof(cl_uint));
  k.setArg(0, out);
  REQUIRE(device().queue().enqueueNDRangeKernel(k, cl::NullRange, cl::NDRange(1)) == CL_SUCCESS);
  std::vector<cl_uint> got(17);
  REQUIRE(device().queue().enqueueReadBuffer(out, CL_TRUE, 0, 17 * sizeof(cl_uint), got.data()) == CL_SUCCESS);
  CHECK(got[0] == sizeof(tvray_render_params));
  CHECK(got[1] == offsetof(tvray_render_params, eye));
  CHECK(got[2] == offsetof(tvray_render_params, forward));
  CHECK(got[3] == offsetof(tvray_render_params, box_min));
  CHECK(got[4] == offsetof(tvray_render_params, voxels_per_unit));
  CHECK(got[5] == offsetof(tvray_render_params, step));
  CHECK(got[6] == offsetof(tvray_render_params, value_to_tf));
  CHECK(got[7] == offsetof(tvray_render_params, dims));
  CHECK(got[8] == offsetof(tvray_render_params, width));
  CHECK(got[9] == offsetof(tvray_render_params, max_samples));
  CHECK(got[10] == offsetof(tvray_render_params, band_group));
  CHECK(got[11] == offsetof(tvray_render_params, plane_distance));
  CHECK(got[12] == offsetof(tvray_render_params, ambient));
  CHECK(got[13] == offsetof(tvray_render_params, specular_power));
  CHECK(sizeof(tvray_render_params) == 192);
  CHECK(got[14] == sizeof(tvray_skip_params));
  CHECK(got[15] == offsetof(tvray_skip_params, cells));
  CHECK(got[16] == offsetof(tvray_skip_params, mixed_dda));
  CHECK(sizeof(tvray_skip_params) == 32);
}

TEST_CASE("ray-box test is IEEE-robust for zero directions and origins on slab planes", "[math][hard]") {
  using namespace tvray::f32;
  const tvray_vec3 bmin = tvray_make_vec3(-1, -0.5f, -1), bmax = tvray_make_vec3(1, 0.5f, 1);
  float t0 = 0, t1 = 0;
  // Origin on the plane y = bmax.y, direction with +0 and -0 components.
  for (float zero : {0.0f, -0.0f}) {
    REQUIRE(tvray_intersect_box(tvray_make_vec3(-3, 0.5f, 0), tvray_make_vec3(1, zero, zero), bmin, bmax, &t0, &t1));
    CHECK(t0 == 2.0f);
    CHECK(t1 == 4.0f);
    // Just outside the plane: a miss, not NaN.
    CHECK_FALSE(tvray_intersect_box(tvray_make_vec3(-3, 0.5000001f, 0), tvray_make_vec3(1, zero, zero), bmin, bmax,
                                    &t0, &t1));
  }
  // Origin inside: t0 < 0 < t1.
  REQUIRE(tvray_intersect_box(tvray_make_vec3(0, 0, 0), tvray_make_vec3(0, 0, -1), bmin, bmax, &t0, &t1));
  CHECK(t0 == -1.0f);
  CHECK(t1 == 1.0f);
  // Box behind the ray: no hit.
  CHECK_FALSE(tvray_intersect_box(tvray_make_vec3(0, 0, 3), tvray_make_vec3(0, 0, 1), bmin, bmax, &t0, &t1));
  // Origin on the min corner, moving out along -x: only the corner point.
  REQUIRE(tvray_intersect_box(tvray_make_vec3(-1, -0.5f, -1), tvray_make_vec3(-1, 0, 0), bmin, bmax, &t0, &t1));
  CHECK(t0 == -2.0f);
  CHECK(t1 == 0.0f);
}

TEST_CASE("lattice_first finds the first sample at or after t, exactly", "[math][lattice]") {
  std::mt19937 rng(1234);
  std::uniform_real_distribution<float> entry(-2.f, 2.f), stepd(1e-4f, 0.05f), off(0.f, 3.f);
  for (int i = 0; i < 20000; ++i) {
    const float t_entry = entry(rng), step = stepd(rng), t = t_entry + off(rng);
    const int k = tvray::f32::tvray_lattice_first(t_entry, step, t);
    INFO("t_entry " << t_entry << " step " << step << " t " << t << " k " << k);
    REQUIRE(tvray::f32::tvray_lattice_t(t_entry, step, k) >= t);
    if (k > 0) REQUIRE(tvray::f32::tvray_lattice_t(t_entry, step, k - 1) < t);
  }
}

TEST_CASE("reference renderer matches the closed form on a constant volume", "[reference][analytic]") {
  // Constant value, constant TF alpha a: after n samples A = 1 - (1-a)^n and
  // C = rgb * A, until A first reaches the ERT threshold. The centre ray of an
  // axis-aligned orthographic view crosses the full box, length 2.
  const Volume vol = make_volume<uint8_t>({20, 20, 20}, VoxelType::UInt8, [](double, double, double) { return 7; });
  for (double a : {0.001, 0.01, 0.2}) {
    for (double ert : {0.95, 1.0}) {
      const TransferFunction tf = constant_tf(0.25f, 0.5f, 1.0f, float(a));
      RenderSettings st;
      st.width = st.height = 3;
      st.ert_threshold = ert;
      st.range = {0, 10};
      uint64_t samples = 0;
      Image img = render_reference(vol, tf, Camera::orbit(0, 0, 3, 30, true), st, &samples);
      const double step = default_step(vol.dims);
      int n_box = 0;
      while ((n_box + 0.5) * step < 2.0) ++n_box;
      int n = 0;
      double A = 0;
      while (n < n_box && A < ert) {
        A = 1 - std::pow(1 - double(float(a)), n + 1);
        ++n;
      }
      const float* c = &img.rgba[(1 * 3 + 1) * 4];
      INFO("alpha " << a << " ert " << ert << " n " << n);
      CHECK(c[3] == Approx(A).epsilon(1e-6));
      CHECK(c[0] == Approx(0.25 * A).epsilon(1e-6));
      CHECK(c[2] == Approx(1.0 * A).epsilon(1e-6));
      CHECK(samples >= uint64_t(n));
    }
  }
}

TEST_CASE("opacity correction keeps a constant volume's opacity when the step changes", "[reference][analytic]") {
  const Volume vol = make_volume<uint8_t>({16, 16, 16}, VoxelType::UInt8, [](double, double, double) { return 1; });
  const TransferFunction tf = constant_tf(1, 1, 1, 0.02f);
  RenderSettings st;
  st.width = st.height = 1;
  st.ert_threshold = 1.0;
  st.range = {0, 2};
  // Steps that divide the path length 2 exactly, so sample counts are exact.
  st.step = 2.0 / 40;
  st.opacity_unit = 2.0 / 40;
  const float a40 = render_reference(vol, tf, Camera::orbit(0, 0, 3, 30, true), st).rgba[3];
  st.step = 2.0 / 160;
  const float a160 = render_reference(vol, tf, Camera::orbit(0, 0, 3, 30, true), st).rgba[3];
  CHECK(a160 == Approx(a40).epsilon(1e-5));
  CHECK(a40 == Approx(1 - std::pow(1 - 0.02, 40)).epsilon(1e-5));
}

TEST_CASE("device renderer matches the reference renderer", "[device][reference]") {
  // Error bound, and why: the device works in float, the reference in double.
  // (1) Positions and weights differ by ~1e-7 relative, which moves a sample's
  //     value by at most |gradient| * 1e-5 voxels: invisible after the TF.
  // (2) A sample that lies within float rounding of the box exit, or an
  //     opacity within rounding of the ERT threshold, can be taken by one
  //     side and not the other: that changes the pixel by at most one
  //     sample's opacity-weighted colour, i.e. <= alpha_max = 0.2 here.
  // (3) Image samplers may filter with reduced precision: OpenCL leaves the
  //     linear filter's precision to the device, and GPUs use fixed-point
  //     weights (8 fractional bits on NVIDIA), an error of a few 2^-9 of the
  //     value jump between neighbouring voxels per sample (an H100 measures
  //     1.5 * 2^-8: the coordinate is quantised too).
  // So per channel: max abs <= alpha_max (the one-sample case of (2)), such
  // pixels are rare, and the RMSE stays near float rounding: buffer <= 1e-4
  // (PoCL measures ~6e-7), image <= 2e-3 (PoCL measures ~3e-4).
  // For (3) the filter's weight error e_w is measured. Trilinear filtering
  // errs by at most 3 e_w of the largest jump between neighbours, which is
  // the whole TF range for the checkerboard. A pixel is a transmittance-
  // weighted sum over its samples; the ramp TF's colour and opacity move by
  // at most that much per sample, and the transmittance of these volumes sums
  // to a few samples' worth (opacity up to 0.2 per sample), so a pixel moves
  // by about filter_dev = 10 * 3 e_w at most: the image sampler's "rare"
  // threshold and RMSE bound grow by that (H100: e_w = 0.0059, so 0.18;
  // PoCL: ~1e-7, so the bounds stay as they were).
  const float alpha_max = 0.2f;
  const double e_w = device().info().image_support ? linear_filter_weight_error(device()) : 0.0;
  // An error above 2^-6 (four times the H100's) would be a broken probe or
  // filter: it must fail here, not quietly widen the bounds below.
  REQUIRE(e_w <= 1.0 / 64);
  const double filter_dev = 10 * 3 * e_w;
  std::printf("linear image filter on %s: weight error %.3g\n", device().info().name.c_str(), e_w);
  const TransferFunction tf = ramp_tf(alpha_max);
  double worst_max_abs[2] = {0, 0}, worst_rmse[2] = {0, 0}, worst_fraction[2] = {0, 0};  // buffer, image
  std::vector<std::pair<SamplerKind, VolumeLayout>> configs = {{SamplerKind::Buffer, VolumeLayout::Linear},
                                                               {SamplerKind::Buffer, VolumeLayout::Bricked},
                                                               {SamplerKind::Buffer, VolumeLayout::Padded}};
  if (device().info().image_support) configs.push_back({SamplerKind::Image, VolumeLayout::Linear});
  for (auto& nv : test_volumes()) {
    for (auto [sk, layout] : configs) {
      Renderer r(device(), sk, layout);
      r.upload(nv.vol);
      r.set_transfer_function(tf);
      for (auto& nc : test_cameras()) {
        RenderSettings st;
        st.width = 48;
        st.height = 40;
        st.range = nv.vol.finite_range();
        FrameStats fs;
        Image got = r.render(nc.cam, st, &fs);
        uint64_t ref_samples = 0;
        Image want = render_reference(nv.vol, tf, nc.cam, st, &ref_samples);
        const double rare = sk == SamplerKind::Image ? 2e-3 + filter_dev : 2e-3;
        ImageError e = image_error(got, want, rare);
        const std::string name =
            std::string(nv.name) + "_" + sampler_name(sk) + "_" + layout_name(layout) + "_" + nc.name;
        INFO(name << ": max abs RGBA " << e.max_abs[0] << " " << e.max_abs[1] << " " << e.max_abs[2] << " "
                  << e.max_abs[3] << ", rmse RGBA " << e.rmse[0] << " " << e.rmse[1] << " " << e.rmse[2] << " "
                  << e.rmse[3] << ", fraction above " << rare << " " << e.fraction_above << ", samples " << fs.samples
                  << " vs " << ref_samples);
        const int si = sk == SamplerKind::Image;
        worst_max_abs[si] = std::max(worst_max_abs[si], e.worst_max_abs());
        worst_rmse[si] = std::max(worst_rmse[si], e.worst_rmse());
        worst_fraction[si] = std::max(worst_fraction[si], e.fraction_above);
        const double rmse_bound = sk == SamplerKind::Image ? 2e-3 + filter_dev : 1e-4;
        const double fraction_bound = sk == SamplerKind::Image ? 0.02 : 0.005;
        const bool ok = e.worst_max_abs() <= alpha_max && e.fraction_above <= fraction_bound &&
                        e.worst_rmse() <= rmse_bound;
        if (!ok) save_failure(name, got, want);
        CHECK(ok);
        CHECK(fs.bound_hits == 0);
        // Sample counts differ only by samples within rounding of an exit.
        CHECK(std::fabs(double(fs.samples) - double(ref_samples)) <= 0.01 * double(ref_samples) + 8);
      }
    }
  }
  for (int si = 0; si < 1 + int(device().info().image_support); ++si)
    std::printf("device vs reference on %s, %s sampler: worst max abs %.3g, worst RMSE %.3g, worst fraction of "
                "pixels above the rare threshold %.3g\n",
                device().info().name.c_str(), si ? "image" : "buffer", worst_max_abs[si], worst_rmse[si],
                worst_fraction[si]);
}

TEST_CASE("anisotropic spacing and non-cubic dims render with the right shape", "[device][shape]") {
  // A full constant 16x16x32 volume seen orthographically along -x: its
  // silhouette is the y-z rectangle [-0.5,0.5] x [-1,1]; with spacing
  // (1, 1, 0.25) the box becomes [-1,1] in y and [-0.5,0.5] in z.
  const TransferFunction tf = constant_tf(1, 1, 1, 0.5f);
  for (auto spacing : {std::array<double, 3>{1, 1, 1}, std::array<double, 3>{1, 1, 0.25}}) {
    Volume vol = make_volume<uint8_t>({16, 16, 32}, VoxelType::UInt8, [](double, double, double) { return 1; });
    vol.spacing = spacing;
    const VolumeBox box = volume_box(vol.dims, vol.spacing);
    Renderer r(device(), SamplerKind::Buffer);
    r.upload(vol);
    r.set_transfer_function(tf);
    RenderSettings st;
    st.width = st.height = 100;
    st.range = {0, 1};
    Camera cam = Camera::orbit(0, 0, 4, 30, true);
    cam.parallel_scale = 1.25;  // image spans [-1.25, 1.25] in y (left-right) and z (up-down)
    Image img = r.render(cam, st);
    int cols = 0, rows = 0;
    for (int x = 0; x < 100; ++x) cols += img.rgba[(50 * 100 + x) * 4 + 3] > 0.1f;
    for (int y = 0; y < 100; ++y) rows += img.rgba[(y * 100 + 50) * 4 + 3] > 0.1f;
    INFO("spacing z " << spacing[2] << " cols " << cols << " rows " << rows);
    CHECK(std::abs(cols - int(std::lround((box.max[1] - box.min[1]) / 2.5 * 100))) <= 1);
    CHECK(std::abs(rows - int(std::lround((box.max[2] - box.min[2]) / 2.5 * 100))) <= 1);
  }
}

TEST_CASE("non-finite voxels are transparent", "[device][nan]") {
  Volume vol = make_volume<float>({8, 8, 8}, VoxelType::Float32, [](double, double, double) { return 1.0; });
  float* p = reinterpret_cast<float*>(vol.bytes.data());
  for (int i = 0; i < 512; ++i) p[i] = std::numeric_limits<float>::quiet_NaN();
  vol.nonfinite_count = 512;
  Renderer r(device(), SamplerKind::Buffer);
  r.upload(vol);
  r.set_transfer_function(constant_tf(1, 1, 1, 0.5f));
  RenderSettings st;
  st.width = st.height = 8;
  st.range = {0, 2};
  Image img = r.render(Camera::orbit(10, 10, 3), st);
  for (float c : img.rgba) REQUIRE(c == 0.0f);
}

TEST_CASE("a volume larger than the device's maximum allocation is refused with both sizes", "[device][bad-input]") {
  DeviceInfo d;
  d.name = "tiny";
  d.max_alloc = 1000;
  REQUIRE_THROWS_WITH(check_fits_device(d, 5000, "big.raw"),
                      Catch::Contains("big.raw") && Catch::Contains("5000") && Catch::Contains("1000"));
  REQUIRE_NOTHROW(check_fits_device(d, 1000, "ok.raw"));
}

TEST_CASE("every kernel program builds on this device", "[device][build]") {
  for (const char* t : {"uchar", "ushort", "short", "float"})
    CHECK_NOTHROW(device().program("render_naive.cl", std::string("-cl-std=CL1.2 -DTVRAY_VOXEL_T=") + t));
  if (device().info().image_support)
    CHECK_NOTHROW(device().program("render_naive.cl", "-cl-std=CL1.2 -DTVRAY_SAMPLER_IMAGE"));
  CHECK_NOTHROW(device().program("layout_probe.cl"));
  // The buffer path without a voxel type is a build error whose message
  // names the call, the error and the file, and carries the build log.
  REQUIRE_THROWS_WITH(device().program("render_naive.cl", "-cl-std=CL1.2"),
                      Catch::Contains("clBuildProgram failed: CL_BUILD_PROGRAM_FAILURE") &&
                          Catch::Contains("render_naive.cl") && Catch::Contains("TVRAY_VOXEL_T"));
}

namespace split_test {
// The compositing loop instantiated in float over a host array, to check
// what skippers rely on: splitting a ray into overlapping intervals gives a
// bitwise identical result to one interval.
using namespace tvray::f32;
struct ArrayVolume {
  std::vector<float> v;
};
#define TVRAY_VOLUME_PARAM const ArrayVolume* volume
#define TVRAY_VOLUME_ARG volume
static inline float tvray_sample(TVRAY_VOLUME_PARAM, const tvray_shade* s, tvray_vec3 c) {
  int x0, x1;
  float w;
  tvray_trilinear_axis(c.x, s->nx, &x0, &x1, &w);
  return tvray_lerp(volume->v[x0], volume->v[x1], w);
}
#define TVRAY_REAL float
#define TVRAY_CPU_DEVICE  // the loop PoCL runs (branch-free blend, exponent-1 loop)
#include "kernels/tvray_composite_loop.h"
#undef TVRAY_CPU_DEVICE
#undef TVRAY_REAL
#undef TVRAY_VOLUME_PARAM
#undef TVRAY_VOLUME_ARG

// The shade of a 64-voxel line along x in the box [-1, 1] (32 voxels per
// unit), a step of 1/5 voxel, unit opacity exponent and density.
inline tvray_shade line_shade(const TransferFunction& tf) {
  tvray_shade s{};
  s.box_min = tvray_make_vec3(-1, -1, -1);
  s.voxels_per_unit = tvray_make_vec3(32, 32, 32);
  s.step = 2.0f / 320;
  s.opacity_exponent = 1;
  s.density = 1;
  s.value_origin = 0;
  s.value_to_tf = 1;
  s.nx = 64;
  s.ny = s.nz = 1;
  s.tf_size = int(tf.table.size());
  s.max_samples = 100000;
  return s;
}
}  // namespace split_test

TEST_CASE("overlapping intervals never composite a sample twice", "[math][lattice][exact]") {
  using namespace split_test;
  std::mt19937 rng(99);
  std::uniform_real_distribution<float> val(0.f, 1.f), cut(0.f, 2.f), margin(0.f, 0.05f);
  ArrayVolume vol;
  for (int i = 0; i < 64; ++i) vol.v.push_back(i % 7 < 3 ? 0.f : val(rng));
  const TransferFunction tf = ramp_tf(0.15f);
  tvray_shade s = line_shade(tf);
  s.ert_threshold = 0.999f;
  const tvray_vec3 o = tvray_make_vec3(-1.3f, 0, 0), d = tvray_make_vec3(1, 0, 0);
  const float t_entry = 0.3f, t_exit = 2.3f;
  tvray_rgba whole = {0, 0, 0, 0};
  int k = 0, n_whole = 0;
  tvray_composite_interval(&vol, tf.table.front().data(), &s, o, d, t_entry, t_entry, t_exit, &k, &whole, &n_whole);
  for (int trial = 0; trial < 500; ++trial) {
    std::vector<float> cuts = {cut(rng), cut(rng), cut(rng), cut(rng)};
    std::sort(cuts.begin(), cuts.end());
    tvray_rgba acc = {0, 0, 0, 0};
    int kk = 0, n = 0;
    float begin = t_entry;
    int state = TVRAY_RAY_OPEN;
    for (float c : cuts) {
      const float end = t_entry + c, m = margin(rng);
      // Widen both ends by a margin, as a skipper does around its boundaries.
      state = tvray_composite_interval(&vol, tf.table.front().data(), &s, o, d, t_entry, begin - m, end + m, &kk, &acc,
                                       &n);
      if (state != TVRAY_RAY_OPEN) break;  // a terminated ray takes no more samples
      begin = end;
    }
    if (state == TVRAY_RAY_OPEN)
      tvray_composite_interval(&vol, tf.table.front().data(), &s, o, d, t_entry, begin, t_exit, &kk, &acc, &n);
    INFO("trial " << trial);
    REQUIRE(std::memcmp(&acc, &whole, sizeof acc) == 0);
    REQUIRE(n == n_whole);
  }
}

TEST_CASE("transparent samples leave the colour untouched and never end a ray", "[math][lattice][exact]") {
  // On CPUs the compositing loop blends every sample, transparent ones too
  // (no branch on the opacity): those must add exact zeros, and a threshold
  // <= 0 must still end the ray at its first visible sample, not its first.
  using namespace split_test;
  ArrayVolume vol;
  for (int i = 0; i < 64; ++i) vol.v.push_back(i < 20 ? 0.f : (i < 40 ? 0.6f : 0.f));
  const TransferFunction tf = ramp_tf(0.3f);
  tvray_shade s = line_shade(tf);
  const tvray_vec3 o = tvray_make_vec3(-1.0f, 0, 0), d = tvray_make_vec3(1, 0, 0);
  const float t_entry = 0.001f, t_exit = 2.0f;  // lattice coordinates 0.032 off the voxel centres
  const auto coord = [&](int k) {
    return tvray_voxel_coord(tvray_madd(o, tvray_lattice_t(t_entry, s.step, k), d), s.box_min, s.voxels_per_unit).x;
  };
  // The first sample whose trilinear stencil reaches voxel 20 (centre 20.5).
  int first_visible = 0;
  while (coord(first_visible) <= 20.5f - 1.0f) ++first_visible;
  for (const float ert : {0.0f, -1.0f}) {
    s.ert_threshold = ert;
    tvray_rgba acc = {0, 0, 0, 0};
    int k = 0, n = 0;
    REQUIRE(tvray_composite_interval(&vol, tf.table.front().data(), &s, o, d, t_entry, t_entry, t_exit, &k, &acc,
                                     &n) == TVRAY_RAY_TERMINATED);
    REQUIRE(n == first_visible + 1);
    REQUIRE(acc.a > 0.0f);
  }
  // A whole ray against its visible part alone: the transparent samples
  // before and after it change no bit of the colour.
  s.ert_threshold = 2;  // never
  tvray_rgba whole = {0, 0, 0, 0}, part = {0, 0, 0, 0};
  int k = 0, n = 0;
  tvray_composite_interval(&vol, tf.table.front().data(), &s, o, d, t_entry, t_entry, t_exit, &k, &whole, &n);
  k = first_visible;
  n = 0;
  int last_visible = first_visible;
  while (coord(last_visible + 1) < 40.5f) ++last_visible;
  tvray_composite_interval(&vol, tf.table.front().data(), &s, o, d, t_entry, t_entry,
                           tvray_lattice_t(t_entry, s.step, last_visible + 1), &k, &part, &n);
  REQUIRE(std::memcmp(&whole, &part, sizeof whole) == 0);
}

TEST_CASE("linear, bricked and padded buffer layouts render bitwise identical images", "[device][layout][exact]") {
  const TransferFunction tf = ramp_tf(0.2f);
  std::vector<NamedVolume> volumes = test_volumes();
  // Edges that differ voxel by voxel, where a wrong border copy or a clamp
  // off by one shows; NaN and infinite voxels on the faces and corners.
  std::mt19937 rng(7);
  volumes.push_back({"noise-u8", make_volume<uint8_t>({19, 13, 11}, VoxelType::UInt8, [&](double, double, double) {
                       return int(rng() % 256);
                     })});
  Volume odd = make_volume<float>({9, 14, 6}, VoxelType::Float32,
                                  [&](double, double, double) { return double(rng() % 1000) / 100.0 - 2.0; });
  float* f = reinterpret_cast<float*>(odd.bytes.data());
  const size_t n = odd.dims.count();
  f[0] = std::numeric_limits<float>::quiet_NaN();
  f[n - 1] = std::numeric_limits<float>::infinity();
  f[odd.dims.x - 1] = -std::numeric_limits<float>::infinity();
  f[n / 2] = std::numeric_limits<float>::quiet_NaN();
  volumes.push_back({"odd-f32-nonfinite", odd});
  for (auto& nv : volumes) {
    Renderer linear(device(), SamplerKind::Buffer, VolumeLayout::Linear);
    Renderer bricked(device(), SamplerKind::Buffer, VolumeLayout::Bricked);
    Renderer padded(device(), SamplerKind::Buffer, VolumeLayout::Padded);
    Renderer padded_shared(device(), SamplerKind::Buffer, VolumeLayout::Padded);  // padded from a step on the device
    for (Renderer* r : {&linear, &bricked, &padded}) r->upload(nv.vol);
    cl::Buffer step(device().context(), CL_MEM_READ_ONLY, nv.vol.bytes.size());
    REQUIRE(device().queue().enqueueWriteBuffer(step, CL_TRUE, 0, nv.vol.bytes.size(), nv.vol.bytes.data()) ==
            CL_SUCCESS);
    padded_shared.upload(nv.vol, &step);
    for (Renderer* r : {&linear, &bricked, &padded, &padded_shared}) r->set_transfer_function(tf);
    REQUIRE(bricked.layout() == VolumeLayout::Bricked);
    REQUIRE(padded.layout() == VolumeLayout::Padded);
    REQUIRE(padded_shared.layout() == VolumeLayout::Padded);
    for (auto& nc : test_cameras()) {
      RenderSettings st;
      st.width = 40;
      st.height = 32;
      st.range = nv.vol.finite_range();
      const Image a = linear.render(nc.cam, st);
      for (Renderer* r : {&bricked, &padded, &padded_shared}) {
        const Image b = r->render(nc.cam, st);
        INFO(nv.name << " " << nc.name << " " << layout_name(r->layout()));
        REQUIRE(std::memcmp(a.rgba.data(), b.rgba.data(), a.rgba.size() * sizeof(float)) == 0);
      }
    }
  }
}

TEST_CASE("the auto layout is padded on CPUs and linear elsewhere", "[device][layout]") {
  Renderer r(device(), SamplerKind::Buffer);
  r.upload(test_volumes().front().vol);
  CHECK(r.layout() == (device().is_cpu() ? VolumeLayout::Padded : VolumeLayout::Linear));
}
