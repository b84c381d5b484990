// The device Chebyshev distance map (Deakin & Knackstedt 2020) against brute
// force (every cell against every occupied cell) and against
// chebyshev_distance_host: random and blocky occupancy, a single occupied cell
// (cubes), all empty (255), all occupied (0), non-cubic and one-cell-thick
// grids, lines longer than the saturation, the 1-D pass rules of
// kernels/tvray_distmap.h on the host, the leap guarantee checked with box
// counts, the EmptinessGrid path, launch records and 128^3 pass times.
#include <catch2/catch.hpp>

#include <algorithm>
#include <cstdio>
#include <cstdlib>
#include <random>
#include <string>

#include "device_test_util.hpp"
#include "kernels/tvray_distmap.h"
#include "occupancy_test_util.hpp"
#include "render_test_util.hpp"
#include "tvray/base/error.hpp"
#include "tvray/skip/distance_map.hpp"
#include "tvray/skip/emptiness_grid.hpp"

using namespace tvray;
using test::empty_occupancy;
using test::Occupancy;
using test::random_occupancy;

namespace {

constexpr int kSat = DistanceMap::kSaturated;

// --rng-seed N if given, else a fixed seed; printed so a failure can be rerun.
unsigned test_seed(const char* what) {
  const unsigned seed = Catch::rngSeed() != 0 ? Catch::rngSeed() : 20200u;
  std::printf("%s: seed %u (rerun with --rng-seed %u)\n", what, seed, seed);
  return seed;
}

// The definition, literally: per cell the minimum over all occupied cells of
// the L-infinity distance, saturated. O(cells x occupied cells).
std::vector<uint8_t> brute_force(const Occupancy& o) {
  struct Cell {
    int64_t x, y, z;
  };
  std::vector<Cell> occupied;
  for (uint32_t z = 0; z < o.cells.z; ++z)
    for (uint32_t y = 0; y < o.cells.y; ++y)
      for (uint32_t x = 0; x < o.cells.x; ++x)
        if (o.occ[o.index(x, y, z)]) occupied.push_back({x, y, z});
  std::vector<uint8_t> d(o.occ.size(), uint8_t(kSat));
  for (uint32_t z = 0; z < o.cells.z; ++z)
    for (uint32_t y = 0; y < o.cells.y; ++y)
      for (uint32_t x = 0; x < o.cells.x; ++x) {
        int64_t best = kSat;
        for (const Cell& c : occupied) {
          const int64_t m = std::max({std::abs(c.x - x), std::abs(c.y - y), std::abs(c.z - z)});
          best = std::min(best, m);
          if (best == 0) break;
        }
        d[o.index(x, y, z)] = uint8_t(best);
      }
  return d;
}

cl::Buffer upload(const std::vector<uint8_t>& occ) { return test::upload_occupancy(device(), occ); }

std::vector<uint8_t> device_map(const Occupancy& o) {
  DistanceMap map(device());
  map.build(upload(o.occ), o.cells);
  REQUIRE(map.cells() == o.cells);
  REQUIRE(map.size_bytes() == o.cells.count());
  return map.read_back();
}

// Mismatching cells, with the first one in the log.
size_t mismatches(const Occupancy& o, const std::vector<uint8_t>& got, const std::vector<uint8_t>& want) {
  REQUIRE(got.size() == want.size());
  size_t bad = 0;
  for (size_t i = 0; i < got.size(); ++i)
    if (got[i] != want[i] && bad++ == 0) {
      const size_t x = i % o.cells.x, y = (i / o.cells.x) % o.cells.y, z = i / (size_t(o.cells.x) * o.cells.y);
      UNSCOPED_INFO("first mismatch at cell (" << x << ", " << y << ", " << z << "): got " << int(got[i]) << ", want "
                                               << int(want[i]));
    }
  return bad;
}

// The renderer's guarantee, checked with box counts from a host summed table:
// value 0 iff occupied; for value d > 0 the cube of radius d - 1 around the
// cell holds no occupied cell (cells outside the grid are empty), and the cube
// of radius d holds one unless d is the saturation.
struct LeapCheck {
  size_t bad_zero = 0, bad_empty_cube = 0, bad_tight = 0, saturated = 0, max_finite = 0;
};

LeapCheck check_leap(const Occupancy& o, const std::vector<uint8_t>& d) {
  REQUIRE(d.size() == o.occ.size());
  const int64_t nx = o.cells.x, ny = o.cells.y, nz = o.cells.z, sx = nx + 1, sy = ny + 1;
  std::vector<uint64_t> s(size_t(sx * sy * (nz + 1)), 0);
  auto at = [&](int64_t x, int64_t y, int64_t z) -> uint64_t& { return s[size_t((z * sy + y) * sx + x)]; };
  for (int64_t z = 0; z < nz; ++z)
    for (int64_t y = 0; y < ny; ++y)
      for (int64_t x = 0; x < nx; ++x)
        at(x + 1, y + 1, z + 1) = uint64_t(o.occ[o.index(x, y, z)] != 0) + at(x, y + 1, z + 1) + at(x + 1, y, z + 1) +
                                  at(x + 1, y + 1, z) - at(x, y, z + 1) - at(x, y + 1, z) - at(x + 1, y, z) +
                                  at(x, y, z);
  auto cube = [&](int64_t x, int64_t y, int64_t z, int64_t r) {
    const int64_t x0 = std::max<int64_t>(x - r, 0), x1 = std::min(x + r + 1, nx);
    const int64_t y0 = std::max<int64_t>(y - r, 0), y1 = std::min(y + r + 1, ny);
    const int64_t z0 = std::max<int64_t>(z - r, 0), z1 = std::min(z + r + 1, nz);
    return at(x1, y1, z1) - at(x0, y1, z1) - at(x1, y0, z1) - at(x1, y1, z0) + at(x0, y0, z1) + at(x0, y1, z0) +
           at(x1, y0, z0) - at(x0, y0, z0);
  };
  LeapCheck c;
  for (int64_t z = 0; z < nz; ++z)
    for (int64_t y = 0; y < ny; ++y)
      for (int64_t x = 0; x < nx; ++x) {
        const int v = d[o.index(x, y, z)];
        const bool occ = o.occ[o.index(x, y, z)] != 0;
        if ((v == 0) != occ) ++c.bad_zero;
        if (v == 0) continue;
        if (cube(x, y, z, v - 1) != 0) ++c.bad_empty_cube;  // the leap would skip an occupied cell
        if (v == kSat)
          ++c.saturated;
        else if (cube(x, y, z, v) == 0)
          ++c.bad_tight;  // the leap could have been longer
        else
          c.max_finite = std::max(c.max_finite, size_t(v));
      }
  CHECK(c.bad_zero == 0);
  CHECK(c.bad_empty_cube == 0);
  CHECK(c.bad_tight == 0);
  return c;
}

// min(sat, min over i of max(|j - i|, g(i))), the rule of passes y and z.
std::vector<uint8_t> brute_line(const std::vector<uint8_t>& g) {
  const int n = int(g.size());
  std::vector<uint8_t> h(g.size());
  for (int j = 0; j < n; ++j) {
    int best = kSat;
    for (int i = 0; i < n; ++i) best = std::min(best, std::max(std::abs(j - i), int(g[size_t(i)])));
    h[size_t(j)] = uint8_t(best);
  }
  return h;
}

}  // namespace

TEST_CASE("1-D pass rules equal brute force on random lines", "[distance_map]") {
  std::mt19937 rng(test_seed("distance map 1-D lines"));
  std::uniform_int_distribution<int> len(1, 600), byte(0, 255), kind(0, 5);
  std::uniform_real_distribution<double> u(0.0, 1.0);
  const size_t stride = 3;  // interleaved with other lines, which must stay untouched
  for (int t = 0; t < 400; ++t) {
    const int n = t < 4 ? 1 + t : len(rng);
    const int k = kind(rng);
    // 0 anything, 1 sparse and far apart, 2 rising (the deque's largest), 3
    // falling, 4 saw tooth, 5 saturated with flat plateaus in between.
    auto value = [&](int i) -> int {
      if (k == 0) return byte(rng);
      if (k == 1) return u(rng) < 0.02 ? byte(rng) / 8 : kSat;
      if (k == 2) return std::min(i, kSat);
      if (k == 3) return std::min(n - 1 - i, kSat);
      if (k == 4) return (i * 37 + t) % 256;
      return u(rng) < 0.5 ? kSat : byte(rng) / 4 + 150;
    };
    std::vector<uint8_t> g(static_cast<size_t>(n));
    for (int i = 0; i < n; ++i) g[size_t(i)] = uint8_t(value(i));
    INFO("line " << t << " of " << n << " cells, kind " << k);
    std::vector<uint8_t> in(size_t(n) * stride, 7), out(size_t(n) * stride, 99);
    for (int i = 0; i < n; ++i) in[size_t(i) * stride] = g[size_t(i)];
    tvray_dm_line(in.data(), out.data(), stride, n);
    const std::vector<uint8_t> want = brute_line(g);
    size_t bad = 0, untouched = 0;
    for (int i = 0; i < n; ++i) {
      bad += out[size_t(i) * stride] != want[size_t(i)];
      for (size_t s = 1; s < stride; ++s) untouched += out[size_t(i) * stride + s] == 99;
    }
    CHECK(bad == 0);
    CHECK(untouched == size_t(n) * (stride - 1));

    // Pass x: the same rule over 0 (occupied) / saturated (empty).
    const size_t len_n = static_cast<size_t>(n);
    std::vector<uint8_t> occ(len_n), g01(len_n), dx(len_n);
    for (int i = 0; i < n; ++i) {
      occ[size_t(i)] = g[size_t(i)] < 40 ? uint8_t(1 + i % 3) : 0;  // any non-zero byte is occupied
      g01[size_t(i)] = occ[size_t(i)] ? 0 : uint8_t(kSat);
    }
    tvray_dm_line_occupancy(occ.data(), dx.data(), 1, n);
    CHECK(dx == brute_line(g01));
  }
}

TEST_CASE("host reference equals brute force", "[distance_map]") {
  std::mt19937 rng(test_seed("distance map host reference"));
  for (Dims d : {Dims{1, 1, 1}, Dims{5, 3, 7}, Dims{16, 16, 16}, Dims{33, 20, 9}, Dims{300, 2, 3}}) {
    for (double p : {0.0, 0.003, 0.05, 0.5, 1.0}) {
      INFO("cells " << to_string(d) << " p " << p);
      const Occupancy o = random_occupancy(d, p, 1, rng);
      const std::vector<uint8_t> want = brute_force(o);
      CHECK(mismatches(o, chebyshev_distance_host(o.occ, d), want) == 0);
    }
  }
  CHECK_THROWS_AS(chebyshev_distance_host(std::vector<uint8_t>(5), Dims{2, 2, 2}), Error);
}

TEST_CASE("device distance map equals brute force on random grids", "[distance_map]") {
  std::mt19937 rng(test_seed("distance map random grids"));
  for (Dims d : {Dims{1, 1, 1}, Dims{5, 3, 7}, Dims{8, 8, 8}, Dims{16, 16, 16}, Dims{33, 20, 9}, Dims{7, 41, 13}}) {
    for (int block : {1, 3}) {
      for (double p : {0.0, 0.001, 0.01, 0.1, 0.5, 1.0}) {
        if (block > 1 && (p == 0.0 || p == 1.0)) continue;  // same as block 1
        INFO("cells " << to_string(d) << " block " << block << " p " << p);
        const Occupancy o = random_occupancy(d, p, block, rng);
        CHECK(mismatches(o, device_map(o), brute_force(o)) == 0);
      }
    }
  }
}

TEST_CASE("a single occupied cell gives cubes of equal distance", "[distance_map]") {
  const Dims d{21, 13, 9};
  const int64_t spots[][3] = {{0, 0, 0}, {20, 12, 8}, {10, 6, 4}, {3, 12, 0}, {17, 1, 7}};
  for (const auto& p : spots) {
    INFO("occupied cell (" << p[0] << ", " << p[1] << ", " << p[2] << ")");
    Occupancy o = empty_occupancy(d);
    o.occ[o.index(p[0], p[1], p[2])] = 1;
    std::vector<uint8_t> want(o.occ.size());
    for (uint32_t z = 0; z < d.z; ++z)
      for (uint32_t y = 0; y < d.y; ++y)
        for (uint32_t x = 0; x < d.x; ++x)
          want[o.index(x, y, z)] = uint8_t(
              std::max({std::abs(int64_t(x) - p[0]), std::abs(int64_t(y) - p[1]), std::abs(int64_t(z) - p[2])}));
    CHECK(mismatches(o, device_map(o), want) == 0);
  }
}

TEST_CASE("all empty is saturated everywhere, all occupied is 0", "[distance_map]") {
  for (Dims d : {Dims{1, 1, 1}, Dims{4, 4, 4}, Dims{17, 5, 30}, Dims{1, 64, 3}, Dims{260, 1, 2}}) {
    INFO("cells " << to_string(d));
    Occupancy o = empty_occupancy(d);
    const std::vector<uint8_t> empty = device_map(o);
    CHECK(std::count(empty.begin(), empty.end(), uint8_t(kSat)) == std::ptrdiff_t(d.count()));
    std::fill(o.occ.begin(), o.occ.end(), uint8_t(1));
    const std::vector<uint8_t> full = device_map(o);
    CHECK(std::count(full.begin(), full.end(), uint8_t(0)) == std::ptrdiff_t(d.count()));
  }
}

TEST_CASE("non-cubic and one-cell-thick grids", "[distance_map]") {
  std::mt19937 rng(test_seed("distance map thin grids"));
  for (Dims d : {Dims{1, 37, 23}, Dims{29, 1, 31}, Dims{19, 27, 1}, Dims{101, 1, 1}, Dims{1, 90, 1}, Dims{1, 1, 77},
                 Dims{2, 45, 3}, Dims{64, 3, 17}}) {
    for (double p : {0.005, 0.05, 0.3}) {
      INFO("cells " << to_string(d) << " p " << p);
      const Occupancy o = random_occupancy(d, p, 1, rng);
      const std::vector<uint8_t> got = device_map(o);
      CHECK(mismatches(o, got, brute_force(o)) == 0);
      check_leap(o, got);
    }
  }
}

TEST_CASE("lines longer than the saturation", "[distance_map]") {
  // One occupied cell at a corner or in the middle of grids longer than 255
  // cells along one axis (or two): the distances are max(|dx|, |dy|, |dz|)
  // up to 254 and saturate at 255 from there.
  struct Case {
    Dims d;
    int64_t x, y, z;
  };
  const Case cases[] = {{{300, 2, 3}, 0, 0, 0},     {{2, 300, 3}, 1, 0, 2},     {{3, 2, 300}, 0, 1, 299},
                        {{600, 1, 1}, 300, 0, 0},   {{1, 600, 1}, 0, 599, 0},   {{1, 1, 600}, 0, 0, 17},
                        {{260, 2, 260}, 0, 0, 259}, {{270, 270, 1}, 135, 0, 0}, {{1, 280, 270}, 0, 279, 0}};
  for (const Case& c : cases) {
    INFO("cells " << to_string(c.d) << ", occupied (" << c.x << ", " << c.y << ", " << c.z << ")");
    Occupancy o = empty_occupancy(c.d);
    o.occ[o.index(c.x, c.y, c.z)] = 1;
    std::vector<uint8_t> want(o.occ.size());
    for (uint32_t z = 0; z < c.d.z; ++z)
      for (uint32_t y = 0; y < c.d.y; ++y)
        for (uint32_t x = 0; x < c.d.x; ++x)
          want[o.index(x, y, z)] = uint8_t(std::min<int64_t>(
              kSat, std::max({std::abs(int64_t(x) - c.x), std::abs(int64_t(y) - c.y), std::abs(int64_t(z) - c.z)})));
    const std::vector<uint8_t> got = device_map(o);
    CHECK(mismatches(o, got, want) == 0);
    CHECK(std::count(got.begin(), got.end(), uint8_t(kSat)) > 0);
    CHECK(mismatches(o, chebyshev_distance_host(o.occ, c.d), want) == 0);
  }
  // A few occupied cells along a 600-cell line, with gaps above and below 2 x 255.
  Occupancy o = empty_occupancy({3, 600, 2});
  for (int64_t y : {0, 100, 103, 400}) o.occ[o.index(1, y, 1)] = 1;
  CHECK(mismatches(o, device_map(o), brute_force(o)) == 0);
}

TEST_CASE("leap guarantee on larger sparse grids", "[distance_map]") {
  std::mt19937 rng(test_seed("distance map leap guarantee"));
  size_t saturated = 0, max_finite = 0;
  for (Dims d : {Dims{64, 48, 40}, Dims{97, 31, 57}, Dims{300, 20, 12}}) {
    for (int block : {1, 4}) {
      for (double p : {0.00005, 0.001, 0.05}) {
        INFO("cells " << to_string(d) << " block " << block << " p " << p);
        Occupancy o = random_occupancy(d, p, block, rng);
        o.occ[o.index(0, d.y / 2, d.z / 5)] = 1;  // at least one, at x = 0
        const std::vector<uint8_t> got = device_map(o);
        const LeapCheck c = check_leap(o, got);
        CHECK(mismatches(o, got, chebyshev_distance_host(o.occ, d)) == 0);
        saturated += c.saturated;
        max_finite = std::max(max_finite, c.max_finite);
      }
    }
  }
  CHECK(saturated > 0);     // the 300-cell grids reach the saturation
  CHECK(max_finite > 100);  // and long finite leaps occur
}

TEST_CASE("distance map from an EmptinessGrid of a step-TF volume", "[distance_map]") {
  // Voxels 0 or 255 in random 3-voxel blocks; the TF is transparent below
  // entry 600 and opaque from it (as in test_octree.cpp): the map must follow
  // the grid's occupancy, whatever it is.
  std::mt19937 rng(99);
  const TransferFunction tf = test::step_tf_600();
  RenderSettings settings;
  settings.range = {0, 255};
  for (Dims d : {Dims{40, 24, 16}, Dims{64, 64, 64}}) {
    const Occupancy hot = random_occupancy(d, 0.01, 3, rng);
    Volume v = test::hot_volume(hot);
    INFO("voxels " << to_string(d));
    EmptinessGrid grid(device(), 2);
    grid.build(v);
    grid.classify(tf, settings);
    const Occupancy cells{grid.cells(), grid.read_back().occupied};
    REQUIRE(std::count(cells.occ.begin(), cells.occ.end(), uint8_t(1)) > 0);
    DistanceMap map(device());
    map.build(grid);
    CHECK(map.cells() == grid.cells());
    CHECK(mismatches(cells, map.read_back(), brute_force(cells)) == 0);
  }
}

TEST_CASE("distance map launches are recorded per pass; bad grids throw", "[distance_map]") {
  std::mt19937 rng(5);
  const Occupancy o = random_occupancy({20, 9, 13}, 0.05, 2, rng);
  const auto& times = device().launch_times();
  auto launches = [&](const std::string& name) { return times.count(name) ? times.at(name).second : 0; };
  const int before[] = {launches("distmap_x"), launches("distmap_y"), launches("distmap_z")};
  DistanceMap map(device());
  const cl::Buffer occ = upload(o.occ);
  map.build(occ, o.cells);
  CHECK(launches("distmap_x") == before[0] + 1);
  CHECK(launches("distmap_y") == before[1] + 1);
  CHECK(launches("distmap_z") == before[2] + 1);
  const std::vector<uint8_t> first = map.read_back();
  CHECK(mismatches(o, first, brute_force(o)) == 0);
  map.build(occ, o.cells);  // a rebuild over the same buffers gives the same map
  CHECK(map.read_back() == first);
  CHECK(launches("distmap_z") == before[2] + 2);

  DistanceMap fresh(device());
  CHECK_THROWS_AS(fresh.read_back(), Error);
  CHECK_THROWS_AS(fresh.build(occ, Dims{0, 4, 4}), Error);
  CHECK_THROWS_AS(fresh.build(occ, Dims{1u << 24, 1, 1}), Error);
}

// At a size the small cases do not reach; build times are the bench's (tvray bench, build_phases).
TEST_CASE("distance map of 128^3 cells leaps exactly, sparse and very sparse", "[distance_map]") {
  std::mt19937 rng(128);
  const Dims d{128, 128, 128};
  for (double p : {0.02, 0.0005}) {
    const Occupancy o = random_occupancy(d, p, 4, rng);
    const cl::Buffer occ = upload(o.occ);
    DistanceMap map(device());
    map.build(occ, d);
    INFO(p << " occupied");
    check_leap(o, map.read_back());
  }
}
