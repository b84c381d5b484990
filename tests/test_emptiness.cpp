// Host cell emptiness: min/max with apron against brute force, TF
// classification, isolated new cells and connected components.
#include <catch2/catch.hpp>

#include <algorithm>
#include <cmath>
#include <random>

#include "render_test_util.hpp"
#include "tvray/skip/classification.hpp"

using namespace tvray;

TEST_CASE("cell min/max covers exactly the voxels a sample in the cell can blend", "[emptiness]") {
  std::mt19937 rng(7);
  std::uniform_int_distribution<int> val(0, 255);
  for (Dims d : {Dims{17, 9, 8}, Dims{8, 8, 8}, Dims{1, 5, 23}}) {
    for (int cs : {1, 3, 8}) {
      Volume v = test::make_volume<uint8_t>(d, VoxelType::UInt8, [&](double, double, double) { return val(rng); });
      const CellGrid g = cell_min_max(v, cs);
      REQUIRE(g.cells.x == (d.x + cs - 1) / cs);
      for (uint32_t cz = 0; cz < g.cells.z; ++cz)
        for (uint32_t cy = 0; cy < g.cells.y; ++cy)
          for (uint32_t cx = 0; cx < g.cells.x; ++cx) {
            // A sample at voxel coordinate c in [cs*i, cs*(i+1)) reads voxels
            // floor(c - 1/2) and floor(c - 1/2) + 1, clamped: cs*i-1 .. cs*(i+1).
            double lo = 1e9, hi = -1e9;
            auto range = [&](uint32_t c, uint32_t n, int64_t& a, int64_t& b) {
              a = std::max<int64_t>(0, int64_t(c) * cs - 1);
              b = std::min<int64_t>(int64_t(n) - 1, int64_t(c + 1) * cs);
            };
            int64_t x0, x1, y0, y1, z0, z1;
            range(cx, d.x, x0, x1);
            range(cy, d.y, y0, y1);
            range(cz, d.z, z0, z1);
            for (int64_t z = z0; z <= z1; ++z)
              for (int64_t y = y0; y <= y1; ++y)
                for (int64_t x = x0; x <= x1; ++x) {
                  lo = std::min(lo, v.value(uint32_t(x), uint32_t(y), uint32_t(z)));
                  hi = std::max(hi, v.value(uint32_t(x), uint32_t(y), uint32_t(z)));
                }
            const size_t c = (size_t(cz) * g.cells.y + cy) * g.cells.x + cx;
            INFO("dims " << to_string(d) << " cell size " << cs << " cell " << cx << "," << cy << "," << cz);
            REQUIRE(g.min[c] == float(lo));
            REQUIRE(g.max[c] == float(hi));
          }
    }
  }
}

TEST_CASE("a cell is empty exactly when the TF is transparent over its value range", "[emptiness]") {
  // One bright voxel at (4,4,4) in 16^3, cell size 8: its apron reaches only
  // cell (0,0,0); the TF is transparent below 0.5.
  Volume v = test::make_volume<uint8_t>({16, 16, 16}, VoxelType::UInt8, [](double x, double y, double z) {
    return (std::fabs(x - 4.5 / 16) < 1e-9 && std::fabs(y - 4.5 / 16) < 1e-9 && std::fabs(z - 4.5 / 16) < 1e-9) ? 200
                                                                                                             : 10;
  });
  TransferFunction tf = test::constant_tf(1, 1, 1, 0);
  for (int i = TransferFunction::kTableSize / 2; i < TransferFunction::kTableSize; ++i) tf.table[i][3] = 0.5f;
  const CellGrid g = cell_min_max(v, 8);
  const auto occ = occupied_cells(g, tf, ValueRange{0, 255});
  REQUIRE(occ.size() == 8);
  CHECK(occ[0] == 1);
  for (size_t c = 1; c < 8; ++c) CHECK(occ[c] == 0);
  CHECK(empty_cell_fraction(g, tf, {0, 255}) == Approx(7.0 / 8.0));
}

TEST_CASE("isolated new cells and connected components", "[emptiness]") {
  const Dims cells{6, 6, 6};
  auto at = [&](int x, int y, int z) { return (size_t(z) * 6 + y) * 6 + x; };
  std::vector<uint8_t> before(216, 0), now(216, 0);
  before[at(1, 1, 1)] = 1;
  now[at(1, 1, 1)] = 1;
  now[at(2, 2, 2)] = 1;  // grows next to the old cell: not isolated (26-neighbour)
  now[at(5, 5, 5)] = 1;  // appears far away: isolated
  now[at(4, 5, 5)] = 1;  // and its neighbour: isolated too (nothing old nearby)
  CHECK(isolated_new_cells(before, now, cells) == 2);
  CHECK(connected_components(now, cells) == 2);
  CHECK(connected_components(before, cells) == 1);
  now[at(3, 3, 3)] = 1;  // diagonal bridge joins them (26-connectivity)
  now[at(4, 4, 4)] = 1;
  CHECK(connected_components(now, cells) == 1);
  CHECK(connected_components(std::vector<uint8_t>(216, 0), cells) == 0);
}
