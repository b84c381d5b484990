#include "tvray/skip/kdtree.hpp"

#include "host/skip/kdtree/kdtree_host_reference.hpp"

#include <algorithm>
#include <cstdlib>
#include <string>

#include "tvray/base/error.hpp"
#include "tvray/skip/emptiness_grid.hpp"

namespace tvray {

namespace {

// Work-items per launch are rounded up to this (construct_depth checks the
// count); also construct_depth_group's work-group size.
constexpr uint32_t kGroupMultiple = 64;

tvray_kd_node_box8 unused_box8() {
  tvray_kd_node_box8 n{};
  n.split_dim = TVRAY_KD_UNUSED;
  return n;
}

tvray_kd_node_compact2 unused_compact2() {
  tvray_kd_node_compact2 n{};
  n.split_dim = TVRAY_KD_UNUSED;
  return n;
}

tvray_cell3 cell3(const Dims& d) { return tvray_make_cell3(int(d.x), int(d.y), int(d.z)); }

tvray_kd_live root_live(const Dims& cells) {
  return tvray_kd_make_live(0u, tvray_make_cell3(0, 0, 0), cell3(cells));
}

}  // namespace

static_assert(kKdMaxCells == TVRAY_KD_MAX_CELLS, "the kd-tree's cell bound is the kernels'");
static_assert(int(KdLayouts::Box8) == TVRAY_KD_LAYOUT_BOX8 && int(KdLayouts::Compact2) == TVRAY_KD_LAYOUT_COMPACT2,
              "KdLayouts are the kernels' layout bits");
static_assert(int(KdAdaptRules::Adapt) == TVRAY_KD_UPDATE_ADAPT && int(KdAdaptRules::Local) == TVRAY_KD_UPDATE_LOCAL &&
                  int(KdAdaptRules::Safe) == TVRAY_KD_UPDATE_SAFE,
              "KdAdaptRules are the kernels' update rules");

void kd_add_node_stats(KdTreeStats& stats, const tvray_kd_split& s, tvray_cell3 a, tvray_cell3 b,
                       uint32_t violations_of_node, int local_rebuild) {
  uint32_t c[TVRAY_KD_STAT_COUNT];
  tvray_kd_node_stats(s, a, b, violations_of_node, local_rebuild, c);
  stats.violations += c[TVRAY_KD_STAT_VIOLATIONS];
  stats.filled_cells += c[TVRAY_KD_STAT_FILLED_CELLS];
  stats.filled_occupied += c[TVRAY_KD_STAT_FILLED_OCCUPIED];
  stats.local_rebuilds += c[TVRAY_KD_STAT_LOCAL_REBUILDS];
  stats.nodes += c[TVRAY_KD_STAT_NODES];
}

void KdTree::check_build(const Dims& cells, int max_depth, SlabSearch search) {
  if (search == SlabSearch::None) throw Error("kd-tree: a slab search is needed (scan or summed)");
  if (cells.count() == 0) throw Error("kd-tree: empty cell grid " + to_string(cells));
  if (cells.x > TVRAY_KD_MAX_CELLS || cells.y > TVRAY_KD_MAX_CELLS || cells.z > TVRAY_KD_MAX_CELLS)
    throw Error("kd-tree: cell grid " + to_string(cells) + " has more than " + std::to_string(TVRAY_KD_MAX_CELLS) +
                " cells on an axis (split planes are one byte); use a larger cell size");
  if (max_depth < 0 || max_depth > kKdMaxBuildDepth)
    throw Error("kd-tree: max depth " + std::to_string(max_depth) + " is outside 0.." +
                std::to_string(kKdMaxBuildDepth));
}

KdTree::KdTree(ClContext& cl) : cl_(cl) {
  group_nodes_max_ = cl.is_cpu() ? 0u : 4096u;
  if (cl.developer().kd_group_nodes >= 0) group_nodes_max_ = uint32_t(cl.developer().kd_group_nodes);
}

bool KdTree::has(NodeLayout layout) const {
  const int bit = layout == NodeLayout::Box8 ? TVRAY_KD_LAYOUT_BOX8 : TVRAY_KD_LAYOUT_COMPACT2;
  return built_ && (layouts_ & bit) != 0;
}

uint64_t KdTree::size_bytes(NodeLayout layout) const {
  return uint64_t(slot_count_) *
         (layout == NodeLayout::Box8 ? sizeof(tvray_kd_node_box8) : sizeof(tvray_kd_node_compact2));
}

void KdTree::build(const EmptinessGrid& grid, int max_depth, SlabSearch search, KdLayouts layouts) {
  build(grid.occupied_buffer(), grid.summed_buffer(), grid.cells(), max_depth, search, layouts);
}

void KdTree::ensure_nodes(int set, uint32_t slots, int bits) {
  // Node arrays, kept across builds of the same size. Only the slots
  // reachable from the root are written (and read by the traversals); slots
  // below leaves keep whatever an earlier build left there. (Marking them all
  // UNUSED first cost 160 ms at depth 24 on PoCL, 16x the tree itself.)
  const bool box8 = bits & TVRAY_KD_LAYOUT_BOX8, compact2 = bits & TVRAY_KD_LAYOUT_COMPACT2;
  auto bytes = [&](const cl::Buffer& b) { return b() ? b.getInfo<CL_MEM_SIZE>() : size_t(0); };
  if (box8 && bytes(box8_[set]) != slots * sizeof(tvray_kd_node_box8))
    box8_[set] = cl_.buffer(CL_MEM_READ_WRITE, slots * sizeof(tvray_kd_node_box8), "kd-tree box8 nodes");
  if (compact2 && bytes(compact2_[set]) != slots * sizeof(tvray_kd_node_compact2))
    compact2_[set] = cl_.buffer(CL_MEM_READ_WRITE, slots * sizeof(tvray_kd_node_compact2), "kd-tree compact2 nodes");
  if (!box8) box8_[set] = cl::Buffer();
  if (!compact2) compact2_[set] = cl::Buffer();
}

void KdTree::build(const cl::Buffer& occupied, const cl::Buffer& summed, const Dims& cells, int max_depth,
                   SlabSearch search, KdLayouts layouts) {
  check_build(cells, max_depth, search);
  const bool scan = search == SlabSearch::Scan;
  if ((scan ? occupied() : summed()) == nullptr)
    throw Error(std::string("kd-tree: the ") + slab_search_name(search) + " search needs the " +
                (scan ? "occupancy" : "summed table") + " buffer");
  const int bits = int(layouts);
  const uint32_t slots = tvray_kd_slot_count(max_depth);
  for (NodeLayout l : {NodeLayout::Box8, NodeLayout::Compact2}) {
    const uint64_t bytes =
        uint64_t(slots) * (l == NodeLayout::Box8 ? sizeof(tvray_kd_node_box8) : sizeof(tvray_kd_node_compact2));
    const int bit = l == NodeLayout::Box8 ? TVRAY_KD_LAYOUT_BOX8 : TVRAY_KD_LAYOUT_COMPACT2;
    if ((bits & bit) && bytes > cl_.info().max_alloc) {
      const uint64_t node = bytes / slots;
      int fits = max_depth;
      while (fits > 0 && uint64_t(tvray_kd_slot_count(fits)) * node > cl_.info().max_alloc) --fits;
      throw Error("kd-tree: " + human_bytes(bytes) + " of " + node_layout_name(l) + " nodes for max depth " +
                  std::to_string(max_depth) + " exceed the largest allocation of device '" + cl_.info().name +
                  "', " + human_bytes(cl_.info().max_alloc) +
                  (fits > 0 ? " (max depth " + std::to_string(fits) + " fits)" : std::string()));
    }
  }
  ensure_nodes(current_, slots, bits);
  built_ = false;
  cells_ = cells;
  max_depth_ = max_depth;
  slot_count_ = slots;
  search_ = search;
  layouts_ = bits;

  const std::string defines = scan ? "-DTVRAY_KD_SLAB_SCAN" : "";
  // construct_depth and construct_depth_group take the same arguments.
  auto set_fixed_args = [&](cl::Kernel& kernel) {
    set_kernel_arg(kernel, 0, scan ? occupied : dummy_, "occupied");
    set_kernel_arg(kernel, 1, scan ? dummy_ : summed, "summed");
    set_kernel_arg(kernel, 2, cl_int(cells.x), "ncx");
    set_kernel_arg(kernel, 3, cl_int(cells.y), "ncy");
    set_kernel_arg(kernel, 4, cl_int(cells.z), "ncz");
  };
  if (dummy_() == nullptr) dummy_ = cl_.buffer(CL_MEM_READ_WRITE, 16, "kd-tree unused argument");
  cl::Kernel item = cl_.make_kernel("kdtree.cl", "construct_depth", defines), group;
  set_fixed_args(item);
  if (!scan && group_nodes_max_ > 0) {
    group = cl_.make_kernel("kdtree.cl", "construct_depth_group", defines);
    set_fixed_args(group);
  }
  run_depths(item, group() ? &group : nullptr, 0, "construct_depth", root_live(cells));
  built_ = true;
}

void KdTree::adapt(const EmptinessGrid& grid, const KdAdaptParams& params) {
  adapt(grid.summed_buffer(), grid.cells(), params);
}

void KdTree::adapt(const cl::Buffer& summed, const Dims& cells, const KdAdaptParams& params) {
  if (!built_) throw Error("kd-tree: adapt() needs a tree built before");
  if (cells.x != cells_.x || cells.y != cells_.y || cells.z != cells_.z)
    throw Error("kd-tree: adapt() to cell grid " + to_string(cells) + " from a tree over " + to_string(cells_));
  if (!(layouts_ & TVRAY_KD_LAYOUT_COMPACT2)) throw Error("kd-tree: adapt() reads the old tree's compact2 nodes");
  if (params.range < 1) throw Error("kd-tree: adaptation scan range " + std::to_string(params.range) + " < 1");
  if (summed() == nullptr) throw Error("kd-tree: adapt() needs the summed table");
  const int old_set = current_;
  current_ ^= 1;
  ensure_nodes(current_, slot_count_, layouts_);
  built_ = false;
  cl::Kernel k = cl_.make_kernel("kdtree.cl", "adapt_depth");
  set_kernel_arg(k, 0, summed, "summed");
  set_kernel_arg(k, 1, cl_int(cells.x), "ncx");
  set_kernel_arg(k, 2, cl_int(cells.y), "ncy");
  set_kernel_arg(k, 3, cl_int(cells.z), "ncz");
  set_kernel_arg(k, 14, compact2_[old_set], "old");
  set_kernel_arg(k, 15, cl_int(params.rules), "update");
  set_kernel_arg(k, 16, cl_int(params.range), "range");
  set_kernel_arg(k, 17, cl_uint(params.local_min_cells), "local_min_cells");
  run_depths(k, nullptr, 1, "adapt_depth", root_live(cells));
  built_ = true;
}

void KdTree::run_depths(cl::Kernel& item, cl::Kernel* group, int o, const char* kernel_name,
                        const tvray_kd_live& root) {
  cl::CommandQueue& q = cl_.queue();
  times_ = KdTreeTimes{};
  stats_ = KdTreeStats{};
  if (counter_() == nullptr) counter_ = cl_.buffer(CL_MEM_READ_WRITE, sizeof(cl_uint), "kd-tree live counter");
  if (stats_buffer_() == nullptr)
    stats_buffer_ = cl_.buffer(CL_MEM_READ_WRITE, TVRAY_KD_STAT_COUNT * sizeof(cl_uint), "kd-tree counters");
  if (dummy_() == nullptr) dummy_ = cl_.buffer(CL_MEM_READ_WRITE, 16, "kd-tree unused argument");
  const cl_uint zero = 0;
  cl_check(q.enqueueFillBuffer(stats_buffer_, zero, 0, TVRAY_KD_STAT_COUNT * sizeof(cl_uint)), "clEnqueueFillBuffer",
           "kd-tree counters");

  // The live lists, ping-pong: depth d reads live_[d % 2] and appends to the
  // other one, which must hold twice the live nodes of depth d.
  auto ensure = [&](int which, size_t entries) {
    if (live_capacity_[which] >= entries) return;
    size_t cap = std::max<size_t>(live_capacity_[which], 64);
    while (cap < entries) cap *= 2;
    live_[which] = cl_.buffer(CL_MEM_READ_WRITE, cap * sizeof(tvray_kd_live), "kd-tree live nodes");
    live_capacity_[which] = cap;
  };
  ensure(0, 1);
  cl_check(q.enqueueWriteBuffer(live_[0], CL_TRUE, 0, sizeof(root), &root), "clEnqueueWriteBuffer",
           "kd-tree root");
  // Arguments 5..14 in construct_depth's numbering: live, live_count, next,
  // next_count, depth, max_depth, layouts, box8, compact2, stats. adapt_depth
  // has no `occupied` first: its numbers are `o` = 1 lower.
  auto set_common = [&](cl::Kernel& k) {
    set_kernel_arg(k, 8 - o, counter_, "next_count");
    set_kernel_arg(k, 10 - o, cl_int(max_depth_), "max_depth");
    set_kernel_arg(k, 11 - o, cl_int(layouts_), "layouts");
    set_kernel_arg(k, 12 - o, (layouts_ & TVRAY_KD_LAYOUT_BOX8) ? box8_[current_] : dummy_, "box8");
    set_kernel_arg(k, 13 - o, (layouts_ & TVRAY_KD_LAYOUT_COMPACT2) ? compact2_[current_] : dummy_, "compact2");
    set_kernel_arg(k, 14 - o, stats_buffer_, "stats");
  };
  set_common(item);
  if (group) set_common(*group);

  cl_uint live = 1;
  for (int d = 0; d <= max_depth_ && live > 0; ++d) {
    const int cur = d & 1, nxt = cur ^ 1;
    ensure(nxt, d < max_depth_ ? 2 * size_t(live) : 1);  // max depth: leaves only
    cl_check(q.enqueueFillBuffer(counter_, zero, 0, sizeof(cl_uint)), "clEnqueueFillBuffer", "kd-tree live counter");
    const bool by_group = group != nullptr && live <= group_nodes_max_;
    cl::Kernel& k = by_group ? *group : item;
    const std::string name = std::string(kernel_name) + "[" + std::to_string(d) + "]";
    cl::Event ev;
    set_kernel_arg(k, 5 - o, live_[cur], "live");
    set_kernel_arg(k, 6 - o, live, "live_count");
    set_kernel_arg(k, 7 - o, live_[nxt], "next");
    set_kernel_arg(k, 9 - o, cl_int(d), "depth");
    // A work-group per node, or a work-item per node rounded up to whole groups.
    const size_t global = by_group ? size_t(live) * kGroupMultiple
                                   : (size_t(live) + kGroupMultiple - 1) / kGroupMultiple * kGroupMultiple;
    const cl::NDRange local = by_group ? cl::NDRange(kGroupMultiple) : cl::NullRange;
    cl_check(q.enqueueNDRangeKernel(k, cl::NullRange, cl::NDRange(global), local, nullptr, &ev),
             "clEnqueueNDRangeKernel", name);
    cl_uint next = 0;
    cl_check(q.enqueueReadBuffer(counter_, CL_TRUE, 0, sizeof(next), &next), "clEnqueueReadBuffer",
             "kd-tree live counter");
    const double ms = ClContext::event_ms(ev);
    cl_.record(name, ms);
    times_.depth_ms.push_back(ms);
    times_.live.push_back(live);
    if (next > 2 * live) throw Error("kd-tree: " + name + " appended " + std::to_string(next) + " children of " +
                                     std::to_string(live) + " nodes");
    live = next;
  }
  if (live != 0) throw Error("kd-tree: nodes left undecided below max depth " + std::to_string(max_depth_));
  cl_uint counts[TVRAY_KD_STAT_COUNT];
  cl_check(q.enqueueReadBuffer(stats_buffer_, CL_TRUE, 0, sizeof(counts), counts), "clEnqueueReadBuffer",
           "kd-tree counters");
  stats_.violations = counts[TVRAY_KD_STAT_VIOLATIONS];
  stats_.filled_cells = counts[TVRAY_KD_STAT_FILLED_CELLS];
  stats_.filled_occupied = counts[TVRAY_KD_STAT_FILLED_OCCUPIED];
  stats_.local_rebuilds = counts[TVRAY_KD_STAT_LOCAL_REBUILDS];
  stats_.nodes = counts[TVRAY_KD_STAT_NODES];
}

namespace {
// The slots not reachable from the root (below leaves; never written by the
// build) set to `unused`, as a tree built from scratch has them.
template <class Node>
void mark_unreachable(std::vector<Node>& nodes, const Node& unused) {
  std::vector<bool> reachable(nodes.size(), false);
  if (!nodes.empty()) reachable[0] = true;
  for (size_t i = 0; i < nodes.size(); ++i) {
    if (!reachable[i]) {
      nodes[i] = unused;
      continue;
    }
    if (tvray_kd_is_leaf(nodes[i].split_dim)) continue;
    for (size_t c : {2 * i + 1, 2 * i + 2})
      if (c < nodes.size()) reachable[c] = true;
  }
}
}  // namespace

std::vector<tvray_kd_node_box8> kd_read_back_box8(const KdTree& tree) {
  if (!tree.has(NodeLayout::Box8)) throw Error("kd_read_back_box8 called without a box8 build");
  std::vector<tvray_kd_node_box8> h(tree.slot_count());
  cl_check(tree.context().queue().enqueueReadBuffer(tree.box8_buffer(), CL_TRUE, 0, h.size() * sizeof(h[0]), h.data()),
           "clEnqueueReadBuffer", "kd-tree box8 nodes");
  mark_unreachable(h, unused_box8());
  return h;
}

std::vector<tvray_kd_node_compact2> kd_read_back_compact2(const KdTree& tree) {
  if (!tree.has(NodeLayout::Compact2)) throw Error("kd_read_back_compact2 called without a compact2 build");
  std::vector<tvray_kd_node_compact2> h(tree.slot_count());
  cl_check(tree.context().queue().enqueueReadBuffer(tree.compact2_buffer(), CL_TRUE, 0, h.size() * sizeof(h[0]), h.data()),
           "clEnqueueReadBuffer", "kd-tree compact2 nodes");
  mark_unreachable(h, unused_compact2());
  return h;
}

std::vector<uint32_t> kd_summed_table(const std::vector<uint8_t>& occupied, const Dims& cells) {
  if (occupied.size() != cells.count())
    throw Error("kd-tree: " + std::to_string(occupied.size()) + " occupancy values for cell grid " +
                to_string(cells));
  std::vector<uint32_t> s(occupied.size());
  const size_t nx = cells.x, ny = cells.y, nz = cells.z;
  for (size_t i = 0; i < s.size(); ++i) s[i] = occupied[i] != 0;
  for (size_t z = 0; z < nz; ++z)
    for (size_t y = 0; y < ny; ++y)
      for (size_t x = 1; x < nx; ++x) s[(z * ny + y) * nx + x] += s[(z * ny + y) * nx + x - 1];
  for (size_t z = 0; z < nz; ++z)
    for (size_t y = 1; y < ny; ++y)
      for (size_t x = 0; x < nx; ++x) s[(z * ny + y) * nx + x] += s[(z * ny + y - 1) * nx + x];
  for (size_t z = 1; z < nz; ++z)
    for (size_t i = 0; i < nx * ny; ++i) s[z * nx * ny + i] += s[(z - 1) * nx * ny + i];
  return s;
}

std::vector<tvray_kd_node_box8> build_kdtree_host(const std::vector<uint8_t>& occupied, const Dims& cells,
                                                  int max_depth, SlabSearch search, KdTreeStats* stats) {
  KdTree::check_build(cells, max_depth, search);
  if (stats) *stats = KdTreeStats{};
  if (occupied.size() != cells.count())
    throw Error("kd-tree: " + std::to_string(occupied.size()) + " occupancy values for cell grid " +
                to_string(cells));
  std::vector<uint32_t> summed;
  if (search == SlabSearch::Summed) summed = kd_summed_table(occupied, cells);
  const tvray_cell3 d = cell3(cells);
  std::vector<tvray_kd_node_box8> tree(tvray_kd_slot_count(max_depth), unused_box8());
  std::vector<tvray_kd_live> live{root_live(cells)}, next;
  for (int depth = 0; depth <= max_depth && !live.empty(); ++depth) {
    next.clear();
    for (const tvray_kd_live& node : live) {
      tvray_cell3 a, b;
      tvray_kd_live_box(node, &a, &b);
      const tvray_kd_split s = search == SlabSearch::Scan
                                   ? tvray_kd_decide_scan(occupied.data(), d, a, b, depth, max_depth)
                                   : tvray_kd_decide_summed(summed.data(), d, a, b, depth, max_depth);
      if (stats)
        kd_add_node_stats(*stats, s, a, b,
                   search == SlabSearch::Summed ? tvray_kd_empty_children_occupied(summed.data(), d, a, b, s) : 0u,
                   0);
      tvray_kd_live children[2];
      const int n = tvray_kd_write_node(node, s, TVRAY_KD_LAYOUT_BOX8, tree.data(), nullptr, children);
      next.insert(next.end(), children, children + n);
    }
    live.swap(next);
  }
  return tree;
}

}  // namespace tvray
