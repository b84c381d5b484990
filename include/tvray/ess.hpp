#pragma once
// Empty-space skipping for one time step (thesis chapter 4): the emptiness
// grid and the structures built over it, and the names the CLI, the benchmark
// and its JSON use for each configuration.
#include <cstdint>
#include <memory>
#include <string>
#include <utility>
#include <vector>

#include "tvray/emptiness_grid.hpp"
#include "tvray/kdtree.hpp"
#include "tvray/opencl.hpp"
#include "tvray/renderer.hpp"
#include "tvray/transfer_function.hpp"
#include "tvray/update_policy.hpp"
#include "tvray/volume.hpp"

namespace tvray {

class OccupancyWindow;

enum class Structure { Naive, Octree, KdTree, Macrocell, DistMap };
enum class Traversal { None, Restart, Backtrack, Stack, Dda, Leap };
enum class NodeLayout { None, Box8, Compact2 };
enum class SlabSearch { None, Scan, Summed };
// What a kd traversal does in a MIXED leaf (max depth reached with empty
// cells inside): composite it whole (the thesis) or walk its cells by DDA.
enum class MixedLeaves { None, Composite, Dda };

Structure parse_structure(const std::string& name);  // naive|octree|kdtree|macrocell|distmap
Traversal parse_traversal(const std::string& name);  // none|restart|backtrack|stack|dda|leap
NodeLayout parse_node_layout(const std::string& name);  // box8|compact2|none
SlabSearch parse_slab_search(const std::string& name);  // scan|summed|none
MixedLeaves parse_mixed_leaves(const std::string& name);  // composite|dda|none
const char* structure_name(Structure s);
const char* traversal_name(Traversal t);
const char* node_layout_name(NodeLayout l);
const char* slab_search_name(SlabSearch s);
const char* mixed_leaves_name(MixedLeaves m);

struct EssConfig {
  Structure structure = Structure::Naive;
  Traversal traversal = Traversal::None;
  NodeLayout node_layout = NodeLayout::None;  // kd-tree only
  SlabSearch slab_search = SlabSearch::None;  // kd-tree only
  int max_depth = 0;                          // kd-tree only (thesis: 14, 18, 24)
  MixedLeaves mixed_leaves = MixedLeaves::None;  // kd-tree only
  // From one step to the next (kd-tree only: other structures rebuild, and
  // normalized() turns their auto into rebuild).
  UpdatePolicy update;
  // "kdtree/stack/box8/summed/24" (+dda when MIXED leaves are walked by DDA),
  // "octree/restart", "naive"
  std::string label() const;
};

// `--structure auto`: the configuration the project's measurements show
// fastest on the device class (docs/performance.md), for a grid of `cells`;
// every choice renders bitwise the naive image.
EssConfig auto_config(bool cpu, const Dims& cells);

// The traversals a structure has (the first is its default).
std::vector<Traversal> traversals_of(Structure s);
// Fills the defaults of a structure's unset fields and throws tvray::Error
// for combinations that do not exist (e.g. octree with backtrack).
EssConfig normalized(EssConfig c);
// Every structure x traversal x node layout x slab search x mixed-leaf
// handling for the given kd-tree depths, naive first.
std::vector<EssConfig> all_configs(const std::vector<int>& kd_depths);

// What the ESS render kernel needs of a built structure (non-owning).
struct SkipView {
  int method = 0;               // TVRAY_SKIP_* of kernels/tvray_skip_method.h (skip_method())
  const cl::Buffer* bytes = nullptr;
  int node_stride = 1;          // kd nodes: 8 (box8) or 2 (compact2)
  int cells[3] = {0, 0, 0};
  int cell_size = 8;
  int depth = 0;                // octree depth D or kd max depth
  int stack_capacity = 1;       // entries per work-item (stack traversals)
  const cl::Buffer* mixed_cells = nullptr;  // kd-tree: cell occupancy to walk MIXED leaves by DDA
};

// The kernels' name of a structure and traversal (TVRAY_SKIP_*; TVRAY_SKIP_NONE for naive).
int skip_method(Structure s, Traversal t);

// Build times of one configuration's structures, phase by phase (ms).
struct BuildReport {
  std::vector<std::pair<std::string, double>> phases;
  // kd-tree: the construct_depth launches of its phase, and their live nodes.
  std::vector<double> kd_depth_ms;
  std::vector<uint32_t> kd_live;
  // kd-tree: what this step did to the tree ("build", "adapt", "local",
  // "safe", "keep": a window's tree reused), why (`--update auto`: "first",
  // "quality", "cheaper", "adapt"), and the tree's counts after it.
  std::string update_action, update_reason;
  KdTreeStats kd_stats;
  bool has_kd_stats = false;
  double total_ms() const {
    double t = 0;
    for (const auto& p : phases) t += p.second;
    return t;
  }
};

// The structures of one time step. build_grid() scans the volume (min/max),
// classify() applies a transfer function (occupancy, summed table) and drops
// every structure derived from the old occupancy; prepare() builds what a
// configuration needs (once; later calls reuse it).
class EmptySpaceSkipping {
 public:
  explicit EmptySpaceSkipping(ClContext& cl, int cell_size = 8);
  ~EmptySpaceSkipping();
  void build_grid(const Volume& volume);
  // The same from a step already on the device (linear voxels of `type`).
  void build_grid(const cl::Buffer& volume, const Dims& dims, VoxelType type);
  // `sampler`: the renderer's active sampler (Renderer::sampler()), whose
  // values the classification bounds.
  void classify(const TransferFunction& tf, const RenderSettings& settings, SamplerKind sampler);
  // Builds what `config` needs (again if `rebuild`) and reports the phases
  // that config depends on (grid scan, classification, summed table,
  // structure), each measured when it was last built.
  BuildReport prepare(const EssConfig& config, bool rebuild = false);
  // The window that configurations with `--update window:K` build over
  // (non-owning; nullptr: none). Set it to the window covering the current
  // step before prepare().
  void set_window(const OccupancyWindow* window);
  // prepare() first. nullptr for naive.
  bool view(const EssConfig& config, SkipView& out) const;
  // A render with `config`'s structure took `ms` (device time): the cost
  // `--update auto` weighs adapting against rebuilding with.
  void record_render(const EssConfig& config, double ms);
  uint64_t structure_bytes(const EssConfig& config) const;
  const EmptinessGrid& grid() const;
  int cell_size() const;

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

}  // namespace tvray
