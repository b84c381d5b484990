// The generated "moving, growing blobs" series: deterministic, mostly empty
// space at the start, blobs that grow and move.
#include <catch2/catch.hpp>

#include <algorithm>
#include <array>
#include <chrono>
#include <cstdint>
#include <vector>

#include "tvray/error.hpp"
#include "tvray/generate.hpp"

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
