// lambda2: vortex strength max(-lambda2, 0) of interacting, diffusing
// Lamb-Oseen vortex tubes (the catalogue in include/tvray/tools/generate.hpp), and
// the double-precision host reference the tests compare the kernel with.
#include <algorithm>
#include <array>
#include <cmath>
#include <vector>

#include "host/generate/common.hpp"

namespace tvray {
namespace gen {
namespace {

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

// The tubes are made once for the seed; a step uses those alive at its time.
struct Lambda2 final : DeviceDataset {
  std::vector<Tube> tubes;

  explicit Lambda2(const GenerationContext& ctx) : tubes(make_tubes(ctx.params.seed, ctx.extent)) {}

  void step(GenerationContext& ctx, int step, Volume& vol) override {
    const double t = ctx.time_of(step);
    std::vector<cl_float> rec;
    std::vector<Vec3> points, axes;
    std::vector<double> reach;
    tubes_at(tubes, t, rec, points, axes, reach);
    const Vec3 lo{0, 0, 0};
    TileLists tl = build_tile_lists(
        ctx.params.dims, ctx.inv_m, int(points.size()),
        [&](int k, const Vec3& c, double half_diag) {
          const Vec3 d = sub(c, points[size_t(k)]);
          const Vec3 perp = sub(d, mul(axes[size_t(k)], dot(d, axes[size_t(k)])));
          return norm(perp) <= reach[size_t(k)] + half_diag;
        },
        [&](int, std::array<double, 3>& a, std::array<double, 3>& b) {
          a = lo;
          b = ctx.extent;
        });
    GenParamsCl p = ctx.base_params(step);
    p.tile = tl.tile;
    p.tiles_x = cl_int(tl.tiles.x);
    p.tiles_y = cl_int(tl.tiles.y);
    p.f[0] = 1.0f;
    cl::Buffer tb = ctx.upload(rec.data(), rec.size() * sizeof(cl_float), "lambda2 tubes");
    cl::Buffer rb = ctx.upload(tl.range.data(), tl.range.size() * sizeof(cl_int2), "lambda2 tile ranges");
    cl::Buffer ib = ctx.upload(tl.items.data(), tl.items.size() * sizeof(cl_int), "lambda2 tile items");
    cl::Kernel k = ctx.kernel("gen_lambda2");
    cl_check(k.setArg(2, tb), "clSetKernelArg", "tubes");
    cl_check(k.setArg(3, rb), "clSetKernelArg", "tile ranges");
    cl_check(k.setArg(4, ib), "clSetKernelArg", "tile items");
    ctx.run_slabs(k, p, vol);
  }
};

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

std::unique_ptr<DeviceDataset> make_lambda2(GenerationContext& ctx) { return std::make_unique<Lambda2>(ctx); }

}  // namespace gen

using namespace gen;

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

}  // namespace tvray
