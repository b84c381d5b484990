// The small analytic test volumes (empty, full, sphere-shell, single-voxel,
// checkerboard, slab, moving-sphere): integer definitions in
// include/tvray/tools/generate.hpp that tests can repeat exactly, all computed by
// the one kernel gen_analytic.
#include <algorithm>
#include <cstring>
#include <string>

#include "host/generate/common.hpp"
#include "tvray/base/error.hpp"

namespace tvray::gen {
namespace {

struct Analytic final : DeviceDataset {
  void step(GenerationContext& ctx, int step, Volume& vol) override {
    const Dims& d = ctx.params.dims;
    const int X = int(d.x), Y = int(d.y), Z = int(d.z);
    const int m = std::min({X, Y, Z});
    cl_int8 a;
    std::memset(&a, 0, sizeof a);
    const std::string& n = ctx.ds->name;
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
      a.s[1] = X / 4 + (ctx.params.steps > 1 ? (X / 2) * step / (ctx.params.steps - 1) : 0);
      a.s[2] = Y / 2;
      a.s[3] = Z / 2;
      a.s[4] = -1;
      a.s[5] = r * r;
    }
    GenParamsCl p = ctx.base_params(step);
    cl::Kernel k = ctx.kernel("gen_analytic");
    cl_check(k.setArg(2, a), "clSetKernelArg", "analytic parameters");
    ctx.run_slabs(k, p, vol);
  }
};

}  // namespace

std::unique_ptr<DeviceDataset> make_analytic(GenerationContext&) { return std::make_unique<Analytic>(); }

}  // namespace tvray::gen
