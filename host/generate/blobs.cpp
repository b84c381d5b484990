// blobs, the moving, growing soft blobs of the demo, computed on the host:
// each blob is a Gaussian truncated at 3 sigma (shifted down so it reaches
// exactly zero there), which leaves real empty space between blobs.
#include <algorithm>
#include <cmath>
#include <thread>
#include <vector>

#include "host/generate/common.hpp"
#include "tvray/base/error.hpp"

namespace tvray {
namespace gen {
namespace {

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
}  // namespace gen

using namespace gen;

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

}  // namespace tvray
