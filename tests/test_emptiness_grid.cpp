// The device emptiness grid (thesis 4.1) against the host reference:
// cell min/max with apron for every voxel type, occupancy under several
// transfer functions and mappings, summed-table box counts against brute
// force, and re-classification without a rescan.
#include <catch2/catch.hpp>

#include <cmath>
#include <cstdio>
#include <limits>
#include <random>

#include "device_test_util.hpp"
#include "kernels/tvray_emptiness.h"
#include "render_test_util.hpp"
#include "tvray/render/renderer.hpp"
#include "tvray/skip/classification.hpp"
#include "tvray/skip/emptiness_grid.hpp"

using namespace tvray;

namespace {

const double kNaN = std::numeric_limits<double>::quiet_NaN();

// Random voxels of `type`; float volumes get NaN voxels, a NaN block (whole
// cells of only NaN at small cell sizes) and one +Inf.
Volume random_volume(Dims d, VoxelType type, std::mt19937& rng) {
  std::uniform_real_distribution<double> u(0.0, 1.0);
  switch (type) {
    case VoxelType::UInt8:
      return test::make_volume<uint8_t>(d, type, [&](double, double, double) { return std::floor(u(rng) * 256); });
    case VoxelType::UInt16:
      return test::make_volume<uint16_t>(d, type, [&](double, double, double) { return std::floor(u(rng) * 65536); });
    case VoxelType::Int16:
      return test::make_volume<int16_t>(d, type,
                                        [&](double, double, double) { return std::floor(u(rng) * 65536) - 32768; });
    default: {
      Volume v = test::make_volume<float>(d, type, [&](double x, double y, double z) {
        if (std::fabs(x - 0.5) < 0.25 && std::fabs(y - 0.5) < 0.3 && std::fabs(z - 0.5) < 0.2) return kNaN;
        return u(rng) < 0.1 ? kNaN : (u(rng) - 0.5) * 1e3;
      });
      reinterpret_cast<float*>(v.bytes.data())[d.count() / 3] = std::numeric_limits<float>::infinity();
      return v;
    }
  }
}

// Smooth field so that cells differ: distance from a point, scaled to 0..255.
Volume smooth_u8(Dims d) {
  return test::make_volume<uint8_t>(d, VoxelType::UInt8, [](double x, double y, double z) {
    const double r = std::sqrt((x - 0.3) * (x - 0.3) + (y - 0.6) * (y - 0.6) + (z - 0.45) * (z - 0.45));
    return std::floor(std::fmin(255.0, r * 280.0));
  });
}

// Alpha > 0 in [0, 300) and [700, N), 0 in the gap (boundaries away from the
// entries 341/682 where 85/255 and 170/255 round differently in float).
TransferFunction gap_tf() {
  TransferFunction tf = test::ramp_tf(1.0f);
  for (int i = 0; i < TransferFunction::kTableSize; ++i) tf.table[size_t(i)][3] = (i < 300 || i >= 700) ? 0.5f : 0.0f;
  return tf;
}

TransferFunction spike_tf(int entry) {
  TransferFunction tf = test::constant_tf(1, 1, 1, 0);
  tf.table[size_t(entry)][3] = 0.25f;
  return tf;
}

// The shared rule (tvray_cell_occupied) run on the host: the occupancy
// classify_cells must reproduce for any mapping.
std::vector<uint8_t> reference_occupancy(const CellGrid& g, const TransferFunction& tf, const EmptinessMapping& m) {
  return occupied_cells(g, tf, m);
}

size_t count_ones(const std::vector<uint8_t>& v) {
  size_t n = 0;
  for (uint8_t o : v) n += o;
  return n;
}

RenderSettings settings_for(ValueRange range, double tf_offset = 0, double tf_scale = 1, double density = 1) {
  RenderSettings s;
  s.range = range;
  s.tf_offset = tf_offset;
  s.tf_scale = tf_scale;
  s.density = density;
  return s;
}

}  // namespace

TEST_CASE("device cell min/max equals the host cell_min_max exactly", "[emptiness_grid]") {
  std::mt19937 rng(11);
  for (VoxelType type : {VoxelType::UInt8, VoxelType::UInt16, VoxelType::Int16, VoxelType::Float32}) {
    for (Dims d : {Dims{17, 9, 30}, Dims{8, 8, 8}, Dims{20, 1, 13}, Dims{1, 1, 5}}) {
      const Volume v = random_volume(d, type, rng);
      for (int cs : {1, 3, 8}) {
        EmptinessGrid grid(device(), cs);
        grid.build(v);
        const CellGrid want = cell_min_max(v, cs);
        const auto got = grid.read_back();
        INFO("type " << int(type) << " dims " << to_string(d) << " cell size " << cs);
        REQUIRE(grid.cells() == want.cells);
        REQUIRE(got.min.size() == want.min.size());
        CHECK(got.occupied.empty());
        size_t mismatches = 0, nan_only = 0;
        for (size_t c = 0; c < want.min.size(); ++c) {
          mismatches += !(got.min[c] == want.min[c] && got.max[c] == want.max[c]);
          nan_only += want.min[c] > want.max[c];
        }
        CHECK(mismatches == 0);
        if (type == VoxelType::Float32 && cs == 1 && d == Dims{17, 9, 30}) CHECK(nan_only > 0);
      }
    }
  }
}

TEST_CASE("device occupancy equals the host occupied_cells", "[emptiness_grid]") {
  const Volume v = smooth_u8({40, 33, 27});
  const ValueRange range{0, 255};
  for (int cs : {3, 8}) {
    EmptinessGrid grid(device(), cs);
    grid.build(v);
    const CellGrid g = cell_min_max(v, cs);
    struct Case {
      const char* name;
      TransferFunction tf;
    };
    for (const Case& c : {Case{"ramp", test::ramp_tf(0.8f)}, Case{"gap", gap_tf()},
                          Case{"transparent", test::constant_tf(1, 1, 1, 0)}, Case{"spike", spike_tf(500)},
                          Case{"opaque", test::constant_tf(1, 1, 1, 1)}}) {
      INFO("tf " << c.name << " cell size " << cs);
      grid.classify(c.tf, settings_for(range));
      const auto got = grid.read_back();
      const auto want = occupied_cells(g, c.tf, range);
      REQUIRE(got.occupied.size() == want.size());
      CHECK(got.occupied == want);
      const std::string name = c.name;
      if (name == "transparent") CHECK(count_ones(want) == 0);
      if (name == "opaque") CHECK(count_ones(want) == want.size());
      if (name == "gap" || name == "spike") {
        CHECK(count_ones(want) > 0);  // the test TFs really split the grid
        CHECK(count_ones(want) < want.size());
      }
      CHECK(got.summed.back() == count_ones(want));
    }
  }
}

TEST_CASE("device occupancy under tf_offset, tf_scale and density", "[emptiness_grid]") {
  std::mt19937 rng(5);
  const Volume u8 = smooth_u8({33, 20, 17});
  const Volume f32 = random_volume({19, 14, 11}, VoxelType::Float32, rng);
  for (const Volume* v : {&u8, &f32}) {
    const ValueRange range = v->type == VoxelType::UInt8 ? ValueRange{0, 255} : ValueRange{-500, 500};
    EmptinessGrid grid(device(), 3);
    grid.build(*v);
    const CellGrid g = cell_min_max(*v, 3);
    for (const TransferFunction& tf : {gap_tf(), spike_tf(200), test::ramp_tf(1.0f)}) {
      for (auto [off, scale] : {std::pair<double, double>{0.2, 1.7}, {-0.1, 0.6}, {0.9, -1.3}, {0.5, -0.4}, {0.0, 0.0}}) {
        for (double density : {1.0, 0.3}) {
          INFO("type " << int(v->type) << " tf " << tf.name << " offset " << off << " scale " << scale);
          const RenderSettings s = settings_for(range, off, scale, density);
          grid.classify(tf, s);
          const auto want = reference_occupancy(g, tf, EmptinessMapping::from_settings(s, v->type));
          CHECK(grid.read_back().occupied == want);
        }
      }
    }
    // Density 0: nothing can be visible whatever the TF.
    grid.classify(test::constant_tf(1, 1, 1, 1), settings_for(range, 0, 1, 0.0));
    const auto got = grid.read_back();
    CHECK(count_ones(got.occupied) == 0);
    CHECK(got.summed.back() == 0);
  }
}

TEST_CASE("summed-table box counts equal brute force", "[emptiness_grid]") {
  std::mt19937 rng(3);
  const Volume v = random_volume({61, 37, 45}, VoxelType::UInt8, rng);
  EmptinessGrid grid(device(), 1);  // cell size 1: random occupancy, 61x37x45 cells
  grid.build(v);
  grid.classify(spike_tf(1000), settings_for({0, 255}));  // only values near 249..255 visible
  const auto h = grid.read_back();
  const Dims cd = grid.cells();
  const tvray_cell3 d = tvray_make_cell3(int(cd.x), int(cd.y), int(cd.z));
  const size_t ones = count_ones(h.occupied);
  REQUIRE(ones > 0);
  REQUIRE(ones < h.occupied.size());
  auto brute = [&](tvray_cell3 a, tvray_cell3 b) {
    uint32_t n = 0;
    for (int z = std::max(a.z, 0); z < std::min(b.z, d.z); ++z)
      for (int y = std::max(a.y, 0); y < std::min(b.y, d.y); ++y)
        for (int x = std::max(a.x, 0); x < std::min(b.x, d.x); ++x)
          n += h.occupied[(size_t(z) * cd.y + y) * cd.x + x];
    return n;
  };
  CHECK(tvray_count_occupied(h.summed.data(), d, tvray_make_cell3(0, 0, 0), d) == ones);
  // Every entry is the inclusive count of [0, c].
  size_t bad = 0;
  for (int z = 0; z < d.z; z += 4)
    for (int y = 0; y < d.y; ++y)
      for (int x = 0; x < d.x; ++x)
        bad += h.summed[(size_t(z) * cd.y + y) * cd.x + x] !=
               brute(tvray_make_cell3(0, 0, 0), tvray_make_cell3(x + 1, y + 1, z + 1));
  CHECK(bad == 0);
  std::uniform_int_distribution<int> px(-2, d.x + 2), py(-2, d.y + 2), pz(-2, d.z + 2);
  for (int i = 0; i < 2000; ++i) {
    tvray_cell3 a = tvray_make_cell3(px(rng), py(rng), pz(rng)), b = tvray_make_cell3(px(rng), py(rng), pz(rng));
    if (i % 4 != 0) {  // mostly proper boxes; every fourth may be empty or inverted
      if (a.x > b.x) std::swap(a.x, b.x);
      if (a.y > b.y) std::swap(a.y, b.y);
      if (a.z > b.z) std::swap(a.z, b.z);
    }
    INFO("box [" << a.x << "," << a.y << "," << a.z << ") .. [" << b.x << "," << b.y << "," << b.z << ")");
    REQUIRE(tvray_count_occupied(h.summed.data(), d, a, b) == brute(a, b));
  }
}

TEST_CASE("a TF change re-classifies without rescanning", "[emptiness_grid]") {
  const Volume v = smooth_u8({48, 40, 36});
  const ValueRange range{0, 255};
  EmptinessGrid grid(device(), 8);
  grid.build(v);
  const CellGrid g = cell_min_max(v, 8);
  const auto scans = [] { return device().launch_times().at("compute_cell_minmax").second; };
  const int scans_before = scans();
  grid.classify(spike_tf(100), settings_for(range));
  const auto first = grid.read_back();
  CHECK(first.occupied == occupied_cells(g, spike_tf(100), range));
  grid.classify(spike_tf(900), settings_for(range));
  const auto second = grid.read_back();
  CHECK(second.occupied == occupied_cells(g, spike_tf(900), range));
  CHECK(first.occupied != second.occupied);
  CHECK(second.min == first.min);
  CHECK(scans() == scans_before);
  CHECK(device().launch_times().at("classify_cells").second >= 2);
}

// At a size the small cases do not reach; phase times are the bench's (tvray bench, build_phases).
TEST_CASE("emptiness grid of a 256^3 uint8 volume, cell size 8, equals the host's", "[emptiness_grid]") {
  const Dims d{256, 256, 256};
  Volume v = test::make_volume<uint8_t>(d, VoxelType::UInt8, [](double x, double y, double z) {
    const double r = std::sqrt((x - 0.5) * (x - 0.5) + (y - 0.5) * (y - 0.5) + (z - 0.5) * (z - 0.5));
    return std::floor(std::fmin(255.0, r * 400.0));
  });
  EmptinessGrid grid(device(), 8);
  grid.build(v);
  grid.classify(gap_tf(), settings_for({0, 255}));
  const CellGrid g = cell_min_max(v, 8);
  const auto h = grid.read_back();
  CHECK(h.min == g.min);
  CHECK(h.max == g.max);
  CHECK(h.occupied == occupied_cells(g, gap_tf(), ValueRange{0, 255}));
}

TEST_CASE("cells of only the series' minimum are empty under a ramp from it, on the device", "[emptiness_grid]") {
  // The case that made every skipper take the naive renderer's samples: a
  // background of exactly the minimum and a TF whose opacity is 0 there and
  // rises from the next value on. A cell is empty iff all its voxels (apron
  // included) are the minimum; the grid must find exactly those.
  const TransferFunction ramp = TransferFunction::preset("grayscale");
  auto field = [](double x, double y, double z) {
    const double r = std::sqrt((x - 0.35) * (x - 0.35) + (y - 0.5) * (y - 0.5) + (z - 0.6) * (z - 0.6));
    return r < 0.3 ? std::floor(200 * (0.3 - r) / 0.3) + 1 : 0.0;
  };
  struct Case {
    Volume volume;
    ValueRange range;
    double background;
  };
  std::vector<Case> cases;
  cases.push_back({test::make_volume<uint8_t>(Dims{61, 47, 40}, VoxelType::UInt8, field), {0, 255}, 0});
  cases.push_back({test::make_volume<uint8_t>(Dims{61, 47, 40}, VoxelType::UInt8,
                                              [&](double x, double y, double z) { return 37 + field(x, y, z) / 4; }),
                   {37, 200}, 37});
  cases.push_back({test::make_volume<int16_t>(Dims{61, 47, 40}, VoxelType::Int16,
                                              [&](double x, double y, double z) { return -1024 + 9 * field(x, y, z); }),
                   {-1024, 3071}, -1024});
  for (const Case& c : cases) {
    EmptinessGrid grid(device(), 8);
    grid.build(c.volume);
    grid.classify(ramp, settings_for(c.range));
    const auto h = grid.read_back();
    const CellGrid g = cell_min_max(c.volume, 8);
    size_t truly_empty = 0, empty = 0, wrong = 0;
    for (size_t k = 0; k < g.max.size(); ++k) {
      const bool only_background = g.max[k] == float(c.background);
      truly_empty += only_background;
      empty += !h.occupied[k];
      wrong += only_background == bool(h.occupied[k]);
    }
    INFO("type " << int(c.volume.type) << " background " << c.background);
    CHECK(wrong == 0);
    CHECK(empty == truly_empty);
    CHECK(truly_empty > g.max.size() / 2);
  }
}

namespace {

// The host's sample mask (Renderer::sample_mask): per voxel of the padded
// layout (a border one voxel wide repeating the edge), the shared rule
// (tvray_cell_occupied, via occupied_cells) over the 8 voxels of the stencil
// it starts; 1 where it starts none (the far border).
std::vector<uint8_t> reference_sample_mask(const Volume& v, const TransferFunction& tf, const RenderSettings& s) {
  const Dims d = v.dims;
  const Dims p{d.x + 2, d.y + 2, d.z + 2};
  const auto padded = [&](uint32_t x, uint32_t y, uint32_t z) {
    const auto src = [](uint32_t c, uint32_t n) { return c == 0 ? 0u : (c > n ? n - 1 : c - 1); };
    return float(v.value(src(x, d.x), src(y, d.y), src(z, d.z)));
  };
  CellGrid g;
  g.cells = p;
  g.cell_size = 1;
  g.type = v.type;
  g.min.assign(p.count(), std::numeric_limits<float>::infinity());
  g.max.assign(p.count(), -std::numeric_limits<float>::infinity());
  std::vector<uint8_t> starts(p.count(), 0);
  for (uint32_t z = 0; z + 1 < p.z; ++z)
    for (uint32_t y = 0; y + 1 < p.y; ++y)
      for (uint32_t x = 0; x + 1 < p.x; ++x) {
        const size_t i = (size_t(z) * p.y + y) * p.x + x;
        starts[i] = 1;
        for (int k = 0; k < 8; ++k) {
          const float f = padded(x + (k & 1), y + ((k >> 1) & 1), z + ((k >> 2) & 1));
          g.min[i] = std::fmin(g.min[i], f);
          g.max[i] = std::fmax(g.max[i], f);
        }
      }
  std::vector<uint8_t> mask = occupied_cells(g, tf, EmptinessMapping::from_settings(s, v.type));
  for (size_t i = 0; i < mask.size(); ++i)
    if (!starts[i]) mask[i] = 1;
  return mask;
}

}  // namespace

TEST_CASE("the sample mask classifies every stencil as the shared rule does", "[emptiness_grid][sample_mask]") {
  std::mt19937 rng(11);
  struct Case {
    const char* name;
    TransferFunction tf;
  };
  for (VoxelType type : {VoxelType::UInt8, VoxelType::UInt16, VoxelType::Int16}) {
    const Volume v = type == VoxelType::UInt8 ? smooth_u8({21, 14, 9}) : random_volume({13, 10, 7}, type, rng);
    const ValueRange range = type == VoxelType::UInt8    ? ValueRange{0, 255}
                             : type == VoxelType::UInt16 ? ValueRange{0, 65535}
                                                         : ValueRange{-32768, 32767};
    Renderer renderer(device(), SamplerKind::Buffer);
    renderer.upload(v);
    if (!device().is_cpu()) {  // GPUs read no mask (their compositing loop is the scalar one)
      renderer.set_transfer_function(gap_tf());
      CHECK(renderer.sample_mask(settings_for(range)).empty());
      continue;
    }
    for (const Case& c : {Case{"ramp", test::ramp_tf(0.8f)}, Case{"gap", gap_tf()},
                          Case{"transparent", test::constant_tf(1, 1, 1, 0)}, Case{"spike", spike_tf(500)},
                          Case{"opaque", test::constant_tf(1, 1, 1, 1)}}) {
      renderer.set_transfer_function(c.tf);
      for (const RenderSettings& s : {settings_for(range), settings_for(range, 0.1, 0.7), settings_for(range, 0, 1, 0)}) {
        INFO(voxel_type_name(type) << " tf " << c.name << " offset " << s.tf_offset << " scale " << s.tf_scale
                                   << " density " << s.density);
        const std::vector<uint8_t> got = renderer.sample_mask(s);
        REQUIRE(got.size() == size_t(v.dims.x + 2) * (v.dims.y + 2) * (v.dims.z + 2));  // CPUs: padded, read
        const std::vector<uint8_t> want = reference_sample_mask(v, c.tf, s);
        CHECK(got == want);
        const std::string name = c.name;
        if (name == "gap" && s.density > 0 && type == VoxelType::UInt8) {
          size_t clear = 0;
          for (uint8_t m : want) clear += !m;
          CHECK(clear > 0);  // the smooth field's gap really clears stencils
          CHECK(clear < want.size());
        }
      }
    }
  }
}
