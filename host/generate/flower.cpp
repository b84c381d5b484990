// flower: a static micro-CT-like dried flower of thin curved petals, stem,
// leaves and filaments (the catalogue in include/tvray/tools/generate.hpp), built
// from sheet, tube and ball primitives listed per tile for the kernel.
#include <algorithm>
#include <array>
#include <cmath>
#include <vector>

#include "host/generate/common.hpp"

namespace tvray::gen {
namespace {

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

// The primitives and their tile lists are made and uploaded once for the seed.
struct Flower final : DeviceDataset {
  std::vector<Prim> flower;
  TileLists flower_tiles;
  cl::Buffer flower_prims_buf, flower_range_buf, flower_items_buf;

  explicit Flower(GenerationContext& ctx) {
    flower = make_flower(ctx.params.seed, ctx.params.dims);
    flower_tiles = build_tile_lists(
        ctx.params.dims, ctx.inv_m, int(flower.size()),
        [&](int k, const Vec3& c, double half_diag) { return prim_touches(flower[size_t(k)], c, half_diag); },
        [&](int k, std::array<double, 3>& a, std::array<double, 3>& b) {
          for (int i = 0; i < 3; ++i) {
            a[i] = flower[size_t(k)].centre[i] - flower[size_t(k)].radius;
            b[i] = flower[size_t(k)].centre[i] + flower[size_t(k)].radius;
          }
        });
    std::vector<cl_float> rec;
    for (const Prim& pr : flower) rec.insert(rec.end(), pr.f.begin(), pr.f.end());
    flower_prims_buf = ctx.upload(rec.data(), rec.size() * sizeof(cl_float), "flower primitives");
    flower_range_buf =
        ctx.upload(flower_tiles.range.data(), flower_tiles.range.size() * sizeof(cl_int2), "flower tiles");
    flower_items_buf =
        ctx.upload(flower_tiles.items.data(), flower_tiles.items.size() * sizeof(cl_int), "flower items");
  }

  void step(GenerationContext& ctx, int step, Volume& vol) override {
    GenParamsCl p = ctx.base_params(step);
    p.tile = flower_tiles.tile;
    p.tiles_x = cl_int(flower_tiles.tiles.x);
    p.tiles_y = cl_int(flower_tiles.tiles.y);
    cl::Kernel k = ctx.kernel("gen_flower");
    cl_check(k.setArg(2, flower_prims_buf), "clSetKernelArg", "primitives");
    cl_check(k.setArg(3, flower_range_buf), "clSetKernelArg", "tile ranges");
    cl_check(k.setArg(4, flower_items_buf), "clSetKernelArg", "tile items");
    ctx.run_slabs(k, p, vol);
  }
};

}  // namespace

std::unique_ptr<DeviceDataset> make_flower(GenerationContext& ctx) { return std::make_unique<Flower>(ctx); }

}  // namespace tvray::gen
