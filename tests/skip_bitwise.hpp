#pragma once
// The device half of test_skip: scenes (analytic, generated and real volumes,
// and volumes and transfer functions made to hit the classification's edges)
// and check_bitwise, which renders every structure x traversal x node layout
// against the naive renderer over hard cameras. Shared with
// test_preintegration, which runs the same check with pre-integrated
// segments.
#include <catch2/catch.hpp>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <cstring>
#include <functional>
#include <limits>
#include <random>
#include <string>
#include <vector>

#include "device_test_util.hpp"
#include "hard_cameras.hpp"
#include "render_test_util.hpp"
#include "test_tier.hpp"
#include "tvray/base/error.hpp"
#include "tvray/skip/classification.hpp"
#include "tvray/skip/emptiness_grid.hpp"
#include "tvray/skip/skipping.hpp"
#include "tvray/tools/generate.hpp"

namespace tvray::test {

// ------------------------------------------------------------ device images

struct Scene {
  std::string name;
  Volume volume;
  TransferFunction tf;
  int cell_size;
  int cameras;  // how many of the camera list to use
  ValueRange range{0, 0};  // mapped onto the TF; lo == hi: the volume's finite range
  double tf_offset = 0, tf_scale = 1;
  bool edge = false;  // made to hit the classification's edges: must have empty cells
};

// Transparent below `threshold` of the range, a colour ramp above.
inline TransferFunction step_tf(float threshold) {
  TransferFunction tf = test::ramp_tf(0.6f);
  for (int i = 0; i < TransferFunction::kTableSize; ++i)
    if (float(i) / (TransferFunction::kTableSize - 1) < threshold) tf.table[size_t(i)][3] = 0.0f;
  return tf;
}

inline RenderSettings scene_settings(const Scene& sc, int width, int height) {
  RenderSettings st;
  st.width = width;
  st.height = height;
  st.range = sc.range.hi > sc.range.lo ? sc.range : sc.volume.finite_range();
  st.tf_offset = sc.tf_offset;
  st.tf_scale = sc.tf_scale;
  return st;
}

// The first value v >= from whose table position under `range` is exactly an
// integer (as the renderer computes it): a TF edge placed there is hit exactly.
inline int exact_position_value(ValueRange range, int from) {
  RenderSettings st;
  st.range = range;
  const EmptinessMapping m = EmptinessMapping::from_settings(st, VoxelType::UInt16);
  for (int v = from; v < from + 1000; ++v) {
    const float x = (float(v) - m.value_origin) * m.value_to_tf * float(TransferFunction::kTableSize - 1);
    if (x == std::floor(x)) return v;
  }
  throw Error("no exact table position found");
}

inline TransferFunction alpha_tf(const std::string& name, const std::function<float(int)>& alpha) {
  TransferFunction tf = test::ramp_tf(1.0f);
  tf.name = name;
  for (int i = 0; i < TransferFunction::kTableSize; ++i) tf.table[size_t(i)][3] = alpha(i);
  return tf;
}

// Volumes and transfer functions made to hit the classification's edges:
// cells of exactly the minimum under a ramp from it, TF steps and spikes at
// exact table positions with plateaus of voxels on them, transfer offset and
// scale (thesis 5.4).
inline void add_edge_scenes(std::vector<Scene>& s) {
  auto blob = [](double x, double y, double z, double cx, double cy, double cz, double r) {
    return (x - cx) * (x - cx) + (y - cy) * (y - cy) + (z - cz) * (z - cz) < r * r;
  };
  // Zero background (most cells hold only zeros), grayscale ramp from 0.
  s.push_back({"zero background, ramp from 0, 48^3", test::make_volume<uint8_t>(Dims{48, 48, 48}, VoxelType::UInt8,
                                                                                   [&](double x, double y, double z) {
                                                                                     const double d = std::sqrt(
                                                                                         (x - .4) * (x - .4) +
                                                                                         (y - .5) * (y - .5) +
                                                                                         (z - .55) * (z - .55));
                                                                                     return d < 0.3 ? std::floor(
                                                                                                          250 * (0.3 - d) / 0.3)
                                                                                                    : 0.0;
                                                                                   }),
               TransferFunction::preset("grayscale"), 4, 220, {0, 255}});
  const ValueRange wide{0, 1023};
  const int edge = exact_position_value(wide, 300);
  // A step right above an exact position; shells of voxels exactly on it.
  s.push_back({"step edge on a plateau, 40^3", test::make_volume<uint16_t>(Dims{40, 40, 40}, VoxelType::UInt16,
                                                                            [&](double x, double y, double z) {
                                                                              if (blob(x, y, z, .5, .5, .5, .15))
                                                                                return double(edge + 40);
                                                                              if (blob(x, y, z, .5, .5, .5, .35) ||
                                                                                  blob(x, y, z, .15, .2, .8, .1))
                                                                                return double(edge);
                                                                              return 0.0;
                                                                            }),
               alpha_tf("step above " + std::to_string(edge), [&](int i) { return i > edge ? 0.6f : 0.0f; }), 4, 220,
               wide});
  // A spike between two plateaus one value either side of it.
  const int spike = exact_position_value(wide, 150);
  s.push_back({"spike between plateaus, 40^3", test::make_volume<uint8_t>(Dims{40, 40, 40}, VoxelType::UInt8,
                                                                           [&](double x, double y, double z) {
                                                                             if (blob(x, y, z, .3, .5, .5, .2))
                                                                               return double(spike - 1);
                                                                             if (blob(x, y, z, .72, .5, .5, .2))
                                                                               return double(spike + 1);
                                                                             if (blob(x, y, z, .5, .2, .2, .06))
                                                                               return double(spike);
                                                                             return 0.0;
                                                                           }),
               alpha_tf("spike at " + std::to_string(spike), [&](int i) { return i == spike ? 1.0f : 0.0f; }), 4, 220,
               wide});
  // CT-like int16: air at -1024, the series' minimum, under a ramp from it.
  auto ct = [&](double x, double y, double z) {
    if (blob(x, y, z, .5, .5, .5, .25)) return 1200.0;
    if (blob(x, y, z, .5, .5, .5, .4)) return 40.0;
    return -1024.0;
  };
  s.push_back({"int16 air at the minimum, 36^3", test::make_volume<int16_t>(Dims{36, 36, 36}, VoxelType::Int16, ct),
               TransferFunction::preset("grayscale"), 4, 100, {-1024, 3071}});
  s.push_back({"int16 with transfer offset and scale, 36^3",
               test::make_volume<int16_t>(Dims{36, 36, 36}, VoxelType::Int16, ct), step_tf(0.3f), 4, 100,
               {-1024, 3071}, 0.2, 1.7});
}

inline std::vector<Scene> scenes() {
  std::vector<Scene> s;
  s.push_back({"sphere shell 40^3", test::make_volume<uint8_t>(Dims{40, 40, 40}, VoxelType::UInt8,
                                                               [](double x, double y, double z) {
                                                                 const double r = std::sqrt(
                                                                     (x - .5) * (x - .5) + (y - .5) * (y - .5) +
                                                                     (z - .5) * (z - .5));
                                                                 return std::fabs(r - 0.35) < 0.05 ? 220.0 : 0.0;
                                                               }),
               step_tf(0.2f), 4, 220});
  s.push_back({"single voxel 33x20x9", test::make_volume<uint8_t>(Dims{33, 20, 9}, VoxelType::UInt8,
                                                                   [](double, double, double) { return 0.0; }),
               step_tf(0.2f), 4, 220});
  s.back().volume.bytes[(size_t(4) * 20 + 11) * 33 + 17] = 255;
  s.push_back({"checkerboard 32^3", test::make_volume<uint16_t>(Dims{32, 32, 32}, VoxelType::UInt16,
                                                                 [](double x, double y, double z) {
                                                                   const int c = int(x * 4) + int(y * 4) + int(z * 4);
                                                                   return c % 2 ? 4000.0 : 0.0;
                                                                 }),
               step_tf(0.3f), 4, 220});
  s.push_back({"one-cell-thick slab 48x48x4", test::make_volume<uint8_t>(Dims{48, 48, 4}, VoxelType::UInt8,
                                                                          [](double x, double y, double) {
                                                                            return (x - .5) * (x - .5) +
                                                                                               (y - .3) * (y - .3) <
                                                                                           0.04
                                                                                       ? 200.0
                                                                                       : 0.0;
                                                                          }),
               step_tf(0.2f), 4, 220});
  {
    BlobsParams bp;
    bp.dims = Dims{45, 38, 50};
    bp.steps = 4;
    bp.seed = 3;
    s.push_back({"blobs 45x38x50", generate_blobs_step(bp, 2), TransferFunction::preset("blobs"), 8, 220});
  }
  {
    GenerateParams gp;
    gp.name = "rayleigh-taylor";
    gp.dims = Dims{24, 24, 48};
    gp.steps = 25;
    Generator gen(&device(), gp);
    const int step = rayleigh_taylor_droplet_step(25);
    s.push_back({"rayleigh-taylor droplet step", gen.step(step), TransferFunction::preset("rayleigh-taylor"), 4, 100});
  }
  {
    GenerateParams gp;
    gp.name = "lambda2";
    gp.dims = Dims{40, 40, 40};
    gp.steps = 10;
    Generator gen(&device(), gp);
    s.push_back({"lambda2 40^3 (float)", gen.step(3), TransferFunction::preset("lambda2"), 4, 100});
    // NaN voxels are transparent for the renderer and ignored by the min/max scan.
    Volume holes = s.back().volume;
    float* f = reinterpret_cast<float*>(holes.bytes.data());
    for (size_t i = 0; i < holes.dims.count(); i += 37) f[i] = std::numeric_limits<float>::quiet_NaN();
    s.push_back({"lambda2 40^3 with NaN voxels", std::move(holes), TransferFunction::preset("lambda2"), 4, 60});
  }
  {  // real data: the head CT, downsampled 4x into the repository (data/small/)
    SeriesSpec spec;
    spec.path = std::string(TVRAY_SOURCE_KERNEL_DIR) + "/../data/small/cranium_ct_64x64x27_uint16.raw";
    Volume ct = VolumeSeries::open(spec).load(0);
    s.push_back({"head CT 64x64x27 (real)", std::move(ct), TransferFunction::preset("ct-bone"), 4, 220, {0, 4095}});
  }
  const size_t first_edge = s.size();
  add_edge_scenes(s);
  for (size_t k = first_edge; k < s.size(); ++k) s[k].edge = true;
  return s;
}

inline std::vector<Camera> cameras(const Scene& sc, int pixels, std::mt19937& rng) {
  return test::hard_cameras(sc.volume, sc.cameras, pixels, rng);
}

// The voxel types a check that is not about the sampler covers: all in the
// full tier, uint8 and float32 (an integer and the float code path) in the fast one.
inline std::vector<VoxelType> types_for_tier() {
  if (full_tier()) return {};
  return {VoxelType::UInt8, VoxelType::Float32};
}

// Whether `sc` is of one of `types` (empty: every type).
inline bool of_types(const Scene& sc, const std::vector<VoxelType>& types) {
  return types.empty() || std::find(types.begin(), types.end(), sc.volume.type) != types.end();
}

inline std::vector<SkipConfig> bitwise_configs() {
  std::vector<SkipConfig> out;
  for (const SkipConfig& c : all_configs({24, 3})) {
    if (c.structure == Structure::Naive) continue;
    if (c.structure == Structure::KdTree && c.slab_search == SlabSearch::Scan) continue;  // same tree (test_kdtree)
    out.push_back(c);
  }
  return out;
}

// camera_limit 0: every camera of a scene (in the fast tier about 32 of
// them, tier_subset). With `preintegrated` every render
// (naive and skipping) blends pre-integrated segments, at `step_factor` times
// the default step (steps longer than the emptiness cells' half-voxel apron
// put the samples next to an interval's ends outside the empty cells'
// guarantee).
//
// `types` (empty: all) keeps the scenes of those voxel types: every type is a
// program of its own per structure (a PoCL build each), so a check that is
// about something else than the sampler (a work-group shape, a sample batch)
// covers an integer and the float type in the fast tier (types_for_tier).
inline void check_bitwise(SamplerKind sampler, int camera_limit, bool preintegrated = false, double step_factor = 1,
                          const std::vector<VoxelType>& types = {}) {
  std::mt19937 rng(31337);
  const int W = 21, H = 21;
  const std::vector<SkipConfig> configs = bitwise_configs();
  REQUIRE(configs.size() == 28);  // octree x2, kd x3 x2 layouts x2 depths x2 mixed-leaf modes, DDA, leap
  size_t dda_config = configs.size();
  for (size_t k = 0; k < configs.size(); ++k)
    if (configs[k].structure == Structure::Macrocell) dda_config = k;
  REQUIRE(dda_config < configs.size());
  uint64_t ideal_mismatches = 0, ideal_compared = 0;
  uint64_t renders = 0, differing = 0, frames_with_samples = 0, skipped_samples = 0;
  for (Scene& sc : scenes()) {
    if (!of_types(sc, types)) continue;
    RenderSettings st = scene_settings(sc, W, H);
    st.preintegrated = preintegrated;
    if (step_factor != 1) {
      st.opacity_unit = default_step(sc.volume.dims);
      st.step = st.opacity_unit * step_factor;
    }
    Renderer renderer(device(), sampler);
    renderer.upload(sc.volume);
    renderer.set_transfer_function(sc.tf);
    EmptySpaceSkipping structures(device(), sc.cell_size);
    structures.build_grid(sc.volume);
    structures.classify(sc.tf, st, renderer.sampler());
    // The buffer sampler's classification is exact and finds empty cells
    // here; the image sampler's guard band may not (it must stay bitwise).
    if (sc.edge && renderer.sampler() == SamplerKind::Buffer) {
      size_t occupied = 0;
      const auto occ = structures.grid().read_back().occupied;
      for (uint8_t o : occ) occupied += o;
      INFO(sc.name << ", " << sampler_name(renderer.sampler()) << " sampler");
      CHECK(occupied < occ.size());
    }
    std::vector<SkipView> views(configs.size());
    for (size_t k = 0; k < configs.size(); ++k) {
      structures.prepare(configs[k]);
      REQUIRE(structures.view(configs[k], views[k]));
    }
    std::vector<Camera> cams = cameras(sc, W, rng);
    if (camera_limit > 0 && int(cams.size()) > camera_limit) cams.resize(size_t(camera_limit));
    cams = test::tier_subset(cams, 32);  // the fast tier: a spread of every kind of hard camera
    for (size_t c = 0; c < cams.size(); ++c) {
      FrameStats naive_stats;
      const Image naive = renderer.render(cams[c], st, &naive_stats);
      CHECK(naive_stats.bound_hits == 0);
      frames_with_samples += naive_stats.samples > 0;
      std::vector<uint64_t> samples(configs.size());
      for (size_t k = 0; k < configs.size(); ++k) {
        FrameStats fs;
        const Image img = renderer.render(cams[c], st, &fs, &views[k]);
        samples[k] = fs.samples;
        ++renders;
        const bool same = std::memcmp(img.rgba.data(), naive.rgba.data(), img.rgba.size() * sizeof(float)) == 0;
        if (!same || fs.bound_hits != 0) {
          ++differing;
          float worst = 0;
          int pixels = 0;
          for (size_t i = 0; i < img.rgba.size(); i += 4) {
            float d = 0;
            for (int ch = 0; ch < 4; ++ch) d = std::max(d, std::fabs(img.rgba[i + ch] - naive.rgba[i + ch]));
            worst = std::max(worst, d);
            pixels += d != 0;
          }
          if (differing <= 10)
            FAIL_CHECK(sc.name << ", " << configs[k].label() << ", camera " << c << ": " << pixels
                               << " pixels differ (max " << worst << "), bound hits " << fs.bound_hits);
        }
        CHECK(fs.samples <= naive_stats.samples);
        skipped_samples += naive_stats.samples - std::min(naive_stats.samples, fs.samples);
      }
      // kd-trees whose MIXED leaves are walked take exactly the cell-exact
      // DDA's samples (the benchmark's ideal count).
      for (size_t k = 0; k < configs.size(); ++k) {
        if (configs[k].mixed_leaves != MixedLeaves::Dda) continue;
        ++ideal_compared;
        if (samples[k] != samples[dda_config] && ++ideal_mismatches <= 5)
          FAIL_CHECK(sc.name << ", " << configs[k].label() << ", camera " << c << ": " << samples[k]
                             << " samples, the DDA " << samples[dda_config]);
      }
    }
  }
  CHECK(ideal_compared > 0);
  CHECK(ideal_mismatches == 0);
  std::printf("test_skip: %s sampler%s, step x%g: %llu skipping renders, %llu differ from naive; %llu lattice samples "
              "skipped\n",
              sampler_name(sampler), preintegrated ? ", pre-integrated" : "", step_factor, (unsigned long long)renders,
              (unsigned long long)differing,
              (unsigned long long)skipped_samples);
  CHECK(differing == 0);
  CHECK(frames_with_samples > 0);
  CHECK(skipped_samples > 0);  // the structures really skip
}

}  // namespace tvray::test
