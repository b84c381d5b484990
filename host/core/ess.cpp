#include "tvray/ess.hpp"

#include <map>
#include <set>

#include "kernels/tvray_skip_method.h"
#include "tvray/distance_map.hpp"
#include "tvray/error.hpp"
#include "tvray/kdtree.hpp"
#include "tvray/octree.hpp"

namespace tvray {

namespace {

template <typename E>
struct NameTable {
  E value;
  const char* name;
};

const NameTable<Structure> kStructures[] = {{Structure::Naive, "naive"},
                                            {Structure::Octree, "octree"},
                                            {Structure::KdTree, "kdtree"},
                                            {Structure::Macrocell, "macrocell"},
                                            {Structure::DistMap, "distmap"}};
const NameTable<Traversal> kTraversals[] = {{Traversal::None, "none"},     {Traversal::Restart, "restart"},
                                            {Traversal::Backtrack, "backtrack"}, {Traversal::Stack, "stack"},
                                            {Traversal::Dda, "dda"},       {Traversal::Leap, "leap"}};
const NameTable<NodeLayout> kLayouts[] = {
    {NodeLayout::None, "none"}, {NodeLayout::Box8, "box8"}, {NodeLayout::Compact2, "compact2"}};
const NameTable<SlabSearch> kSearches[] = {
    {SlabSearch::None, "none"}, {SlabSearch::Scan, "scan"}, {SlabSearch::Summed, "summed"}};
const NameTable<MixedLeaves> kMixed[] = {
    {MixedLeaves::None, "none"}, {MixedLeaves::Composite, "composite"}, {MixedLeaves::Dda, "dda"}};

template <typename E, size_t N>
E parse_name(const NameTable<E> (&table)[N], const std::string& name, const char* what) {
  std::string all;
  for (const auto& e : table) {
    if (name == e.name) return e.value;
    all += (all.empty() ? "" : ", ") + std::string(e.name);
  }
  throw Error(std::string(what) + ": unknown name '" + name + "' (" + all + ")");
}

template <typename E, size_t N>
const char* name_of(const NameTable<E> (&table)[N], E value) {
  for (const auto& e : table)
    if (e.value == value) return e.name;
  return "?";
}

struct SkipMethod {
  Structure structure;
  Traversal traversal;
  int method;
};
const SkipMethod kSkipMethods[] = {{Structure::Naive, Traversal::None, TVRAY_SKIP_NONE},
                                   {Structure::Octree, Traversal::Restart, TVRAY_SKIP_OCTREE_RESTART},
                                   {Structure::Octree, Traversal::Stack, TVRAY_SKIP_OCTREE_STACK},
                                   {Structure::KdTree, Traversal::Restart, TVRAY_SKIP_KD_RESTART},
                                   {Structure::KdTree, Traversal::Backtrack, TVRAY_SKIP_KD_BACKTRACK},
                                   {Structure::KdTree, Traversal::Stack, TVRAY_SKIP_KD_STACK},
                                   {Structure::Macrocell, Traversal::Dda, TVRAY_SKIP_MACROCELL_DDA},
                                   {Structure::DistMap, Traversal::Leap, TVRAY_SKIP_DISTMAP_LEAP}};

KdSlabSearch kd_search(SlabSearch s) { return s == SlabSearch::Scan ? KdSlabSearch::Scan : KdSlabSearch::Summed; }

}  // namespace

Structure parse_structure(const std::string& n) { return parse_name(kStructures, n, "--structure"); }
Traversal parse_traversal(const std::string& n) { return parse_name(kTraversals, n, "--traversal"); }
NodeLayout parse_node_layout(const std::string& n) { return parse_name(kLayouts, n, "--node-layout"); }
SlabSearch parse_slab_search(const std::string& n) { return parse_name(kSearches, n, "--slab-search"); }
MixedLeaves parse_mixed_leaves(const std::string& n) { return parse_name(kMixed, n, "--mixed-leaves"); }
const char* structure_name(Structure s) { return name_of(kStructures, s); }
const char* traversal_name(Traversal t) { return name_of(kTraversals, t); }
const char* node_layout_name(NodeLayout l) { return name_of(kLayouts, l); }
const char* slab_search_name(SlabSearch s) { return name_of(kSearches, s); }
const char* mixed_leaves_name(MixedLeaves m) { return name_of(kMixed, m); }

int skip_method(Structure s, Traversal t) {
  for (const SkipMethod& m : kSkipMethods)
    if (m.structure == s && m.traversal == t) return m.method;
  throw Error(std::string("no skipping method for ") + structure_name(s) + "/" + traversal_name(t));
}

std::string EssConfig::label() const {
  std::string s = structure_name(structure);
  if (structure == Structure::Naive) return s;
  s += std::string("/") + traversal_name(traversal);
  if (structure == Structure::KdTree)
    s += std::string("/") + node_layout_name(node_layout) + "/" + slab_search_name(slab_search) + "/" +
         std::to_string(max_depth) + (mixed_leaves == MixedLeaves::Dda ? "+dda" : "");
  return s;
}

EssConfig auto_config(bool cpu, const Dims& cells) {
  EssConfig c;
  const bool kd_fits = cells.x <= TVRAY_KD_MAX_CELLS && cells.y <= TVRAY_KD_MAX_CELLS && cells.z <= TVRAY_KD_MAX_CELLS;
  if (!kd_fits) {  // split planes are one byte: the cell-exact DDA has no such bound
    c.structure = Structure::Macrocell;
    return normalized(c);
  }
  c.structure = Structure::KdTree;
  c.traversal = Traversal::Stack;
  c.slab_search = SlabSearch::Summed;
  if (cpu) {
    // PoCL, blobs 256^3 at 512^2 (docs/performance.md): 283 ms against the
    // DDA's 369, the distance map's 421 and naive's 600.
    c.node_layout = NodeLayout::Compact2;
    c.max_depth = 18;
    c.mixed_leaves = MixedLeaves::Dda;
  } else {
    // GPUs: the thesis's fastest (kd-restart's successor, stack, box8 at
    // depth 24, ch. 5) until scripts/gpu_check.sh ranks them on our kernels.
    c.node_layout = NodeLayout::Box8;
    c.max_depth = 24;
    c.mixed_leaves = MixedLeaves::Composite;
  }
  return normalized(c);
}

std::vector<Traversal> traversals_of(Structure s) {
  switch (s) {
    case Structure::Naive:
      return {Traversal::None};
    case Structure::Octree:
      return {Traversal::Stack, Traversal::Restart};
    case Structure::KdTree:
      return {Traversal::Stack, Traversal::Restart, Traversal::Backtrack};
    case Structure::Macrocell:
      return {Traversal::Dda};
    case Structure::DistMap:
      return {Traversal::Leap};
  }
  return {};
}

EssConfig normalized(EssConfig c) {
  const auto allowed = traversals_of(c.structure);
  if (c.traversal == Traversal::None) c.traversal = allowed.front();
  bool ok = false;
  for (Traversal t : allowed) ok = ok || t == c.traversal;
  if (!ok) {
    std::string all;
    for (Traversal t : allowed) all += (all.empty() ? "" : ", ") + std::string(traversal_name(t));
    throw Error(std::string("--traversal ") + traversal_name(c.traversal) + " does not exist for structure " +
                structure_name(c.structure) + " (" + all + ")");
  }
  if (c.structure == Structure::KdTree) {
    if (c.node_layout == NodeLayout::None) c.node_layout = NodeLayout::Box8;
    if (c.slab_search == SlabSearch::None) c.slab_search = SlabSearch::Summed;
    if (c.max_depth == 0) c.max_depth = 24;
    if (c.mixed_leaves == MixedLeaves::None) c.mixed_leaves = MixedLeaves::Composite;
    if (c.max_depth < 1 || c.max_depth > 27)
      throw Error("--max-depth " + std::to_string(c.max_depth) + ": a kd-tree's depth must be 1 .. 27");
  } else {
    c.node_layout = NodeLayout::None;
    c.slab_search = SlabSearch::None;
    c.max_depth = 0;
    c.mixed_leaves = MixedLeaves::None;
  }
  return c;
}

std::vector<EssConfig> all_configs(const std::vector<int>& kd_depths) {
  std::vector<EssConfig> out;
  for (const auto& s : kStructures) {
    for (Traversal t : traversals_of(s.value)) {
      EssConfig c;
      c.structure = s.value;
      c.traversal = t;
      if (s.value != Structure::KdTree) {
        out.push_back(normalized(c));
        continue;
      }
      for (int depth : kd_depths)
        for (NodeLayout l : {NodeLayout::Box8, NodeLayout::Compact2})
          for (SlabSearch search : {SlabSearch::Summed, SlabSearch::Scan})
            for (MixedLeaves mixed : {MixedLeaves::Composite, MixedLeaves::Dda}) {
              c.node_layout = l;
              c.slab_search = search;
              c.max_depth = depth;
              c.mixed_leaves = mixed;
              out.push_back(normalized(c));
            }
    }
  }
  return out;
}

struct EmptySpaceSkipping::Impl {
  ClContext& cl;
  EmptinessGrid grid;
  bool built = false, classified = false;
  double minmax_ms = 0;
  Octree octree;
  bool have_octree = false;
  DistanceMap distmap;
  bool have_distmap = false;
  // kd-trees by (max depth, slab search): the tree is the same for both
  // searches, the build time is not.
  // They outlive a step (drop_structures) as octree and distmap do, so the
  // next step's build reuses their node arrays.
  std::map<std::pair<int, int>, std::unique_ptr<KdTree>> kdtrees;
  std::set<std::pair<int, int>> kd_current;  // built for the current step and TF

  Impl(ClContext& c, int cell_size) : cl(c), grid(c, cell_size), octree(c), distmap(c) {}

  void drop_structures() {
    have_octree = have_distmap = false;
    kd_current.clear();
  }
  void grid_built() {
    minmax_ms = grid.times().minmax_ms;
    built = true;
    classified = false;
    drop_structures();
  }
};

EmptySpaceSkipping::EmptySpaceSkipping(ClContext& cl, int cell_size) : impl_(std::make_unique<Impl>(cl, cell_size)) {}
EmptySpaceSkipping::~EmptySpaceSkipping() = default;

const EmptinessGrid& EmptySpaceSkipping::grid() const { return impl_->grid; }
int EmptySpaceSkipping::cell_size() const { return impl_->grid.cell_size(); }

void EmptySpaceSkipping::build_grid(const Volume& volume) {
  impl_->grid.build(volume);
  impl_->grid_built();
}

void EmptySpaceSkipping::build_grid(const cl::Buffer& volume, const Dims& dims, VoxelType type) {
  impl_->grid.build(volume, dims, type);
  impl_->grid_built();
}

void EmptySpaceSkipping::classify(const TransferFunction& tf, const RenderSettings& settings, SamplerKind sampler) {
  Impl& m = *impl_;
  if (!m.built) throw Error("EmptySpaceSkipping::classify called before build_grid");
  m.grid.classify(tf, EmptinessMapping::from_settings(settings, m.grid.type(), sampler));
  m.classified = true;
  m.drop_structures();
}

BuildReport EmptySpaceSkipping::prepare(const EssConfig& config, bool rebuild) {
  Impl& m = *impl_;
  const EssConfig c = normalized(config);
  BuildReport r;
  if (c.structure == Structure::Naive) return r;
  if (!m.classified) throw Error("EmptySpaceSkipping::prepare called before classify");
  r.phases.push_back({"minmax", m.minmax_ms});
  r.phases.push_back({"classify", m.grid.times().classify_ms});
  switch (c.structure) {
    case Structure::Octree:
      if (!m.have_octree || rebuild) {
        m.octree.build(m.grid);
        m.have_octree = true;
      }
      r.phases.push_back({"octree", m.octree.times().total_ms()});
      break;
    case Structure::KdTree: {
      r.phases.push_back({"summed", m.grid.times().summed_ms});
      const std::pair<int, int> key{c.max_depth, int(c.slab_search)};
      auto& tree = m.kdtrees[key];
      if (!tree) tree = std::make_unique<KdTree>(m.cl);
      if (!m.kd_current.count(key) || rebuild) {
        tree->build(m.grid, c.max_depth, kd_search(c.slab_search));
        m.kd_current.insert(key);
      }
      r.phases.push_back({std::string("kdtree_") + slab_search_name(c.slab_search), tree->times().total_ms()});
      r.kd_depth_ms = tree->times().depth_ms;
      r.kd_live = tree->times().live;
      break;
    }
    case Structure::Macrocell:
      break;  // walks the grid's occupancy itself
    case Structure::DistMap:
      if (!m.have_distmap || rebuild) {
        m.distmap.build(m.grid);
        m.have_distmap = true;
      }
      r.phases.push_back({"distmap", m.distmap.times().total_ms()});
      break;
    default:
      break;
  }
  return r;
}

bool EmptySpaceSkipping::view(const EssConfig& config, SkipView& v) const {
  const Impl& m = *impl_;
  const EssConfig c = normalized(config);
  if (c.structure == Structure::Naive) return false;
  const Dims& cells = m.grid.cells();
  v = SkipView{};
  v.cells[0] = int(cells.x);
  v.cells[1] = int(cells.y);
  v.cells[2] = int(cells.z);
  v.cell_size = m.grid.cell_size();
  v.method = skip_method(c.structure, c.traversal);
  switch (c.structure) {
    case Structure::Octree:
      if (!m.have_octree) throw Error("EmptySpaceSkipping::view: octree not prepared");
      if (m.octree.depth() > 10)
        throw Error("octree of depth " + std::to_string(m.octree.depth()) +
                    ": the traversals support at most 1024 cells per axis (use a larger --cell-size)");
      v.bytes = &m.octree.nodes();
      v.depth = m.octree.depth();
      // Only the stack traversal has a stack: __local memory it does not use
      // would still cut the work-groups a GPU core can hold.
      if (c.traversal == Traversal::Stack) v.stack_capacity = 3 * v.depth + 1;
      break;
    case Structure::KdTree: {
      auto it = m.kdtrees.find({c.max_depth, int(c.slab_search)});
      if (it == m.kdtrees.end() || !m.kd_current.count(it->first))
        throw Error("EmptySpaceSkipping::view: kd-tree not prepared");
      const bool box8 = c.node_layout == NodeLayout::Box8;
      v.bytes = box8 ? &it->second->box8_buffer() : &it->second->compact2_buffer();
      v.node_stride = box8 ? 8 : 2;
      v.depth = c.max_depth;
      if (c.traversal == Traversal::Stack) v.stack_capacity = c.max_depth + 1;
      if (c.mixed_leaves == MixedLeaves::Dda) v.mixed_cells = &m.grid.occupied_buffer();
      break;
    }
    case Structure::Macrocell:
      v.bytes = &m.grid.occupied_buffer();
      break;
    case Structure::DistMap:
      if (!m.have_distmap) throw Error("EmptySpaceSkipping::view: distance map not prepared");
      v.bytes = &m.distmap.distances();
      break;
    default:
      return false;
  }
  return true;
}

uint64_t EmptySpaceSkipping::structure_bytes(const EssConfig& config) const {
  const Impl& m = *impl_;
  const EssConfig c = normalized(config);
  switch (c.structure) {
    case Structure::Octree:
      return m.octree.size_bytes();
    case Structure::KdTree: {
      auto it = m.kdtrees.find({c.max_depth, int(c.slab_search)});
      if (it == m.kdtrees.end() || !m.kd_current.count(it->first)) return 0;
      const uint64_t nodes = uint64_t(it->second->slot_count()) * (c.node_layout == NodeLayout::Box8 ? 8u : 2u);
      return nodes + (c.mixed_leaves == MixedLeaves::Dda ? m.grid.cells().count() : 0u);
    }
    case Structure::Macrocell:
      return m.grid.cells().count();
    case Structure::DistMap:
      return m.grid.cells().count();
    default:
      return 0;
  }
}

}  // namespace tvray
