#include "tvray/skip/distance_map.hpp"

#include <algorithm>
#include <string>

#include "kernels/tvray_distmap.h"
#include "tvray/base/error.hpp"
#include "tvray/skip/emptiness_grid.hpp"

namespace tvray {

static_assert(DistanceMap::kSaturated == TVRAY_DM_SAT, "DistanceMap::kSaturated must match kernels/tvray_distmap.h");

namespace {


}  // namespace

DistanceMap::DistanceMap(ClContext& cl) : cl_(cl) {}

void DistanceMap::build(const EmptinessGrid& grid) { build(grid.occupied_buffer(), grid.cells()); }

void DistanceMap::build(const cl::Buffer& occupied, const Dims& cells) {
  if (cells.count() == 0) throw Error("distance map: empty cell grid " + to_string(cells));
  if (std::max({cells.x, cells.y, cells.z}) >= uint32_t(TVRAY_DM_MAX_LINE))
    throw Error("distance map: cell grid " + to_string(cells) + " has a line of " + std::to_string(TVRAY_DM_MAX_LINE) +
                " cells or more");
  const uint64_t count = cells.count();
  if (count > cl_.info().max_alloc)
    throw Error("distance map: " + std::to_string(count) + " cells of " + to_string(cells) +
                " exceed the device's largest buffer (" + std::to_string(cl_.info().max_alloc) + " bytes)");
  if (cells_ != cells || !built_) {
    distances_ = cl_.buffer(CL_MEM_READ_WRITE, size_t(count), "distance map");
    scratch_ = cl_.buffer(CL_MEM_READ_WRITE, size_t(count), "distance map scratch");
  }
  cells_ = cells;
  built_ = false;

  // Three launches, no host waits in between: the in-order queue runs each
  // pass after the one that wrote its input.
  const cl_int cx = cl_int(cells.x), cy = cl_int(cells.y), cz = cl_int(cells.z);
  struct Pass {
    const char* name;
    const cl::Buffer* in;
    const cl::Buffer* out;
    cl::NDRange lines;
  };
  const Pass passes[] = {
      {"distmap_x", &occupied, &distances_, cl::NDRange(cells.y, cells.z)},
      {"distmap_y", &distances_, &scratch_, cl::NDRange(cells.x, cells.z)},
      {"distmap_z", &scratch_, &distances_, cl::NDRange(cells.x, cells.y)},
  };
  cl::CommandQueue& q = cl_.queue();
  cl::Event ev[3];
  for (int i = 0; i < 3; ++i) {
    cl::Kernel k = cl_.make_kernel("distmap.cl", passes[i].name);
    set_kernel_arg(k, 0, *passes[i].in, "in");
    set_kernel_arg(k, 1, *passes[i].out, "out");
    set_kernel_arg(k, 2, cx, "ncx");
    set_kernel_arg(k, 3, cy, "ncy");
    set_kernel_arg(k, 4, cz, "ncz");
    cl_check(q.enqueueNDRangeKernel(k, cl::NullRange, passes[i].lines, cl::NullRange, nullptr, &ev[i]),
             "clEnqueueNDRangeKernel", passes[i].name);
  }
  cl_check(q.finish(), "clFinish", "distance map build");

  double* ms[] = {&times_.x_ms, &times_.y_ms, &times_.z_ms};
  times_ = DistanceMapTimes{};
  for (int i = 0; i < 3; ++i) {
    *ms[i] = ClContext::event_ms(ev[i]);
    cl_.record(passes[i].name, *ms[i]);
  }
  built_ = true;
}

std::vector<uint8_t> DistanceMap::read_back() const {
  if (!built_) throw Error("DistanceMap::read_back called before build");
  std::vector<uint8_t> h(static_cast<size_t>(cells_.count()));
  cl_check(cl_.queue().enqueueReadBuffer(distances_, CL_TRUE, 0, h.size(), h.data()), "clEnqueueReadBuffer",
           "distance map");
  return h;
}

std::vector<uint8_t> chebyshev_distance_host(const std::vector<uint8_t>& occupied, const Dims& cells) {
  const uint64_t n = cells.count();
  if (occupied.size() != n)
    throw Error("chebyshev_distance_host: " + std::to_string(occupied.size()) + " occupancy bytes for cell grid " +
                to_string(cells));
  const int64_t nx = cells.x, ny = cells.y, nz = cells.z;
  // Inclusive summed table with a zero border: s(x+1, y+1, z+1) counts the
  // occupied cells of [0, x] x [0, y] x [0, z].
  const int64_t sx = nx + 1, sy = ny + 1;
  std::vector<uint64_t> s(size_t(sx * sy * (nz + 1)), 0);
  auto at = [&](int64_t x, int64_t y, int64_t z) -> uint64_t& { return s[size_t((z * sy + y) * sx + x)]; };
  for (int64_t z = 0; z < nz; ++z)
    for (int64_t y = 0; y < ny; ++y)
      for (int64_t x = 0; x < nx; ++x)
        at(x + 1, y + 1, z + 1) = uint64_t(occupied[size_t((z * ny + y) * nx + x)] != 0) + at(x, y + 1, z + 1) +
                                  at(x + 1, y, z + 1) + at(x + 1, y + 1, z) - at(x, y, z + 1) - at(x, y + 1, z) -
                                  at(x + 1, y, z) + at(x, y, z);
  // Occupied cells in the cube of radius r around (x, y, z), clipped to the grid.
  auto cube = [&](int64_t x, int64_t y, int64_t z, int64_t r) {
    const int64_t x0 = std::max<int64_t>(x - r, 0), x1 = std::min(x + r + 1, nx);
    const int64_t y0 = std::max<int64_t>(y - r, 0), y1 = std::min(y + r + 1, ny);
    const int64_t z0 = std::max<int64_t>(z - r, 0), z1 = std::min(z + r + 1, nz);
    return at(x1, y1, z1) - at(x0, y1, z1) - at(x1, y0, z1) - at(x1, y1, z0) + at(x0, y0, z1) + at(x0, y1, z0) +
           at(x1, y0, z0) - at(x0, y0, z0);
  };
  std::vector<uint8_t> d(static_cast<size_t>(n));
  const int64_t sat = DistanceMap::kSaturated;
  for (int64_t z = 0; z < nz; ++z)
    for (int64_t y = 0; y < ny; ++y)
      for (int64_t x = 0; x < nx; ++x) {
        // The smallest r in [0, sat) with an occupied cell in its cube, else sat.
        int64_t lo = 0, hi = sat;
        while (lo < hi) {
          const int64_t mid = (lo + hi) / 2;
          if (cube(x, y, z, mid) > 0)
            hi = mid;
          else
            lo = mid + 1;
        }
        d[size_t((z * ny + y) * nx + x)] = uint8_t(lo);
      }
  return d;
}

}  // namespace tvray
