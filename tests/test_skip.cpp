// Empty-space skipping (thesis 4.3 and the two baselines):
//  - on the host, the traversals of kernels/tvray_skip.h over known structures:
//    kd-restart = kd-backtrack = kd-stack interval for interval, for both
//    node layouts; intervals tile [t_lo, t_hi] with t strictly advancing; no
//    point of an interval reported empty lies in an occupied cell; hard rays
//    (axis-parallel, +-0 components, in split planes, through edges and
//    corners, grazing faces, starting inside);
//  - on the device, every structure x traversal x node layout renders images
//    bitwise identical to the naive renderer's over >= 200 cameras per volume
//    (analytic, generated and real volumes, non-power-of-two and one-cell-
//    thick grids), with no loop bound hit.
#include <catch2/catch.hpp>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <functional>
#include <limits>
#include <random>
#include <string>
#include <vector>

#include "device_test_util.hpp"
#include "hard_cameras.hpp"
#include "host/skip/kdtree/kdtree_host_reference.hpp"
#include "kernels/kdtree.h"
#include "kernels/octree.h"
#include "occupancy_test_util.hpp"
#include "render_test_util.hpp"
#include "skip_bitwise.hpp"
#include "tvray/base/error.hpp"
#include "tvray/skip/distance_map.hpp"
#include "tvray/skip/emptiness_grid.hpp"
#include "tvray/skip/kdtree.hpp"
#include "tvray/skip/octree.hpp"
#include "tvray/skip/skipping.hpp"
#include "tvray/tools/generate.hpp"

namespace host_skip {
struct Interval {
  float t0, t1;
  int filled;
  bool operator==(const Interval& o) const { return t0 == o.t0 && t1 == o.t1 && filled == o.filled; }
};
struct tvray_skip_visitor {
  std::vector<Interval>* out;
  // As render_skip's deferred schedule: stop at the first empty box after a
  // filled one (not recorded: the resumed walk meets it again).
  bool stop_after_run = false;
  bool have_run = false;
};
#define TVRAY_SKIP_VISITOR_PARAMS tvray_skip_visitor* v
#define TVRAY_SKIP_VISITOR_ARGS v
static inline int tvray_skip_visit(tvray_skip_visitor* v, float t0, float t1, int filled) {
  if (!filled && v->stop_after_run && v->have_run) return 1;
  v->have_run = v->have_run || filled;
  v->out->push_back({t0, t1, filled});
  return 0;
}
using std::fmax;
using std::fmin;
#include "kernels/tvray_skip.h"
#undef TVRAY_SKIP_VISITOR_PARAMS
#undef TVRAY_SKIP_VISITOR_ARGS
}  // namespace host_skip

using namespace tvray;
using namespace tvray::test;
using host_skip::Interval;
using Grid = test::Occupancy;

// The intervals of a walk that stops after every run of filled boxes and is
// resumed where the run ended, as render_skip schedules it by default.
// traverse(t_from, &sp, &visitor) walks from t_from (stack traversals resume
// from sp). Stops after `max_resumes` resumes (the caller checks the count).
template <class Traverse>
std::vector<Interval> resumed_walk(float t_lo, Traverse traverse, int max_resumes = 100000) {
  std::vector<Interval> list;
  host_skip::tvray_skip_visitor v{&list, true};
  float t = t_lo;
  int sp = 0;
  for (int k = 0; k < max_resumes; ++k) {
    v.have_run = false;
    const int status = traverse(t, &sp, &v);
    if (status != host_skip::TVRAY_SKIP_STOPPED) break;
    t = list.back().t1;
  }
  return list;
}

namespace {

// A cell-space ray and its part inside the grid's box [0, cells], by the
// same IEEE-robust slab rule as the renderer's box test.
struct TestRay {
  host_skip::tvray_cell_ray r;
  float t_lo = 0, t_hi = 0;
  std::string what;
};

bool clip_to_grid(TestRay& ray, const Dims& cells) {
  const float n[3] = {float(cells.x), float(cells.y), float(cells.z)};
  float lo = -INFINITY, hi = INFINITY;
  for (int a = 0; a < 3; ++a) {
    const float o = ray.r.o[a], d = ray.r.d[a];
    if (d == 0.0f) {
      if (o < 0.0f || o > n[a]) return false;
      continue;
    }
    const float ta = (0.0f - o) / d, tb = (n[a] - o) / d;
    lo = std::fmax(lo, std::fmin(ta, tb));
    hi = std::fmin(hi, std::fmax(ta, tb));
  }
  ray.t_lo = std::fmax(lo, 0.0f);
  ray.t_hi = hi;
  return lo <= hi && hi >= 0.0f && ray.t_hi > ray.t_lo;
}

TestRay make_ray(float ox, float oy, float oz, float dx, float dy, float dz, const std::string& what) {
  TestRay t;
  const float o[3] = {ox, oy, oz}, d[3] = {dx, dy, dz}, zero[3] = {0, 0, 0}, one[3] = {1, 1, 1};
  t.r = host_skip::tvray_make_cell_ray(o, d, zero, one);
  t.what = what;
  return t;
}

// Rays in cell coordinates: the hard cases first, then random ones.
std::vector<TestRay> test_rays(const Dims& cells, std::mt19937& rng, int random_count) {
  std::vector<TestRay> rays;
  const float nx = float(cells.x), ny = float(cells.y), nz = float(cells.z);
  auto add = [&](TestRay t) {
    if (clip_to_grid(t, cells)) rays.push_back(t);
  };
  for (float s : {1.0f, -1.0f})
    for (float zero : {0.0f, -0.0f}) {
      // Axis-parallel rays, on cell planes (integer) and through cell centres.
      for (float y : {0.0f, 1.0f, 0.5f * ny, std::floor(0.5f * ny), ny})
        for (float z : {0.0f, 1.5f, std::floor(0.5f * nz), nz}) {
          add(make_ray(s > 0 ? -1.0f : nx + 1.0f, y, z, s, zero, zero, "x-parallel"));
          add(make_ray(y * nx / std::max(ny, 1.0f), s > 0 ? -1.0f : ny + 1.0f, z, zero, s, zero, "y-parallel"));
          add(make_ray(y * nx / std::max(ny, 1.0f), z * ny / std::max(nz, 1.0f), s > 0 ? -1.0f : nz + 1.0f, zero, zero,
                       s, "z-parallel"));
        }
      // In a split plane (x = integer, d.x = +-0), diagonal in y and z.
      for (float x : {1.0f, std::floor(0.5f * nx), nx - 1.0f})
        add(make_ray(x, -0.5f, -0.5f, zero, s * 0.6f, 0.8f, "in a plane x = const"));
      // Through cell corners and edges.
      add(make_ray(-1.0f, -1.0f, -1.0f, s, s, s, "corner diagonal"));
      add(make_ray(s > 0 ? 0.0f : nx, 0.0f, 0.0f, s * 1.0f, 1.0f, 1.0f, "corner diagonal from a corner"));
      add(make_ray(0.0f, 0.0f, 2.0f, s, 1.0f, zero, "edge diagonal in z = 2"));
      // Grazing: on a face, moving along it.
      add(make_ray(0.0f, 0.0f, 0.25f * nz, zero, s > 0 ? 1.0f : -1.0f, 0.01f, "grazing the x = 0 face"));
      add(make_ray(nx, 0.5f * ny, nz, 0.3f * s, zero, zero, "along an edge of the box"));
    }
  std::uniform_real_distribution<float> u(0, 1);
  std::normal_distribution<float> g(0, 1);
  for (int i = 0; i < random_count; ++i) {
    float d[3] = {g(rng), g(rng), g(rng)};
    if (i % 5 == 1) d[i % 3] = 0.0f;  // some +-0 components
    if (i % 7 == 2) d[(i + 1) % 3] = -0.0f;
    if (d[0] == 0 && d[1] == 0 && d[2] == 0) d[0] = 1;
    float o[3];
    if (i % 3 == 0) {  // starts inside the grid (camera inside), sometimes on a plane
      o[0] = u(rng) * nx;
      o[1] = u(rng) * ny;
      o[2] = u(rng) * nz;
      if (i % 2) o[i % 3] = std::floor(o[i % 3]);
    } else {  // from outside
      const float len = std::sqrt(d[0] * d[0] + d[1] * d[1] + d[2] * d[2]);
      const float c[3] = {u(rng) * nx, u(rng) * ny, u(rng) * nz};
      const float back = 2.0f * (nx + ny + nz);
      for (int a = 0; a < 3; ++a) o[a] = c[a] - back * d[a] / len;
    }
    add(make_ray(o[0], o[1], o[2], d[0], d[1], d[2], "random " + std::to_string(i)));
  }
  return rays;
}

std::string describe(const TestRay& t) {
  char buf[256];
  std::snprintf(buf, sizeof buf, "%s: o (%g, %g, %g) d (%g, %g, %g) t [%g, %g]", t.what.c_str(), t.r.o[0], t.r.o[1],
                t.r.o[2], t.r.d[0], t.r.d[1], t.r.d[2], t.t_lo, t.t_hi);
  return buf;
}

// Intervals tile [t_lo, t_hi] in order, each strictly longer than zero.
void check_tiling(const std::vector<Interval>& iv, const TestRay& ray) {
  INFO(describe(ray));
  REQUIRE(!iv.empty());
  CHECK(iv.front().t0 == ray.t_lo);
  CHECK(iv.back().t1 == ray.t_hi);
  for (size_t k = 0; k < iv.size(); ++k) {
    CHECK(iv[k].t1 > iv[k].t0);
    if (k) CHECK(iv[k].t0 == iv[k - 1].t1);
  }
}

// No point well inside an interval reported empty (filled = 0) lies in an
// occupied cell, or inside one reported filled (1) in an empty cell. Points
// within 1e-3 cells of a cell face are skipped (either side is right).
int check_interval_cells(const std::vector<Interval>& iv, const TestRay& ray, const Grid& g, int filled) {
  INFO(describe(ray));
  int checked = 0;
  for (const Interval& i : iv) {
    if (i.filled != filled) continue;
    for (int k = 1; k < 8; ++k) {
      const double t = double(i.t0) + (double(i.t1) - double(i.t0)) * k / 8.0;
      int c[3];
      bool near_face = false;
      for (int a = 0; a < 3; ++a) {
        const double x = double(ray.r.o[a]) + t * double(ray.r.d[a]);
        near_face = near_face || std::fabs(x - std::round(x)) < 1e-3;
        c[a] = int(std::floor(x));
      }
      if (near_face) continue;
      ++checked;
      if (bool(g.at(c[0], c[1], c[2])) != bool(filled)) {
        FAIL_CHECK((filled ? "empty" : "occupied") << " cell (" << c[0] << "," << c[1] << "," << c[2] << ") inside "
                                                   << (filled ? "a filled" : "an empty") << " interval [" << i.t0
                                                   << ", " << i.t1 << "] at t = " << t);
        return checked;
      }
    }
  }
  return checked;
}
int check_empty_intervals(const std::vector<Interval>& iv, const TestRay& ray, const Grid& g) {
  return check_interval_cells(iv, ray, g, 0);
}
int check_filled_intervals(const std::vector<Interval>& iv, const TestRay& ray, const Grid& g) {
  return check_interval_cells(iv, ray, g, 1);
}

struct KdArrays {
  std::vector<uint8_t> box8, compact2;
  int max_depth = 0;
};

KdArrays host_kd(const Grid& g, int max_depth) {
  KdArrays k;
  k.max_depth = max_depth;
  const std::vector<tvray_kd_node_box8> nodes = build_kdtree_host(g.occ, g.cells, max_depth);
  k.box8.resize(nodes.size() * 8);
  std::memcpy(k.box8.data(), nodes.data(), k.box8.size());
  k.compact2.resize(nodes.size() * 2);
  for (size_t i = 0; i < nodes.size(); ++i) {
    k.compact2[2 * i] = nodes[i].split_dim;
    k.compact2[2 * i + 1] = nodes[i].split_plane;
  }
  return k;
}

std::vector<Grid> test_grids(std::mt19937& rng) {
  std::vector<Grid> grids;
  for (Dims d : {Dims{1, 1, 1}, Dims{8, 8, 8}, Dims{13, 7, 5}, Dims{16, 16, 1}, Dims{1, 9, 20}, Dims{24, 24, 24}})
    for (double p : {0.0, 0.1, 0.5, 1.0})
      for (int block : {1, 3}) {
        if (block > 1 && (p == 0.0 || p == 1.0)) continue;
        grids.push_back(test::random_occupancy(d, p, block, rng));
      }
  // A sphere shell: a large empty interior with the camera inside.
  Grid shell{Dims{20, 20, 20}, std::vector<uint8_t>(8000, 0)};
  for (int z = 0; z < 20; ++z)
    for (int y = 0; y < 20; ++y)
      for (int x = 0; x < 20; ++x) {
        const double r = std::sqrt((x - 9.5) * (x - 9.5) + (y - 9.5) * (y - 9.5) + (z - 9.5) * (z - 9.5));
        shell.occ[(size_t(z) * 20 + y) * 20 + x] = r > 7 && r < 9;
      }
  grids.push_back(shell);
  return grids;
}

}  // namespace

TEST_CASE("kd-restart, kd-backtrack and kd-stack report the same intervals, both node layouts", "[skip][kdtree]") {
  std::mt19937 rng(4242);
  std::printf("test_skip: kd traversals seed 4242\n");
  int rays_total = 0, checked = 0, checked_filled = 0;
  for (const Grid& g : test_grids(rng)) {
    for (int depth : {16, 3}) {
      const KdArrays kd = host_kd(g, depth);
      const int cells[3] = {int(g.cells.x), int(g.cells.y), int(g.cells.z)};
      host_skip::tvray_skip_stack_entry stack[32];
      for (const TestRay& ray : test_rays(g.cells, rng, 60)) {
        INFO("cells " << to_string(g.cells) << " depth " << depth << " " << describe(ray));
        // Twice: MIXED leaves composited whole (thesis), then walked by DDA.
        for (int mixed = 0; mixed < 2; ++mixed) {
          const uint8_t* mixed_occ = mixed ? g.occ.data() : nullptr;
          std::vector<Interval> lists[6];
          uint32_t visited = 0;
          int sp = 0;
          for (int layout = 0; layout < 2; ++layout) {
            const uint8_t* nodes = layout == 0 ? kd.box8.data() : kd.compact2.data();
            const int stride = layout == 0 ? 8 : 2;
            host_skip::tvray_skip_visitor v0{&lists[3 * layout + 0]}, v1{&lists[3 * layout + 1]},
                v2{&lists[3 * layout + 2]};
            REQUIRE(host_skip::tvray_kd_restart(nodes, stride, depth, mixed_occ, cells, &ray.r, ray.t_lo, ray.t_hi,
                                               &visited, &v0) == host_skip::TVRAY_SKIP_DONE);
            REQUIRE(host_skip::tvray_kd_backtrack(nodes, stride, depth, mixed_occ, cells, &ray.r, ray.t_lo, ray.t_hi,
                                                 &visited, &v1) == host_skip::TVRAY_SKIP_DONE);
            REQUIRE(host_skip::tvray_kd_stack(nodes, stride, depth, mixed_occ, cells, &ray.r, ray.t_lo, ray.t_hi,
                                             stack, depth + 1, &sp, &visited, &v2) == host_skip::TVRAY_SKIP_DONE);
            CHECK(sp == 0);
          }
          for (int k = 1; k < 6; ++k) {
            INFO("mixed leaves " << (mixed ? "dda" : "composite") << ", traversal " << k
                                 << " (0-2: restart, backtrack, stack on box8; 3-5 on compact2)");
            CHECK(lists[k] == lists[0]);
          }
          // Stopped after each filled run and resumed (kd-stack from the
          // stack it left, the others from the root): the same intervals.
          {
            const uint8_t* nodes = kd.box8.data();
            const std::vector<Interval> stacked =
                resumed_walk(ray.t_lo, [&](float t, int* sp_io, host_skip::tvray_skip_visitor* v) {
                  return host_skip::tvray_kd_stack(nodes, 8, depth, mixed_occ, cells, &ray.r, t, ray.t_hi, stack,
                                                  depth + 1, sp_io, &visited, v);
                });
            const std::vector<Interval> restarted =
                resumed_walk(ray.t_lo, [&](float t, int*, host_skip::tvray_skip_visitor* v) {
                  return host_skip::tvray_kd_restart(kd.compact2.data(), 2, depth, mixed_occ, cells, &ray.r, t,
                                                    ray.t_hi, &visited, v);
                });
            CHECK(stacked == lists[0]);
            CHECK(restarted == lists[0]);
          }
          check_tiling(lists[0], ray);
          checked += check_empty_intervals(lists[0], ray, g);
          // With MIXED leaves walked, every filled interval lies in occupied
          // cells only: the ray takes exactly the ideal samples.
          if (mixed) checked_filled += check_filled_intervals(lists[0], ray, g);
        }
        ++rays_total;
      }
    }
  }
  std::printf("test_skip: %d rays, %d points of empty and %d of filled intervals checked\n", rays_total, checked,
              checked_filled);
  CHECK(rays_total > 2000);
  CHECK(checked > 1000);
  CHECK(checked_filled > 1000);
}

TEST_CASE("octree, macrocell DDA and distance-map traversals tile the ray and skip only empty cells", "[skip]") {
  std::mt19937 rng(777);
  int rays_total = 0, checked = 0;
  for (const Grid& g : test_grids(rng)) {
    cl::Buffer occ = device().buffer(CL_MEM_READ_ONLY, g.occ.size(), "occupancy");
    REQUIRE(device().queue().enqueueWriteBuffer(occ, CL_TRUE, 0, g.occ.size(), g.occ.data()) == CL_SUCCESS);
    Octree octree(device());
    octree.build(occ, g.cells);
    const std::vector<uint8_t> oct = octree.read_back();
    const std::vector<uint8_t> dist = chebyshev_distance_host(g.occ, g.cells);
    const int cells[3] = {int(g.cells.x), int(g.cells.y), int(g.cells.z)};
    host_skip::tvray_skip_stack_entry stack[64];
    for (const TestRay& ray : test_rays(g.cells, rng, 40)) {
      INFO("cells " << to_string(g.cells) << " " << describe(ray));
      std::vector<Interval> restart, stacked, dda, leap;
      uint32_t visited = 0;
      int sp = 0;
      host_skip::tvray_skip_visitor v0{&restart}, v1{&stacked}, v2{&dda}, v3{&leap};
      const int D = octree.depth();
      REQUIRE(host_skip::tvray_octree_restart(oct.data(), D, cells, &ray.r, ray.t_lo, ray.t_hi, &visited, &v0) ==
              host_skip::TVRAY_SKIP_DONE);
      REQUIRE(host_skip::tvray_octree_stack(oct.data(), D, cells, &ray.r, ray.t_lo, ray.t_hi, stack, 3 * D + 1, &sp,
                                           &visited, &v1) == host_skip::TVRAY_SKIP_DONE);
      CHECK(sp == 0);
      REQUIRE(host_skip::tvray_macrocell_dda(g.occ.data(), cells, &ray.r, ray.t_lo, ray.t_hi, &visited, &v2) ==
              host_skip::TVRAY_SKIP_DONE);
      REQUIRE(host_skip::tvray_distmap_leap(dist.data(), cells, &ray.r, ray.t_lo, ray.t_hi, &visited, &v3) ==
              host_skip::TVRAY_SKIP_DONE);
      CHECK(stacked == restart);  // the same decision rule gives the same leaves
      // Stopped after each filled run and resumed: the same intervals.
      CHECK(resumed_walk(ray.t_lo, [&](float t, int* sp_io, host_skip::tvray_skip_visitor* v) {
              return host_skip::tvray_octree_stack(oct.data(), D, cells, &ray.r, t, ray.t_hi, stack, 3 * D + 1, sp_io,
                                                  &visited, v);
            }) == restart);
      CHECK(resumed_walk(ray.t_lo, [&](float t, int*, host_skip::tvray_skip_visitor* v) {
              return host_skip::tvray_macrocell_dda(g.occ.data(), cells, &ray.r, t, ray.t_hi, &visited, v);
            }) == dda);
      CHECK(resumed_walk(ray.t_lo, [&](float t, int*, host_skip::tvray_skip_visitor* v) {
              return host_skip::tvray_distmap_leap(dist.data(), cells, &ray.r, t, ray.t_hi, &visited, v);
            }) == leap);
      for (const auto* list : {&restart, &dda, &leap}) {
        check_tiling(*list, ray);
        checked += check_empty_intervals(*list, ray, g);
      }
      ++rays_total;
    }
  }
  std::printf("test_skip: %d rays over octree/DDA/leap, %d points checked\n", rays_total, checked);
  CHECK(checked > 1000);
}


TEST_CASE("every structure and traversal renders bitwise the naive image (buffer sampler, >= 200 cameras in the full tier)",
          "[skip][bitwise]") {
  check_bitwise(SamplerKind::Buffer, 0);
}

TEST_CASE("every structure and traversal renders bitwise the naive image (image sampler)", "[skip][bitwise]") {
  if (!device().info().image_support) {
    WARN("device has no image support: image sampler not tested");
    return;
  }
  check_bitwise(SamplerKind::Image, 40);
}

// The compositing loop reads samples in batches (DeveloperOptions::
// sample_batch_*; the defaults differ between CPUs and GPUs, and between the
// naive and the skipping kernels): any batch must give the same image and
// sample count. Sets the device's developer knobs for a scope and restores
// them on every exit.
struct ScopedDeveloper {
  DeveloperOptions saved = device().developer();
  explicit ScopedDeveloper(const std::function<void(DeveloperOptions&)>& change) {
    DeveloperOptions d = saved;
    change(d);
    device().set_developer(d);
  }
  ~ScopedDeveloper() { device().set_developer(saved); }
};
struct ScopedBatches : ScopedDeveloper {
  ScopedBatches(int naive, int skipping)
      : ScopedDeveloper([=](DeveloperOptions& d) {
          d.sample_batch_naive = naive;
          d.sample_batch_skipping = skipping;
        }) {}
};

TEST_CASE("the compositing loop's sample batch changes no image", "[skip][bitwise]") {
  std::mt19937 rng(4242);
  uint64_t compared = 0;
  std::vector<SamplerKind> samplers = {SamplerKind::Buffer};
  if (device().info().image_support) samplers.push_back(SamplerKind::Image);
  const std::vector<VoxelType> types = types_for_tier();
  for (Scene& sc : scenes()) {
    if (!of_types(sc, types)) continue;
    const RenderSettings st = scene_settings(sc, 21, 21);
    std::vector<Camera> cams = cameras(sc, st.width, rng);
    cams.resize(std::min<size_t>(cams.size(), 8));
    for (SamplerKind sampler : samplers) {
      Renderer renderer(device(), sampler);
      renderer.upload(sc.volume);
      renderer.set_transfer_function(sc.tf);
      for (const Camera& cam : cams) {
        FrameStats one_stats;
        Image one;
        {
          ScopedBatches batches(1, 1);
          one = renderer.render(cam, st, &one_stats);
        }
        for (int batch : {2, 5, 8}) {
          ScopedBatches batches(batch, batch);
          FrameStats fs;
          const Image img = renderer.render(cam, st, &fs);
          INFO(sc.name << ", " << sampler_name(sampler) << " sampler, batch " << batch);
          CHECK(fs.sample_batch == batch);
          CHECK(std::memcmp(img.rgba.data(), one.rgba.data(), img.rgba.size() * sizeof(float)) == 0);
          CHECK(fs.samples == one_stats.samples);
          ++compared;
        }
      }
    }
  }
  CHECK(compared > 0);
  // Skippers at other batches than naive's, against that naive image.
  for (const auto& [naive, skipping] : {std::pair<int, int>{3, 8}, {8, 2}}) {
    ScopedBatches batches(naive, skipping);
    check_bitwise(SamplerKind::Buffer, 6, false, 1, types_for_tier());
  }
}

// Work-groups that are no power of two and overhang the image (the stacks
// interleave by the group's size) render the same image.
TEST_CASE("an odd work-group shape renders bitwise the naive image", "[skip][bitwise]") {
  ScopedDeveloper odd([](DeveloperOptions& d) {
    d.group_w = 5;
    d.group_h = 3;
  });
  check_bitwise(SamplerKind::Buffer, 8, false, 1, types_for_tier());
}

// A time series: the structures of one EmptySpaceSkipping are rebuilt step
// after step into the arrays of the step before (a kd-tree's slots below its
// new leaves keep the old step's nodes). Steps alternate deep and shallow
// trees, including an all-empty step (a tree of one EMPTY root).
TEST_CASE("structures rebuilt for each step of a series render that step bitwise naive", "[skip][bitwise]") {
  BlobsParams bp;
  bp.dims = Dims{45, 38, 50};
  bp.steps = 4;
  bp.seed = 5;
  std::vector<Volume> steps = {generate_blobs_step(bp, 3), generate_blobs_step(bp, 0), Volume{},
                               generate_blobs_step(bp, 2)};
  steps[2] = steps[1];
  std::fill(steps[2].bytes.begin(), steps[2].bytes.end(), uint8_t(0));
  const TransferFunction tf = TransferFunction::preset("blobs");
  const std::vector<SkipConfig> configs = bitwise_configs();
  const int W = 21, H = 21;
  RenderSettings st;
  st.width = W;
  st.height = H;
  st.range = ValueRange{0, 255};
  Renderer renderer(device(), SamplerKind::Buffer);
  EmptySpaceSkipping structures(device(), 4);
  std::mt19937 rng(7);
  const Scene for_cameras{"blobs", steps[0], tf, 4, 24};
  const std::vector<Camera> cams = cameras(for_cameras, W, rng);
  uint64_t renders = 0, differing = 0;
  for (size_t s = 0; s < steps.size(); ++s) {
    renderer.upload(steps[s]);
    renderer.set_transfer_function(tf);
    structures.build_grid(steps[s]);
    structures.classify(tf, st, renderer.sampler());
    SkipView stale;
    for (const SkipConfig& c : configs)  // the last step's structures are not this step's
      if (c.structure != Structure::Macrocell) CHECK_THROWS(structures.view(c, stale));
    std::vector<SkipView> views(configs.size());
    for (size_t k = 0; k < configs.size(); ++k) {
      structures.prepare(configs[k]);
      REQUIRE(structures.view(configs[k], views[k]));
    }
    for (const Camera& cam : cams) {
      const Image naive = renderer.render(cam, st);
      for (size_t k = 0; k < configs.size(); ++k) {
        const Image img = renderer.render(cam, st, nullptr, &views[k]);
        ++renders;
        if (std::memcmp(img.rgba.data(), naive.rgba.data(), img.rgba.size() * sizeof(float)) != 0 &&
            ++differing <= 10)
          FAIL_CHECK("step " << s << ", " << configs[k].label() << " differs from naive");
      }
    }
  }
  CHECK(renders == steps.size() * cams.size() * configs.size());
  CHECK(differing == 0);
}

TEST_CASE("configuration names and combinations", "[skip]") {
  CHECK(all_configs({24}).size() == 1 + 2 + 3 * 2 * 2 * 2 + 1 + 1);
  SkipConfig c;
  c.structure = Structure::KdTree;
  c = normalized(c);
  CHECK(c.traversal == Traversal::Stack);
  CHECK(c.node_layout == NodeLayout::Box8);
  CHECK(c.max_depth == 24);
  CHECK(c.label() == "kdtree/stack/box8/summed/24");
  CHECK(c.mixed_leaves == MixedLeaves::Composite);  // the thesis's default
  c.mixed_leaves = parse_mixed_leaves("dda");
  CHECK(c.label() == "kdtree/stack/box8/summed/24+dda");
  CHECK_THROWS_WITH(parse_mixed_leaves("split"), Catch::Contains("mixed leaves: unknown name 'split'"));
  CHECK_THROWS_WITH(parse_mixed_leaves("split", "--mixed-leaves"), Catch::StartsWith("--mixed-leaves: unknown name 'split'"));
  SkipConfig bad;
  bad.structure = Structure::Octree;
  bad.traversal = Traversal::Backtrack;
  CHECK_THROWS_WITH(normalized(bad), Catch::Contains("does not exist for structure octree"));
  CHECK_THROWS_WITH(parse_structure("bvh"), Catch::Contains("unknown name 'bvh'"));
  CHECK(parse_traversal("leap") == Traversal::Leap);
}
