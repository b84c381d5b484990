// kd-tree adaptation (thesis 4.4), local rebuild (4.4.1), the safe update,
// --update auto and window:K: the rules on hand-made boxes, the device
// against the host reference node for node on generated series, the
// never-skip invariant (no occupied cell inside an EMPTY leaf, images bitwise
// naive at every step over the hard cameras), the thesis's failure on the
// Rayleigh-Taylor droplet counted, and flat memory over a 500-step series.
#include <catch2/catch.hpp>

#include <cstdio>
#include <cstring>
#include <fstream>
#include <map>
#include <memory>
#include <random>
#include <string>
#include <vector>

#include "device_test_util.hpp"
#include "hard_cameras.hpp"
#include "host/skip/kdtree/kdtree_host_reference.hpp"
#include "kernels/kdtree_adapt.h"
#include "occupancy_test_util.hpp"
#include "test_tier.hpp"
#include "tvray/base/error.hpp"
#include "tvray/pipeline.hpp"
#include "tvray/skip/emptiness_grid.hpp"
#include "tvray/skip/kdtree.hpp"
#include "tvray/skip/skipping.hpp"
#include "tvray/tools/generate.hpp"

using namespace tvray;

namespace {

tvray_cell3 c3(int x, int y, int z) { return tvray_make_cell3(x, y, z); }

// One node decision of the update on a host occupancy (mode ADAPT on entry).
struct Decision {
  tvray_kd_split split;
  int mode = TVRAY_KD_MODE_ADAPT;
  uint32_t violations = 0;
  int local_rebuild = 0;
};
Decision decide(const test::Occupancy& o, tvray_cell3 a, tvray_cell3 b, int depth, int max_depth, int old_dim,
                int old_plane, int old_left, int old_right, KdAdaptRules rules, int range = 4,
                uint32_t local_min_cells = 64) {
  const std::vector<uint32_t> table = kd_summed_table(o.occ, o.cells);
  const tvray_cell3 d = c3(int(o.cells.x), int(o.cells.y), int(o.cells.z));
  Decision r;
  r.split = tvray_kd_decide_adapt(table.data(), d, a, b, depth, max_depth, old_dim, old_plane, old_left, old_right,
                                  int(rules), range, local_min_cells, &r.mode, &r.violations, &r.local_rebuild);
  return r;
}

bool same_tree(const std::vector<tvray_kd_node_box8>& a, const std::vector<tvray_kd_node_box8>& b) {
  return a.size() == b.size() && std::memcmp(a.data(), b.data(), a.size() * sizeof(a[0])) == 0;
}

// A generated series, small enough for the tests, and the renderer's value
// range over all its steps (so every step classifies under one mapping).
struct Series {
  std::string name;
  std::vector<Volume> steps;
  TransferFunction tf;
  ValueRange range;
};
Series generate(const std::string& name, Dims dims, int steps) {
  GenerateParams p;
  p.name = name;
  p.dims = dims;
  p.steps = steps;
  Generator gen(&device(), p);
  Series s{name, {}, TransferFunction::preset(gen.dataset().transfer_function), {}};
  for (int t = 0; t < steps; ++t) {
    s.steps.push_back(gen.step(t));
    const ValueRange r = s.steps.back().finite_range();
    if (t == 0 || r.lo < s.range.lo) s.range.lo = r.lo;
    if (t == 0 || r.hi > s.range.hi) s.range.hi = r.hi;
  }
  return s;
}
const Series& small_series(const std::string& name) {
  static std::map<std::string, Series> cache;
  auto it = cache.find(name);
  if (it != cache.end()) return it->second;
  Series s = name == "rayleigh-taylor" ? generate(name, Dims{32, 32, 64}, 8) : generate(name, Dims{48, 48, 48}, 6);
  return cache.emplace(name, std::move(s)).first->second;
}

RenderSettings settings_for(const Series& s, int w, int h) {
  RenderSettings st;
  st.width = w;
  st.height = h;
  st.range = s.range;
  return st;
}

}  // namespace

TEST_CASE("adaptation rules on hand-made boxes (thesis 4.4, 4.4.1)", "[kdtree][adapt]") {
  const Dims cells{16, 4, 4};
  test::Occupancy o = test::empty_occupancy(cells);
  const tvray_cell3 a = c3(0, 0, 0), b = c3(16, 4, 4);

  SECTION("an old EMPTY leaf stays EMPTY unread, except for the safe update") {
    o.set(3, 1, 1);
    const Decision ad = decide(o, a, b, 1, 10, TVRAY_KD_EMPTY, 0, 0, 0, KdAdaptRules::Adapt);
    CHECK(ad.split.split_dim == TVRAY_KD_EMPTY);
    CHECK(ad.violations == 1);
    const Decision lo = decide(o, a, b, 1, 10, TVRAY_KD_EMPTY, 0, 0, 0, KdAdaptRules::Local);
    CHECK(lo.split.split_dim == TVRAY_KD_EMPTY);
    CHECK(lo.violations == 1);
    const Decision sf = decide(o, a, b, 1, 10, TVRAY_KD_EMPTY, 0, 0, 0, KdAdaptRules::Safe);
    CHECK(sf.mode == TVRAY_KD_MODE_REBUILD);
    CHECK(sf.local_rebuild == 1);
    CHECK(sf.violations == 0);
    CHECK(sf.split.split_dim == 0);  // the initial construction: the thickest empty run is x [4, 16)
    CHECK(sf.split.split_plane == 4);
    CHECK(sf.split.right_empty == 1);
  }
  SECTION("a still-empty old EMPTY leaf is EMPTY without a violation") {
    const Decision sf = decide(o, a, b, 1, 10, TVRAY_KD_EMPTY, 0, 0, 0, KdAdaptRules::Safe);
    CHECK(sf.split.split_dim == TVRAY_KD_EMPTY);
    CHECK(sf.mode == TVRAY_KD_MODE_ADAPT);
    CHECK(sf.violations == 0);
  }
  SECTION("an old filled leaf never splits; too big and not really full, it is rebuilt locally") {
    o.set(0, 0, 0);
    o.set(15, 3, 3);
    for (int old : {TVRAY_KD_FULL, TVRAY_KD_CELL, TVRAY_KD_MIXED}) {
      const Decision ad = decide(o, a, b, 2, 10, old, 0, 0, 0, KdAdaptRules::Adapt);
      CHECK(ad.split.split_dim == TVRAY_KD_FULL);
      CHECK(ad.mode == TVRAY_KD_MODE_ADAPT);
      const Decision lo = decide(o, a, b, 2, 10, old, 0, 0, 0, KdAdaptRules::Local, 4, 256);
      CHECK(lo.mode == TVRAY_KD_MODE_REBUILD);  // 256 cells >= 256
      CHECK(lo.local_rebuild == 1);
      CHECK(lo.split.split_dim == 0);  // initial construction: no empty slab on x... rule 7 or a run
      const Decision small = decide(o, a, b, 2, 10, old, 0, 0, 0, KdAdaptRules::Local, 4, 257);
      CHECK(small.split.split_dim == TVRAY_KD_FULL);  // below the threshold: FULL, as the thesis
      CHECK(small.mode == TVRAY_KD_MODE_ADAPT);
    }
  }
  SECTION("empty, full and max-depth boxes are decided by their count whatever the old node") {
    CHECK(decide(o, a, b, 1, 10, 0, 8, 0, 0, KdAdaptRules::Adapt).split.split_dim == TVRAY_KD_EMPTY);
    const test::Occupancy full = test::full_occupancy(cells);
    CHECK(decide(full, a, b, 1, 10, 0, 8, 0, 0, KdAdaptRules::Adapt).split.split_dim == TVRAY_KD_FULL);
    o.set(2, 2, 2);
    CHECK(decide(o, a, b, 10, 10, 0, 8, 0, 0, KdAdaptRules::Adapt).split.split_dim == TVRAY_KD_MIXED);
  }
  SECTION("an old plane outside the new box makes the node FULL (or a local rebuild)") {
    o.set(2, 2, 2);
    o.set(12, 1, 1);
    const tvray_cell3 b2 = c3(8, 4, 4);
    const Decision ad = decide(o, a, b2, 1, 10, 0, 8, TVRAY_KD_FULL, TVRAY_KD_FULL, KdAdaptRules::Adapt);
    CHECK(ad.split.split_dim == TVRAY_KD_FULL);  // plane 8 is the box's end: not inside
    const Decision ad2 = decide(o, a, b2, 1, 10, 0, 0, TVRAY_KD_FULL, TVRAY_KD_FULL, KdAdaptRules::Adapt);
    CHECK(ad2.split.split_dim == TVRAY_KD_FULL);
  }
  SECTION("both old children inner: the old plane is copied, axis and all") {
    o.set(1, 1, 1);
    o.set(14, 2, 2);
    const Decision ad = decide(o, a, b, 1, 10, 0, 9, 1, 2, KdAdaptRules::Adapt);
    CHECK(ad.split.split_dim == 0);
    CHECK(ad.split.split_plane == 9);
    CHECK(ad.split.left_empty == 0);
    CHECK(ad.split.right_empty == 0);
  }
  SECTION("compute_newSplit scans only the range, in the old children's context") {
    for (int x = 10; x < 16; ++x) o.set(x, 0, 0);  // data in x [10, 16)
    // Old left child EMPTY, old plane 8, window [4, 12): the first non-empty
    // slab is 10.
    Decision d = decide(o, a, b, 1, 10, 0, 8, TVRAY_KD_EMPTY, TVRAY_KD_FULL, KdAdaptRules::Adapt);
    CHECK(d.split.split_dim == 0);
    CHECK(d.split.split_plane == 10);
    CHECK(d.split.left_empty == 1);
    CHECK(d.violations == 0);
    // Range 1, window [7, 9): nothing in it, so the split goes to its end.
    d = decide(o, a, b, 1, 10, 0, 8, TVRAY_KD_EMPTY, TVRAY_KD_FULL, KdAdaptRules::Adapt, 1);
    CHECK(d.split.split_plane == 9);
    CHECK(d.split.left_empty == 1);
    // Old right child EMPTY, old plane 12: the data reaches the box's end, no
    // plane is left inside the box: FULL.
    d = decide(o, a, b, 1, 10, 0, 12, TVRAY_KD_FULL, TVRAY_KD_EMPTY, KdAdaptRules::Adapt, 4, 1024);
    CHECK(d.split.split_dim == TVRAY_KD_FULL);
    // The droplet: a cell far below the window is inside the claimed EMPTY
    // child: adapt and local skip it (counted), safe rebuilds the node.
    o.set(1, 2, 2);
    for (KdAdaptRules rules : {KdAdaptRules::Adapt, KdAdaptRules::Local}) {
      d = decide(o, a, b, 1, 10, 0, 8, TVRAY_KD_EMPTY, TVRAY_KD_FULL, rules);
      CHECK(d.split.split_plane == 10);
      CHECK(d.split.left_empty == 1);
      CHECK(d.violations == 1);
    }
    d = decide(o, a, b, 1, 10, 0, 8, TVRAY_KD_EMPTY, TVRAY_KD_FULL, KdAdaptRules::Safe);
    CHECK(d.mode == TVRAY_KD_MODE_REBUILD);
    CHECK(d.local_rebuild == 1);
    CHECK(d.violations == 0);
    // The axis never changes, even where another axis would split better.
    test::Occupancy y = test::empty_occupancy(cells);
    for (int x = 0; x < 16; ++x) y.set(x, 3, 3);  // only y = 3, z = 3: empty slabs on y and z
    d = decide(y, a, b, 1, 10, 0, 8, TVRAY_KD_FULL, TVRAY_KD_FULL, KdAdaptRules::Adapt);
    CHECK(d.split.split_dim == 0);  // kept (no empty x slab in range)
    CHECK(d.split.split_plane == 8);
    // An interior run within the window moves the plane to its end nearer
    // the centre; a run that reaches the box's end makes that child EMPTY.
    test::Occupancy r = test::empty_occupancy(cells);
    r.set(0, 0, 0);
    r.set(15, 0, 0);  // empty x slabs 1..14
    d = decide(r, a, b, 1, 10, 0, 8, TVRAY_KD_FULL, TVRAY_KD_FULL, KdAdaptRules::Adapt);
    CHECK(d.split.split_plane == 4);  // window [4, 12) is one run; 4 and 12 are equally near 8: run_min
    CHECK(d.split.left_empty + d.split.right_empty == 0);
  }
  SECTION("the EMPTY children a split writes are checked into the violation count") {
    o.set(0, 0, 0);
    o.set(15, 0, 0);
    tvray_kd_split s{0, 4, 1, 0, 2};  // claims x [0, 4) EMPTY: it holds (0, 0, 0)
    const std::vector<uint32_t> table = kd_summed_table(o.occ, cells);
    CHECK(tvray_kd_empty_children_occupied(table.data(), c3(16, 4, 4), a, b, s) == 1);
    s.right_empty = 1;
    CHECK(tvray_kd_empty_children_occupied(table.data(), c3(16, 4, 4), a, b, s) == 2);
  }
}

TEST_CASE("device adaptation equals the host reference node for node on generated series", "[kdtree][adapt]") {
  struct Params {
    KdAdaptParams p;
    int depth;
  };
  std::vector<Params> params;
  for (KdAdaptRules rules : {KdAdaptRules::Adapt, KdAdaptRules::Local, KdAdaptRules::Safe}) {
    params.push_back({{rules, 4, 64}, 14});
    params.push_back({{rules, 1, 1}, 5});
    params.push_back({{rules, 64, 8}, 20});
  }
  uint64_t compared = 0, violating_steps = 0;
  for (const std::string name : {"lambda2", "supernova", "rayleigh-taylor"}) {
    const Series& s = small_series(name);
    RenderSettings st = settings_for(s, 8, 8);
    std::vector<std::unique_ptr<EmptinessGrid>> grids;
    std::vector<std::vector<uint8_t>> occ;
    for (const Volume& v : s.steps) {
      grids.push_back(std::make_unique<EmptinessGrid>(device(), 4));
      grids.back()->build(v);
      grids.back()->classify(s.tf, st);
      occ.push_back(grids.back()->read_back().occupied);
    }
    const Dims cells = grids[0]->cells();
    for (const Params& pr : params) {
      INFO(name << ", rules " << int(pr.p.rules) << ", range " << pr.p.range << ", local " << pr.p.local_min_cells
                << ", depth " << pr.depth);
      KdTree tree(device());
      tree.build(*grids[0], pr.depth);
      KdTreeStats host_stats;
      std::vector<tvray_kd_node_box8> host = build_kdtree_host(occ[0], cells, pr.depth, SlabSearch::Summed,
                                                               &host_stats);
      REQUIRE(same_tree(kd_read_back_box8(tree), host));
      CHECK(tree.stats().violations == 0);
      CHECK(tree.stats().nodes == host_stats.nodes);
      for (size_t t = 1; t < s.steps.size(); ++t) {
        INFO("step " << t);
        tree.adapt(*grids[t], pr.p);
        host = adapt_kdtree_host(host, occ[t], cells, pr.depth, pr.p, &host_stats);
        const std::vector<tvray_kd_node_box8> dev = kd_read_back_box8(tree);
        REQUIRE(same_tree(dev, host));
        // The compact2 nodes (the next adaptation's input) match the box8 ones.
        const std::vector<tvray_kd_node_compact2> c2 = kd_read_back_compact2(tree);
        for (size_t i = 0; i < c2.size(); ++i)
          if (c2[i].split_dim != dev[i].split_dim || c2[i].split_plane != dev[i].split_plane)
            FAIL("compact2 slot " << i << " differs from box8");
        const KdTreeStats& ds = tree.stats();
        CHECK(ds.violations == host_stats.violations);
        CHECK(ds.filled_cells == host_stats.filled_cells);
        CHECK(ds.filled_occupied == host_stats.filled_occupied);
        CHECK(ds.local_rebuilds == host_stats.local_rebuilds);
        CHECK(ds.nodes == host_stats.nodes);
        // The counter is the independent count over the tree's EMPTY leaves.
        CHECK(uint64_t(ds.violations) == kd_empty_leaf_violations(host, occ[t], cells));
        if (pr.p.rules == KdAdaptRules::Safe) CHECK(ds.violations == 0);
        if (pr.p.rules == KdAdaptRules::Adapt) CHECK(ds.local_rebuilds == 0);
        violating_steps += ds.violations > 0;
        ++compared;
      }
    }
  }
  CHECK(compared == 9 * (5 + 5 + 7));
  CHECK(violating_steps > 0);  // the series do move data into old EMPTY leaves
}

TEST_CASE("adapt and local miss the Rayleigh-Taylor droplet at steps/2 (fig 5.11); safe misses nothing",
          "[kdtree][adapt]") {
  const int steps = 12, droplet = rayleigh_taylor_droplet_step(steps);
  REQUIRE(droplet == 6);
  const Series s = generate("rayleigh-taylor", Dims{64, 64, 128}, steps);
  RenderSettings st = settings_for(s, 8, 8);
  std::vector<std::unique_ptr<EmptinessGrid>> grids;
  for (const Volume& v : s.steps) {
    grids.push_back(std::make_unique<EmptinessGrid>(device(), 8));
    grids.back()->build(v);
    grids.back()->classify(s.tf, st);
  }
  for (KdAdaptRules rules : {KdAdaptRules::Adapt, KdAdaptRules::Local, KdAdaptRules::Safe}) {
    KdTree tree(device());
    tree.build(*grids[0], 18);
    KdAdaptParams p;  // the defaults: range 4, every not-really-FULL node rebuilt locally
    p.rules = rules;
    std::vector<uint32_t> violations{0};
    for (int t = 1; t <= droplet; ++t) {
      tree.adapt(*grids[size_t(t)], p);
      violations.push_back(tree.stats().violations);
    }
    INFO("rules " << int(rules) << ": violations per step " << Catch::Detail::stringify(violations));
    if (rules == KdAdaptRules::Safe) {
      for (uint32_t v : violations) CHECK(v == 0);
    } else {
      for (int t = 0; t < droplet; ++t) CHECK(violations[size_t(t)] == 0);  // the bulk is followed
      CHECK(violations[size_t(droplet)] > 0);                               // the droplet is skipped
    }
  }
}

TEST_CASE("safe, auto and window:K never skip data: images bitwise naive at every step, hard cameras",
          "[adapt][bitwise]") {
  const std::string dir = TVRAY_TEST_TMP;
  uint64_t renders = 0, differing = 0, expected = 0;
  for (const std::string name : {"lambda2", "supernova", "rayleigh-taylor"}) {
    const Series& s = small_series(name);
    const std::string path = dir + "/" + name + ".raw";
    GenerateParams gp;
    gp.name = name;
    gp.dims = s.steps[0].dims;
    gp.steps = int(s.steps.size());
    Generator gen(&device(), gp);
    write_generated_series(gen, path);
    SeriesSpec spec;
    spec.path = path;
    const VolumeSeries series = VolumeSeries::open(spec);
    const int W = 12, H = 12;
    const RenderSettings st = settings_for(s, W, H);
    std::mt19937 rng(99);
    const std::vector<Camera> cams = test::tier_subset(test::hard_cameras(s.steps[0], 80, W, rng), 16);
    expected += 3 * 3 * cams.size() * s.steps.size();  // updates x traversals x cameras x steps
    std::vector<int> order;
    for (int i = 0; i < series.step_count(); ++i) order.push_back(i);
    for (const std::string update : {"safe", "auto", "window:3"}) {
      for (Traversal trav : {Traversal::Stack, Traversal::Restart, Traversal::Backtrack}) {
        PipelineOptions po;
        po.sampler = SamplerKind::Buffer;
        po.cell_size = 4;
        po.structure.structure = Structure::KdTree;
        po.structure.traversal = trav;
        po.structure.max_depth = trav == Traversal::Stack ? 14 : 6;
        po.structure.node_layout = trav == Traversal::Restart ? NodeLayout::Compact2 : NodeLayout::Box8;
        po.structure.update = parse_update(update);
        po.structure.update.auto_bound = 1.05;  // rebuild often enough to take both paths
        StepPipeline pipeline(device(), series, order, s.tf, st, po);
        while (pipeline.next()) {
          INFO(name << " " << update << " " << traversal_name(trav) << " step " << pipeline.index());
          const BuildReport& br = pipeline.build_report();
          REQUIRE(br.has_kd_stats);
          CHECK(br.kd_stats.violations == 0);
          for (const Camera& cam : cams) {
            const Image naive = pipeline.renderer().render(cam, st);
            const Image img = pipeline.render(cam, st);
            ++renders;
            if ((img.rgba.size() != naive.rgba.size() ||
                 std::memcmp(img.rgba.data(), naive.rgba.data(), img.rgba.size() * sizeof(float)) != 0) &&
                ++differing <= 10)
              FAIL_CHECK("differs from naive");
          }
          pipeline.finish_step();
        }
      }
    }
  }
  CHECK(renders == expected);
  CHECK(expected >= (test::full_tier() ? uint64_t(3 * 3 * 80) * (6 + 6 + 8) : uint64_t(3 * 3 * 16) * (6 + 6 + 8)));
  CHECK(differing == 0);
}

TEST_CASE("a 500-step series keeps device allocations and host memory flat", "[adapt][memory]") {
  const std::string dir = TVRAY_TEST_TMP;
  GenerateParams gp;
  gp.name = "moving-sphere";
  gp.dims = Dims{32, 32, 32};
  gp.steps = 500;
  Generator gen(&device(), gp);
  const std::string path = dir + "/sphere.raw";
  write_generated_series(gen, path);
  SeriesSpec spec;
  spec.path = path;
  const VolumeSeries series = VolumeSeries::open(spec);
  std::vector<int> order;
  for (int i = 0; i < series.step_count(); ++i) order.push_back(i);
  RenderSettings st;
  st.width = 16;
  st.height = 16;
  st.range = ValueRange{0, 255};
  const TransferFunction tf = TransferFunction::preset("grayscale");
  auto rss_kib = [] {
    std::ifstream status("/proc/self/status");
    std::string line;
    while (std::getline(status, line))
      if (line.rfind("VmRSS:", 0) == 0) return std::stol(line.substr(6));
    return -1L;
  };
  for (const std::string update : {"safe", "auto", "window:4"}) {
    INFO(update);
    PipelineOptions po;
    po.sampler = SamplerKind::Buffer;
    po.cell_size = 4;
    po.structure.structure = Structure::KdTree;
    po.structure.max_depth = 14;
    po.structure.update = parse_update(update);
    StepPipeline pipeline(device(), series, order, tf, st, po);
    ClContext::Allocations at_50{};
    long rss_50 = 0;
    const Camera cam = Camera::orbit(30, 20, 2.5, 30);
    while (pipeline.next()) {
      pipeline.render(cam, st);
      pipeline.finish_step();
      if (pipeline.index() == 50) {
        at_50 = device().live_allocations();
        rss_50 = rss_kib();
      }
    }
    const ClContext::Allocations at_end = device().live_allocations();
    const long rss_end = rss_kib();
    CHECK(at_end.objects == at_50.objects);  // every device allocation made once per series
    CHECK(at_end.bytes == at_50.bytes);
    CHECK(rss_end - rss_50 < 8 * 1024);  // host: within 8 MiB over 450 steps
    std::printf("test_kd_adapt: %s over 500 steps: %lld device objects, %lld bytes; RSS %ld -> %ld KiB\n",
                update.c_str(), (long long)at_end.objects, (long long)at_end.bytes, rss_50, rss_end);
  }
}
