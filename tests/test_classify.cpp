// Exact transfer-function classification (kernels/tvray_classify.h): a table
// entry counts for a value range only if the renderer's own lookup gives it a
// non-zero weight for some value in the range. Checked against the lookup
// itself (tvray::f32, the device's float arithmetic), over every value of 8-
// and 16-bit data, with and without transfer offset and scale (thesis 5.4).
#include <catch2/catch.hpp>

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <functional>
#include <random>
#include <string>
#include <vector>

#include "host/base/kernel_math.hpp"
#include "tvray/base/transfer_function.hpp"
#include "tvray/skip/classification.hpp"

using namespace tvray;

namespace {

constexpr int kN = TransferFunction::kTableSize;

// The entries to which tvray_tf_lookup gives a non-zero weight at u, read off
// the lookup itself: with a table whose alpha is 1 at entry j alone, the
// looked-up alpha is j's weight. Entries outside [floor(x) - 2, floor(x) + 2]
// are checked together (alpha 1 on all of them must look up to 0).
struct EntrySet {
  int lo = 1, hi = 0;  // empty when lo > hi
  void add(int j) {
    if (lo > hi) {
      lo = hi = j;
    } else {
      lo = std::min(lo, j);
      hi = std::max(hi, j);
    }
  }
  void add(const EntrySet& o) {
    if (o.lo > o.hi) return;
    add(o.lo);
    add(o.hi);
  }
};

class WeightProbe {
 public:
  explicit WeightProbe(int n) : n_(n), table_(size_t(n) * 4, 0.0f) {}
  EntrySet weighted(float u) {
    const float x = std::fmin(std::fmax(u, 0.0f), 1.0f) * float(n_ - 1);
    const int c = int(std::floor(x)), a = std::max(0, c - 2), b = std::min(n_ - 1, c + 2);
    EntrySet s;
    for (int j = a; j <= b; ++j) {
      set_alpha(j, 1.0f);
      if (f32::tvray_tf_lookup(table_.data(), n_, u).a > 0.0f) s.add(j);
      set_alpha(j, 0.0f);
    }
    for (int j = 0; j < n_; ++j) set_alpha(j, j < a || j > b ? 1.0f : 0.0f);
    const float outside = f32::tvray_tf_lookup(table_.data(), n_, u).a;
    for (int j = 0; j < n_; ++j) set_alpha(j, 0.0f);
    REQUIRE(outside == 0.0f);
    return s;
  }

 private:
  void set_alpha(int j, float a) { table_[size_t(j) * 4 + 3] = a; }
  int n_;
  std::vector<float> table_;
};

EntrySet rule(float u0, float u1, int n) {
  EntrySet s;
  f32::tvray_tf_entry_range(u0, u1, n, &s.lo, &s.hi);
  return s;
}

TransferFunction alpha_tf(const std::string& name, const std::function<float(int)>& alpha) {
  TransferFunction tf;
  tf.name = name;
  tf.table.resize(kN);
  for (int i = 0; i < kN; ++i) tf.table[size_t(i)] = {0.5f, 0.5f, 0.5f, alpha(i)};
  return tf;
}

// Ramps, steps and spikes at the first, last and interior entries.
std::vector<TransferFunction> edge_tfs() {
  const int mid = 437, last = kN - 1;
  std::vector<TransferFunction> out;
  for (int j : {0, mid, last - 1})
    out.push_back(alpha_tf("ramp up from " + std::to_string(j),
                           [=](int i) { return i <= j ? 0.0f : float(i - j) / float(last - j); }));
  for (int j : {1, mid, last})
    out.push_back(alpha_tf("ramp down to " + std::to_string(j),
                           [=](int i) { return i >= j ? 0.0f : float(j - i) / float(j); }));
  for (int j : {1, mid, last}) out.push_back(alpha_tf("step up at " + std::to_string(j), [=](int i) { return i >= j ? 0.7f : 0.0f; }));
  for (int j : {0, mid, last - 1})
    out.push_back(alpha_tf("step down after " + std::to_string(j), [=](int i) { return i <= j ? 0.7f : 0.0f; }));
  for (int j : {0, mid, last}) out.push_back(alpha_tf("spike at " + std::to_string(j), [=](int i) { return i == j ? 1.0f : 0.0f; }));
  return out;
}

// A sample's visibility as the renderer decides it: the lookup's alpha.
bool visible(const TransferFunction& tf, const EmptinessMapping& m, float sample) {
  const float u = f32::tvray_tf_coord(sample, m.value_origin, m.value_to_tf);
  return f32::tvray_tf_lookup(tf.table.front().data(), int(tf.table.size()), u).a > 0.0f;
}

bool classified(const TransferFunction& tf, const std::vector<int32_t>& next, const EmptinessMapping& m, float mn,
                float mx) {
  return f32::tvray_cell_occupied(mn, mx, next.data(), int(tf.table.size()), m.value_origin, m.value_to_tf,
                                  m.spread_guard, m.value_guard, m.value_floor, m.density) != 0;
}

}  // namespace

TEST_CASE("the entry rule gives exactly the entries the lookup weights", "[classify]") {
  std::mt19937 rng(2024);
  for (int n : {kN, 2, 7}) {
    WeightProbe probe(n);
    std::vector<float> us;
    for (int i = 0; i < n; ++i) {  // exact table positions and their float neighbours
      const float u = float(i) / float(n - 1);
      us.insert(us.end(), {u, std::nextafter(u, -1.0f), std::nextafter(u, 2.0f)});
    }
    std::uniform_real_distribution<float> wide(-0.1f, 1.1f);
    for (int k = 0; k < 2000; ++k) us.push_back(wide(rng));
    us.insert(us.end(), {-3.0f, 0.0f, -0.0f, 1.0f, 4.0f});
    for (float u : us) {
      INFO("n " << n << " u " << u);
      const EntrySet want = probe.weighted(u), got = rule(u, u, n);
      REQUIRE(want.lo <= want.hi);
      REQUIRE(got.lo == want.lo);
      REQUIRE(got.hi == want.hi);
    }
    // Ranges: the union over the range, sampled at every float position the
    // ends allow plus a dense sweep (the rule's ends must be reached).
    std::uniform_real_distribution<float> unit(0.0f, 1.0f);
    for (int k = 0; k < 400; ++k) {
      float u0 = us[size_t(rng() % us.size())], u1 = k % 2 ? u0 + 0.01f * unit(rng) : us[size_t(rng() % us.size())];
      if (u0 > u1) std::swap(u0, u1);
      EntrySet want = probe.weighted(u0);
      want.add(probe.weighted(u1));
      const int steps = 4 * n + 16;
      for (int s = 1; s < steps; ++s) want.add(probe.weighted(u0 + (u1 - u0) * float(s) / float(steps)));
      INFO("n " << n << " u0 " << u0 << " u1 " << u1);
      const EntrySet got = rule(u0, u1, n), swapped = rule(u1, u0, n);
      CHECK(got.lo == want.lo);
      CHECK(got.hi == want.hi);
      CHECK((swapped.lo == got.lo && swapped.hi == got.hi));
    }
  }
  // An exact table position weights its own entry only: the case that made
  // every cell of zeros occupied under a ramp from 0.
  CHECK(rule(0.0f, 0.0f, kN).hi == 0);
  CHECK(rule(0.5f, 1.0f, 3).lo == 1);
  CHECK(rule(0.5f, 1.0f, 3).hi == 2);
  const EntrySet nan = rule(std::nanf(""), 0.5f, kN);
  CHECK((nan.lo == 0 && nan.hi == kN - 1));
}

TEST_CASE("every 8- and 16-bit value and value range classifies exactly", "[classify]") {
  const std::vector<TransferFunction> tfs = edge_tfs();
  struct Case {
    VoxelType type;
    int max_value;
    ValueRange range;
    double tf_offset, tf_scale;
    int sub;  // samples per unit interval between neighbouring values
  };
  const std::vector<Case> cases = {
      {VoxelType::UInt8, 255, {0, 255}, 0, 1, 64},      {VoxelType::UInt8, 255, {0, 255}, 0.2, 1.7, 64},
      {VoxelType::UInt8, 255, {0, 255}, 0.9, -1.3, 64}, {VoxelType::UInt8, 255, {37, 200}, 0, 1, 64},
      {VoxelType::UInt8, 255, {0, 1023}, -0.1, 0.6, 64}, {VoxelType::UInt16, 65535, {0, 65535}, 0, 1, 4},
      {VoxelType::UInt16, 65535, {1000, 60000}, 0.25, 2.0, 4}, {VoxelType::UInt16, 65535, {0, 4095}, 0, 1, 4},
  };
  std::mt19937 rng(99);
  for (const Case& c : cases) {
    RenderSettings st;
    st.range = c.range;
    st.tf_offset = c.tf_offset;
    st.tf_scale = c.tf_scale;
    const EmptinessMapping m = EmptinessMapping::from_settings(st, c.type);
    REQUIRE(m.spread_guard == 0.0f);  // integer voxels on the buffer sampler: no guard band
    REQUIRE(m.value_guard == 0.0f);
    for (const TransferFunction& tf : tfs) {
      const std::vector<int32_t> next = next_visible_entries(tf);
      // visible_unit[v]: some sample in [v, v + 1] is visible; single[v]: v itself.
      std::vector<uint8_t> single(size_t(c.max_value) + 1), unit(size_t(c.max_value));
      size_t mismatches = 0;
      for (int v = 0; v <= c.max_value; ++v) {
        single[size_t(v)] = visible(tf, m, float(v));
        mismatches += classified(tf, next, m, float(v), float(v)) != bool(single[size_t(v)]);
      }
      for (int v = 0; v < c.max_value; ++v) {
        bool any = single[size_t(v)] || single[size_t(v) + 1];
        for (int s = 1; s < c.sub && !any; ++s) any = visible(tf, m, float(v) + float(s) / float(c.sub));
        unit[size_t(v)] = any;
        mismatches += classified(tf, next, m, float(v), float(v + 1)) != any;
      }
      // Wider ranges: visible iff one of their unit intervals is (prefix counts).
      std::vector<uint32_t> prefix(unit.size() + 1, 0);
      for (size_t v = 0; v < unit.size(); ++v) prefix[v + 1] = prefix[v] + unit[v];
      std::uniform_int_distribution<int> value(0, c.max_value);
      const int pairs = c.max_value <= 255 ? 0 : 20000;
      auto check_pair = [&](int a, int b) {
        if (a > b) std::swap(a, b);
        const bool want = a == b ? bool(single[size_t(a)]) : prefix[size_t(b)] > prefix[size_t(a)];
        mismatches += classified(tf, next, m, float(a), float(b)) != want;
      };
      if (pairs == 0) {
        for (int a = 0; a <= c.max_value; ++a)
          for (int b = a; b <= c.max_value; ++b) check_pair(a, b);
      } else {
        for (int k = 0; k < pairs; ++k) {
          const int a = value(rng);
          check_pair(a, std::min(c.max_value, a + int(rng() % 600)));
        }
      }
      INFO("type " << int(c.type) << " range [" << c.range.lo << ", " << c.range.hi << "] tf offset " << c.tf_offset
                   << " scale " << c.tf_scale << ", " << tf.name);
      CHECK(mismatches == 0);
    }
  }
}

TEST_CASE("a cell of the series' minimum is empty under a ramp from the minimum", "[classify]") {
  const TransferFunction ramp = TransferFunction::preset("grayscale");
  REQUIRE(ramp.table.front()[3] == 0.0f);
  REQUIRE(ramp.table[1][3] > 0.0f);
  const std::vector<int32_t> next = next_visible_entries(ramp);
  struct Case {
    VoxelType type;
    ValueRange range;
  };
  for (const Case& c : {Case{VoxelType::UInt8, {0, 255}}, Case{VoxelType::UInt8, {37, 200}},
                        Case{VoxelType::Int16, {-1024, 3071}}, Case{VoxelType::Int16, {-1000, 2000}},
                        Case{VoxelType::UInt16, {0, 4095}}, Case{VoxelType::Float32, {-0.3, 1.7}}}) {
    RenderSettings st;
    st.range = c.range;
    const EmptinessMapping m = EmptinessMapping::from_settings(st, c.type);
    const float lo = float(c.range.lo);
    INFO("type " << int(c.type) << " minimum " << lo);
    CHECK_FALSE(classified(ramp, next, m, lo, lo));
    const float above = lo + (c.type == VoxelType::Float32 ? 1e-3f : 1.0f);
    CHECK(classified(ramp, next, m, lo, above));  // anything above it can show
    // With a transfer offset the ramp starts elsewhere: the minimum's cell is
    // then empty only if it maps to or below the table's start.
    st.tf_offset = -0.25;
    CHECK(classified(ramp, next, EmptinessMapping::from_settings(st, c.type), lo, lo));
  }
}

TEST_CASE("guard bands: float voxels and the image sampler stay conservative", "[classify]") {
  const TransferFunction ramp = TransferFunction::preset("grayscale");
  const std::vector<int32_t> next = next_visible_entries(ramp);
  RenderSettings st;
  st.range = {0, 255};
  const EmptinessMapping image = EmptinessMapping::from_settings(st, VoxelType::UInt8, SamplerKind::Image);
  CHECK(image.value_guard > 0.0f);
  CHECK_FALSE(classified(ramp, next, image, 0.0f, 0.0f));  // zeros read as exactly 0 on any sampler
  // A step whose edge is an exact table position: the buffer sampler keeps
  // the edge exact, the image sampler's guard reaches past it.
  st.range = {0, 1023};
  const EmptinessMapping buffer = EmptinessMapping::from_settings(st, VoxelType::UInt16);
  auto position = [&](int v) { return f32::tvray_tf_coord(float(v), buffer.value_origin, buffer.value_to_tf) * float(kN - 1); };
  int edge = -1;
  for (int v = 300; v < 400 && edge < 0; ++v)
    if (position(v) == float(v)) edge = v;
  REQUIRE(edge > 0);
  const TransferFunction step = alpha_tf("step", [&](int i) { return i > edge ? 0.5f : 0.0f; });
  const std::vector<int32_t> step_next = next_visible_entries(step);
  CHECK_FALSE(classified(step, step_next, buffer, 0.0f, float(edge)));
  CHECK(classified(step, step_next, EmptinessMapping::from_settings(st, VoxelType::UInt16, SamplerKind::Image), 0.0f,
                   float(edge)));
  // Float voxels: a cell of one value interpolates exactly, a spread cell is
  // widened.
  const EmptinessMapping f = EmptinessMapping::from_settings(st, VoxelType::Float32);
  CHECK_FALSE(classified(step, step_next, f, float(edge), float(edge)));
  CHECK(classified(step, step_next, f, 0.0f, float(edge)));
  // snorm images clamp -32768 to -32767: the floor lifts the cell's range.
  const EmptinessMapping snorm = EmptinessMapping::from_settings(st, VoxelType::Int16, SamplerKind::Image);
  CHECK(snorm.value_floor == -32767.0f);
  CHECK_THROWS(EmptinessMapping::from_settings(st, VoxelType::UInt8, SamplerKind::Auto));
}
