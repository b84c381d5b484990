// rayleigh-taylor: the mixing layer of heavy over light fluid, and the droplet
// that detaches below it at step steps/2 (the catalogue in
// include/tvray/tools/generate.hpp).
#include <algorithm>
#include <cmath>
#include <vector>

#include "host/generate/common.hpp"
#include "tvray/base/error.hpp"

namespace tvray {
namespace gen {
namespace {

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

// The modes and the droplet's path are made once for the seed.
struct RayleighTaylor final : DeviceDataset {
  RtSetup rt;
  double rt_drop_z = 0, rt_drop_r = 0, rt_drop_floor = 0;  // droplet centre height at its step, radius, lowest centre

  explicit RayleighTaylor(const GenerationContext& ctx) {
    rt = make_rt(ctx.params.seed, ctx.extent);
    const int D = rayleigh_taylor_droplet_step(ctx.params.steps);
    if (D < 0) return;
    const double M = 1.0 / ctx.inv_m;
    rt_drop_r = std::max(0.022 * ctx.extent[2], 2.5 * ctx.inv_m);
    // The lowest voxel the layer can reach at step D (lower than at D-1), and
    // the cells it feeds through the one-voxel apron.
    const RtState s = rt_state(ctx.extent, ctx.time_of(D), ctx.inv_m);
    const int z_bottom = int(std::floor(s.low() * M - 0.5));
    const int bulk_cell = floor_div(z_bottom - 1, 8);
    const int top_cell = bulk_cell - 2;  // highest cell the droplet may feed
    // Droplet voxels lie below centre + radius; the highest one, plus the
    // apron, must stay in top_cell.
    const double z_max = (8.0 * top_cell + 6.0) * ctx.inv_m - rt_drop_r;
    rt_drop_floor = rt_drop_r + 0.5 * ctx.inv_m;  // its voxels stay inside the box
    if (z_max < rt_drop_floor)
      throw Error("generate rayleigh-taylor: " + to_string(ctx.params.dims) + " with " +
                  std::to_string(ctx.params.steps) +
                  " steps leaves no room for the droplet two 8^3 cells below the mixing layer at step " +
                  std::to_string(D) + " (make the box taller, e.g. 32,32,64)");
    rt_drop_z = std::max(std::min(0.5 * s.low(), z_max), rt_drop_floor);
  }

  void step(GenerationContext& ctx, int step, Volume& vol) override {
    const double t = ctx.time_of(step);
    const RtState s = rt_state(ctx.extent, t, ctx.inv_m);
    GenParamsCl p = ctx.base_params(step);
    p.f[0] = cl_float(kRtModes);
    p.f[1] = cl_float(s.z0);
    p.f[2] = cl_float(s.bubble);
    p.f[3] = cl_float(s.spike);
    p.f[4] = cl_float(s.delta);
    p.f[5] = cl_float(24.0 / ctx.extent[2]);
    for (int a = 0; a < 3; ++a) p.f[6 + a] = cl_float(rt.noise_offset[a] + 0.8 * rt.noise_drift[a] * t);
    const int D = rayleigh_taylor_droplet_step(ctx.params.steps);
    if (D >= 0 && step >= D) {
      const double tD = ctx.time_of(D);
      const double fall = tD < 1 ? (t - tD) / (1 - tD) : 0.0;
      const double z = rt_drop_z - 0.6 * (rt_drop_z - rt_drop_floor) * fall;
      p.f[9] = 1.0f;
      p.f[10] = cl_float(ctx.extent[0] * (rt.drop_x + 0.05 * fall));
      p.f[11] = cl_float(ctx.extent[1] * rt.drop_y);
      p.f[12] = cl_float(z);
      p.f[13] = cl_float(rt_drop_r);
    }
    cl::Buffer mb = ctx.upload(rt.modes.data(), rt.modes.size() * sizeof(cl_float), "rayleigh-taylor modes");
    cl::Kernel k = ctx.kernel("gen_rayleigh_taylor");
    cl_check(k.setArg(2, mb), "clSetKernelArg", "modes");
    ctx.run_slabs(k, p, vol);
  }
};

}  // namespace

std::unique_ptr<DeviceDataset> make_rayleigh_taylor(GenerationContext& ctx) {
  return std::make_unique<RayleighTaylor>(ctx);
}

}  // namespace gen

int rayleigh_taylor_droplet_step(int steps) { return steps >= 2 ? steps / 2 : -1; }

}  // namespace tvray
