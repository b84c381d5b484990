#pragma once
// Cell occupancy grids for the tests of the structures built over the
// emptiness grid (octree, kd-tree, distance map, traversals).
#include <cstdint>
#include <random>
#include <vector>

#include "render_test_util.hpp"
#include "tvray/device/opencl.hpp"
#include "tvray/volume/volume.hpp"

namespace tvray::test {

struct Occupancy {
  Dims cells;
  std::vector<uint8_t> occ;  // one per cell, x fastest
  size_t index(int64_t x, int64_t y, int64_t z) const {
    return (size_t(z) * cells.y + size_t(y)) * cells.x + size_t(x);
  }
  bool exists(int64_t x, int64_t y, int64_t z) const {
    return x >= 0 && y >= 0 && z >= 0 && x < cells.x && y < cells.y && z < cells.z;
  }
  // Cells outside the grid are empty.
  bool at(int64_t x, int64_t y, int64_t z) const { return exists(x, y, z) && occ[index(x, y, z)] != 0; }
  void set(int64_t x, int64_t y, int64_t z, bool v = true) { occ[index(x, y, z)] = v ? 1 : 0; }
};

inline Occupancy empty_occupancy(Dims d) { return Occupancy{d, std::vector<uint8_t>(d.count(), 0)}; }
inline Occupancy full_occupancy(Dims d) { return Occupancy{d, std::vector<uint8_t>(d.count(), 1)}; }

// Occupied with probability p, decided per block of `block`^3 cells (block 1:
// independent cells). Blocks give FULL and EMPTY nodes above the finest level.
inline Occupancy random_occupancy(Dims d, double p, int block, std::mt19937& rng) {
  std::uniform_real_distribution<double> u(0.0, 1.0);
  const Dims b{(d.x + block - 1) / block, (d.y + block - 1) / block, (d.z + block - 1) / block};
  std::vector<uint8_t> blocks(b.count());
  for (auto& v : blocks) v = u(rng) < p;
  Occupancy o = empty_occupancy(d);
  for (uint32_t z = 0; z < d.z; ++z)
    for (uint32_t y = 0; y < d.y; ++y)
      for (uint32_t x = 0; x < d.x; ++x)
        o.occ[o.index(x, y, z)] = blocks[(size_t(z / block) * b.y + y / block) * b.x + x / block];
  return o;
}

inline cl::Buffer upload_occupancy(ClContext& cl, const std::vector<uint8_t>& occ) {
  cl_int err = CL_SUCCESS;
  cl::Buffer b(cl.context(), CL_MEM_READ_ONLY | CL_MEM_COPY_HOST_PTR, occ.size(), const_cast<uint8_t*>(occ.data()),
               &err);
  cl_check(err, "clCreateBuffer", "test occupancy");
  return b;
}

// Transparent below table entry 600, opaque white from it: with voxels of 0
// and 255 (range 0..255) a cell is occupied iff a 255 lies in it or its apron.
inline TransferFunction step_tf_600() {
  TransferFunction tf = constant_tf(1, 1, 1, 0);
  for (int i = 600; i < TransferFunction::kTableSize; ++i) tf.table[size_t(i)][3] = 1.0f;
  return tf;
}

// A uint8 volume of 255 where `hot` is occupied and 0 elsewhere.
inline Volume hot_volume(const Occupancy& hot) {
  Volume v = make_volume<uint8_t>(hot.cells, VoxelType::UInt8, [](double, double, double) { return 0.0; });
  for (size_t i = 0; i < hot.occ.size(); ++i) v.bytes[i] = hot.occ[i] ? 255 : 0;
  return v;
}

}  // namespace tvray::test
