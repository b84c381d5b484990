// Adaptive sampling (issue 25, kernels/tvray_adaptive.h): the thesis's stride
// doubling and tvray's error-bounded strides, on the device and in the
// double-precision reference, against the fixed-step image.
#include <catch2/catch.hpp>

#include <cstring>
#include <vector>

#include "device_test_util.hpp"
#include "host/base/kernel_math.hpp"
#include "render_test_util.hpp"
#include "tvray/base/error.hpp"
#include "tvray/render/adaptive.hpp"
#include "tvray/skip/skipping.hpp"

using namespace tvray;
using namespace tvray::test;

namespace {

// One-voxel-thick bright plane x = 37 in an otherwise zero 64^3 volume: its
// cell (voxels 32..39) spans [0, 255], the widest range there is, and the
// sheet is visible only where its trilinear value passes 0.7 of the range,
// a band of 0.6 voxels (3 lattice steps) that a stride of 8 can step over.
Volume sheet_volume() {
  return make_volume<uint8_t>({64, 64, 64}, VoxelType::UInt8,
                              [](double x, double, double) { return int(x * 64) == 37 ? 255 : 0; });
}

// Transparent below u = 0.7, then up to opacity 0.9, white.
TransferFunction sheet_tf() {
  TransferFunction tf;
  tf.name = "test-sheet";
  tf.table.resize(TransferFunction::kTableSize);
  for (int i = 0; i < TransferFunction::kTableSize; ++i) {
    const float u = float(i) / (TransferFunction::kTableSize - 1);
    tf.table[i] = {1.0f, 1.0f, 1.0f, u < 0.7f ? 0.0f : 0.9f * (u - 0.7f) / 0.3f};
  }
  return tf;
}

Volume shell_volume() {
  return make_volume<uint16_t>({32, 32, 32}, VoxelType::UInt16, [](double x, double y, double z) {
    const double r = std::sqrt((x - .5) * (x - .5) + (y - .5) * (y - .5) + (z - .5) * (z - .5));
    return std::fabs(r - 0.35) < 0.06 ? 60000 : 0;
  });
}

Volume ramp_volume() {
  return make_volume<float>({32, 32, 32}, VoxelType::Float32, [](double x, double, double) { return -3.0 + 10.0 * x; });
}

Volume constant_volume() {
  return make_volume<uint8_t>({32, 32, 32}, VoxelType::UInt8, [](double, double, double) { return 128; });
}

RenderSettings settings_for(const Volume& vol, AdaptiveMode mode, int max_stride = 8, int size = 48) {
  RenderSettings st;
  st.width = st.height = size;
  st.range = vol.finite_range();
  if (st.range.lo == st.range.hi) st.range.hi = st.range.lo + 1;
  st.adaptive = mode;
  st.adaptive_max_stride = max_stride;
  return st;
}

// A device render; bounded mode gets the limits as the pipeline makes them
// (cells of 8 voxels, the reference's too).
Image render_device(Renderer& r, const Volume& vol, const TransferFunction& tf, const Camera& cam,
                    const RenderSettings& st, FrameStats* fs = nullptr, const SkipView* skip = nullptr) {
  r.upload(vol);
  r.set_transfer_function(tf);
  if (st.adaptive == AdaptiveMode::Bounded) {
    Dims cells{0, 0, 0};
    const std::vector<uint8_t> limits = cell_stride_limits(vol, tf, st, 8, &cells);
    r.set_stride_limits(limits, cells, 8);
  }
  return r.render(cam, st, fs, skip);
}

bool same_bits(const Image& a, const Image& b) {
  return a.rgba.size() == b.rgba.size() && std::memcmp(a.rgba.data(), b.rgba.data(), a.rgba.size() * 4) == 0;
}

struct Case {
  const char* name;
  Volume vol;
  TransferFunction tf;
};

std::vector<Case> cases() {
  std::vector<Case> c;
  c.push_back({"sheet", sheet_volume(), sheet_tf()});
  c.push_back({"shell-u16", shell_volume(), ramp_tf(0.3f)});
  c.push_back({"ramp-f32", ramp_volume(), ramp_tf(0.2f)});
  c.push_back({"constant", constant_volume(), constant_tf(0.8f, 0.6f, 0.2f, 0.05f)});
  return c;
}

const Camera kCamera = Camera::orbit(25, 15, 3.2);

}  // namespace

TEST_CASE("adaptive modes at max stride 1 reproduce the fixed-step image bitwise", "[adaptive][exact]") {
  for (const Case& c : cases()) {
    INFO(c.name);
    Renderer r(device(), SamplerKind::Buffer);
    FrameStats fixed_stats, stats;
    const Image fixed = render_device(r, c.vol, c.tf, kCamera, settings_for(c.vol, AdaptiveMode::Off), &fixed_stats);
    const Image fixed_ref = render_reference(c.vol, c.tf, kCamera, settings_for(c.vol, AdaptiveMode::Off));
    for (AdaptiveMode mode : {AdaptiveMode::Thesis, AdaptiveMode::Bounded}) {
      INFO(adaptive_name(mode));
      const RenderSettings st = settings_for(c.vol, mode, 1);
      CHECK(same_bits(render_device(r, c.vol, c.tf, kCamera, st, &stats), fixed));
      CHECK(stats.samples == fixed_stats.samples);
      CHECK(stats.max_stride == 1);
      CHECK(same_bits(render_reference(c.vol, c.tf, kCamera, st), fixed_ref));
    }
  }
}

namespace loop_test {
// The compositing loop in double over a 1-D host array, bounded mode, to
// check the opacity correction against the closed form of a constant medium.
using namespace tvray::f64;
struct ArrayVolume {
  std::vector<double> v;
};
#define TVRAY_VOLUME_PARAM const ArrayVolume* volume
#define TVRAY_VOLUME_ARG volume
static inline double tvray_sample(TVRAY_VOLUME_PARAM, const tvray_shade* s, tvray_vec3 c) {
  int x0, x1;
  double w;
  tvray_trilinear_axis(c.x, s->nx, &x0, &x1, &w);
  return tvray_lerp(volume->v[x0], volume->v[x1], w);
}
#define TVRAY_ADAPTIVE_MODE(s) ((s)->adaptive)
#define TVRAY_REAL double
#include "kernels/tvray_composite_loop.h"
#undef TVRAY_REAL
#undef TVRAY_VOLUME_PARAM
#undef TVRAY_VOLUME_ARG
#undef TVRAY_ADAPTIVE_MODE
}  // namespace loop_test

TEST_CASE("a stride of s blends like s compositings of a constant medium (closed form)", "[adaptive][math]") {
  using namespace loop_test;
  const double alpha = 0.03, exponent = 0.7;
  const tvray_rgba col = {0.9, 0.4, 0.1, alpha};
  for (int stride : {1, 2, 3, 8, 64}) {
    tvray_shade s{};
    s.density = 1;
    s.opacity_exponent = exponent;
    s.ert_threshold = 2;  // never
    tvray_rgba once = {0.1, 0.2, 0.3, 0.25}, repeated = once;
    REQUIRE(tvray_blend_strided(&s, 0.5, col, stride, &once) == TVRAY_RAY_OPEN);
    const double a1 = tvray_correct_opacity(alpha, 1, exponent);
    for (int i = 0; i < stride; ++i) tvray_composite(&repeated, col, a1);
    INFO("stride " << stride);
    CHECK(once.a == Approx(repeated.a).epsilon(1e-12));
    CHECK(once.r == Approx(repeated.r).epsilon(1e-12));
    CHECK(once.b == Approx(repeated.b).epsilon(1e-12));
    // alpha' = 1 - (1 - alpha)^(s * exponent) in closed form.
    tvray_rgba fresh = {0, 0, 0, 0};
    tvray_blend_strided(&s, 0.5, col, stride, &fresh);
    CHECK(fresh.a == Approx(1 - std::pow(1 - alpha, stride * exponent)).epsilon(1e-12));
  }

  // A whole ray through a constant medium: N lattice samples, fewer scans,
  // the same opacity 1 - (1 - alpha)^N as N fixed steps.
  const TransferFunction tf = constant_tf(0.9f, 0.4f, 0.1f, float(alpha));
  ArrayVolume vol;
  vol.v.assign(64, 0.5);
  std::vector<uint8_t> limits(8, TVRAY_STRIDE_UNLIMITED);  // cells of 8 voxels, all smooth
  tvray_shade s{};
  s.box_min = tvray_make_vec3(-1, -1, -1);
  s.voxels_per_unit = tvray_make_vec3(32, 32, 32);
  s.step = 2.0 / 320;
  s.ert_threshold = 2;
  s.opacity_exponent = 1;
  s.density = 1;
  s.value_to_tf = 1;
  s.nx = 64;
  s.ny = s.nz = 1;
  s.tf_size = int(tf.table.size());
  s.max_samples = 100000;
  s.stride_cell_size = 8;
  s.cells_per_voxel = 1.0 / 8;
  s.stride_cells[0] = 8;
  s.stride_cells[1] = s.stride_cells[2] = 1;
  s.stride_limits = limits.data();
  const tvray_vec3 o = tvray_make_vec3(-1, 0, 0), d = tvray_make_vec3(1, 0, 0);
  for (int mode : {TVRAY_ADAPTIVE_OFF, TVRAY_ADAPTIVE_THESIS, TVRAY_ADAPTIVE_BOUNDED}) {
    s.adaptive = mode;
    s.max_stride = 8;
    s.adaptive_tolerance = 1.0 / 255;
    tvray_rgba acc = {0, 0, 0, 0};
    int k = 0, samples = 0;
    REQUIRE(tvray_composite_interval(&vol, tf.table.front().data(), &s, o, d, 0.0, 0.0, 2.0, &k, &acc, &samples) ==
            TVRAY_RAY_OPEN);
    const int lattice = 320;  // samples at (k + 1/2) * step inside [0, 2)
    INFO("mode " << mode << ", scans " << samples);
    const double want = 1 - std::pow(1 - double(tf.table[0][3]), lattice);
    CHECK(acc.a == Approx(want).epsilon(1e-9));
    CHECK(acc.r == Approx(0.9f * want).epsilon(1e-6));
    if (mode == TVRAY_ADAPTIVE_OFF) CHECK(samples == lattice);
    else CHECK(samples <= lattice / 8 + 8);  // stride 8 after the ramp-up, shorter only at the end
  }
}

TEST_CASE("samples drop in homogeneous regions; the image stays the fixed-step one", "[adaptive][device]") {
  const Case c{"constant", constant_volume(), constant_tf(0.8f, 0.6f, 0.2f, 0.05f)};
  Renderer r(device(), SamplerKind::Buffer);
  FrameStats fixed_stats;
  const Image fixed = render_device(r, c.vol, c.tf, kCamera, settings_for(c.vol, AdaptiveMode::Off), &fixed_stats);
  for (AdaptiveMode mode : {AdaptiveMode::Thesis, AdaptiveMode::Bounded}) {
    INFO(adaptive_name(mode));
    FrameStats stats;
    const Image img = render_device(r, c.vol, c.tf, kCamera, settings_for(c.vol, mode), &stats);
    CHECK(stats.max_stride == 8);
    CHECK(double(stats.samples) < 0.25 * double(fixed_stats.samples));
    // Strides in a constant medium are exact up to float rounding of pow.
    CHECK(image_error(img, fixed, 0).worst_max_abs() < 2e-4);
  }
}

TEST_CASE("stride limits: empty and smooth cells allow strides, cells near a sheet or a steep TF do not",
          "[adaptive][limits]") {
  const Volume sheet = sheet_volume();
  RenderSettings st = settings_for(sheet, AdaptiveMode::Bounded);
  Dims cells{0, 0, 0};
  const std::vector<uint8_t> limits = cell_stride_limits(sheet, sheet_tf(), st, 8, &cells);
  REQUIRE(cells.x == 8);
  for (uint32_t z = 0; z < cells.z; ++z)
    for (uint32_t y = 0; y < cells.y; ++y)
      for (uint32_t x = 0; x < cells.x; ++x) {
        INFO(x << "," << y << "," << z);
        // The sheet lies in cell x = 4 (voxels 32..39); its neighbours'
        // aprons (voxels 23..32 and 39..48) do not reach voxel 37.
        const int want = x == 4 ? 1 : TVRAY_STRIDE_UNLIMITED;
        REQUIRE(int(limits[(size_t(z) * cells.y + y) * cells.x + x]) == want);
      }
  // A ramp TF over a value ramp: every cell's opacity changes by far more
  // than 1/255 ...
  const Volume ramp = ramp_volume();
  RenderSettings rs = settings_for(ramp, AdaptiveMode::Bounded);
  const std::vector<uint8_t> steep = cell_stride_limits(ramp, ramp_tf(0.8f), rs, 8);
  CHECK(strided_cell_fraction(steep) == 0.0);
  // ... which a tolerance of 1 accepts everywhere, and so does a flat TF.
  rs.adaptive_tolerance = 1.0;
  CHECK(strided_cell_fraction(cell_stride_limits(ramp, ramp_tf(0.8f), rs, 8)) == 1.0);
  rs.adaptive_tolerance = kDefaultAdaptiveTolerance;
  CHECK(strided_cell_fraction(cell_stride_limits(ramp, constant_tf(1, 0, 0, 0.3f), rs, 8)) == 1.0);
  // The cap: a stride never spans more than one cell edge.
  CHECK(f32::tvray_stride_cap(8, 0.1f, 0.25f) == 2);
  CHECK(f32::tvray_stride_cap(8, 0.01f, 0.25f) == 8);
  CHECK(f32::tvray_stride_cap(8, 1.0f, 0.25f) == 1);
}

TEST_CASE("the TF variation bounds every change a lookup over the range can make", "[adaptive][limits]") {
  using namespace tvray::f32;
  const std::vector<TransferFunction> tfs = {ramp_tf(0.5f), sheet_tf(), constant_tf(0.2f, 0.3f, 0.4f, 0.5f)};
  for (const TransferFunction& tf : tfs) {
    const int n = int(tf.table.size());
    for (float u0 : {0.0f, 0.1f, 0.33f, 0.69f, 0.9f})
      for (float width : {0.0f, 0.001f, 0.01f, 0.2f}) {
        const float u1 = u0 + width;
        const float bound = tvray_tf_variation(tf.table.front().data(), n, u0, u1, 1.0f);
        float mn[4] = {1e9f, 1e9f, 1e9f, 1e9f}, mx[4] = {-1e9f, -1e9f, -1e9f, -1e9f};
        for (int i = 0; i <= 200; ++i) {
          const tvray_rgba c = tvray_tf_lookup(tf.table.front().data(), n, u0 + (u1 - u0) * float(i) / 200);
          const float a = std::min(std::max(c.a, 0.0f), 1.0f);
          const float comp[4] = {a * c.r, a * c.g, a * c.b, a};
          for (int k = 0; k < 4; ++k) {
            mn[k] = std::min(mn[k], comp[k]);
            mx[k] = std::max(mx[k], comp[k]);
          }
        }
        INFO(tf.name << " u " << u0 << " + " << width);
        for (int k = 0; k < 4; ++k) CHECK(mx[k] - mn[k] <= bound + 1e-6f);
      }
  }
}

TEST_CASE("bounded never steps over a thin sheet; the thesis's doubling does (fig 5.12)", "[adaptive][device]") {
  const Volume vol = sheet_volume();
  const TransferFunction tf = sheet_tf();
  Renderer r(device(), SamplerKind::Buffer);
  for (const Camera& cam : {kCamera, Camera::orbit(-40, 30, 3.0), Camera::orbit(5, 5, 2.5)}) {
    FrameStats fixed_stats, bounded_stats, thesis_stats;
    const Image fixed = render_device(r, vol, tf, cam, settings_for(vol, AdaptiveMode::Off, 8, 64), &fixed_stats);
    const Image bounded =
        render_device(r, vol, tf, cam, settings_for(vol, AdaptiveMode::Bounded, 8, 64), &bounded_stats);
    const Image thesis = render_device(r, vol, tf, cam, settings_for(vol, AdaptiveMode::Thesis, 8, 64), &thesis_stats);
    // Bounded strides only through cells whose neighbourhood classifies
    // within 1/255 (here: all transparent), so no sample that changes the
    // image is skipped: the image is the fixed-step one to the tolerance.
    const ImageError eb = image_error(bounded, fixed, 0);
    const ImageError et = image_error(thesis, fixed, 0);
    INFO("bounded max " << eb.worst_max_abs() << ", thesis max " << et.worst_max_abs() << "; samples fixed "
                        << fixed_stats.samples << " bounded " << bounded_stats.samples << " thesis "
                        << thesis_stats.samples);
    if (eb.worst_max_abs() > kDefaultAdaptiveTolerance) save_failure("adaptive_sheet_bounded", bounded, fixed);
    CHECK(eb.worst_max_abs() <= kDefaultAdaptiveTolerance);
    CHECK(double(bounded_stats.samples) < 0.75 * double(fixed_stats.samples));
    // The thesis's scan compares only a stride's ends: where both are
    // transparent it steps over the sheet, and whole pixels lose it.
    CHECK(et.worst_max_abs() > 0.3);
  }
}

TEST_CASE("device adaptive matches the double reference of the same model", "[adaptive][device]") {
  for (const Case& c : cases()) {
    for (AdaptiveMode mode : {AdaptiveMode::Off, AdaptiveMode::Thesis, AdaptiveMode::Bounded}) {
      INFO(c.name << " " << adaptive_name(mode));
      Renderer r(device(), SamplerKind::Buffer);
      const RenderSettings st = settings_for(c.vol, mode);
      const Image dev = render_device(r, c.vol, c.tf, kCamera, st);
      const Image ref = render_reference(c.vol, c.tf, kCamera, st);
      // Fixed step: float against double, as tests/test_render.cpp bounds
      // it. Adaptive: the same where float and double take the same strides;
      // a pixel whose stride decision flips (a sample on a cell boundary, a
      // thesis comparison at the tolerance) differs by at most what a stride
      // changes, which the two other bounds below hold.
      const ImageError e = image_error(dev, ref, 2e-3);
      INFO("max " << e.worst_max_abs() << ", rmse " << e.worst_rmse() << ", above 2e-3 " << e.fraction_above);
      if (e.fraction_above > 0.01) save_failure(std::string("adaptive_vs_ref_") + c.name, dev, ref);
      CHECK(e.fraction_above <= (mode == AdaptiveMode::Off ? 0.0 : 0.01));
      CHECK(e.worst_rmse() < 2e-3);
    }
  }
}

TEST_CASE("with a skipping structure adaptive sampling runs and stays near the fixed step", "[adaptive][device][skip]") {
  for (const Case& c : cases()) {
    if (std::string(c.name) == "constant" || std::string(c.name) == "ramp-f32") continue;  // no empty cells
    INFO(c.name);
    Renderer r(device(), SamplerKind::Buffer);
    EmptySpaceSkipping structures(device(), 8);
    structures.build_grid(c.vol);
    const RenderSettings fixed_st = settings_for(c.vol, AdaptiveMode::Off, 8, 64);
    structures.classify(c.tf, fixed_st, SamplerKind::Buffer);
    SkipConfig cfg;
    cfg.structure = Structure::Macrocell;
    cfg = normalized(cfg);
    structures.prepare(cfg);
    SkipView view;
    REQUIRE(structures.view(cfg, view));
    FrameStats fixed_stats;
    const Image fixed = render_device(r, c.vol, c.tf, kCamera, fixed_st, &fixed_stats);
    for (AdaptiveMode mode : {AdaptiveMode::Thesis, AdaptiveMode::Bounded}) {
      INFO(adaptive_name(mode));
      const RenderSettings st = settings_for(c.vol, mode, 8, 64);
      FrameStats naive_stats, skip_stats;
      const Image naive = render_device(r, c.vol, c.tf, kCamera, st, &naive_stats);
      const Image skipped = render_device(r, c.vol, c.tf, kCamera, st, &skip_stats, &view);
      CHECK(skip_stats.bound_hits == 0);
      CHECK(skip_stats.samples <= naive_stats.samples);
      const double naive_err = image_error(naive, fixed, 0).worst_max_abs();
      const double skip_err = image_error(skipped, fixed, 0).worst_max_abs();
      INFO("max abs vs fixed: naive adaptive " << naive_err << ", skipping adaptive " << skip_err);
      // Runs restart at stride 1, so strides line up differently from the
      // naive ray's; bounded stays within the tolerance either way.
      if (mode == AdaptiveMode::Bounded) {
        CHECK(naive_err <= 4 * kDefaultAdaptiveTolerance);
        CHECK(skip_err <= 4 * kDefaultAdaptiveTolerance);
      }
    }
  }
}

TEST_CASE("bad adaptive settings give one clear error", "[adaptive][bad-input]") {
  CHECK(parse_adaptive("off") == AdaptiveMode::Off);
  CHECK(parse_adaptive("thesis") == AdaptiveMode::Thesis);
  CHECK(parse_adaptive("bounded") == AdaptiveMode::Bounded);
  CHECK(std::string(adaptive_name(AdaptiveMode::Bounded)) == "bounded");
  REQUIRE_THROWS_WITH(parse_adaptive("fast"), Catch::Contains("adaptive sampling") && Catch::Contains("fast"));
  REQUIRE_THROWS_WITH(parse_adaptive("fast", "--adaptive"), Catch::StartsWith("--adaptive: unknown name 'fast'"));
  for (int bad : {0, 3, 12, 128, -8})
    REQUIRE_THROWS_WITH(check_adaptive_max_stride(bad, "--adaptive-max-stride"), Catch::Contains("--adaptive-max-stride"));
  CHECK(check_adaptive_max_stride(16) == 16);
  // Bounded without stride limits is refused, not rendered wrong.
  const Volume vol = shell_volume();
  Renderer r(device(), SamplerKind::Buffer);
  r.upload(vol);
  r.set_transfer_function(ramp_tf(0.3f));
  REQUIRE_THROWS_WITH(r.render(kCamera, settings_for(vol, AdaptiveMode::Bounded)), Catch::Contains("stride limits"));
}
