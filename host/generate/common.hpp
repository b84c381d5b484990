#pragma once
// What the generated data sets (generate_*.cpp) share: the project's own PRNG,
// vector algebra in box units, per-tile primitive lists, and the device
// plumbing that runs a kernel of kernels/generate.cl over a volume in
// z-slabs. Private to host/core.
#include <algorithm>
#include <array>
#include <cmath>
#include <cstdint>
#include <memory>
#include <string>
#include <utility>
#include <vector>

#include "tvray/device/opencl.hpp"
#include "tvray/tools/generate.hpp"

namespace tvray::gen {

// splitmix64: tiny, well mixed, and identical everywhere (unlike std:: distributions).
struct SplitMix64 {
  uint64_t state;
  uint64_t next() {
    uint64_t z = (state += 0x9E3779B97F4A7C15ull);
    z = (z ^ (z >> 30)) * 0xBF58476D1CE4E5B9ull;
    z = (z ^ (z >> 27)) * 0x94D049BB133111EBull;
    return z ^ (z >> 31);
  }
  double uniform(double lo, double hi) { return lo + (hi - lo) * double(next() >> 11) * 0x1.0p-53; }
};

constexpr double kPi = 3.14159265358979323846;

// Voxels along x per work item (GEN_VW in kernels/generate.cl); tiles are a multiple of it.
constexpr uint32_t kVectorWidth = 8;

// Mirrors gen_params in kernels/generate.cl (all 4-byte fields, no padding).
struct GenParamsCl {
  cl_int x, y, z, z0, nz, tile, tiles_x, tiles_y;
  cl_float inv_m;
  cl_uint seed;
  cl_float t;
  cl_float f[21];
};
static_assert(sizeof(GenParamsCl) == 128, "gen_params layout");

using Vec3 = std::array<double, 3>;

inline Vec3 add(const Vec3& a, const Vec3& b) { return {a[0] + b[0], a[1] + b[1], a[2] + b[2]}; }
inline Vec3 sub(const Vec3& a, const Vec3& b) { return {a[0] - b[0], a[1] - b[1], a[2] - b[2]}; }
inline Vec3 mul(const Vec3& a, double s) { return {a[0] * s, a[1] * s, a[2] * s}; }
inline double dot(const Vec3& a, const Vec3& b) { return a[0] * b[0] + a[1] * b[1] + a[2] * b[2]; }
inline Vec3 cross(const Vec3& a, const Vec3& b) {
  return {a[1] * b[2] - a[2] * b[1], a[2] * b[0] - a[0] * b[2], a[0] * b[1] - a[1] * b[0]};
}
inline double norm(const Vec3& a) { return std::sqrt(dot(a, a)); }
inline Vec3 normalised(const Vec3& a) { return mul(a, 1.0 / norm(a)); }

inline Vec3 random_unit(SplitMix64& rng) {
  const double z = rng.uniform(-1.0, 1.0), phi = rng.uniform(0.0, 2 * kPi);
  const double s = std::sqrt(std::max(0.0, 1 - z * z));
  return {s * std::cos(phi), s * std::sin(phi), z};
}

// Rodrigues: v rotated by `angle` about the unit axis k.
inline Vec3 rotate(const Vec3& v, const Vec3& k, double angle) {
  const double c = std::cos(angle), s = std::sin(angle);
  return add(add(mul(v, c), mul(cross(k, v), s)), mul(k, dot(k, v) * (1 - c)));
}

inline double smooth01(double t) {
  t = std::min(std::max(t, 0.0), 1.0);
  return t * t * (3 - 2 * t);
}

inline uint64_t seed_state(uint32_t seed, uint64_t salt) { return salt ^ ((uint64_t(seed) << 32) | seed); }

// Per-tile lists of primitives: tile t (of `tile`^3 voxels) lists the
// primitives whose bounding test passes for it, in primitive order.
struct TileLists {
  int tile = 16;
  Dims tiles;
  std::vector<cl_int2> range;
  std::vector<cl_int> items;
};

// `touches(prim, centre, half_diagonal)` in box units; `aabb(prim, lo, hi)`
// gives the voxel box a primitive can touch (inclusive, clamped here).
template <class Touches, class Aabb>
TileLists build_tile_lists(const Dims& dims, double inv_m, int prim_count, Touches touches, Aabb aabb) {
  TileLists tl;
  const uint32_t T = uint32_t(tl.tile);
  tl.tiles = {(dims.x + T - 1) / T, (dims.y + T - 1) / T, (dims.z + T - 1) / T};
  const double half_diag = std::sqrt(3.0) * 0.5 * T * inv_m;
  std::vector<std::pair<uint32_t, int>> pairs;
  for (int k = 0; k < prim_count; ++k) {
    std::array<double, 3> lo{}, hi{};
    aabb(k, lo, hi);  // box units
    uint32_t t0[3], t1[3];
    const uint32_t nt[3] = {tl.tiles.x, tl.tiles.y, tl.tiles.z};
    bool none = false;
    for (int a = 0; a < 3; ++a) {
      const double v0 = std::floor(lo[a] / inv_m - 1), v1 = std::ceil(hi[a] / inv_m + 1);
      if (v1 < 0 || v0 > double(nt[a]) * T) none = true;
      t0[a] = uint32_t(std::max(0.0, v0) / T);
      t1[a] = std::min(nt[a] - 1, uint32_t(std::min(double(nt[a]) * T, std::max(0.0, v1)) / T));
    }
    if (none) continue;
    for (uint32_t tz = t0[2]; tz <= t1[2]; ++tz)
      for (uint32_t ty = t0[1]; ty <= t1[1]; ++ty)
        for (uint32_t tx = t0[0]; tx <= t1[0]; ++tx) {
          const Vec3 c = {(tx * T + 0.5 * T) * inv_m, (ty * T + 0.5 * T) * inv_m, (tz * T + 0.5 * T) * inv_m};
          if (touches(k, c, half_diag)) pairs.push_back({(tz * tl.tiles.y + ty) * tl.tiles.x + tx, k});
        }
  }
  std::sort(pairs.begin(), pairs.end());
  tl.range.assign(tl.tiles.count(), cl_int2{{0, 0}});
  tl.items.reserve(pairs.size() + 1);
  for (size_t i = 0; i < pairs.size(); ++i) {
    cl_int2& r = tl.range[pairs[i].first];
    if (r.s[1] == 0) r.s[0] = cl_int(tl.items.size());
    ++r.s[1];
    tl.items.push_back(pairs[i].second);
  }
  if (tl.items.empty()) tl.items.push_back(0);  // no zero-size buffers
  return tl;
}

// What every device data set's step uses: its parameters (defaults filled
// in), the box in box units (the longest side is 1) and the kernel plumbing.
struct GenerationContext {
  ClContext* cl = nullptr;
  GenerateParams params;
  const GeneratedDataset* ds = nullptr;
  double kernel_ms = 0;
  Vec3 extent{1, 1, 1};
  double inv_m = 1;
  cl::Buffer out_buffer;
  size_t out_capacity = 0;

  double time_of(int step) const { return params.steps > 1 ? double(step) / double(params.steps - 1) : 0.0; }
  cl::Buffer upload(const void* data, size_t bytes, const char* what);
  cl::Kernel kernel(const char* name);
  GenParamsCl base_params(int step) const;
  // Runs `k` (argument 0: gen_params, 1: the output slab; the rest set by the
  // caller) over the volume in z-slabs and reads the voxels into `vol`.
  void run_slabs(cl::Kernel& k, GenParamsCl p, Volume& vol);
};

// A data set computed on the device: seed-dependent set-up made once when it
// is created, then step() fills each time step's voxels.
class DeviceDataset {
 public:
  virtual ~DeviceDataset() = default;
  virtual void step(GenerationContext& ctx, int step, Volume& vol) = 0;
};

// One per generate_*.cpp.
std::unique_ptr<DeviceDataset> make_lambda2(GenerationContext& ctx);
std::unique_ptr<DeviceDataset> make_supernova(GenerationContext& ctx);
std::unique_ptr<DeviceDataset> make_rayleigh_taylor(GenerationContext& ctx);
std::unique_ptr<DeviceDataset> make_flower(GenerationContext& ctx);
// empty, full, sphere-shell, single-voxel, checkerboard, slab, moving-sphere.
std::unique_ptr<DeviceDataset> make_analytic(GenerationContext& ctx);

}  // namespace tvray::gen
