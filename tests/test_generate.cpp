// The generated data sets: the host "blobs" series (deterministic, mostly
// empty space at the start, blobs that grow and move) and the device data
// sets of kernels/generate.cl modelled on the thesis's four (lambda2,
// supernova, rayleigh-taylor, flower) plus small analytic volumes, checked at
// small sizes for determinism, sidecars, round trips and the behaviour each
// data set exists for (emptiness trends, connectivity, a detached droplet).
#include <catch2/catch.hpp>

#include <algorithm>
#include <array>
#include <chrono>
#include <cmath>
#include <cstdint>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <functional>
#include <string>
#include <vector>

#include <nlohmann/json.hpp>

#include "device_test_util.hpp"
#include "tvray/base/error.hpp"
#include "tvray/base/transfer_function.hpp"
#include "tvray/skip/classification.hpp"
#include "tvray/tools/generate.hpp"

namespace {

// Fraction of 8x8x8 bricks (partial ones at the border included) whose voxels are all zero.
double empty_brick_fraction(const tvray::Volume& v) {
  const uint32_t b = 8;
  uint32_t bx = (v.dims.x + b - 1) / b, by = (v.dims.y + b - 1) / b, bz = (v.dims.z + b - 1) / b;
  std::vector<uint8_t> occupied(size_t(bx) * by * bz, 0);
  for (uint32_t z = 0; z < v.dims.z; ++z)
    for (uint32_t y = 0; y < v.dims.y; ++y)
      for (uint32_t x = 0; x < v.dims.x; ++x)
        if (v.bytes[(size_t(z) * v.dims.y + y) * v.dims.x + x] != 0)
          occupied[(size_t(z / b) * by + y / b) * bx + x / b] = 1;
  size_t empty = 0;
  for (uint8_t o : occupied) empty += o == 0;
  return double(empty) / double(occupied.size());
}

std::array<double, 3> centre_of_mass(const tvray::Volume& v) {
  double sx = 0, sy = 0, sz = 0, total = 0;
  for (uint32_t z = 0; z < v.dims.z; ++z)
    for (uint32_t y = 0; y < v.dims.y; ++y)
      for (uint32_t x = 0; x < v.dims.x; ++x) {
        double w = v.bytes[(size_t(z) * v.dims.y + y) * v.dims.x + x];
        sx += w * x;
        sy += w * y;
        sz += w * z;
        total += w;
      }
  REQUIRE(total > 0);
  return {sx / total, sy / total, sz / total};
}

uint64_t nonzero_count(const tvray::Volume& v) {
  uint64_t n = 0;
  for (uint8_t b : v.bytes) n += b != 0;
  return n;
}

}  // namespace

TEST_CASE("generated blobs: volume layout and source", "[generate]") {
  tvray::BlobsParams p;
  p.dims = {40, 32, 24};
  tvray::Volume v = tvray::generate_blobs_step(p, 3);
  CHECK(v.dims == p.dims);
  CHECK(v.type == tvray::VoxelType::UInt8);
  CHECK(v.bytes.size() == size_t(40) * 32 * 24);
  CHECK(v.spacing == std::array<double, 3>{1.0, 1.0, 1.0});
  CHECK(v.source == "generated:blobs step 3");
  CHECK(nonzero_count(v) > 0);
}

TEST_CASE("generated blobs: deterministic for a seed, different across seeds", "[generate]") {
  tvray::BlobsParams p;
  for (int step : {0, 5}) {
    tvray::Volume a = tvray::generate_blobs_step(p, step);
    tvray::Volume b = tvray::generate_blobs_step(p, step);
    CHECK(a.bytes == b.bytes);
  }
  tvray::BlobsParams q = p;
  q.seed = 2;
  CHECK(tvray::generate_blobs_step(p, 0).bytes != tvray::generate_blobs_step(q, 0).bytes);
  // Steps of one series differ too.
  CHECK(tvray::generate_blobs_step(p, 0).bytes != tvray::generate_blobs_step(p, 1).bytes);
}

TEST_CASE("generated blobs: empty space at the start, shrinking as blobs grow", "[generate]") {
  for (uint32_t seed : {1u, 2u, 3u, 7u, 42u}) {
    INFO("seed " << seed);
    tvray::BlobsParams p;
    p.seed = seed;
    tvray::Volume first = tvray::generate_blobs_step(p, 0);
    tvray::Volume last = tvray::generate_blobs_step(p, p.steps - 1);
    double e0 = empty_brick_fraction(first), e1 = empty_brick_fraction(last);
    CHECK(e0 > 0.5);
    CHECK(e1 < e0);
    CHECK(e1 > 0.0);  // still some empty space at the end
    // Growth: more occupied voxels at the end than at the start.
    CHECK(nonzero_count(last) > nonzero_count(first) * 5 / 4);
  }
}

TEST_CASE("generated blobs: values span the uint8 range", "[generate]") {
  tvray::BlobsParams p;
  for (int step = 0; step < p.steps; ++step) {
    tvray::Volume v = tvray::generate_blobs_step(p, step);
    uint8_t lo = 255, hi = 0;
    for (uint8_t b : v.bytes) {
      lo = std::min(lo, b);
      hi = std::max(hi, b);
    }
    INFO("step " << step);
    CHECK(lo == 0);
    CHECK(hi >= 200);
  }
}

TEST_CASE("generated blobs: blobs move between steps", "[generate]") {
  tvray::BlobsParams p;
  std::array<double, 3> prev = centre_of_mass(tvray::generate_blobs_step(p, 0));
  for (int step = 1; step < p.steps; ++step) {
    std::array<double, 3> c = centre_of_mass(tvray::generate_blobs_step(p, step));
    double dx = c[0] - prev[0], dy = c[1] - prev[1], dz = c[2] - prev[2];
    INFO("step " << step);
    CHECK(dx * dx + dy * dy + dz * dz > 0.1 * 0.1);  // in voxels
    prev = c;
  }
}

TEST_CASE("generated blobs: a full default series is fast", "[generate]") {
  tvray::BlobsParams p;
  auto t0 = std::chrono::steady_clock::now();
  uint64_t total = 0;
  for (int step = 0; step < p.steps; ++step) total += tvray::generate_blobs_step(p, step).bytes.size();
  double s = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  CHECK(total == p.dims.count() * uint64_t(p.steps));
  CHECK(s < 1.0);
}

TEST_CASE("generated blobs: bad arguments are errors", "[generate]") {
  tvray::BlobsParams p;
  CHECK_THROWS_AS(tvray::generate_blobs_step(p, -1), tvray::Error);
  CHECK_THROWS_AS(tvray::generate_blobs_step(p, p.steps), tvray::Error);
  tvray::BlobsParams none = p;
  none.steps = 0;
  CHECK_THROWS_AS(tvray::generate_blobs_step(none, 0), tvray::Error);
  tvray::BlobsParams flat = p;
  flat.dims = {16, 0, 16};
  CHECK_THROWS_AS(tvray::generate_blobs_step(flat, 0), tvray::Error);
  tvray::BlobsParams one = p;
  one.steps = 1;
  CHECK_NOTHROW(tvray::generate_blobs_step(one, 0));
}

// ===================================================================== device data sets

namespace {

using tvray::Dims;
using tvray::GenerateParams;
using tvray::Generator;
using tvray::Volume;

GenerateParams params(const std::string& name, Dims dims, int steps, uint32_t seed = 1) {
  GenerateParams p;
  p.name = name;
  p.dims = dims;
  p.steps = steps;
  p.seed = seed;
  return p;
}

std::vector<Volume> generate_all(const GenerateParams& p) {
  Generator gen(&device(), p);
  std::vector<Volume> out;
  for (int t = 0; t < gen.params().steps; ++t) out.push_back(gen.step(t));
  return out;
}

tvray::ValueRange series_range(const std::vector<Volume>& steps) {
  tvray::ValueRange r = steps.at(0).finite_range();
  for (const Volume& v : steps) {
    const tvray::ValueRange s = v.finite_range();
    r.lo = std::min(r.lo, s.lo);
    r.hi = std::max(r.hi, s.hi);
  }
  return r;
}

// Occupied 8^3 cells (apron included) under a TF, as empty_cell_fraction counts them.
std::vector<uint8_t> occupied(const Volume& v, const tvray::TransferFunction& tf, const tvray::ValueRange& range,
                              Dims* cells = nullptr) {
  const tvray::CellGrid g = tvray::cell_min_max(v, 8);
  if (cells) *cells = g.cells;
  return tvray::occupied_cells(g, tf, range);
}

size_t cell_index(const Dims& n, uint32_t x, uint32_t y, uint32_t z) { return (size_t(z) * n.y + y) * n.x + x; }

template <class F>
void for_neighbours(const Dims& n, size_t c, F f) {  // 26 neighbours and c itself
  const uint32_t x = uint32_t(c % n.x), y = uint32_t(c / n.x % n.y), z = uint32_t(c / (size_t(n.x) * n.y));
  for (int dz = -1; dz <= 1; ++dz)
    for (int dy = -1; dy <= 1; ++dy)
      for (int dx = -1; dx <= 1; ++dx) {
        const int64_t X = int64_t(x) + dx, Y = int64_t(y) + dy, Z = int64_t(z) + dz;
        if (X < 0 || Y < 0 || Z < 0 || X >= n.x || Y >= n.y || Z >= n.z) continue;
        f(cell_index(n, uint32_t(X), uint32_t(Y), uint32_t(Z)));
      }
}

int components26(const std::vector<uint8_t>& occ, const Dims& n) {
  std::vector<int> label(occ.size(), -1);
  int count = 0;
  for (size_t s = 0; s < occ.size(); ++s) {
    if (!occ[s] || label[s] >= 0) continue;
    std::vector<size_t> stack = {s};
    label[s] = count;
    while (!stack.empty()) {
      const size_t c = stack.back();
      stack.pop_back();
      for_neighbours(n, c, [&](size_t m) {
        if (occ[m] && label[m] < 0) {
          label[m] = count;
          stack.push_back(m);
        }
      });
    }
    ++count;
  }
  return count;
}

// Cells occupied in `now` with no occupied cell of `before` in their 3x3x3 neighbourhood.
size_t isolated_new(const std::vector<uint8_t>& before, const std::vector<uint8_t>& now, const Dims& n) {
  size_t count = 0;
  for (size_t c = 0; c < now.size(); ++c) {
    if (!now[c]) continue;
    bool near = false;
    for_neighbours(n, c, [&](size_t m) { near = near || before[m]; });
    count += !near;
  }
  return count;
}

size_t count_of(const std::vector<uint8_t>& occ) {
  size_t n = 0;
  for (uint8_t o : occ) n += o;
  return n;
}

float f32(const Volume& v, uint64_t i) {
  float f;
  std::memcpy(&f, v.bytes.data() + 4 * i, 4);
  return f;
}

std::string tmp_path(const std::string& name) {
  std::filesystem::create_directories(TVRAY_TEST_TMP);
  return std::string(TVRAY_TEST_TMP) + "/" + name;
}

nlohmann::json read_json(const std::string& path) {
  std::ifstream in(path);
  REQUIRE(in);
  return nlohmann::json::parse(in);
}

std::vector<uint8_t> read_bytes(const std::string& path) {
  std::ifstream in(path, std::ios::binary);
  REQUIRE(in);
  return std::vector<uint8_t>((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
}

// Small sizes per data set for the tests (odd x to exercise partial vectors).
const std::vector<GenerateParams>& small_sets() {
  static const std::vector<GenerateParams> sets = {
      params("lambda2", {45, 40, 36}, 4),        params("supernova", {45, 40, 36}, 3),
      params("rayleigh-taylor", {27, 32, 64}, 6), params("flower", {61, 64, 56}, 1),
      params("blobs", {33, 30, 28}, 3),
  };
  return sets;
}

}  // namespace

TEST_CASE("generate catalogue: thesis sizes, types and presets", "[generate]") {
  struct Expect {
    const char* name;
    Dims dims;
    int steps;
    tvray::VoxelType type;
  };
  const Expect expect[] = {{"lambda2", {529, 529, 529}, 80, tvray::VoxelType::Float32},
                           {"supernova", {432, 432, 432}, 50, tvray::VoxelType::Float32},
                           {"rayleigh-taylor", {128, 128, 256}, 25, tvray::VoxelType::Float32},
                           {"flower", {1024, 1024, 1024}, 1, tvray::VoxelType::UInt8},
                           {"blobs", {96, 96, 96}, 8, tvray::VoxelType::UInt8}};
  for (const Expect& e : expect) {
    INFO(e.name);
    const tvray::GeneratedDataset& d = tvray::find_generated_dataset(e.name);
    CHECK(d.default_dims == e.dims);
    CHECK(d.default_steps == e.steps);
    CHECK(d.type == e.type);
  }
  for (const char* name : {"lambda2", "supernova", "rayleigh-taylor", "flower"})
    CHECK(tvray::find_generated_dataset(name).transfer_function == name);
  for (const tvray::GeneratedDataset& d : tvray::generated_datasets()) {
    INFO(d.name);
    CHECK_NOTHROW(tvray::TransferFunction::preset(d.transfer_function));
    CHECK(!d.description.empty());
  }
  for (const char* name : {"empty", "full", "sphere-shell", "single-voxel", "checkerboard", "slab", "moving-sphere"})
    CHECK(tvray::find_generated_dataset(name).default_dims == Dims{64, 64, 64});
  CHECK(tvray::find_generated_dataset("moving-sphere").default_steps > 1);
  CHECK(tvray::rayleigh_taylor_droplet_step(25) == 12);
  CHECK(tvray::rayleigh_taylor_droplet_step(1) == -1);
  try {
    tvray::find_generated_dataset("no-such-set");
    FAIL("no error");
  } catch (const tvray::Error& e) {
    const std::string msg = e.what();
    CHECK(msg.find("no-such-set") != std::string::npos);
    CHECK(msg.find("rayleigh-taylor") != std::string::npos);
  }
  // Defaults fill in when dims/steps are left 0 (no voxels are generated here).
  Generator g(&device(), params("rayleigh-taylor", {0, 0, 0}, 0));
  CHECK(g.params().dims == Dims{128, 128, 256});
  CHECK(g.params().steps == 25);
}

TEST_CASE("generate: same seed same bytes, other seed other bytes", "[generate]") {
  for (const GenerateParams& p : small_sets()) {
    INFO(p.name);
    Generator a(&device(), p), b(&device(), p);
    GenerateParams q = p;
    q.seed = 7;
    Generator c(&device(), q);
    for (int t = 0; t < p.steps; ++t) {
      INFO("step " << t);
      const Volume va = a.step(t), vb = b.step(t);
      CHECK(va.dims == p.dims);
      CHECK(va.bytes.size() == p.dims.count() * tvray::voxel_size(a.dataset().type));
      CHECK(va.bytes == vb.bytes);
      CHECK(va.bytes != c.step(t).bytes);
    }
    // Out of order gives the same bytes as in order (no state between steps).
    CHECK(a.step(0).bytes == b.step(0).bytes);
    if (p.steps > 1) CHECK(a.step(0).bytes != a.step(p.steps - 1).bytes);
  }
}

TEST_CASE("generate: values are finite and non-negative, empty space exactly 0", "[generate]") {
  for (const GenerateParams& p : small_sets()) {
    if (p.name == "blobs" || p.name == "flower") continue;  // uint8
    INFO(p.name);
    for (const Volume& v : generate_all(p)) {
      uint64_t zeros = 0, positive = 0;
      for (uint64_t i = 0; i < v.dims.count(); ++i) {
        const float f = f32(v, i);
        REQUIRE(std::isfinite(f));
        REQUIRE(f >= 0.0f);
        zeros += f == 0.0f;
        positive += f > 0.0f;
      }
      CHECK(zeros > 0);
      CHECK(positive > 0);
    }
  }
}

TEST_CASE("generate: sidecars and round trips through VolumeSeries", "[generate]") {
  namespace fs = std::filesystem;
  for (const GenerateParams& p : small_sets()) {
    INFO(p.name);
    Generator gen(p.name == "blobs" ? nullptr : &device(), p);
    const std::vector<Volume> expected = generate_all(p);
    const std::string base = tmp_path("rt_" + p.name);

    SECTION("one multi-step file, written step by step") {
      const std::string raw = base + ".raw";
      tvray::write_generated_series(gen, raw);
      CHECK(!fs::exists(raw + ".tmp"));
      CHECK(!fs::exists(base + ".json.tmp"));
      const nlohmann::json j = read_json(base + ".json");
      CHECK(j["dims"] == nlohmann::json({p.dims.x, p.dims.y, p.dims.z}));
      CHECK(j["dtype"] == tvray::voxel_type_name(gen.dataset().type));
      CHECK(j["time_steps"] == p.steps);
      CHECK(j["transfer_function"] == gen.dataset().transfer_function);
      CHECK(j["generator"]["name"] == p.name);
      CHECK(j["generator"]["seed"] == p.seed);
      CHECK(j["generator"]["step"] == 0);
      CHECK(j["generator"]["steps"] == p.steps);
      const tvray::ValueRange r = series_range(expected);
      CHECK(j["value_range"][0].get<double>() == r.lo);
      CHECK(j["value_range"][1].get<double>() == r.hi);

      tvray::SeriesSpec spec;
      spec.path = raw;
      const tvray::VolumeSeries s = tvray::VolumeSeries::open(spec);
      REQUIRE(s.step_count() == p.steps);
      CHECK(s.dims() == p.dims);
      CHECK(s.type() == gen.dataset().type);
      for (int t = 0; t < p.steps; ++t) CHECK(s.load(t).bytes == expected[size_t(t)].bytes);

      // The streaming writer's sidecar matches write_raw_with_sidecar's.
      const std::string raw2 = base + "_whole.raw";
      tvray::write_raw_with_sidecar(expected, raw2, gen.sidecar_extra(0));
      nlohmann::json j2 = read_json(base + "_whole.json"), j1 = j;
      CHECK(j1["file"] == fs::path(raw).filename().string());
      j1.erase("file");
      j2.erase("file");
      CHECK(j1 == j2);
      CHECK(read_bytes(raw) == read_bytes(raw2));
    }
    SECTION("one file per step") {
      for (int t = 0; t < p.steps; ++t) {
        char name[64];
        std::snprintf(name, sizeof name, "_%03d.raw", t);
        tvray::write_generated_step(gen, t, base + name);
        const nlohmann::json j = read_json(base + std::string(name).replace(4, 4, ".json"));
        CHECK(j["time_steps"] == 1);
        CHECK(j["generator"]["step"] == t);
        CHECK(j["transfer_function"] == gen.dataset().transfer_function);
      }
      tvray::SeriesSpec spec;
      spec.path = base + "_%03d.raw";
      spec.time = std::array<int, 3>{0, p.steps - 1, 1};
      const tvray::VolumeSeries s = tvray::VolumeSeries::open(spec);
      REQUIRE(s.step_count() == p.steps);
      for (int t = 0; t < p.steps; ++t) CHECK(s.load(t).bytes == expected[size_t(t)].bytes);
    }
  }
}

TEST_CASE("generate: the streaming writer checks its input and cleans up", "[generate]") {
  namespace fs = std::filesystem;
  const std::string raw = tmp_path("writer.raw");
  Volume a;
  a.dims = {4, 3, 2};
  a.type = tvray::VoxelType::UInt8;
  a.bytes.assign(24, 1);
  Volume b = a;
  b.dims = {3, 4, 2};
  {
    tvray::RawSeriesWriter w(raw, 2);
    w.append(a);
    CHECK_THROWS_AS(w.append(b), tvray::Error);
  }
  CHECK(!fs::exists(raw + ".tmp"));
  {
    tvray::RawSeriesWriter w(raw, 2);
    w.append(a);
    CHECK_THROWS_AS(w.finish(), tvray::Error);  // one step short
  }
  CHECK(!fs::exists(raw + ".tmp"));
  {
    tvray::RawSeriesWriter w(raw, 1, {{"dims", 1}});
    w.append(a);
    CHECK_THROWS_AS(w.finish(), tvray::Error);  // extra keys cannot replace the writer's
  }
  CHECK(!fs::exists(raw + ".tmp"));
  CHECK_THROWS_AS(tvray::write_raw_with_sidecar({a}, raw, {{"dtype", "float32"}}), tvray::Error);
  CHECK(!fs::exists(raw + ".tmp"));
  CHECK_THROWS_AS(tvray::RawSeriesWriter(tmp_path("bad.json"), 1), tvray::Error);
}

TEST_CASE("generate lambda2: the kernel matches a double-precision host reference", "[generate]") {
  const GenerateParams p = params("lambda2", {48, 40, 44}, 5);
  Generator gen(&device(), p);
  for (int t : {0, 4}) {
    INFO("step " << t);
    const Volume v = gen.step(t);
    float peak = 0;
    for (uint64_t i = 0; i < v.dims.count(); ++i) peak = std::max(peak, f32(v, i));
    REQUIRE(peak > 0);
    // Every vortex voxel of a few slices plus a lattice of others.
    int checked = 0, vortex = 0;
    for (uint32_t z = 0; z < v.dims.z; ++z)
      for (uint32_t y = 0; y < v.dims.y; ++y)
        for (uint32_t x = 0; x < v.dims.x; ++x) {
          const uint64_t i = (uint64_t(z) * v.dims.y + y) * v.dims.x + x;
          const float got = f32(v, i);
          if (!((z % 11 == 3 && got > 0) || (x % 7 == 0 && y % 5 == 0 && z % 3 == 0))) continue;
          const double want = tvray::lambda2_reference(p, t, x, y, z);
          INFO("voxel " << x << "," << y << "," << z << " got " << got << " want " << want << " peak " << peak);
          REQUIRE(std::abs(got - want) <= 2e-3 * peak + 1e-3 * want);
          ++checked;
          vortex += want > 0;
        }
    CHECK(checked > 500);
    CHECK(vortex > 50);
  }
}

TEST_CASE("generate lambda2: the vortex region spreads, empty cells fall steadily", "[generate]") {
  const GenerateParams p = params("lambda2", {96, 96, 96}, 8);
  const std::vector<Volume> steps = generate_all(p);
  const tvray::ValueRange range = series_range(steps);
  CHECK(range.lo == 0.0);
  const tvray::TransferFunction tf = tvray::TransferFunction::preset("lambda2");
  std::vector<double> empty;
  for (const Volume& v : steps) empty.push_back(tvray::empty_cell_fraction(tvray::cell_min_max(v, 8), tf, range));
  for (size_t t = 0; t < empty.size(); ++t) {
    INFO("step " << t << " empty " << empty[t]);
    if (t > 0) CHECK(empty[t] < empty[t - 1]);
  }
  CHECK(empty.front() > 0.6);
  CHECK(empty.back() < empty.front() - 0.3);
  CHECK(empty.back() > 0.05);
}

TEST_CASE("generate supernova: one 26-connected component at every step", "[generate]") {
  const GenerateParams p = params("supernova", {64, 64, 64}, 6);
  const std::vector<Volume> steps = generate_all(p);
  const tvray::ValueRange range = series_range(steps);
  const tvray::TransferFunction tf = tvray::TransferFunction::preset("supernova");
  size_t previous = 0;
  for (size_t t = 0; t < steps.size(); ++t) {
    INFO("step " << t);
    Dims n;
    const std::vector<uint8_t> occ = occupied(steps[t], tf, range, &n);
    CHECK(components26(occ, n) == 1);
    const size_t count = count_of(occ);
    CHECK(count > occ.size() / 10);
    CHECK(count < occ.size() * 6 / 10);
    // Compact: the box's corner cells stay empty; and it changes slowly
    // (these 6 steps are 10 steps of the thesis's 50 apart).
    CHECK(occ[0] == 0);
    CHECK(occ.back() == 0);
    if (t > 0) CHECK(double(count) < 1.3 * double(previous));
    previous = count;
  }
}

TEST_CASE("generate rayleigh-taylor: a detached droplet appears at the documented step", "[generate]") {
  const GenerateParams p = params("rayleigh-taylor", {32, 32, 64}, 25);
  const int D = tvray::rayleigh_taylor_droplet_step(p.steps);
  REQUIRE(D == 12);
  const std::vector<Volume> steps = generate_all(p);
  const tvray::ValueRange range = series_range(steps);
  CHECK(range.lo == 0.0);
  const tvray::TransferFunction tf = tvray::TransferFunction::preset("rayleigh-taylor");
  Dims n;
  std::vector<std::vector<uint8_t>> occ;
  for (const Volume& v : steps) occ.push_back(occupied(v, tf, range, &n));
  for (int t = 1; t < p.steps; ++t) {
    INFO("step " << t);
    const size_t fresh = isolated_new(occ[size_t(t - 1)], occ[size_t(t)], n);
    if (t == D)
      CHECK(fresh > 0);
    else
      CHECK(fresh == 0);
    CHECK(components26(occ[size_t(t)], n) == (t >= D ? 2 : 1));
  }
  // Pure fluids are empty: the top and bottom cell layers hold nothing at the start.
  for (uint32_t y = 0; y < n.y; ++y)
    for (uint32_t x = 0; x < n.x; ++x) {
      CHECK(occ[0][cell_index(n, x, y, 0)] == 0);
      CHECK(occ[0][cell_index(n, x, y, n.z - 1)] == 0);
    }
  // The mixing layer thickens: more occupied cells at the end.
  CHECK(count_of(occ.back()) > count_of(occ.front()) * 3 / 2);
}

TEST_CASE("generate flower: thin material with a sharp boundary, mostly empty cells", "[generate]") {
  const GenerateParams p = params("flower", {128, 128, 128}, 1);
  const Volume v = generate_all(p).at(0);
  uint64_t material = 0;
  for (uint8_t b : v.bytes) {
    REQUIRE((b == 0 || b >= 96));  // air is exactly 0, material dense
    material += b != 0;
  }
  CHECK(material > v.dims.count() / 500);
  CHECK(material < v.dims.count() / 10);
  const tvray::TransferFunction tf = tvray::TransferFunction::preset("flower");
  const double empty = tvray::empty_cell_fraction(tvray::cell_min_max(v, 8), tf, v.finite_range());
  INFO("empty " << empty);
  CHECK(empty >= 0.6);
  CHECK(empty < 0.98);
}

TEST_CASE("generate: small analytic volumes hold exactly the intended voxels", "[generate]") {
  const Dims d{37, 40, 48};
  const int X = int(d.x), Y = int(d.y), Z = int(d.z), m = std::min({X, Y, Z});
  using Pred = std::function<bool(int, int, int, int)>;  // x, y, z, step
  auto d2 = [](int x, int y, int z, int cx, int cy, int cz) {
    return int64_t(x - cx) * (x - cx) + int64_t(y - cy) * (y - cy) + int64_t(z - cz) * (z - cz);
  };
  const int ro = std::max(2, 2 * m / 5), ri = ro - std::max(1, m / 16);
  const int k = (Z / 8) / 2, r = std::max(1, m / 6), steps = 5;
  struct Case {
    const char* name;
    int steps;
    Pred on;
  };
  const std::vector<Case> cases = {
      {"empty", 1, [](int, int, int, int) { return false; }},
      {"full", 1, [](int, int, int, int) { return true; }},
      {"sphere-shell", 1,
       [&](int x, int y, int z, int) {
         const int64_t q = d2(x, y, z, X / 2, Y / 2, Z / 2);
         return q > int64_t(ri) * ri && q <= int64_t(ro) * ro;
       }},
      {"single-voxel", 1, [&](int x, int y, int z, int) { return x == X / 2 && y == Y / 2 && z == Z / 2; }},
      {"checkerboard", 1, [](int x, int y, int z, int) { return (x / 8 + y / 8 + z / 8) % 2 == 1; }},
      {"slab", 1, [&](int, int, int z, int) { return z >= 8 * k && z < 8 * k + 8; }},
      {"moving-sphere", steps,
       [&](int x, int y, int z, int t) {
         return d2(x, y, z, X / 4 + (X / 2) * t / (steps - 1), Y / 2, Z / 2) <= int64_t(r) * r;
       }},
  };
  for (const Case& c : cases) {
    INFO(c.name);
    const std::vector<Volume> vols = generate_all(params(c.name, d, c.steps));
    REQUIRE(int(vols.size()) == c.steps);
    for (int t = 0; t < c.steps; ++t) {
      INFO("step " << t);
      const Volume& v = vols[size_t(t)];
      REQUIRE(v.type == tvray::VoxelType::UInt8);
      uint64_t wrong = 0, on = 0;
      for (int z = 0; z < Z; ++z)
        for (int y = 0; y < Y; ++y)
          for (int x = 0; x < X; ++x) {
            const uint8_t b = v.bytes[(size_t(z) * Y + y) * X + x];
            const bool want = c.on(x, y, z, t);
            wrong += b != (want ? 255 : 0);
            on += want;
          }
      CHECK(wrong == 0);
      if (std::string(c.name) != "empty") CHECK(on > 0);
    }
  }
  // The slab is one whole cell layer of the 8^3 grid.
  CHECK(8 * k + 8 <= Z);
}

TEST_CASE("generate: voxels far from a sphere's centre stay outside it", "[generate]") {
  // The moving sphere (radius 1) sits at (X/4, Y/2, Z/2) at step 0. In a long
  // row, |dx|^2 passes 2^32; in a tall column beside a 3-voxel row, dz^2
  // passes 2^32 and adds to dx^2: 32-bit lanes must neither wrap.
  for (const Dims d : {Dims{140000, 1, 1}, Dims{3, 1, 140000}}) {
    INFO(d.x << "x" << d.y << "x" << d.z);
    const Volume v = generate_all(params("moving-sphere", d, 2)).at(0);
    REQUIRE(v.bytes.size() == size_t(d.count()));
    const int64_t cx = d.x / 4, cz = d.z / 2;
    uint64_t wrong = 0;
    for (int64_t z = 0; z < int64_t(d.z); ++z)
      for (int64_t x = 0; x < int64_t(d.x); ++x)
        wrong += v.bytes[size_t(z * d.x + x)] != ((x - cx) * (x - cx) + (z - cz) * (z - cz) <= 1 ? 255 : 0);
    CHECK(wrong == 0);
  }
}

TEST_CASE("generate: bad arguments are errors", "[generate]") {
  CHECK_THROWS_AS(Generator(&device(), params("nope", {8, 8, 8}, 1)), tvray::Error);
  CHECK_THROWS_AS(Generator(nullptr, params("lambda2", {8, 8, 8}, 1)), tvray::Error);  // needs a device
  CHECK_NOTHROW(Generator(nullptr, params("blobs", {8, 8, 8}, 2)).step(1));
  CHECK_THROWS_AS(Generator(&device(), params("slab", {8, 8, 4}, 1)).step(0), tvray::Error);
  // Too short for the droplet to sit two cells below the mixing layer.
  CHECK_THROWS_AS(Generator(&device(), params("rayleigh-taylor", {16, 16, 16}, 25)), tvray::Error);
  CHECK_NOTHROW(Generator(&device(), params("rayleigh-taylor", {16, 16, 16}, 1)).step(0));  // no droplet
  Generator g(&device(), params("sphere-shell", {8, 8, 8}, 2));
  CHECK_THROWS_AS(g.step(-1), tvray::Error);
  CHECK_THROWS_AS(g.step(2), tvray::Error);
  CHECK_NOTHROW(g.step(1));
}
