#include "tvray/skip/skipping.hpp"

#include <map>
#include <set>

#include "host/base/name_table.hpp"
#include "kernels/kdtree.h"
#include "tvray/base/error.hpp"
#include "tvray/skip/skip_structure.hpp"

namespace tvray {

namespace {

const NameTable<Traversal> kTraversals[] = {{Traversal::None, "none"},     {Traversal::Restart, "restart"},
                                            {Traversal::Backtrack, "backtrack"}, {Traversal::Stack, "stack"},
                                            {Traversal::Dda, "dda"},       {Traversal::Leap, "leap"}};
const NameTable<NodeLayout> kLayouts[] = {
    {NodeLayout::None, "none"}, {NodeLayout::Box8, "box8"}, {NodeLayout::Compact2, "compact2"}};
const NameTable<SlabSearch> kSearches[] = {
    {SlabSearch::None, "none"}, {SlabSearch::Scan, "scan"}, {SlabSearch::Summed, "summed"}};
const NameTable<MixedLeaves> kMixed[] = {
    {MixedLeaves::None, "none"}, {MixedLeaves::Composite, "composite"}, {MixedLeaves::Dda, "dda"}};

}  // namespace

Structure parse_structure(const std::string& n, const std::string& what) {
  std::string all;
  for (const StructureInfo* info : registered_structures()) {
    if (n == info->name) return info->structure;
    all += (all.empty() ? "" : ", ") + std::string(info->name);
  }
  throw Error(what + ": unknown name '" + n + "' (" + all + ")");
}
Traversal parse_traversal(const std::string& n, const std::string& what) { return parse_name(kTraversals, n, what); }
NodeLayout parse_node_layout(const std::string& n, const std::string& what) { return parse_name(kLayouts, n, what); }
SlabSearch parse_slab_search(const std::string& n, const std::string& what) { return parse_name(kSearches, n, what); }
MixedLeaves parse_mixed_leaves(const std::string& n, const std::string& what) { return parse_name(kMixed, n, what); }
const char* structure_name(Structure s) {
  for (const StructureInfo* info : registered_structures())
    if (info->structure == s) return info->name;
  return "?";
}
const char* traversal_name(Traversal t) { return name_of(kTraversals, t); }
const char* node_layout_name(NodeLayout l) { return name_of(kLayouts, l); }
const char* slab_search_name(SlabSearch s) { return name_of(kSearches, s); }
const char* mixed_leaves_name(MixedLeaves m) { return name_of(kMixed, m); }

int skip_method(Structure s, Traversal t) {
  for (const auto& [traversal, method] : structure_info(s).methods)
    if (traversal == t) return method;
  throw Error(std::string("no skipping method for ") + structure_name(s) + "/" + traversal_name(t));
}

std::string SkipConfig::label() const {
  std::string s = structure_name(structure);
  if (structure == Structure::Naive) return s;
  s += std::string("/") + traversal_name(traversal);
  if (structure == Structure::KdTree)
    s += std::string("/") + node_layout_name(node_layout) + "/" + slab_search_name(slab_search) + "/" +
         std::to_string(max_depth) + (mixed_leaves == MixedLeaves::Dda ? "+dda" : "");
  return s;
}

SkipConfig auto_config(bool cpu, const Dims& cells) {
  SkipConfig c;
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
  std::vector<Traversal> out;
  for (const auto& m : structure_info(s).methods) out.push_back(m.first);
  return out;
}

SkipConfig normalized(SkipConfig c) {
  const auto allowed = traversals_of(c.structure);
  if (c.traversal == Traversal::None) c.traversal = allowed.front();
  bool ok = false;
  for (Traversal t : allowed) ok = ok || t == c.traversal;
  if (!ok) {
    std::string all;
    for (Traversal t : allowed) all += (all.empty() ? "" : ", ") + std::string(traversal_name(t));
    throw Error(std::string("traversal ") + traversal_name(c.traversal) + " does not exist for structure " +
                structure_name(c.structure) + " (" + all + ")");
  }
  if (c.structure == Structure::KdTree) {
    if (c.node_layout == NodeLayout::None) c.node_layout = NodeLayout::Box8;
    if (c.slab_search == SlabSearch::None) c.slab_search = SlabSearch::Summed;
    if (c.max_depth == 0) c.max_depth = 24;
    if (c.mixed_leaves == MixedLeaves::None) c.mixed_leaves = MixedLeaves::Composite;
    if (c.max_depth < 1 || c.max_depth > 27)
      throw Error("kd-tree max depth " + std::to_string(c.max_depth) + ": must be 1 .. 27");
  } else {
    c.node_layout = NodeLayout::None;
    c.slab_search = SlabSearch::None;
    c.max_depth = 0;
    c.mixed_leaves = MixedLeaves::None;
    if (c.update.mode == UpdateMode::Auto) c.update.mode = UpdateMode::Rebuild;
    if (c.update.mode != UpdateMode::Rebuild)
      throw Error("update policy " + c.update.name() + ": only the kd-tree follows a series (thesis 4.4); " +
                  structure_name(c.structure) + " is rebuilt every step (update policy rebuild)");
  }
  return c;
}

std::vector<SkipConfig> all_configs(const std::vector<int>& kd_depths) {
  std::vector<SkipConfig> out;
  for (const StructureInfo* info : registered_structures()) {
    for (Traversal t : traversals_of(info->structure)) {
      SkipConfig c;
      c.structure = info->structure;
      c.traversal = t;
      if (info->structure != Structure::KdTree) {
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
  // One instance per StructureInfo::instance_key (a kd-tree per depth and
  // search). They outlive a step: the next step updates them in their
  // arrays (SkipStructure::update; by default a rebuild).
  std::map<std::string, std::unique_ptr<SkipStructure>> structures;
  std::set<std::string> current;  // built or updated for the current step and TF
  const OccupancyWindow* window = nullptr;

  Impl(ClContext& c, int cell_size) : cl(c), grid(c, cell_size) {}

  void drop_structures() { current.clear(); }
  void grid_built() {
    minmax_ms = grid.times().minmax_ms;
    built = true;
    classified = false;
    drop_structures();
  }
  // The instance serving `c`, or nullptr if it is not built for this step.
  const SkipStructure* prepared(const SkipConfig& c) const {
    const std::string key = structure_info(c.structure).instance_key(c);
    auto it = structures.find(key);
    return it != structures.end() && current.count(key) ? it->second.get() : nullptr;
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

BuildReport EmptySpaceSkipping::prepare(const SkipConfig& config, bool rebuild) {
  Impl& m = *impl_;
  const SkipConfig c = normalized(config);
  BuildReport r;
  if (c.structure == Structure::Naive) return r;
  if (!m.classified) throw Error("EmptySpaceSkipping::prepare called before classify");
  r.phases.push_back({"minmax", m.minmax_ms});
  r.phases.push_back({"classify", m.grid.times().classify_ms});
  const StructureInfo& info = structure_info(c.structure);
  const std::string key = info.instance_key(c);
  std::unique_ptr<SkipStructure>& s = m.structures[key];
  const bool windowed = c.update.mode == UpdateMode::Window;
  if (!s) {
    s = info.make(m.cl);
    s->update(m.grid, c, m.window);  // nothing to update from: builds (a window's tree over the window)
  } else if (rebuild && !windowed) {
    s->build(m.grid, c);
  } else if (rebuild || !m.current.count(key)) {
    s->update(m.grid, c, m.window);  // the instance holds an earlier step's structure
  }
  m.current.insert(key);
  s->report(m.grid, r);
  return r;
}

void EmptySpaceSkipping::record_render(const SkipConfig& config, double ms) {
  const SkipConfig c = normalized(config);
  if (c.structure == Structure::Naive) return;
  const std::string key = structure_info(c.structure).instance_key(c);
  auto it = impl_->structures.find(key);
  if (it != impl_->structures.end()) it->second->rendered(ms);
}

void EmptySpaceSkipping::set_window(const OccupancyWindow* window) { impl_->window = window; }

bool EmptySpaceSkipping::view(const SkipConfig& config, SkipView& v) const {
  const SkipConfig c = normalized(config);
  if (c.structure == Structure::Naive) return false;
  const SkipStructure* s = impl_->prepared(c);
  if (!s) throw Error(std::string("EmptySpaceSkipping::view: ") + structure_name(c.structure) + " not prepared");
  v = s->bind(impl_->grid, c);
  return true;
}

uint64_t EmptySpaceSkipping::structure_bytes(const SkipConfig& config) const {
  const SkipConfig c = normalized(config);
  if (c.structure == Structure::Naive) return 0;
  const SkipStructure* s = impl_->prepared(c);
  return s ? s->bytes(impl_->grid, c) : 0;
}

}  // namespace tvray
