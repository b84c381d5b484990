// The device octree (thesis 4.1.1) against a host recursion that applies the
// definitions: EMPTY iff no occupied cell in the node's box, FULL iff every
// cell of the box exists (not padding) and is occupied, else MIXED. Also the
// layout helpers of kernels/octree.h, the tiling of the root by the octree's
// leaves, padding, the EmptinessGrid path and per-level build times.
#include <catch2/catch.hpp>

#include <cstdio>
#include <random>
#include <string>

#include "device_test_util.hpp"
#include "kernels/octree.h"
#include "occupancy_test_util.hpp"
#include "render_test_util.hpp"
#include "tvray/base/error.hpp"
#include "tvray/skip/emptiness_grid.hpp"
#include "tvray/skip/octree.hpp"

using namespace tvray;
using test::Occupancy;
using test::random_occupancy;

namespace {

int expected_depth(Dims d) {
  const uint32_t m = std::max({d.x, d.y, d.z});
  int k = 0;
  while ((1u << k) < m) ++k;
  return k;
}

// The host recursion: fills want[] with every node's code from the counts of
// occupied cells in its box. Returns the occupied count of node (L, x, y, z).
uint64_t reference(const Occupancy& o, int depth, int level, uint32_t x, uint32_t y, uint32_t z,
                   std::vector<uint8_t>& want) {
  uint64_t n = 0;
  if (level == depth) {
    n = o.at(x, y, z) ? 1 : 0;
  } else {
    for (int c = 0; c < 8; ++c)
      n += reference(o, depth, level + 1, 2 * x + (c & 1), 2 * y + ((c >> 1) & 1), 2 * z + (c >> 2), want);
  }
  const uint64_t side = uint64_t(1) << (depth - level), volume = side * side * side;
  want[size_t(tvray_octree_node_index(level, x, y, z))] =
      n == 0 ? TVRAY_OCT_EMPTY : n == volume ? TVRAY_OCT_FULL : TVRAY_OCT_MIXED;
  return n;
}

cl::Buffer upload(const std::vector<uint8_t>& occ) { return test::upload_occupancy(device(), occ); }

struct Stats {
  size_t leaves = 0, full_above_finest = 0, empty_above_finest = 0, mixed = 0;
};

// Every invariant of one built tree against the occupancy it was built from.
Stats check_tree(const Octree& tree, const Occupancy& o) {
  const int D = expected_depth(o.cells);
  REQUIRE(tree.depth() == D);
  REQUIRE(tree.cells() == o.cells);
  const uint64_t count = tvray_octree_node_count(D);
  REQUIRE(tree.node_count() == count);
  REQUIRE(tree.size_bytes() == count);
  const std::vector<uint8_t> got = tree.read_back();
  REQUIRE(got.size() == count);

  // 1. Every node's code equals the host recursion's.
  std::vector<uint8_t> want(size_t(count), 0xff);
  reference(o, D, 0, 0, 0, 0, want);
  size_t bad = 0, first_bad = 0;
  for (size_t i = 0; i < want.size(); ++i) {
    REQUIRE(want[i] != 0xff);  // the recursion reached every node: the layout has no holes
    if (got[i] != want[i] && bad++ == 0) first_bad = i;
  }
  INFO("first mismatching node " << first_bad);
  CHECK(bad == 0);

  // 2. Finest level: padding EMPTY, real cells their occupancy.
  const uint32_t side = 1u << D;
  size_t bad_pad = 0, bad_leaf = 0;
  for (uint32_t z = 0; z < side; ++z)
    for (uint32_t y = 0; y < side; ++y)
      for (uint32_t x = 0; x < side; ++x) {
        const uint8_t c = got[size_t(tvray_octree_node_index(D, x, y, z))];
        if (!o.exists(x, y, z))
          bad_pad += c != TVRAY_OCT_EMPTY;
        else
          bad_leaf += c != (o.at(x, y, z) ? TVRAY_OCT_FULL : TVRAY_OCT_EMPTY);
      }
  CHECK(bad_pad == 0);
  CHECK(bad_leaf == 0);

  // 3. The tree's leaves (EMPTY/FULL nodes reached through MIXED ones) tile
  // the padded root exactly once; no occupied cell inside an EMPTY leaf, every
  // cell of a FULL leaf real and occupied; no MIXED node at the finest level.
  Stats s;
  std::vector<uint8_t> covered(size_t(side) * side * side, 0);
  size_t bad_empty = 0, bad_full = 0, mixed_finest = 0;
  struct Item {
    int level;
    uint32_t x, y, z;
  };
  std::vector<Item> stack{{0, 0, 0, 0}};
  while (!stack.empty()) {
    const Item it = stack.back();
    stack.pop_back();
    const tvray_oct_index node = tvray_octree_node_index(it.level, it.x, it.y, it.z);
    const uint8_t c = got[size_t(node)];
    if (c == TVRAY_OCT_MIXED) {
      ++s.mixed;
      if (it.level == D) {
        ++mixed_finest;
        continue;
      }
      for (int k = 0; k < 8; ++k) {
        const Item ch{it.level + 1, 2 * it.x + (k & 1), 2 * it.y + ((k >> 1) & 1), 2 * it.z + (k >> 2)};
        CHECK(tvray_octree_child(it.level, node, k) == tvray_octree_node_index(ch.level, ch.x, ch.y, ch.z));
        stack.push_back(ch);
      }
      continue;
    }
    ++s.leaves;
    if (it.level < D) (c == TVRAY_OCT_FULL ? s.full_above_finest : s.empty_above_finest)++;
    const uint32_t n = 1u << (D - it.level);
    for (uint32_t z = it.z * n; z < (it.z + 1) * n; ++z)
      for (uint32_t y = it.y * n; y < (it.y + 1) * n; ++y)
        for (uint32_t x = it.x * n; x < (it.x + 1) * n; ++x) {
          ++covered[(size_t(z) * side + y) * side + x];
          if (c == TVRAY_OCT_EMPTY) bad_empty += o.at(x, y, z);
          if (c == TVRAY_OCT_FULL) bad_full += !o.at(x, y, z);  // padding or unoccupied
        }
  }
  size_t bad_cover = 0;
  for (uint8_t v : covered) bad_cover += v != 1;
  CHECK(bad_cover == 0);
  CHECK(bad_empty == 0);
  CHECK(bad_full == 0);
  CHECK(mixed_finest == 0);
  return s;
}

}  // namespace

TEST_CASE("octree layout helpers", "[octree]") {
  const uint64_t offsets[] = {0, 1, 9, 73, 585, 4681, 37449};
  for (int L = 0; L + 1 < 7; ++L) {
    CHECK(tvray_octree_level_offset(L) == offsets[L]);
    CHECK(tvray_octree_level_size(L) == uint64_t(1) << (3 * L));
    CHECK(tvray_octree_node_count(L) == offsets[L + 1]);
  }
  uint64_t sum = 0;  // 1 + 8 + ... + 8^L, no overflow up to the deepest tree
  for (int L = 0; L <= TVRAY_OCT_MAX_DEPTH; ++L) {
    CHECK(tvray_octree_level_offset(L) == sum);
    sum += tvray_octree_level_size(L);
    CHECK(tvray_octree_node_count(L) == sum);
  }

  // Every node of levels 0..4: a unique index inside its level, children
  // contiguous in Morton order, parent the inverse.
  for (int L = 0; L <= 4; ++L) {
    const uint32_t n = 1u << L;
    std::vector<uint8_t> seen(size_t(tvray_octree_level_size(L)), 0);
    for (uint32_t z = 0; z < n; ++z)
      for (uint32_t y = 0; y < n; ++y)
        for (uint32_t x = 0; x < n; ++x) {
          const tvray_oct_index i = tvray_octree_node_index(L, x, y, z);
          REQUIRE(i >= tvray_octree_level_offset(L));
          REQUIRE(i < tvray_octree_level_offset(L + 1));
          ++seen[size_t(i - tvray_octree_level_offset(L))];
          const tvray_oct_index first = tvray_octree_child(L, i, 0);
          for (int c = 0; c < 8; ++c) {
            const tvray_oct_index ch = tvray_octree_child(L, i, c);
            CHECK(ch == first + tvray_oct_index(c));
            CHECK(ch == tvray_octree_node_index(L + 1, 2 * x + (c & 1), 2 * y + ((c >> 1) & 1), 2 * z + (c >> 2)));
            CHECK(tvray_octree_parent(L + 1, ch) == i);
          }
        }
    for (uint8_t s : seen) REQUIRE(s == 1);
  }

  std::mt19937 rng(7);
  std::uniform_int_distribution<uint32_t> u(0, (1u << 21) - 1);
  for (int i = 0; i < 10000; ++i) {
    const uint32_t x = u(rng), y = u(rng), z = u(rng);
    uint32_t a, b, c;
    tvray_morton_decode(tvray_morton_encode(x, y, z), &a, &b, &c);
    REQUIRE(a == x);
    REQUIRE(b == y);
    REQUIRE(c == z);
  }
  CHECK(tvray_morton_encode(1, 0, 0) == 1);
  CHECK(tvray_morton_encode(0, 1, 0) == 2);
  CHECK(tvray_morton_encode(0, 0, 1) == 4);
  CHECK(tvray_morton_encode(2, 0, 0) == 8);

  CHECK(Octree::depth_for({1, 1, 1}) == 0);
  CHECK(Octree::depth_for({2, 1, 1}) == 1);
  CHECK(Octree::depth_for({5, 3, 7}) == 3);
  CHECK(Octree::depth_for({8, 8, 8}) == 3);
  CHECK(Octree::depth_for({33, 20, 9}) == 6);
}

TEST_CASE("device octree equals the host recursion on random occupancy", "[octree]") {
  std::mt19937 rng(2026);
  Stats total;
  for (Dims d : {Dims{1, 1, 1}, Dims{5, 3, 7}, Dims{8, 8, 8}, Dims{16, 16, 16}, Dims{33, 20, 9}}) {
    for (int block : {1, 2, 4}) {
      for (double p : {0.0, 0.05, 0.5, 0.95, 1.0}) {
        if (block > 1 && (p == 0.0 || p == 1.0)) continue;  // same as block 1
        INFO("cells " << to_string(d) << " block " << block << " p " << p);
        const Occupancy o = random_occupancy(d, p, block, rng);
        Octree tree(device());
        tree.build(upload(o.occ), d);
        const Stats s = check_tree(tree, o);
        total.full_above_finest += s.full_above_finest;
        total.empty_above_finest += s.empty_above_finest;
        total.mixed += s.mixed;
        const std::vector<uint8_t> nodes = tree.read_back();
        const bool cube = d.x == d.y && d.y == d.z && (d.x & (d.x - 1)) == 0;
        if (p == 0.0) CHECK(nodes[0] == TVRAY_OCT_EMPTY);
        if (p == 1.0) CHECK(nodes[0] == (cube ? TVRAY_OCT_FULL : TVRAY_OCT_MIXED));  // padding is EMPTY
      }
    }
  }
  // The patterns really exercise every code above the finest level.
  CHECK(total.full_above_finest > 0);
  CHECK(total.empty_above_finest > 0);
  CHECK(total.mixed > 0);
}

TEST_CASE("octree from an EmptinessGrid of a step-TF volume", "[octree]") {
  // Voxels 0 or 255 in random 3-voxel blocks; the TF is transparent below
  // entry 600 and opaque from it, so with cell size 1 a cell is occupied iff
  // a 255 lies in its 3x3x3 apron neighbourhood (known on the host).
  std::mt19937 rng(99);
  const TransferFunction tf = test::step_tf_600();
  RenderSettings settings;
  settings.range = {0, 255};
  for (Dims d : {Dims{1, 1, 1}, Dims{5, 3, 7}, Dims{8, 8, 8}, Dims{16, 16, 16}, Dims{33, 20, 9}}) {
    const Occupancy hot = random_occupancy(d, 0.08, 3, rng);  // voxels of 255
    Volume v = test::hot_volume(hot);
    Occupancy known{d, std::vector<uint8_t>(d.count(), 0)};
    for (int64_t z = 0; z < d.z; ++z)
      for (int64_t y = 0; y < d.y; ++y)
        for (int64_t x = 0; x < d.x; ++x) {
          bool any = false;
          for (int dz = -1; dz <= 1; ++dz)
            for (int dy = -1; dy <= 1; ++dy)
              for (int dx = -1; dx <= 1; ++dx) any = any || hot.at(x + dx, y + dy, z + dz);
          known.occ[(size_t(z) * d.y + size_t(y)) * d.x + size_t(x)] = any;
        }
    INFO("cells " << to_string(d));
    EmptinessGrid grid(device(), 1);
    grid.build(v);
    grid.classify(tf, settings);
    REQUIRE(grid.read_back().occupied == known.occ);
    Octree tree(device());
    tree.build(grid);
    check_tree(tree, known);
  }
}

TEST_CASE("octree launches are recorded per level; bad grids throw", "[octree]") {
  std::mt19937 rng(5);
  const Occupancy o = random_occupancy({20, 9, 13}, 0.3, 2, rng);
  const auto& times = device().launch_times();
  auto launches = [&](const std::string& name) { return times.count(name) ? times.at(name).second : 0; };
  const int before[] = {launches("octree_leaves"), launches("octree_level[0]"), launches("octree_level[4]")};
  Octree tree(device());
  tree.build(upload(o.occ), o.cells);
  CHECK(tree.depth() == 5);
  CHECK(launches("octree_leaves") == before[0] + 1);
  CHECK(launches("octree_level[0]") == before[1] + 1);
  CHECK(launches("octree_level[4]") == before[2] + 1);
  CHECK(tree.times().level_ms.size() == 5);
  check_tree(tree, o);

  Octree fresh(device());
  CHECK_THROWS_AS(fresh.read_back(), Error);
  CHECK_THROWS_AS(fresh.build(upload(o.occ), Dims{0, 4, 4}), Error);
}

// At a size the small cases do not reach; build times are the bench's (tvray bench, build_phases).
TEST_CASE("octree of 128^3 cells equals its occupancy", "[octree]") {
  std::mt19937 rng(128);
  const Dims d{128, 128, 128};
  const Occupancy o = random_occupancy(d, 0.4, 4, rng);
  const cl::Buffer occ = upload(o.occ);
  Octree tree(device());
  tree.build(occ, d);
  CHECK(tree.depth() == 7);
  check_tree(tree, o);
}
