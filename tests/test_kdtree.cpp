// The device kd-tree (thesis 4.2) against the host build of the same shared
// functions (byte for byte, both slab searches, both node layouts), and every
// tree against an independent brute-force oracle of the rules of figs
// 4.2/4.3 written here from the definitions: slab emptiness by counting the
// slab's cells, maximal runs enumerated, then the split rules. Also the tree
// invariants (leaves tile the root, EMPTY leaves hold no occupied cell, FULL
// leaves only occupied ones, MIXED leaves both and only at max depth, children
// partition the parent, unused slots UNUSED), the
// hand-worked cases of fig 4.2/4.3, the live counts per depth, the
// EmptinessGrid path, bad input, and construct_depth times at 128^3 cells.
#include <catch2/catch.hpp>

#include <cmath>
#include <cstdio>
#include <cstring>
#include <random>
#include <string>

#include "device_test_util.hpp"
#include "host/skip/kdtree/kdtree_host_reference.hpp"
#include "kernels/kdtree.h"
#include "occupancy_test_util.hpp"
#include "render_test_util.hpp"
#include "tvray/base/error.hpp"
#include "tvray/skip/emptiness_grid.hpp"
#include "tvray/skip/kdtree.hpp"

using namespace tvray;
using test::Occupancy;
using test::random_occupancy;

namespace {

unsigned test_seed() {
  static const unsigned seed = [] {
    const unsigned s = Catch::rngSeed() != 0 ? Catch::rngSeed() : 4242u;  // --rng-seed N overrides
    std::printf("test_kdtree: random grids use seed %u\n", s);
    return s;
  }();
  return seed;
}

Occupancy empty_grid(Dims d) { return test::empty_occupancy(d); }
Occupancy full_grid(Dims d) { return test::full_occupancy(d); }

// Cells whose centre lies at distance [r0, r1) from c.
Occupancy sphere_shell(Dims d, double cx, double cy, double cz, double r0, double r1) {
  Occupancy o = empty_grid(d);
  for (uint32_t z = 0; z < d.z; ++z)
    for (uint32_t y = 0; y < d.y; ++y)
      for (uint32_t x = 0; x < d.x; ++x) {
        const double dx = x + 0.5 - cx, dy = y + 0.5 - cy, dz = z + 0.5 - cz;
        const double r = std::sqrt(dx * dx + dy * dy + dz * dz);
        o.set(int(x), int(y), int(z), r >= r0 && r < r1);
      }
  return o;
}

// Cells with coordinate `at` on `axis` (a one-cell-thick slab).
Occupancy slab(Dims d, int axis, int at) {
  Occupancy o = empty_grid(d);
  for (uint32_t z = 0; z < d.z; ++z)
    for (uint32_t y = 0; y < d.y; ++y)
      for (uint32_t x = 0; x < d.x; ++x) o.set(int(x), int(y), int(z), int(axis == 0 ? x : axis == 1 ? y : z) == at);
  return o;
}

struct Box {
  int a[3], b[3];
  uint64_t volume() const { return uint64_t(b[0] - a[0]) * uint64_t(b[1] - a[1]) * uint64_t(b[2] - a[2]); }
};

uint64_t brute_count(const Occupancy& o, const Box& box) {
  uint64_t n = 0;
  for (int z = box.a[2]; z < box.b[2]; ++z)
    for (int y = box.a[1]; y < box.b[1]; ++y)
      for (int x = box.a[0]; x < box.b[0]; ++x) n += o.at(x, y, z);
  return n;
}

// The thickest run of empty slabs by enumeration of maximal runs: axis -1 if none.
struct Run {
  int axis = -1, lo = 0, hi = 0;
};
Run oracle_run(const Occupancy& o, const Box& box) {
  Run best;
  for (int k = 0; k < 3; ++k) {
    std::vector<bool> empty;
    for (int i = box.a[k]; i < box.b[k]; ++i) {
      Box s = box;
      s.a[k] = i;
      s.b[k] = i + 1;
      empty.push_back(brute_count(o, s) == 0);
    }
    for (size_t i = 0; i < empty.size();) {
      if (!empty[i]) {
        ++i;
        continue;
      }
      size_t j = i;
      while (j < empty.size() && empty[j]) ++j;
      if (int(j - i) > best.hi - best.lo) best = Run{k, box.a[k] + int(i), box.a[k] + int(j)};
      i = j;
    }
  }
  return best;
}

// The rules of figs 4.2/4.3 from the definitions (see kernels/kdtree.h).
struct Decision {
  int dim = 0, plane = 0;
  bool left_empty = false, right_empty = false;
};
Decision oracle(const Occupancy& o, const Box& box, int depth, int max_depth) {
  const uint64_t n = brute_count(o, box), vol = box.volume();
  if (n == 0) return Decision{TVRAY_KD_EMPTY};
  if (n == vol) return Decision{vol == 1 ? TVRAY_KD_CELL : TVRAY_KD_FULL};
  if (depth >= max_depth) return Decision{TVRAY_KD_MIXED};
  const Run r = oracle_run(o, box);
  if (r.axis >= 0) {
    const int lo = box.a[r.axis], hi = box.b[r.axis];
    if (r.lo == lo) return Decision{r.axis, r.hi, true, false};
    if (r.hi == hi) return Decision{r.axis, r.lo, false, true};
    const double c = 0.5 * (lo + hi);
    return Decision{r.axis, std::abs(r.hi - c) < std::abs(r.lo - c) ? r.hi : r.lo};
  }
  int k = 0;
  for (int j = 1; j < 3; ++j)
    if (box.b[j] - box.a[j] > box.b[k] - box.a[k]) k = j;
  return Decision{k, (box.a[k] + box.b[k]) / 2};
}

struct Uploaded {
  cl::Buffer occupied, summed;
};
Uploaded upload(const Occupancy& o) {
  const std::vector<uint32_t> s = kd_summed_table(o.occ, o.cells);
  cl_int err = CL_SUCCESS;
  Uploaded u;
  u.occupied = cl::Buffer(device().context(), CL_MEM_READ_ONLY | CL_MEM_COPY_HOST_PTR, o.occ.size(),
                          const_cast<uint8_t*>(o.occ.data()), &err);
  cl_check(err, "clCreateBuffer", "test occupancy");
  u.summed = cl::Buffer(device().context(), CL_MEM_READ_ONLY | CL_MEM_COPY_HOST_PTR, s.size() * sizeof(uint32_t),
                        const_cast<uint32_t*>(s.data()), &err);
  cl_check(err, "clCreateBuffer", "test summed table");
  return u;
}

bool same_bytes(const std::vector<tvray_kd_node_box8>& a, const std::vector<tvray_kd_node_box8>& b) {
  return a.size() == b.size() && std::memcmp(a.data(), b.data(), a.size() * sizeof(a[0])) == 0;
}

size_t first_difference(const std::vector<tvray_kd_node_box8>& a, const std::vector<tvray_kd_node_box8>& b) {
  for (size_t i = 0; i < std::min(a.size(), b.size()); ++i)
    if (std::memcmp(&a[i], &b[i], sizeof(a[i])) != 0) return i;
  return std::min(a.size(), b.size());
}

struct TreeStats {
  size_t inner = 0, empty = 0, full = 0, cell = 0, mixed = 0, unused = 0;
  std::vector<uint32_t> launched;  // per depth: nodes construct_depth must have decided
};

// Every invariant of one tree (box8 array) against its occupancy, and every
// decision against the oracle. Boxes are followed from the root through the
// split planes (as a compact2 traversal would) and compared with box8's.
TreeStats check_tree(const std::vector<tvray_kd_node_box8>& t, const Occupancy& o, int max_depth) {
  const uint32_t slots = tvray_kd_slot_count(max_depth);
  REQUIRE(t.size() == slots);
  TreeStats s;
  s.launched.assign(size_t(max_depth) + 1, 0);
  std::vector<uint8_t> visited(slots, 0), covered(o.occ.size(), 0);
  size_t bad_box = 0, bad_oracle = 0, bad_inner = 0, bad_empty = 0, bad_full = 0, bad_cell = 0, bad_mixed = 0,
         bad_leaf_plane = 0;
  size_t first_bad = SIZE_MAX;
  auto fail = [&](size_t& counter, uint32_t slot) {
    if (counter++ == 0 && first_bad == SIZE_MAX) first_bad = slot;
  };
  struct Item {
    uint32_t slot;
    int depth;
    Box box;
  };
  std::vector<Item> stack{{0, 0, Box{{0, 0, 0}, {int(o.cells.x), int(o.cells.y), int(o.cells.z)}}}};
  while (!stack.empty()) {
    const Item it = stack.back();
    stack.pop_back();
    REQUIRE(it.slot < slots);
    REQUIRE(visited[it.slot] == 0);
    visited[it.slot] = 1;
    const tvray_kd_node_box8& n = t[it.slot];
    for (int k = 0; k < 3; ++k)
      if (n.box_min[k] != it.box.a[k] || n.box_max_incl[k] + 1 != it.box.b[k]) {
        fail(bad_box, it.slot);
        break;
      }
    const Decision want = oracle(o, it.box, it.depth, max_depth);
    if (n.split_dim != want.dim || n.split_plane != (tvray_kd_is_leaf(want.dim) ? 0 : want.plane))
      fail(bad_oracle, it.slot);
    // Launched: the root, and every node its parent did not write EMPTY.
    const bool written_by_parent = it.slot > 0 && n.split_dim == TVRAY_KD_EMPTY;
    if (!written_by_parent) ++s.launched[size_t(it.depth)];
    const uint64_t count = brute_count(o, it.box), vol = it.box.volume();
    if (!tvray_kd_is_leaf(n.split_dim)) {
      ++s.inner;
      const int k = n.split_dim, p = n.split_plane;
      // An inner node is mixed, above the max depth, split strictly inside.
      if (!(count > 0 && count < vol && it.depth < max_depth && p > it.box.a[k] && p < it.box.b[k])) {
        fail(bad_inner, it.slot);
        continue;
      }
      Item l{tvray_kd_left(it.slot), it.depth + 1, it.box}, r{tvray_kd_right(it.slot), it.depth + 1, it.box};
      l.box.b[k] = p;
      r.box.a[k] = p;
      if (l.box.volume() + r.box.volume() != vol) fail(bad_inner, it.slot);
      stack.push_back(r);
      stack.push_back(l);
      continue;
    }
    if (n.split_plane != 0) fail(bad_leaf_plane, it.slot);
    switch (n.split_dim) {
      case TVRAY_KD_EMPTY:
        ++s.empty;
        if (count != 0) fail(bad_empty, it.slot);
        break;
      case TVRAY_KD_FULL:
        ++s.full;
        // Entirely occupied; never one cell (that is CELL).
        if (count != vol || vol < 2) fail(bad_full, it.slot);
        break;
      case TVRAY_KD_MIXED:
        ++s.mixed;
        // Only at max depth, and holds both occupied and empty cells.
        if (it.depth != max_depth || count == 0 || count == vol) fail(bad_mixed, it.slot);
        break;
      case TVRAY_KD_CELL:
        ++s.cell;
        if (vol != 1 || count != 1) fail(bad_cell, it.slot);
        break;
      default:
        fail(bad_oracle, it.slot);  // UNUSED (or garbage) reached from the root
        continue;
    }
    for (int z = it.box.a[2]; z < it.box.b[2]; ++z)
      for (int y = it.box.a[1]; y < it.box.b[1]; ++y)
        for (int x = it.box.a[0]; x < it.box.b[0]; ++x) ++covered[o.index(x, y, z)];
  }
  size_t bad_cover = 0, bad_unused = 0;
  for (uint8_t c : covered) bad_cover += c != 1;
  tvray_kd_node_box8 unused{};
  unused.split_dim = TVRAY_KD_UNUSED;
  for (uint32_t i = 0; i < slots; ++i) {
    if (visited[i]) continue;
    ++s.unused;
    if (std::memcmp(&t[i], &unused, sizeof(unused)) != 0) fail(bad_unused, i);
  }
  const int bad_depth = first_bad == SIZE_MAX ? -1 : tvray_kd_depth_of(uint32_t(first_bad));
  INFO("first bad slot " << first_bad << " (depth " << bad_depth << ")");
  CHECK(bad_box == 0);
  CHECK(bad_oracle == 0);
  CHECK(bad_inner == 0);
  CHECK(bad_empty == 0);
  CHECK(bad_full == 0);
  CHECK(bad_mixed == 0);
  CHECK(bad_cell == 0);
  CHECK(bad_leaf_plane == 0);
  CHECK(bad_cover == 0);
  CHECK(bad_unused == 0);
  return s;
}

// Builds on the device with both searches and checks everything against the
// host reference and the oracle. Returns the stats of the tree.
TreeStats check_all(const Occupancy& o, int max_depth) {
  INFO("cells " << to_string(o.cells) << ", max depth " << max_depth);
  const std::vector<tvray_kd_node_box8> host = build_kdtree_host(o.occ, o.cells, max_depth, SlabSearch::Summed);
  const std::vector<tvray_kd_node_box8> host_scan = build_kdtree_host(o.occ, o.cells, max_depth, SlabSearch::Scan);
  CHECK(same_bytes(host, host_scan));
  const TreeStats stats = check_tree(host, o, max_depth);
  const Uploaded u = upload(o);
  // The summed search runs a work-item per node, a work-group per node, or
  // groups for the depths with at most 3 live nodes and items below.
  struct Variant {
    SlabSearch search;
    uint32_t group_nodes_max;
  };
  for (Variant var : {Variant{SlabSearch::Scan, 0}, Variant{SlabSearch::Summed, 0},
                      Variant{SlabSearch::Summed, UINT32_MAX}, Variant{SlabSearch::Summed, 3}}) {
    const SlabSearch search = var.search;
    INFO("search " << slab_search_name(search) << ", work-groups for depths of <= " << var.group_nodes_max
                   << " live nodes");
    KdTree tree(device());
    tree.set_group_nodes_max(var.group_nodes_max);
    tree.build(u.occupied, u.summed, o.cells, max_depth, search);
    REQUIRE(tree.max_depth() == max_depth);
    REQUIRE(tree.cells() == o.cells);
    REQUIRE(tree.slot_count() == tvray_kd_slot_count(max_depth));
    const std::vector<tvray_kd_node_box8> box8 = kd_read_back_box8(tree);
    const std::vector<tvray_kd_node_compact2> compact2 = kd_read_back_compact2(tree);
    INFO("first differing slot " << first_difference(box8, host));
    CHECK(same_bytes(box8, host));
    REQUIRE(compact2.size() == box8.size());
    size_t bad_compact = 0;
    for (size_t i = 0; i < box8.size(); ++i)
      bad_compact += compact2[i].split_dim != box8[i].split_dim || compact2[i].split_plane != box8[i].split_plane;
    CHECK(bad_compact == 0);
    // One launch per depth down to the deepest live node, each over exactly
    // the nodes it decided.
    std::vector<uint32_t> want = stats.launched;
    while (!want.empty() && want.back() == 0) want.pop_back();
    CHECK(tree.times().live == want);
    CHECK(tree.times().depth_ms.size() == want.size());
  }
  return stats;
}

// 2-D-like grids (z extent 1) from rows of text, row 0 first ('#' occupied).
Occupancy from_rows(const std::vector<std::string>& rows) {
  Occupancy o = empty_grid(Dims{uint32_t(rows[0].size()), uint32_t(rows.size()), 1});
  for (size_t y = 0; y < rows.size(); ++y)
    for (size_t x = 0; x < rows[y].size(); ++x) o.set(int(x), int(y), 0, rows[y][x] == '#');
  return o;
}

struct SlabAnswer {
  uint32_t count;
  int axis, lo, hi;
};
SlabAnswer slabs_scan(const Occupancy& o, tvray_cell3 a, tvray_cell3 b) {
  SlabAnswer r{};
  const tvray_cell3 d = tvray_make_cell3(int(o.cells.x), int(o.cells.y), int(o.cells.z));
  r.count = tvray_kd_max_empty_slabs_scan(o.occ.data(), d, a, b, &r.axis, &r.lo, &r.hi);
  return r;
}
SlabAnswer slabs_summed(const Occupancy& o, const std::vector<uint32_t>& table, tvray_cell3 a, tvray_cell3 b) {
  SlabAnswer r{};
  const tvray_cell3 d = tvray_make_cell3(int(o.cells.x), int(o.cells.y), int(o.cells.z));
  r.count = tvray_kd_max_empty_slabs_summed(table.data(), d, a, b, &r.axis, &r.lo, &r.hi);
  return r;
}

// The root's decision through the shared functions (both searches must agree).
tvray_kd_split root_split(const Occupancy& o, int max_depth = 24) {
  const tvray_cell3 d = tvray_make_cell3(int(o.cells.x), int(o.cells.y), int(o.cells.z));
  const std::vector<uint32_t> table = kd_summed_table(o.occ, o.cells);
  const tvray_kd_split s = tvray_kd_decide_scan(o.occ.data(), d, tvray_make_cell3(0, 0, 0), d, 0, max_depth);
  const tvray_kd_split t = tvray_kd_decide_summed(table.data(), d, tvray_make_cell3(0, 0, 0), d, 0, max_depth);
  CHECK(s.split_dim == t.split_dim);
  CHECK(s.split_plane == t.split_plane);
  CHECK(s.left_empty == t.left_empty);
  CHECK(s.right_empty == t.right_empty);
  return s;
}

// The device tree built with both searches (checked equal to each other and to the host build).
std::vector<tvray_kd_node_box8> device_tree(const Occupancy& o, int max_depth) {
  const Uploaded u = upload(o);
  KdTree scan(device()), summed(device());
  scan.build(u.occupied, u.summed, o.cells, max_depth, SlabSearch::Scan);
  summed.build(u.occupied, u.summed, o.cells, max_depth, SlabSearch::Summed);
  const std::vector<tvray_kd_node_box8> a = kd_read_back_box8(scan), b = kd_read_back_box8(summed);
  CHECK(same_bytes(a, b));
  CHECK(same_bytes(a, build_kdtree_host(o.occ, o.cells, max_depth)));
  return a;
}

std::string node_str(const tvray_kd_node_box8& n) {
  return std::to_string(n.split_dim) + "@" + std::to_string(n.split_plane) + " [" + std::to_string(n.box_min[0]) +
         "," + std::to_string(n.box_min[1]) + "," + std::to_string(n.box_min[2]) + "].." +
         std::to_string(n.box_max_incl[0]) + "," + std::to_string(n.box_max_incl[1]) + "," +
         std::to_string(n.box_max_incl[2]);
}

void check_node(const std::vector<tvray_kd_node_box8>& t, uint32_t slot, int dim, int plane, Box box) {
  INFO("slot " << slot << ": " << node_str(t[slot]));
  CHECK(int(t[slot].split_dim) == dim);
  CHECK(int(t[slot].split_plane) == plane);
  for (int k = 0; k < 3; ++k) {
    CHECK(int(t[slot].box_min[k]) == box.a[k]);
    CHECK(int(t[slot].box_max_incl[k]) + 1 == box.b[k]);
  }
}

}  // namespace

TEST_CASE("kd-tree layout helpers and node sizes", "[kdtree]") {
  CHECK(sizeof(tvray_kd_node_box8) == 8);
  CHECK(sizeof(tvray_kd_node_compact2) == 2);
  CHECK(sizeof(tvray_kd_live) == 12);
  CHECK(tvray_kd_slot_count(0) == 1);
  CHECK(tvray_kd_slot_count(3) == 15);
  CHECK(tvray_kd_slot_count(24) == (1u << 25) - 1);
  CHECK(tvray_kd_slot_count(27) == (1u << 28) - 1);
  for (uint32_t i = 0; i < 1000; ++i) {
    CHECK(tvray_kd_parent(tvray_kd_left(i)) == i);
    CHECK(tvray_kd_parent(tvray_kd_right(i)) == i);
    CHECK(tvray_kd_is_left_child(tvray_kd_left(i)));
    CHECK_FALSE(tvray_kd_is_left_child(tvray_kd_right(i)));
    CHECK(tvray_kd_depth_of(tvray_kd_left(i)) == tvray_kd_depth_of(i) + 1);
  }
  CHECK(tvray_kd_depth_of(0) == 0);
  CHECK(tvray_kd_depth_of(6) == 2);
  CHECK(tvray_kd_depth_of(7) == 3);
  CHECK(parse_slab_search("scan") == SlabSearch::Scan);
  CHECK(parse_slab_search("summed") == SlabSearch::Summed);
  CHECK(std::string(slab_search_name(SlabSearch::Scan)) == "scan");
  CHECK(std::string(slab_search_name(SlabSearch::Summed)) == "summed");
  CHECK_THROWS_AS(parse_slab_search("sum"), Error);
}

TEST_CASE("kd-tree split rules on hand-worked 2-D-like boxes (figs 4.2, 4.3)", "[kdtree]") {
  SECTION("run touching the lower boundary: split at run_max, left child EMPTY") {
    const Occupancy o = from_rows({"...#####", "...#####", "...#####", "...#####"});
    const tvray_kd_split s = root_split(o);
    CHECK(s.split_dim == 0);
    CHECK(s.split_plane == 3);
    CHECK(s.left_empty == 1);
    CHECK(s.right_empty == 0);
    const auto t = device_tree(o, 24);  // the default max depth: 2^25 - 1 slots, 3 used
    check_node(t, 0, 0, 3, Box{{0, 0, 0}, {8, 4, 1}});
    check_node(t, 1, TVRAY_KD_EMPTY, 0, Box{{0, 0, 0}, {3, 4, 1}});
    check_node(t, 2, TVRAY_KD_FULL, 0, Box{{3, 0, 0}, {8, 4, 1}});
    CHECK(t[3].split_dim == TVRAY_KD_UNUSED);
    CHECK(t.back().split_dim == TVRAY_KD_UNUSED);
    check_tree(t, o, 24);
  }
  SECTION("run touching the upper boundary: split at run_min, right child EMPTY") {
    const Occupancy o = from_rows({"#####...", "#####...", "##......", "#####..."});
    const tvray_kd_split s = root_split(o);
    CHECK(s.split_dim == 0);
    CHECK(s.split_plane == 5);
    CHECK(s.left_empty == 0);
    CHECK(s.right_empty == 1);
    const auto t = device_tree(o, 12);
    check_node(t, 0, 0, 5, Box{{0, 0, 0}, {8, 4, 1}});
    check_node(t, 2, TVRAY_KD_EMPTY, 0, Box{{5, 0, 0}, {8, 4, 1}});
    // Left [0,5)x[0,4): x slabs 2..4 are occupied in rows 0,1,3, y none
    // empty: the run is empty -> middle of the longest axis x: 2.
    check_node(t, 1, 0, 2, Box{{0, 0, 0}, {5, 4, 1}});
    check_node(t, 3, TVRAY_KD_FULL, 0, Box{{0, 0, 0}, {2, 4, 1}});
    // [2,5)x[0,4): row 2 is empty (y run [2,3), interior, centre 2:
    // |2-2| = 0 < |3-2| -> split y = 2).
    check_node(t, 4, 1, 2, Box{{2, 0, 0}, {5, 4, 1}});
    check_tree(t, o, 12);
  }
  SECTION("interior run, run_min nearer the centre") {
    const Occupancy o = from_rows({"###......#", "###......#"});
    const tvray_kd_split s = root_split(o);
    CHECK(s.split_dim == 0);
    CHECK(s.split_plane == 3);  // run [3,9), centre 5: |3-5| = 2 < |9-5| = 4
    CHECK(s.left_empty == 0);
    CHECK(s.right_empty == 0);
    const auto t = device_tree(o, 12);
    check_node(t, 0, 0, 3, Box{{0, 0, 0}, {10, 2, 1}});
    check_node(t, 1, TVRAY_KD_FULL, 0, Box{{0, 0, 0}, {3, 2, 1}});
    check_node(t, 2, 0, 9, Box{{3, 0, 0}, {10, 2, 1}});  // run [3,9) now touches the lower boundary
    check_node(t, 5, TVRAY_KD_EMPTY, 0, Box{{3, 0, 0}, {9, 2, 1}});
    check_node(t, 6, TVRAY_KD_FULL, 0, Box{{9, 0, 0}, {10, 2, 1}});
    check_tree(t, o, 12);
  }
  SECTION("interior run, run_max nearer the centre") {
    const Occupancy o = from_rows({"#......###", "#......###"});
    const tvray_kd_split s = root_split(o);
    CHECK(s.split_dim == 0);
    CHECK(s.split_plane == 7);  // run [1,7), centre 5: |7-5| = 2 < |1-5| = 4
    CHECK(s.left_empty == 0);
    CHECK(s.right_empty == 0);
    const auto t = device_tree(o, 12);
    check_node(t, 0, 0, 7, Box{{0, 0, 0}, {10, 2, 1}});
    check_node(t, 1, 0, 1, Box{{0, 0, 0}, {7, 2, 1}});  // run [1,7) touches the upper boundary
    check_node(t, 2, TVRAY_KD_FULL, 0, Box{{7, 0, 0}, {10, 2, 1}});
    check_node(t, 3, TVRAY_KD_FULL, 0, Box{{0, 0, 0}, {1, 2, 1}});
    check_node(t, 4, TVRAY_KD_EMPTY, 0, Box{{1, 0, 0}, {7, 2, 1}});
    check_tree(t, o, 12);
  }
  SECTION("interior run equally near both ways: run_min") {
    const Occupancy o = from_rows({"#........#"});
    const tvray_kd_split s = root_split(o);
    CHECK(s.split_dim == 0);
    CHECK(s.split_plane == 1);  // run [1,9), centre 5: |1-5| = |9-5|
    check_tree(device_tree(o, 12), o, 12);
  }
  SECTION("no empty slab: middle of the longest axis") {
    const Occupancy diag = from_rows({"#...", ".#..", "..#.", "...#"});
    tvray_kd_split s = root_split(diag);
    CHECK(s.split_dim == 0);  // x and y equally long: x
    CHECK(s.split_plane == 2);
    CHECK(s.left_empty == 0);
    CHECK(s.right_empty == 0);
    const auto t = device_tree(diag, 12);
    check_node(t, 0, 0, 2, Box{{0, 0, 0}, {4, 4, 1}});
    check_node(t, 1, 1, 2, Box{{0, 0, 0}, {2, 4, 1}});  // rows 2, 3 empty: upper boundary
    check_node(t, 4, TVRAY_KD_EMPTY, 0, Box{{0, 2, 0}, {2, 4, 1}});
    check_node(t, 3, 0, 1, Box{{0, 0, 0}, {2, 2, 1}});  // the 2x2 diagonal: no empty slab, x
    check_node(t, 7, 1, 1, Box{{0, 0, 0}, {1, 2, 1}});
    check_node(t, 15, TVRAY_KD_CELL, 0, Box{{0, 0, 0}, {1, 1, 1}});
    check_node(t, 16, TVRAY_KD_EMPTY, 0, Box{{0, 1, 0}, {1, 2, 1}});
    check_tree(t, diag, 12);

    const Occupancy tall = from_rows({"#..", ".#.", "..#", "#..", ".#.", "..#"});
    s = root_split(tall);
    CHECK(s.split_dim == 1);  // y longest
    CHECK(s.split_plane == 3);
    check_tree(device_tree(tall, 12), tall, 12);

    const Occupancy odd = from_rows({"#.#..", ".#.#.", "....#"});  // 5 wide: floor(5/2)
    s = root_split(odd);
    CHECK(s.split_dim == 0);
    CHECK(s.split_plane == 2);
  }
  SECTION("the thickest run wins over axes; ties: lower axis, then the earlier run") {
    // x run [1,3) (2 slabs), y run [1,4) (3 slabs): y.
    const Occupancy y_thicker = from_rows({"#..#", "....", "....", "....", "#..#"});
    tvray_kd_split s = root_split(y_thicker);
    CHECK(s.split_dim == 1);
    CHECK(s.split_plane == 1);  // run [1,4), centre 2.5: |1-2.5| = 1.5 = |4-2.5| -> run_min
    // x run [1,3) and y run [1,3): x.
    const Occupancy tie_axes = from_rows({"#..#", "....", "....", "#..#"});
    s = root_split(tie_axes);
    CHECK(s.split_dim == 0);
    CHECK(s.split_plane == 1);
    // Two x runs of 2: [1,3) and [4,6): the earlier; centre 3.5: |3-3.5| < |1-3.5| -> 3.
    const Occupancy tie_runs = from_rows({"#..#..#"});
    s = root_split(tie_runs);
    CHECK(s.split_dim == 0);
    CHECK(s.split_plane == 3);
    check_tree(device_tree(tie_runs, 12), tie_runs, 12);
  }
  SECTION("single cells, all empty, all full, max depth") {
    Occupancy one = empty_grid({1, 1, 1});
    CHECK(root_split(one).split_dim == TVRAY_KD_EMPTY);
    one.set(0, 0, 0);
    CHECK(root_split(one).split_dim == TVRAY_KD_CELL);
    CHECK(root_split(full_grid({5, 3, 2})).split_dim == TVRAY_KD_FULL);
    CHECK(root_split(empty_grid({5, 3, 2})).split_dim == TVRAY_KD_EMPTY);
    const Occupancy diag = from_rows({"#...", ".#..", "..#.", "...#"});
    CHECK(root_split(diag, 0).split_dim == TVRAY_KD_MIXED);  // mixed at max depth
    const auto t = device_tree(diag, 1);
    check_node(t, 0, 0, 2, Box{{0, 0, 0}, {4, 4, 1}});
    check_node(t, 1, TVRAY_KD_MIXED, 0, Box{{0, 0, 0}, {2, 4, 1}});
    check_node(t, 2, TVRAY_KD_MIXED, 0, Box{{2, 0, 0}, {4, 4, 1}});
    const TreeStats st = check_tree(t, diag, 1);
    CHECK(st.mixed == 2);
  }
}

TEST_CASE("scan and summed slab searches equal brute force on random boxes", "[kdtree]") {
  std::mt19937 rng(test_seed());
  for (Dims d : {Dims{23, 17, 11}, Dims{1, 30, 9}, Dims{40, 1, 1}}) {
    for (double p : {0.02, 0.2, 0.7}) {
      const Occupancy o = random_occupancy(d, p, 1 + int(rng() % 3), rng);
      const std::vector<uint32_t> table = kd_summed_table(o.occ, o.cells);
      std::uniform_int_distribution<int> px(0, int(d.x) - 1), py(0, int(d.y) - 1), pz(0, int(d.z) - 1);
      size_t bad = 0, checked = 0;
      for (int i = 0; i < 300; ++i) {
        int x0 = px(rng), x1 = px(rng), y0 = py(rng), y1 = py(rng), z0 = pz(rng), z1 = pz(rng);
        const Box box{{std::min(x0, x1), std::min(y0, y1), std::min(z0, z1)},
                      {std::max(x0, x1) + 1, std::max(y0, y1) + 1, std::max(z0, z1) + 1}};
        const tvray_cell3 a = tvray_make_cell3(box.a[0], box.a[1], box.a[2]);
        const tvray_cell3 b = tvray_make_cell3(box.b[0], box.b[1], box.b[2]);
        const uint64_t n = brute_count(o, box);
        const Run want = oracle_run(o, box);
        const SlabAnswer s = slabs_scan(o, a, b), t = slabs_summed(o, table, a, b);
        const tvray_cell3 dc = tvray_make_cell3(int(d.x), int(d.y), int(d.z));
        ++checked;
        if (s.count != n || t.count != n || tvray_kd_count_occupied_scan(o.occ.data(), dc, a, b) != n ||
            tvray_count_occupied(table.data(), dc, a, b) != n)
          ++bad;
        if (s.axis != want.axis || s.lo != want.lo || s.hi != want.hi) ++bad;
        if (t.axis != want.axis || t.lo != want.lo || t.hi != want.hi) ++bad;
      }
      INFO("cells " << to_string(d) << " p " << p);
      CHECK(checked == 300);
      CHECK(bad == 0);
    }
  }
}

TEST_CASE("device kd-tree equals the host build and the oracle on many grids", "[kdtree]") {
  std::mt19937 rng(test_seed());
  TreeStats total;
  auto add = [&](const TreeStats& s) {
    total.inner += s.inner;
    total.empty += s.empty;
    total.full += s.full;
    total.cell += s.cell;
    total.mixed += s.mixed;
  };
  SECTION("random occupancy") {
    for (Dims d : {Dims{1, 1, 1}, Dims{5, 3, 7}, Dims{16, 16, 16}, Dims{33, 20, 9}, Dims{1, 40, 23},
                   Dims{64, 1, 17}, Dims{1, 1, 50}, Dims{256, 3, 2}}) {
      for (int block : {1, 3}) {
        for (double p : {0.0, 0.05, 0.5, 0.95, 1.0}) {
          if (block > 1 && (p == 0.0 || p == 1.0)) continue;
          INFO("block " << block << " p " << p);
          add(check_all(random_occupancy(d, p, block, rng), 14));
        }
      }
    }
    // Shallow trees: mixed nodes at the max depth become MIXED leaves.
    for (int D : {0, 1, 3, 6}) add(check_all(random_occupancy({19, 13, 11}, 0.3, 2, rng), D));
    CHECK(total.inner > 0);
    CHECK(total.empty > 0);
    CHECK(total.full > 0);
    CHECK(total.cell > 0);
    CHECK(total.mixed > 0);
  }
  SECTION("sphere shells") {
    add(check_all(sphere_shell({40, 40, 40}, 20, 20, 20, 14, 16), 18));
    add(check_all(sphere_shell({37, 25, 30}, 10, 12, 20, 6, 7.5), 18));  // off centre, clipped by the box
    add(check_all(sphere_shell({24, 24, 24}, 12, 12, 12, 5, 9), 8));     // max depth reached
    CHECK(total.mixed > 0);
  }
  SECTION("single occupied cell") {
    const Dims d{17, 9, 12};
    for (int i = 0; i < 6; ++i) {
      Occupancy o = empty_grid(d);
      const int x = i == 0 ? 0 : i == 1 ? 16 : int(rng() % d.x), y = i == 2 ? 8 : int(rng() % d.y),
                z = i == 3 ? 11 : int(rng() % d.z);
      o.set(x, y, z);
      INFO("cell " << x << "," << y << "," << z);
      const TreeStats s = check_all(o, 12);
      CHECK(s.cell == 1);
      CHECK(s.full == 0);
    }
  }
  SECTION("one-cell-thick slabs") {
    const Dims d{12, 10, 8};
    for (int axis = 0; axis < 3; ++axis)
      for (int at : {0, 3, int(axis == 0 ? d.x : axis == 1 ? d.y : d.z) - 1}) {
        INFO("axis " << axis << " at " << at);
        const TreeStats s = check_all(slab(d, axis, at), 12);
        CHECK(s.full == 1);  // the slab is one FULL leaf, everything else EMPTY
        CHECK(s.cell == 0);
      }
  }
  SECTION("all empty, all full") {
    for (Dims d : {Dims{1, 1, 1}, Dims{7, 5, 3}, Dims{1, 9, 4}, Dims{256, 1, 1}}) {
      const TreeStats e = check_all(empty_grid(d), 14);
      CHECK(e.empty == 1);
      CHECK(e.inner == 0);
      const TreeStats f = check_all(full_grid(d), 14);
      CHECK(f.inner == 0);
      CHECK(f.full + f.cell == 1);
    }
  }
}

TEST_CASE("kd-tree from an EmptinessGrid, max depth 24", "[kdtree]") {
  // Voxels 0 or 255; the TF is opaque only from entry 600, so with cell size
  // 2 a cell is occupied iff a 255 lies in it or its one-voxel apron.
  std::mt19937 rng(test_seed() + 1);
  const TransferFunction tf = test::step_tf_600();
  RenderSettings settings;
  settings.range = {0, 255};
  const Dims dims{60, 45, 33};
  const Occupancy hot = random_occupancy(dims, 0.03, 4, rng);
  Volume v = test::hot_volume(hot);
  EmptinessGrid grid(device(), 2);
  grid.build(v);
  grid.classify(tf, settings);
  const auto h = grid.read_back();
  const Occupancy o{grid.cells(), h.occupied};
  REQUIRE(h.summed == kd_summed_table(o.occ, o.cells));
  for (SlabSearch search : {SlabSearch::Scan, SlabSearch::Summed}) {
    KdTree tree(device());
    tree.build(grid, 24, search);
    CHECK(tree.max_depth() == 24);
    CHECK(tree.size_bytes(NodeLayout::Box8) == uint64_t(tvray_kd_slot_count(24)) * 8);
    CHECK(tree.size_bytes(NodeLayout::Compact2) == uint64_t(tvray_kd_slot_count(24)) * 2);
    const auto box8 = kd_read_back_box8(tree);
    CHECK(same_bytes(box8, build_kdtree_host(o.occ, o.cells, 24, search)));
    const auto compact2 = kd_read_back_compact2(tree);
    size_t bad = 0;
    for (size_t i = 0; i < box8.size(); ++i)
      bad += compact2[i].split_dim != box8[i].split_dim || compact2[i].split_plane != box8[i].split_plane;
    CHECK(bad == 0);
    if (search == SlabSearch::Summed) check_tree(box8, o, 24);
  }
}

TEST_CASE("kd-tree layouts, launch records and bad input", "[kdtree]") {
  std::mt19937 rng(test_seed() + 2);
  const Occupancy o = random_occupancy({20, 9, 13}, 0.3, 2, rng);
  const Uploaded u = upload(o);
  const auto want = build_kdtree_host(o.occ, o.cells, 10);

  const auto& times = device().launch_times();
  auto launches = [&](const std::string& name) { return times.count(name) ? times.at(name).second : 0; };
  const int before0 = launches("construct_depth[0]"), before1 = launches("construct_depth[1]");
  KdTree tree(device());
  tree.build(cl::Buffer(), u.summed, o.cells, 10, SlabSearch::Summed, KdLayouts::Box8);
  CHECK(launches("construct_depth[0]") == before0 + 1);
  CHECK(launches("construct_depth[1]") == before1 + 1);
  CHECK(tree.times().live.at(0) == 1);
  CHECK(tree.times().total_ms() > 0);
  CHECK(tree.has(NodeLayout::Box8));
  CHECK_FALSE(tree.has(NodeLayout::Compact2));
  CHECK(same_bytes(kd_read_back_box8(tree), want));
  CHECK_THROWS_AS(kd_read_back_compact2(tree), Error);

  // Compact2 only, with only the occupancy (scan); then both again, reusing the buffers.
  tree.build(u.occupied, cl::Buffer(), o.cells, 10, SlabSearch::Scan, KdLayouts::Compact2);
  CHECK_THROWS_AS(kd_read_back_box8(tree), Error);
  const auto c2 = kd_read_back_compact2(tree);
  REQUIRE(c2.size() == want.size());
  size_t bad = 0;
  for (size_t i = 0; i < c2.size(); ++i)
    bad += c2[i].split_dim != want[i].split_dim || c2[i].split_plane != want[i].split_plane;
  CHECK(bad == 0);
  // A second build over a different grid in the same object leaves no stale slots.
  const Occupancy other = random_occupancy({20, 9, 13}, 0.6, 1, rng);
  const Uploaded u2 = upload(other);
  tree.build(u2.occupied, u2.summed, other.cells, 10, SlabSearch::Summed);
  CHECK(same_bytes(kd_read_back_box8(tree), build_kdtree_host(other.occ, other.cells, 10)));

  KdTree fresh(device());
  CHECK_THROWS_AS(kd_read_back_box8(fresh), Error);
  CHECK_THROWS_AS(kd_read_back_compact2(fresh), Error);
  CHECK_THROWS_AS(fresh.build(u.occupied, u.summed, o.cells, 28, SlabSearch::Summed), Error);
  CHECK_THROWS_AS(fresh.build(u.occupied, u.summed, o.cells, -1, SlabSearch::Summed), Error);
  CHECK_THROWS_AS(fresh.build(u.occupied, u.summed, Dims{257, 1, 1}, 10, SlabSearch::Summed), Error);
  CHECK_THROWS_AS(fresh.build(u.occupied, u.summed, Dims{0, 4, 4}, 10, SlabSearch::Summed), Error);
  CHECK_THROWS_AS(fresh.build(u.occupied, cl::Buffer(), o.cells, 10, SlabSearch::Summed), Error);
  CHECK_THROWS_AS(fresh.build(cl::Buffer(), u.summed, o.cells, 10, SlabSearch::Scan), Error);
  CHECK_THROWS_AS(build_kdtree_host(o.occ, o.cells, 28), Error);
  CHECK_THROWS_AS(build_kdtree_host(o.occ, Dims{20, 9, 12}, 10), Error);
  CHECK_THROWS_AS(build_kdtree_host(std::vector<uint8_t>(300, 1), Dims{300, 1, 1}, 10), Error);
  CHECK_NOTHROW(KdTree::check_build(Dims{256, 256, 256}, 27));
  CHECK_NOTHROW(KdTree::check_build(Dims{1, 1, 1}, 0));
  // SlabSearch::None is the other structures' value, never a kd-tree's search.
  CHECK_THROWS_WITH(KdTree::check_build(Dims{8, 8, 8}, 8, SlabSearch::None), Catch::Contains("slab search"));
  CHECK_THROWS_WITH(build_kdtree_host(std::vector<uint8_t>(8, 1), Dims{2, 2, 2}, 2, SlabSearch::None),
                    Catch::Contains("slab search"));
  try {
    KdTree::check_build(Dims{300, 2, 2}, 24);
    FAIL("no error");
  } catch (const Error& e) {
    CHECK(std::string(e.what()).find("256") != std::string::npos);
  }
  try {
    KdTree::check_build(Dims{8, 8, 8}, 30);
    FAIL("no error");
  } catch (const Error& e) {
    CHECK(std::string(e.what()).find("max depth 30") != std::string::npos);
  }
}

// At a size the small cases do not reach; build times are the bench's (tvray bench, kd_depth_ms).
TEST_CASE("kd-tree of 128^3 cells at max depth 24 equals the host's, both searches", "[kdtree]") {
  std::mt19937 rng(128);
  const Dims d{128, 128, 128};
  const Occupancy o = random_occupancy(d, 0.4, 4, rng);
  const Uploaded u = upload(o);
  const auto want = build_kdtree_host(o.occ, o.cells, 24);
  for (SlabSearch search : {SlabSearch::Scan, SlabSearch::Summed}) {
    KdTree tree(device());
    tree.build(u.occupied, u.summed, d, 24, search);
    INFO(slab_search_name(search) << " search");
    CHECK(same_bytes(kd_read_back_box8(tree), want));
  }
}
