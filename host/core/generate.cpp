// Generated data sets (see include/tvray/generate.hpp for the catalogue).
//
// "blobs", the moving, growing soft blobs of the demo, is computed here on the
// host: each blob is a Gaussian truncated at 3 sigma (shifted down so it
// reaches exactly zero there), which leaves real empty space between blobs.
// The other data sets are evaluated per voxel by kernels/generate.cl; this
// file derives their time- and seed-dependent parameters (in double, from our
// own PRNG, never std:: distributions), builds per-tile primitive lists so a
// voxel only visits the tubes/primitives that can reach it, and launches the
// kernels in z-slabs. A seed gives the same bytes on the same device.
#include "tvray/generate.hpp"

#include <algorithm>
#include <array>
#include <chrono>
#include <cmath>
#include <cstdint>
#include <cstdio>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <future>
#include <limits>
#include <string>
#include <thread>
#include <utility>
#include <vector>

#include "tvray/error.hpp"

namespace tvray {
namespace {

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
constexpr double kCut = 3.0;  // truncation radius in sigmas

struct Blob {
  double centre[3], amplitude[3], phase[3];
  double frequency;  // cycles over the whole series
  double radius;     // at step 0, fraction of the box
  double weight;
};

std::vector<Blob> make_blobs(uint32_t seed) {
  SplitMix64 rng{0x7476726179ull ^ ((uint64_t(seed) << 32) | seed)};
  int count = 6 + int(rng.next() % 5);  // 6..10
  std::vector<Blob> blobs(static_cast<size_t>(count));
  for (Blob& b : blobs) {
    for (int a = 0; a < 3; ++a) {
      b.centre[a] = rng.uniform(0.2, 0.8);
      b.amplitude[a] = rng.uniform(0.04, 0.12);
      b.phase[a] = rng.uniform(0.0, 2 * kPi);
    }
    b.frequency = rng.uniform(0.4, 1.0);
    b.radius = rng.uniform(0.08, 0.2);
    b.weight = rng.uniform(0.85, 1.1);  // > 0.78 so peaks reach 200+
  }
  return blobs;
}

// One blob at one time, as separable 1-D factors per axis: the Gaussian is
// gx*gy*gz, and gx*gy*gz > exp(-kCut^2/2) exactly inside the truncation sphere.
struct BlobAtTime {
  std::vector<double> g[3];
  uint32_t lo[3], hi[3];  // [lo, hi) where the factor is non-negligible
  double scale;
};

}  // namespace

Volume generate_blobs_step(const BlobsParams& p, int step) {
  if (p.dims.x == 0 || p.dims.y == 0 || p.dims.z == 0)
    throw Error("generated:blobs: empty dims " + std::to_string(p.dims.x) + "x" + std::to_string(p.dims.y) + "x" +
                std::to_string(p.dims.z));
  if (p.steps < 1) throw Error("generated:blobs: needs at least one step, got " + std::to_string(p.steps));
  if (step < 0 || step >= p.steps)
    throw Error("generated:blobs: step " + std::to_string(step) + " outside 0.." + std::to_string(p.steps - 1));

  const double t = p.steps > 1 ? double(step) / double(p.steps - 1) : 0.0;
  const double floor_value = std::exp(-0.5 * kCut * kCut);
  const uint32_t n[3] = {p.dims.x, p.dims.y, p.dims.z};

  std::vector<BlobAtTime> blobs;
  for (const Blob& b : make_blobs(p.seed)) {
    BlobAtTime bt;
    double radius = b.radius * (1.0 + 0.4 * t);  // grows 40% over the series
    double sigma = radius / kCut;                // `radius` is where the blob reaches zero
    for (int a = 0; a < 3; ++a) {
      double c = b.centre[a] + b.amplitude[a] * std::sin(2 * kPi * b.frequency * t + b.phase[a]);
      bt.g[a].assign(n[a], 0.0);
      bt.lo[a] = n[a];
      bt.hi[a] = 0;
      for (uint32_t i = 0; i < n[a]; ++i) {
        double d = ((i + 0.5) / n[a] - c) / sigma;
        if (std::fabs(d) >= kCut) continue;
        bt.g[a][i] = std::exp(-0.5 * d * d);
        bt.lo[a] = std::min(bt.lo[a], i);
        bt.hi[a] = i + 1;
      }
    }
    if (bt.lo[0] >= bt.hi[0] || bt.lo[1] >= bt.hi[1] || bt.lo[2] >= bt.hi[2]) continue;  // outside the box
    bt.scale = b.weight / (1.0 - floor_value);
    blobs.push_back(std::move(bt));
  }

  Volume vol;
  vol.dims = p.dims;
  vol.type = VoxelType::UInt8;
  vol.spacing = {1.0, 1.0, 1.0};
  vol.source = "generated:blobs step " + std::to_string(step);
  vol.bytes.assign(p.dims.count(), 0);

  // Slabs of z per thread; every voxel depends only on its own position, so
  // the result does not depend on the split.
  auto fill = [&](uint32_t z0, uint32_t z1) {
    std::vector<double> sum(size_t(n[0]) * n[1]);
    for (uint32_t z = z0; z < z1; ++z) {
      std::fill(sum.begin(), sum.end(), 0.0);
      for (const BlobAtTime& b : blobs) {
        double gz = b.g[2][z];
        if (gz <= floor_value) continue;
        for (uint32_t y = b.lo[1]; y < b.hi[1]; ++y) {
          double gyz = gz * b.g[1][y];
          if (gyz <= floor_value) continue;
          double* row = &sum[size_t(y) * n[0]];
          for (uint32_t x = b.lo[0]; x < b.hi[0]; ++x) {
            double v = gyz * b.g[0][x] - floor_value;
            if (v > 0) row[x] += v * b.scale;
          }
        }
      }
      uint8_t* out = &vol.bytes[size_t(z) * n[0] * n[1]];
      for (size_t i = 0; i < sum.size(); ++i)
        out[i] = uint8_t(std::lround(255.0 * std::clamp(sum[i], 0.0, 1.0)));
    }
  };

  uint32_t threads = std::max(1u, std::min(std::thread::hardware_concurrency(), 16u));
  threads = std::min(threads, n[2]);
  uint32_t per = (n[2] + threads - 1) / threads;
  std::vector<std::thread> pool;
  try {
    for (uint32_t z0 = per; z0 < n[2]; z0 += per) pool.emplace_back(fill, z0, std::min(n[2], z0 + per));
  } catch (...) {
    // Could not start a thread: the slabs that did start are joined below and
    // this thread does the rest.
  }
  uint32_t done = per * uint32_t(pool.size() + 1);
  fill(0, std::min(n[2], per));
  if (done < n[2]) fill(done, n[2]);
  for (auto& th : pool) th.join();
  return vol;
}


// ====================================================================== catalogue

const std::vector<GeneratedDataset>& generated_datasets() {
  static const std::vector<GeneratedDataset> list = {
      {"lambda2", "vortex strength -lambda2 >= 0 of 40 interacting, diffusing vortex tubes (spreads over time)",
       {529, 529, 529}, 80, VoxelType::Float32, "lambda2", true},
      {"supernova", "one compact turbulent mass that churns and expands slowly", {432, 432, 432}, 50,
       VoxelType::Float32, "supernova", true},
      {"rayleigh-taylor", "mixing layer 4c(1-c) of heavy over light fluid; a detached droplet appears at step steps/2",
       {128, 128, 256}, 25, VoxelType::Float32, "rayleigh-taylor", true},
      {"flower", "static micro-CT-like dried flower: thin curved petals, stem, leaves, filaments", {1024, 1024, 1024},
       1, VoxelType::UInt8, "flower", true},
      {"blobs", "moving, growing soft blobs (host)", {96, 96, 96}, 8, VoxelType::UInt8, "blobs", false},
      {"empty", "all voxels 0", {64, 64, 64}, 1, VoxelType::UInt8, "grayscale", true},
      {"full", "all voxels 255", {64, 64, 64}, 1, VoxelType::UInt8, "grayscale", true},
      {"sphere-shell", "a spherical shell about the centre", {64, 64, 64}, 1, VoxelType::UInt8, "grayscale", true},
      {"single-voxel", "one voxel of 255 at (X/2, Y/2, Z/2)", {64, 64, 64}, 1, VoxelType::UInt8, "grayscale", true},
      {"checkerboard", "8^3 blocks alternating 0 and 255", {64, 64, 64}, 1, VoxelType::UInt8, "grayscale", true},
      {"slab", "one cell-aligned 8-voxel layer of 255 across the box", {64, 64, 64}, 1, VoxelType::UInt8, "grayscale",
       true},
      {"moving-sphere", "a solid sphere moving across the box in x", {64, 64, 64}, 8, VoxelType::UInt8, "grayscale",
       true},
  };
  return list;
}

const GeneratedDataset& find_generated_dataset(const std::string& name) {
  std::string names;
  for (const GeneratedDataset& d : generated_datasets()) {
    if (d.name == name) return d;
    names += (names.empty() ? "" : ", ") + d.name;
  }
  throw Error("generate: unknown data set '" + name + "' (available: " + names + ")");
}

int rayleigh_taylor_droplet_step(int steps) { return steps >= 2 ? steps / 2 : -1; }

// ====================================================================== kernels

namespace {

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

Vec3 add(const Vec3& a, const Vec3& b) { return {a[0] + b[0], a[1] + b[1], a[2] + b[2]}; }
Vec3 sub(const Vec3& a, const Vec3& b) { return {a[0] - b[0], a[1] - b[1], a[2] - b[2]}; }
Vec3 mul(const Vec3& a, double s) { return {a[0] * s, a[1] * s, a[2] * s}; }
double dot(const Vec3& a, const Vec3& b) { return a[0] * b[0] + a[1] * b[1] + a[2] * b[2]; }
Vec3 cross(const Vec3& a, const Vec3& b) {
  return {a[1] * b[2] - a[2] * b[1], a[2] * b[0] - a[0] * b[2], a[0] * b[1] - a[1] * b[0]};
}
double norm(const Vec3& a) { return std::sqrt(dot(a, a)); }
Vec3 normalised(const Vec3& a) { return mul(a, 1.0 / norm(a)); }

Vec3 random_unit(SplitMix64& rng) {
  const double z = rng.uniform(-1.0, 1.0), phi = rng.uniform(0.0, 2 * kPi);
  const double s = std::sqrt(std::max(0.0, 1 - z * z));
  return {s * std::cos(phi), s * std::sin(phi), z};
}

// Rodrigues: v rotated by `angle` about the unit axis k.
Vec3 rotate(const Vec3& v, const Vec3& k, double angle) {
  const double c = std::cos(angle), s = std::sin(angle);
  return add(add(mul(v, c), mul(cross(k, v), s)), mul(k, dot(k, v) * (1 - c)));
}

double smooth01(double t) {
  t = std::min(std::max(t, 0.0), 1.0);
  return t * t * (3 - 2 * t);
}

uint64_t seed_state(uint32_t seed, uint64_t salt) { return salt ^ ((uint64_t(seed) << 32) | seed); }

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

// ------------------------------------------------------------------- lambda2

constexpr int kTubesAtStart = 16, kTubesTotal = 40;
constexpr double kTubeRef = 0.013;          // reference core radius (box units)
constexpr double kFourNu = 0.0018;          // 4 nu: rc^2 grows by this over the series
constexpr double kWindowS1 = 4.0, kWindowS2 = 12.25;  // window over rho in [2, 3.5] rc
constexpr double kBirthRamp = 0.08;         // strength ramp of a newborn tube (series time)
constexpr double kGrowth = 2.0;             // a newborn tube's half length grows this fast (box / series)
constexpr double kTaper = 0.03;             // taper at a growing tube's ends (box units)

struct Tube {
  Vec3 point, drift_amp, drift_phase, axis, tilt_axis;
  double drift_freq, tilt, r0, strength, birth;
  bool initial;

  // Where the tube's reference point is at time t: its birth point plus a
  // drift that is zero at birth (so a child starts on its parent).
  Vec3 point_at(double t) const {
    Vec3 c;
    for (int a = 0; a < 3; ++a)
      c[a] = point[a] + drift_amp[a] * (std::sin(2 * kPi * drift_freq * t + drift_phase[a]) -
                                        std::sin(2 * kPi * drift_freq * birth + drift_phase[a]));
    return c;
  }
  Vec3 axis_at(double t) const { return normalised(rotate(axis, tilt_axis, tilt * (t - birth))); }
  double rc2_at(double t) const { return r0 * r0 + kFourNu * (t - birth); }
};

// 16 tubes on random lines through the box at the start; 24 more are born
// during the series, each on the core of an earlier tube (a cascade), and
// grow out along their own axis from there.
std::vector<Tube> make_tubes(uint32_t seed, const Vec3& extent) {
  SplitMix64 rng{seed_state(seed, 0x6c616d6264613200ull)};
  std::vector<Tube> tubes(kTubesTotal);
  for (int k = 0; k < kTubesTotal; ++k) {
    Tube& t = tubes[size_t(k)];
    for (int a = 0; a < 3; ++a) {
      t.point[a] = extent[a] * rng.uniform(0.15, 0.85);
      t.drift_amp[a] = extent[a] * rng.uniform(0.015, 0.04);
      t.drift_phase[a] = rng.uniform(0, 2 * kPi);
    }
    t.drift_freq = rng.uniform(0.3, 0.8);
    t.axis = random_unit(rng);
    t.tilt_axis = random_unit(rng);
    t.tilt = rng.uniform(0.3, 0.8) * (rng.next() & 1 ? 1 : -1);
    t.r0 = rng.uniform(0.011, 0.015);
    t.strength = rng.uniform(0.8, 1.2) * (rng.next() & 1 ? 1 : -1);  // sign: sense of rotation
    t.initial = k < kTubesAtStart;
    t.birth = t.initial ? 0.0 : 0.85 * (k - kTubesAtStart + 0.5) / double(kTubesTotal - kTubesAtStart);
    if (!t.initial) {
      // Born beside the core of a random earlier tube, at a point of it inside the box.
      const Tube& parent = tubes[size_t(rng.next() % uint64_t(k))];
      const Vec3 pc = parent.point_at(t.birth), pa = parent.axis_at(t.birth);
      Vec3 spot = pc;
      for (int tries = 0; tries < 16; ++tries) {
        const Vec3 cand = add(pc, mul(pa, rng.uniform(-0.4, 0.4)));
        bool inside = true;
        for (int a = 0; a < 3; ++a) inside = inside && cand[a] > 0.1 * extent[a] && cand[a] < 0.9 * extent[a];
        if (inside) {
          spot = cand;
          break;
        }
      }
      const Vec3 side = normalised(cross(pa, random_unit(rng)));
      t.point = add(spot, mul(side, 1.2 * std::sqrt(parent.rc2_at(t.birth))));
    }
  }
  return tubes;
}

// 12 floats per live tube at time t (see gen_lambda2), with its axis and
// influence radius for the tile lists.
void tubes_at(const std::vector<Tube>& tubes, double t, std::vector<cl_float>& out, std::vector<Vec3>& points,
              std::vector<Vec3>& axes, std::vector<double>& reach) {
  out.clear();
  points.clear();
  axes.clear();
  reach.clear();
  for (const Tube& tb : tubes) {
    const double age = t - tb.birth;
    if (age < 0 || (!tb.initial && age == 0)) continue;
    const double ramp = tb.initial ? 1.0 : smooth01(age / kBirthRamp);
    const double half_len = tb.initial ? 1e30 : kTaper + kGrowth * age;
    const Vec3 c = tb.point_at(t), axis = tb.axis_at(t);
    const double rc2 = tb.rc2_at(t);
    const double rc = std::sqrt(rc2);
    // Circulation grows with rc (stretching): K = Gamma / (2 pi rc^2) ~ 1/rc,
    // in units of the reference tube's core rate 1 / (2 pi ref^2).
    const double K = tb.strength * ramp * kTubeRef * kTubeRef / (tb.r0 * rc);
    const float rec[12] = {float(c[0]),   float(c[1]),     float(c[2]),      float(axis[0]),
                           float(axis[1]), float(axis[2]), float(rc2),       float(K),
                           float(kWindowS1), float(kWindowS2), float(half_len), float(kTaper)};
    out.insert(out.end(), rec, rec + 12);
    points.push_back(c);
    axes.push_back(axis);
    reach.push_back(std::sqrt(kWindowS2 * rc2));
  }
}

// ----------------------------------------------------------------- flower

struct Prim {
  std::array<float, 20> f{};
  Vec3 centre;  // bounding sphere, box units
  double radius = 0;
};

// Conservative: can any voxel of the tile (centre c, half diagonal hd) be
// inside the primitive as the kernel tests it? Tighter than the bounding
// sphere, so a voxel visits few primitives.
bool prim_touches(const Prim& pr, const Vec3& c, double hd) {
  if (norm(sub(c, pr.centre)) > pr.radius + hd) return false;
  const auto& f = pr.f;
  const int type = int(f[0]);
  if (type == 2) {  // tube: distance to the segment
    const Vec3 A = {f[2], f[3], f[4]}, B = {f[5], f[6], f[7]};
    const Vec3 ab = sub(B, A), ap = sub(c, A);
    const double h = std::min(1.0, std::max(0.0, dot(ap, ab) / dot(ab, ab)));
    const double d = norm(sub(ap, mul(ab, h)));
    return d <= f[8] + hd && d + hd >= f[9];
  }
  if (type == 3) {  // ball shell above a plane
    const double d = norm(sub(c, {f[2], f[3], f[4]}));
    return d <= f[5] + hd && d + hd >= f[6] && c[2] + hd >= f[7];
  }
  // Sheet: local coordinates of the tile centre, then the range of the
  // midsurface height over the tile's footprint.
  const Vec3 d = sub(c, {f[2], f[3], f[4]});
  const double lu = dot(d, {f[5], f[6], f[7]}), lv = dot(d, {f[8], f[9], f[10]}), lw = dot(d, {f[11], f[12], f[13]});
  const double L = f[14], W = f[15] * 1.07, cu = f[16], cv = f[17], th = f[18] * 1.6;
  if (lu < -hd || lu > L + hd || std::abs(lv) > W + hd) return false;
  auto quad_range = [](double k, double a, double b, double& lo, double& hi) {
    const double qa = k * a * a, qb = k * b * b;
    lo = std::min(qa, qb);
    hi = std::max(qa, qb);
    if (a <= 0 && b >= 0) {
      lo = std::min(lo, 0.0);
      hi = std::max(hi, 0.0);
    }
  };
  double ulo, uhi, vlo, vhi;
  quad_range(cu, std::max(0.0, lu - hd), std::min(L, lu + hd), ulo, uhi);
  quad_range(cv, std::max(-W, lv - hd), std::min(W, lv + hd), vlo, vhi);
  const double ripple = 0.012 * L * 1.07;
  const double gmax = 2 * std::abs(cu) * L + 2 * std::abs(cv) * W;
  const double e = th * std::sqrt(1 + gmax * gmax) + ripple;
  return lw + hd >= ulo + vlo - e && lw - hd <= uhi + vhi + e;
}

Prim make_sheet(const Vec3& origin, const Vec3& U, const Vec3& V, double L, double half_width, double cu, double cv,
                double half_thickness, double veins, double value) {
  const Vec3 W = cross(U, V);
  Prim p;
  p.f = {1.0f, float(value), float(origin[0]), float(origin[1]), float(origin[2]), float(U[0]), float(U[1]),
         float(U[2]), float(V[0]), float(V[1]), float(V[2]), float(W[0]), float(W[1]), float(W[2]), float(L),
         float(half_width), float(cu), float(cv), float(half_thickness), float(veins)};
  const double fmax = std::abs(cu) * L * L + std::abs(cv) * half_width * half_width + 0.012 * L * 1.1;
  p.centre = add(origin, mul(U, 0.5 * L));
  p.radius = std::sqrt(0.25 * L * L + 1.2 * half_width * half_width) + fmax + 2 * half_thickness;
  return p;
}

Prim make_tube(const Vec3& A, const Vec3& B, double r_out, double r_in, double value) {
  Prim p;
  p.f = {2.0f, float(value), float(A[0]), float(A[1]), float(A[2]), float(B[0]), float(B[1]), float(B[2]),
         float(r_out), float(r_in)};
  p.centre = mul(add(A, B), 0.5);
  p.radius = 0.5 * norm(sub(B, A)) + r_out;
  return p;
}

Prim make_ball(const Vec3& c, double r_out, double r_in, double z_min, double value) {
  Prim p;
  p.f = {3.0f, float(value), float(c[0]), float(c[1]), float(c[2]), float(r_out), float(r_in), float(z_min)};
  p.centre = c;
  p.radius = r_out;
  return p;
}

Vec3 bezier(const Vec3& a, const Vec3& b, const Vec3& c, double s) {
  return add(add(mul(a, (1 - s) * (1 - s)), mul(b, 2 * s * (1 - s))), mul(c, s * s));
}

std::vector<Prim> make_flower(uint32_t seed, const Dims& dims) {
  const double M = double(std::max({dims.x, dims.y, dims.z}));
  const double vox = 1.0 / M;
  const Vec3 extent = {dims.x / M, dims.y / M, dims.z / M};
  const double size = std::min({extent[0], extent[1], extent[2]});  // the flower is scaled to the shortest side
  auto S = [&](double v) { return v * size; };
  SplitMix64 rng{seed_state(seed, 0x666c6f7765720000ull)};
  std::vector<Prim> prims;

  const Vec3 head = {0.5 * extent[0], 0.5 * extent[1], extent[2] * 0.5 + S(0.1)};
  const double petal_th = std::max(0.75 * vox, S(0.0014));  // half thickness: ~3 voxels thick at 1024
  const double fil_r = std::max(0.7 * vox, S(0.0012));

  // Receptacle: a spherical shell (a dried seed pod) the petals grow out of.
  const double rec_r = S(0.07), rec_wall = std::max(S(0.008), 1.5 * vox);
  const Vec3 rec_c = sub(head, {0, 0, S(0.012)});
  prims.push_back(make_ball(rec_c, rec_r, rec_r - rec_wall, -1.0, 220));

  // Three whorls of petals, rooted inside the receptacle's wall so they
  // grow out through it (one connected object).
  struct Whorl {
    int count;
    double ring, length, width, elev_lo, elev_hi, cu_lo, cu_hi, offset;
  };
  const Whorl whorls[3] = {{21, 0.060, 0.36, 0.060, -0.05, 0.15, 0.5, 1.0, 0.0},
                           {34, 0.050, 0.27, 0.050, 0.30, 0.55, 0.8, 1.5, 0.5},
                           {34, 0.040, 0.17, 0.036, 0.75, 1.05, 1.2, 2.2, 0.25}};
  for (const Whorl& w : whorls)
    for (int k = 0; k < w.count; ++k) {
      const double theta = 2 * kPi * (k + w.offset + rng.uniform(-0.15, 0.15)) / w.count;
      const double elev = rng.uniform(w.elev_lo, w.elev_hi);
      const Vec3 U = {std::cos(theta) * std::cos(elev), std::sin(theta) * std::cos(elev), std::sin(elev)};
      const Vec3 V = {-std::sin(theta), std::cos(theta), 0.0};
      const Vec3 O = add(head, {S(w.ring) * std::cos(theta), S(w.ring) * std::sin(theta), -S(0.005)});
      const double L = S(w.length * rng.uniform(0.9, 1.1)), hw = S(w.width * rng.uniform(0.9, 1.1));
      // Curvatures are per box unit of the flower's scale: f = cu u^2 / size.
      const double cu = rng.uniform(w.cu_lo, w.cu_hi) / size, cv = rng.uniform(1.5, 3.0) / size;
      prims.push_back(make_sheet(O, U, V, L, hw, cu, cv, petal_th, std::floor(rng.uniform(5, 10)),
                                 rng.uniform(220, 250)));
    }

  // Hollow curved stem from under the receptacle to near the bottom.
  const double stem_r = S(0.02), stem_in = std::min(S(0.012), stem_r - 1.5 * vox);
  const Vec3 s0 = sub(rec_c, {0, 0, rec_r - 0.5 * rec_wall});  // ends in the pod's wall
  const Vec3 s2 = {extent[0] * 0.5 + S(0.04), extent[1] * 0.5 - S(0.03), S(0.015) + stem_r};
  const Vec3 s1 = {extent[0] * 0.5 - S(0.04), extent[1] * 0.5 + S(0.025), 0.5 * (s0[2] + s2[2])};
  const int stem_segments = 10;
  for (int i = 0; i < stem_segments; ++i)
    prims.push_back(make_tube(bezier(s0, s1, s2, double(i) / stem_segments),
                              bezier(s0, s1, s2, double(i + 1) / stem_segments), stem_r, stem_in, 210));

  // Three leaves on the stem.
  for (int k = 0; k < 3; ++k) {
    const double at = 0.35 + 0.17 * k;
    const Vec3 base = bezier(s0, s1, s2, at);
    const double theta = rng.uniform(-0.4, 0.4) + k * 2.4;
    const double elev = rng.uniform(0.3, 0.5);
    const Vec3 U = {std::cos(theta) * std::cos(elev), std::sin(theta) * std::cos(elev), std::sin(elev)};
    const Vec3 V = {-std::sin(theta), std::cos(theta), 0.0};
    prims.push_back(make_sheet(add(base, mul(U, stem_r * 0.5)), U, V, S(0.30 * rng.uniform(0.9, 1.1)),
                               S(0.07 * rng.uniform(0.9, 1.1)), rng.uniform(1.0, 1.6) / size,
                               rng.uniform(2.0, 4.0) / size, petal_th, 7, 200));
  }

  // Filaments with anthers, on a golden-angle spiral over the dome.
  const int filaments = 80;
  for (int k = 0; k < filaments; ++k) {
    const double polar = 0.8 * std::sqrt((k + 0.5) / filaments);
    const double az = k * 2.399963229728653 + rng.uniform(-0.1, 0.1);
    const Vec3 dir = {std::sin(polar) * std::cos(az), std::sin(polar) * std::sin(az), std::cos(polar)};
    const Vec3 base = add(rec_c, mul(dir, rec_r - 0.5 * rec_wall));
    const double len = S(rng.uniform(0.05, 0.09));
    const Vec3 up = normalised(add(dir, {0, 0, 1.0}));
    const Vec3 bend = mul(random_unit(rng), len * 0.25);
    const Vec3 mid = add(add(base, mul(dir, len * 0.55)), bend);
    const Vec3 tip = add(base, mul(up, len));
    const int segs = 3;
    for (int i = 0; i < segs; ++i)
      prims.push_back(make_tube(bezier(base, mid, tip, double(i) / segs), bezier(base, mid, tip, double(i + 1) / segs),
                                fil_r, 0.0, 230));
    prims.push_back(make_ball(tip, std::max(2.2 * fil_r, 1.5 * vox), 0.0, -1.0, 250));
  }
  return prims;
}

// ------------------------------------------------------------- rayleigh-taylor

constexpr int kRtModes = 10;

struct RtSetup {
  std::vector<cl_float> modes;  // 6 per mode
  Vec3 extent;
  double noise_offset[3], noise_drift[3];
  double drop_x, drop_y;
};

RtSetup make_rt(uint32_t seed, const Vec3& extent) {
  SplitMix64 rng{seed_state(seed, 0x7274000000000000ull)};
  RtSetup s;
  s.extent = extent;
  double total = 0;
  std::vector<double> w(kRtModes);
  for (int k = 0; k < kRtModes; ++k) {
    const int nx = 1 + int(rng.next() % 5), ny = int(rng.next() % 6);
    w[size_t(k)] = rng.uniform(0.3, 1.0) / std::sqrt(double(nx * nx + ny * ny));
    total += w[size_t(k)];
    const float rec[6] = {float(2 * kPi * nx / extent[0]), float(2 * kPi * ny / extent[1]),
                          float(rng.uniform(0, 2 * kPi)), float(rng.uniform(0, 2 * kPi)), 0.0f, 0.0f};
    s.modes.insert(s.modes.end(), rec, rec + 6);
  }
  for (int k = 0; k < kRtModes; ++k) s.modes[size_t(6 * k + 4)] = float(w[size_t(k)] / total);
  for (int a = 0; a < 3; ++a) {
    s.noise_offset[a] = rng.uniform(0, 100);
    s.noise_drift[a] = rng.uniform(-1, 1);
  }
  s.drop_x = rng.uniform(0.3, 0.7);
  s.drop_y = rng.uniform(0.3, 0.7);
  return s;
}

struct RtState {
  double z0, bubble, spike, delta;
  double low() const { return z0 - spike - 1.5 * delta; }  // lowest box z the layer can reach
};

RtState rt_state(const Vec3& extent, double t, double inv_m) {
  const double Lz = extent[2];
  RtState s;
  s.z0 = 0.55 * Lz;
  s.bubble = Lz * (0.012 + 0.20 * t * t);
  s.spike = 1.35 * s.bubble;
  s.delta = std::max(Lz * (0.012 + 0.05 * t), 2.0 * inv_m);
  return s;
}

int floor_div(int a, int b) { return a >= 0 ? a / b : -((-a + b - 1) / b); }

}  // namespace

// ====================================================================== Generator

struct Generator::Impl {
  ClContext* cl = nullptr;
  GenerateParams params;
  const GeneratedDataset* ds = nullptr;
  double kernel_ms = 0;
  Vec3 extent{1, 1, 1};
  double inv_m = 1;
  cl::Buffer out_buffer;
  size_t out_capacity = 0;
  // Seed-dependent set-up, made once.
  std::vector<Tube> tubes;
  std::vector<Prim> flower;
  TileLists flower_tiles;
  cl::Buffer flower_prims_buf, flower_range_buf, flower_items_buf;
  RtSetup rt;
  double rt_drop_z = 0, rt_drop_r = 0, rt_drop_floor = 0;  // droplet centre height at its step, radius, lowest centre

  double time_of(int step) const { return params.steps > 1 ? double(step) / double(params.steps - 1) : 0.0; }

  cl::Buffer upload(const void* data, size_t bytes, const char* what) {
    cl_int err = CL_SUCCESS;
    cl::Buffer b = bytes ? cl::Buffer(cl->context(), CL_MEM_READ_ONLY | CL_MEM_COPY_HOST_PTR, bytes,
                                      const_cast<void*>(data), &err)
                         : cl::Buffer(cl->context(), CL_MEM_READ_ONLY, 64, nullptr, &err);  // never read
    cl_check(err, "clCreateBuffer", what);
    return b;
  }

  cl::Kernel kernel(const char* name) {
    cl_int err = CL_SUCCESS;
    cl::Kernel k(cl->program("generate.cl", "-cl-std=CL1.2 -DGEN_VW=" + std::to_string(kVectorWidth)), name, &err);
    cl_check(err, "clCreateKernel", name);
    return k;
  }

  GenParamsCl base_params(int step) const {
    GenParamsCl p;
    std::memset(&p, 0, sizeof p);
    p.x = cl_int(params.dims.x);
    p.y = cl_int(params.dims.y);
    p.z = cl_int(params.dims.z);
    p.inv_m = cl_float(inv_m);
    p.seed = params.seed;
    p.t = cl_float(time_of(step));
    return p;
  }

  // Runs `k` (argument 0: gen_params, 1: the output slab; the rest set by the
  // caller) over the volume in z-slabs and reads the voxels into `vol`.
  void run_slabs(cl::Kernel& k, GenParamsCl p, Volume& vol) {
    const size_t vs = voxel_size(vol.type);
    const size_t slice = size_t(params.dims.x) * params.dims.y * vs;
    const size_t budget = size_t(128) << 20;
    const uint32_t nz = uint32_t(std::max<size_t>(1, std::min<size_t>(params.dims.z, budget / slice)));
    const size_t bytes = slice * nz;
    cl_int err = CL_SUCCESS;
    if (bytes > out_capacity) {
      out_buffer = cl::Buffer(cl->context(), CL_MEM_WRITE_ONLY, bytes, nullptr, &err);
      cl_check(err, "clCreateBuffer", "generated slab (" + std::to_string(bytes) + " bytes)");
      out_capacity = bytes;
    }
    size_t wg = 0;
    cl_check(k.getWorkGroupInfo(cl->device(), CL_KERNEL_WORK_GROUP_SIZE, &wg), "clGetKernelWorkGroupInfo");
    const size_t lx = 4, ly = 8;  // work items of kVectorWidth voxels each
    const bool use_local = wg >= lx * ly;
    const size_t items_x = (params.dims.x + kVectorWidth - 1) / kVectorWidth;
    cl_check(k.setArg(1, out_buffer), "clSetKernelArg", "generated slab");
    kernel_ms = 0;
    for (uint32_t z0 = 0; z0 < params.dims.z; z0 += nz) {
      const uint32_t n = std::min(nz, params.dims.z - z0);
      p.z0 = cl_int(z0);
      p.nz = cl_int(n);
      cl_check(k.setArg(0, sizeof p, &p), "clSetKernelArg", "gen_params");
      const cl::NDRange global((items_x + lx - 1) / lx * lx, (params.dims.y + ly - 1) / ly * ly, n);
      cl::Event ev;
      err = cl->queue().enqueueNDRangeKernel(k, cl::NullRange, global, use_local ? cl::NDRange(lx, ly, 1) : cl::NullRange,
                                             nullptr, &ev);
      cl_check(err, "clEnqueueNDRangeKernel", ds->name);
      err = cl->queue().enqueueReadBuffer(out_buffer, CL_TRUE, 0, slice * n, vol.bytes.data() + slice * z0);
      cl_check(err, "clEnqueueReadBuffer", ds->name);
      const double ms = ClContext::event_ms(ev);
      kernel_ms += ms;
      cl->record(std::string("generate ") + ds->name, ms);
    }
  }

  void lambda2(int step, Volume& vol) {
    const double t = time_of(step);
    std::vector<cl_float> rec;
    std::vector<Vec3> points, axes;
    std::vector<double> reach;
    tubes_at(tubes, t, rec, points, axes, reach);
    const Vec3 lo{0, 0, 0};
    TileLists tl = build_tile_lists(
        params.dims, inv_m, int(points.size()),
        [&](int k, const Vec3& c, double half_diag) {
          const Vec3 d = sub(c, points[size_t(k)]);
          const Vec3 perp = sub(d, mul(axes[size_t(k)], dot(d, axes[size_t(k)])));
          return norm(perp) <= reach[size_t(k)] + half_diag;
        },
        [&](int, std::array<double, 3>& a, std::array<double, 3>& b) {
          a = lo;
          b = extent;
        });
    GenParamsCl p = base_params(step);
    p.tile = tl.tile;
    p.tiles_x = cl_int(tl.tiles.x);
    p.tiles_y = cl_int(tl.tiles.y);
    p.f[0] = 1.0f;
    cl::Buffer tb = upload(rec.data(), rec.size() * sizeof(cl_float), "lambda2 tubes");
    cl::Buffer rb = upload(tl.range.data(), tl.range.size() * sizeof(cl_int2), "lambda2 tile ranges");
    cl::Buffer ib = upload(tl.items.data(), tl.items.size() * sizeof(cl_int), "lambda2 tile items");
    cl::Kernel k = kernel("gen_lambda2");
    cl_check(k.setArg(2, tb), "clSetKernelArg", "tubes");
    cl_check(k.setArg(3, rb), "clSetKernelArg", "tile ranges");
    cl_check(k.setArg(4, ib), "clSetKernelArg", "tile items");
    run_slabs(k, p, vol);
  }

  void supernova(int step, Volume& vol) {
    const double t = time_of(step);
    SplitMix64 rng{seed_state(params.seed, 0x73757065726e6f76ull)};
    double off1[3], drift1[3], off2[3], drift2[3];
    for (int a = 0; a < 3; ++a) {
      off1[a] = rng.uniform(0, 100);
      off2[a] = rng.uniform(0, 100);
    }
    const Vec3 d1 = mul(random_unit(rng), 0.8), d2 = mul(random_unit(rng), 1.2);
    for (int a = 0; a < 3; ++a) {
      drift1[a] = d1[a];
      drift2[a] = d2[a];
    }
    const double size = std::min({extent[0], extent[1], extent[2]});
    GenParamsCl p = base_params(step);
    for (int a = 0; a < 3; ++a) p.f[a] = cl_float(0.5 * extent[a]);
    p.f[3] = cl_float(size * (0.25 + 0.07 * t));
    p.f[4] = 0.3f;
    p.f[5] = 2.0f;
    for (int a = 0; a < 3; ++a) p.f[6 + a] = cl_float(off1[a] + drift1[a] * t);
    p.f[9] = cl_float(std::max(2.5 * inv_m, 0.012 * size));
    p.f[10] = cl_float(7.0 / size);
    for (int a = 0; a < 3; ++a) p.f[11 + a] = cl_float(off2[a] + drift2[a] * t);
    cl::Kernel k = kernel("gen_supernova");
    run_slabs(k, p, vol);
  }

  void setup_rt() {
    rt = make_rt(params.seed, extent);
    const int D = rayleigh_taylor_droplet_step(params.steps);
    if (D < 0) return;
    const double M = 1.0 / inv_m;
    rt_drop_r = std::max(0.022 * extent[2], 2.5 * inv_m);
    // The lowest voxel the layer can reach at step D (lower than at D-1), and
    // the cells it feeds through the one-voxel apron.
    const RtState s = rt_state(extent, time_of(D), inv_m);
    const int z_bottom = int(std::floor(s.low() * M - 0.5));
    const int bulk_cell = floor_div(z_bottom - 1, 8);
    const int top_cell = bulk_cell - 2;  // highest cell the droplet may feed
    // Droplet voxels lie below centre + radius; the highest one, plus the
    // apron, must stay in top_cell.
    const double z_max = (8.0 * top_cell + 6.0) * inv_m - rt_drop_r;
    rt_drop_floor = rt_drop_r + 0.5 * inv_m;  // its voxels stay inside the box
    if (z_max < rt_drop_floor)
      throw Error("generate rayleigh-taylor: " + to_string(params.dims) + " with " + std::to_string(params.steps) +
                  " steps leaves no room for the droplet two 8^3 cells below the mixing layer at step " +
                  std::to_string(D) + " (make the box taller, e.g. 32,32,64)");
    rt_drop_z = std::max(std::min(0.5 * s.low(), z_max), rt_drop_floor);
  }

  void rayleigh_taylor(int step, Volume& vol) {
    const double t = time_of(step);
    const RtState s = rt_state(extent, t, inv_m);
    GenParamsCl p = base_params(step);
    p.f[0] = cl_float(kRtModes);
    p.f[1] = cl_float(s.z0);
    p.f[2] = cl_float(s.bubble);
    p.f[3] = cl_float(s.spike);
    p.f[4] = cl_float(s.delta);
    p.f[5] = cl_float(24.0 / extent[2]);
    for (int a = 0; a < 3; ++a) p.f[6 + a] = cl_float(rt.noise_offset[a] + 0.8 * rt.noise_drift[a] * t);
    const int D = rayleigh_taylor_droplet_step(params.steps);
    if (D >= 0 && step >= D) {
      const double tD = time_of(D);
      const double fall = tD < 1 ? (t - tD) / (1 - tD) : 0.0;
      const double z = rt_drop_z - 0.6 * (rt_drop_z - rt_drop_floor) * fall;
      p.f[9] = 1.0f;
      p.f[10] = cl_float(extent[0] * (rt.drop_x + 0.05 * fall));
      p.f[11] = cl_float(extent[1] * rt.drop_y);
      p.f[12] = cl_float(z);
      p.f[13] = cl_float(rt_drop_r);
    }
    cl::Buffer mb = upload(rt.modes.data(), rt.modes.size() * sizeof(cl_float), "rayleigh-taylor modes");
    cl::Kernel k = kernel("gen_rayleigh_taylor");
    cl_check(k.setArg(2, mb), "clSetKernelArg", "modes");
    run_slabs(k, p, vol);
  }

  void setup_flower() {
    flower = make_flower(params.seed, params.dims);
    flower_tiles = build_tile_lists(
        params.dims, inv_m, int(flower.size()),
        [&](int k, const Vec3& c, double half_diag) { return prim_touches(flower[size_t(k)], c, half_diag); },
        [&](int k, std::array<double, 3>& a, std::array<double, 3>& b) {
          for (int i = 0; i < 3; ++i) {
            a[i] = flower[size_t(k)].centre[i] - flower[size_t(k)].radius;
            b[i] = flower[size_t(k)].centre[i] + flower[size_t(k)].radius;
          }
        });
    std::vector<cl_float> rec;
    for (const Prim& pr : flower) rec.insert(rec.end(), pr.f.begin(), pr.f.end());
    flower_prims_buf = upload(rec.data(), rec.size() * sizeof(cl_float), "flower primitives");
    flower_range_buf = upload(flower_tiles.range.data(), flower_tiles.range.size() * sizeof(cl_int2), "flower tiles");
    flower_items_buf = upload(flower_tiles.items.data(), flower_tiles.items.size() * sizeof(cl_int), "flower items");
  }

  void flower_step(int step, Volume& vol) {
    GenParamsCl p = base_params(step);
    p.tile = flower_tiles.tile;
    p.tiles_x = cl_int(flower_tiles.tiles.x);
    p.tiles_y = cl_int(flower_tiles.tiles.y);
    cl::Kernel k = kernel("gen_flower");
    cl_check(k.setArg(2, flower_prims_buf), "clSetKernelArg", "primitives");
    cl_check(k.setArg(3, flower_range_buf), "clSetKernelArg", "tile ranges");
    cl_check(k.setArg(4, flower_items_buf), "clSetKernelArg", "tile items");
    run_slabs(k, p, vol);
  }

  void analytic(int step, Volume& vol) {
    const Dims& d = params.dims;
    const int X = int(d.x), Y = int(d.y), Z = int(d.z);
    const int m = std::min({X, Y, Z});
    cl_int8 a;
    std::memset(&a, 0, sizeof a);
    const std::string& n = ds->name;
    if (n == "empty") {
      a.s[0] = 0;
    } else if (n == "full") {
      a.s[0] = 1;
    } else if (n == "sphere-shell") {
      const int ro = std::max(2, 2 * m / 5), ri = ro - std::max(1, m / 16);
      a.s[0] = 2;
      a.s[1] = X / 2;
      a.s[2] = Y / 2;
      a.s[3] = Z / 2;
      a.s[4] = ri * ri;
      a.s[5] = ro * ro;
    } else if (n == "single-voxel") {
      a.s[0] = 3;
      a.s[1] = X / 2;
      a.s[2] = Y / 2;
      a.s[3] = Z / 2;
    } else if (n == "checkerboard") {
      a.s[0] = 4;
      a.s[1] = 8;
    } else if (n == "slab") {
      if (Z < 8) throw Error("generate slab: needs Z >= 8 (one 8-voxel cell), got " + to_string(d));
      const int k = (Z / 8) / 2;
      a.s[0] = 5;
      a.s[1] = 8 * k;
      a.s[2] = 8 * k + 8;
    } else if (n == "moving-sphere") {
      const int r = std::max(1, m / 6);
      a.s[0] = 2;
      a.s[1] = X / 4 + (params.steps > 1 ? (X / 2) * step / (params.steps - 1) : 0);
      a.s[2] = Y / 2;
      a.s[3] = Z / 2;
      a.s[4] = -1;
      a.s[5] = r * r;
    }
    GenParamsCl p = base_params(step);
    cl::Kernel k = kernel("gen_analytic");
    cl_check(k.setArg(2, a), "clSetKernelArg", "analytic parameters");
    run_slabs(k, p, vol);
  }
};

Generator::Generator(ClContext* cl, const GenerateParams& params) : impl_(std::make_unique<Impl>()) {
  Impl& m = *impl_;
  m.ds = &find_generated_dataset(params.name);
  m.params = params;
  if (m.params.dims.count() == 0) m.params.dims = m.ds->default_dims;
  if (m.params.steps == 0) m.params.steps = m.ds->default_steps;
  const Dims& d = m.params.dims;
  if (d.x == 0 || d.y == 0 || d.z == 0)
    throw Error("generate " + m.ds->name + ": empty dims " + std::to_string(d.x) + "x" + std::to_string(d.y) + "x" +
                std::to_string(d.z));
  if (m.params.steps < 1) throw Error("generate " + m.ds->name + ": needs at least one step, got " +
                                      std::to_string(m.params.steps));
  if (m.ds->uses_device && !cl) throw Error("generate " + m.ds->name + ": needs an OpenCL device");
  m.cl = cl;
  const double M = double(std::max({d.x, d.y, d.z}));
  m.inv_m = 1.0 / M;
  m.extent = {d.x / M, d.y / M, d.z / M};
  if (m.ds->name == "lambda2") m.tubes = make_tubes(m.params.seed, m.extent);
  if (m.ds->name == "rayleigh-taylor") m.setup_rt();
  if (m.ds->name == "flower") m.setup_flower();
}

Generator::~Generator() = default;

const GeneratedDataset& Generator::dataset() const { return *impl_->ds; }
const GenerateParams& Generator::params() const { return impl_->params; }
double Generator::last_kernel_ms() const { return impl_->kernel_ms; }

Volume Generator::step(int t) {
  Impl& m = *impl_;
  if (t < 0 || t >= m.params.steps)
    throw Error("generate " + m.ds->name + ": step " + std::to_string(t) + " outside 0.." +
                std::to_string(m.params.steps - 1));
  m.kernel_ms = 0;
  if (m.ds->name == "blobs") {
    BlobsParams bp;
    bp.dims = m.params.dims;
    bp.steps = m.params.steps;
    bp.seed = m.params.seed;
    return generate_blobs_step(bp, t);
  }
  Volume vol;
  vol.dims = m.params.dims;
  vol.type = m.ds->type;
  vol.spacing = {1.0, 1.0, 1.0};
  vol.source = "generated:" + m.ds->name + " step " + std::to_string(t);
  vol.bytes.resize(vol.dims.count() * voxel_size(vol.type));
  const std::string& n = m.ds->name;
  if (n == "lambda2")
    m.lambda2(t, vol);
  else if (n == "supernova")
    m.supernova(t, vol);
  else if (n == "rayleigh-taylor")
    m.rayleigh_taylor(t, vol);
  else if (n == "flower")
    m.flower_step(t, vol);
  else
    m.analytic(t, vol);
  return vol;
}

nlohmann::json Generator::sidecar_extra(int step) const {
  const Impl& m = *impl_;
  nlohmann::json gen = {{"name", m.ds->name},
                        {"seed", m.params.seed},
                        {"step", step},
                        {"steps", m.params.steps},
                        {"dims", {m.params.dims.x, m.params.dims.y, m.params.dims.z}}};
  if (m.ds->name == "rayleigh-taylor") gen["droplet_step"] = rayleigh_taylor_droplet_step(m.params.steps);
  if (m.ds->name == "lambda2") gen["value"] = "max(-lambda2, 0) in units of a reference core's squared rotation rate";
  return {{"transfer_function", m.ds->transfer_function}, {"generator", gen}};
}

// ====================================================================== lambda2 reference

namespace {

// Velocity of the tube records (12 floats each, as the kernel reads them) at x.
Vec3 tube_velocity(const std::vector<cl_float>& rec, const Vec3& x) {
  Vec3 u{0, 0, 0};
  for (size_t k = 0; k + 12 <= rec.size(); k += 12) {
    const Vec3 c = {rec[k], rec[k + 1], rec[k + 2]}, a = {rec[k + 3], rec[k + 4], rec[k + 5]};
    const double rc2 = rec[k + 6], K = rec[k + 7], s1 = rec[k + 8], s2 = rec[k + 9], half = rec[k + 10],
                 tau = rec[k + 11];
    const Vec3 d = sub(x, c);
    const double xi = dot(d, a);
    const Vec3 dp = sub(d, mul(a, xi));
    const double s = dot(dp, dp) / rc2;
    const double h = s < 1e-8 ? 1 - 0.5 * s : -std::expm1(-s) / s;
    const double wu = std::min(1.0, std::max(0.0, (s - s1) / (s2 - s1)));
    const double w = 1 - wu * wu * (3 - 2 * wu);
    const double T = smooth01((half - std::abs(xi)) / tau);
    u = add(u, mul(cross(a, d), K * h * w * T));
  }
  return u;
}

// Eigenvalues of a symmetric 3x3 matrix by cyclic Jacobi rotations, sorted descending.
std::array<double, 3> jacobi_eigenvalues(double m[3][3]) {
  for (int sweep = 0; sweep < 50; ++sweep) {
    const double off = m[0][1] * m[0][1] + m[0][2] * m[0][2] + m[1][2] * m[1][2];
    if (off < 1e-30) break;
    for (int p = 0; p < 2; ++p)
      for (int q = p + 1; q < 3; ++q) {
        if (m[p][q] == 0) continue;
        const double theta = (m[q][q] - m[p][p]) / (2 * m[p][q]);
        const double t = (theta >= 0 ? 1 : -1) / (std::abs(theta) + std::sqrt(theta * theta + 1));
        const double c = 1 / std::sqrt(t * t + 1), s = t * c;
        for (int k = 0; k < 3; ++k) {  // columns p, q
          const double mkp = m[k][p], mkq = m[k][q];
          m[k][p] = c * mkp - s * mkq;
          m[k][q] = s * mkp + c * mkq;
        }
        for (int k = 0; k < 3; ++k) {  // rows p, q
          const double mpk = m[p][k], mqk = m[q][k];
          m[p][k] = c * mpk - s * mqk;
          m[q][k] = s * mpk + c * mqk;
        }
      }
  }
  std::array<double, 3> e = {m[0][0], m[1][1], m[2][2]};
  std::sort(e.begin(), e.end(), [](double a, double b) { return a > b; });
  return e;
}

}  // namespace

double lambda2_reference(const GenerateParams& params, int step, uint32_t x, uint32_t y, uint32_t z) {
  GenerateParams p = params;
  p.name = "lambda2";
  const GeneratedDataset& ds = find_generated_dataset("lambda2");
  if (p.dims.count() == 0) p.dims = ds.default_dims;
  if (p.steps == 0) p.steps = ds.default_steps;
  const double M = double(std::max({p.dims.x, p.dims.y, p.dims.z}));
  const Vec3 extent = {p.dims.x / M, p.dims.y / M, p.dims.z / M};
  const double t = p.steps > 1 ? double(step) / double(p.steps - 1) : 0.0;
  std::vector<cl_float> rec;
  std::vector<Vec3> points, axes;
  std::vector<double> reach;
  tubes_at(make_tubes(p.seed, extent), t, rec, points, axes, reach);
  const Vec3 pos = {(x + 0.5) / M, (y + 0.5) / M, (z + 0.5) / M};
  const double h = 1e-6;
  double J[3][3];
  for (int j = 0; j < 3; ++j) {
    Vec3 a = pos, b = pos;
    a[j] += h;
    b[j] -= h;
    const Vec3 ua = tube_velocity(rec, a), ub = tube_velocity(rec, b);
    for (int i = 0; i < 3; ++i) J[i][j] = (ua[i] - ub[i]) / (2 * h);
  }
  double m[3][3];
  for (int i = 0; i < 3; ++i)
    for (int j = 0; j < 3; ++j) {
      double acc = 0;
      for (int k = 0; k < 3; ++k) {
        const double Sik = 0.5 * (J[i][k] + J[k][i]), Skj = 0.5 * (J[k][j] + J[j][k]);
        const double Wik = 0.5 * (J[i][k] - J[k][i]), Wkj = 0.5 * (J[k][j] - J[j][k]);
        acc += Sik * Skj + Wik * Wkj;
      }
      m[i][j] = acc;
    }
  const double l2 = jacobi_eigenvalues(m)[1];
  return l2 < 0 ? -l2 : 0.0;
}

// ====================================================================== writing

void write_generated_series(Generator& gen, const std::string& raw_path,
                            const std::function<void(int, double)>& progress) {
  RawSeriesWriter w(raw_path, gen.params().steps, gen.sidecar_extra(0));
  // Step t is written on another thread while step t+1 is generated (writing
  // is I/O bound, generating compute bound); at most two steps are in memory.
  std::future<void> pending;
  for (int t = 0; t < gen.params().steps; ++t) {
    const auto t0 = std::chrono::steady_clock::now();
    Volume v = gen.step(t);
    if (pending.valid()) pending.get();  // rethrows a write error
    pending = std::async(std::launch::async, [&w, v = std::move(v)]() { w.append(v); });
    if (progress) progress(t, std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count());
  }
  pending.get();
  w.finish();
}

void write_generated_step(Generator& gen, int step, const std::string& raw_path) {
  std::vector<Volume> one;
  one.push_back(gen.step(step));  // moved, not copied: a step can be a GiB
  write_raw_with_sidecar(one, raw_path, gen.sidecar_extra(step));
}

}  // namespace tvray
