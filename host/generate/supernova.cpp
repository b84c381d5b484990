// supernova: one star-shaped turbulent mass that churns and expands slowly
// (the catalogue in include/tvray/tools/generate.hpp); kernels/generate.cl does the
// per-voxel work, this file its time- and seed-dependent parameters.
#include <algorithm>
#include <cmath>

#include "host/generate/common.hpp"

namespace tvray::gen {
namespace {

struct Supernova final : DeviceDataset {
  void step(GenerationContext& ctx, int step, Volume& vol) override {
    const double t = ctx.time_of(step);
    SplitMix64 rng{seed_state(ctx.params.seed, 0x73757065726e6f76ull)};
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
    const double size = std::min({ctx.extent[0], ctx.extent[1], ctx.extent[2]});
    GenParamsCl p = ctx.base_params(step);
    for (int a = 0; a < 3; ++a) p.f[a] = cl_float(0.5 * ctx.extent[a]);
    p.f[3] = cl_float(size * (0.25 + 0.07 * t));
    p.f[4] = 0.3f;
    p.f[5] = 2.0f;
    for (int a = 0; a < 3; ++a) p.f[6 + a] = cl_float(off1[a] + drift1[a] * t);
    p.f[9] = cl_float(std::max(2.5 * ctx.inv_m, 0.012 * size));
    p.f[10] = cl_float(7.0 / size);
    for (int a = 0; a < 3; ++a) p.f[11 + a] = cl_float(off2[a] + drift2[a] * t);
    cl::Kernel k = ctx.kernel("gen_supernova");
    ctx.run_slabs(k, p, vol);
  }
};

}  // namespace

std::unique_ptr<DeviceDataset> make_supernova(GenerationContext&) { return std::make_unique<Supernova>(); }

}  // namespace tvray::gen
