#pragma once
// What a skipping configuration is: the structure, its traversal and, for
// the kd-tree, node layout, slab search, depth, MIXED-leaf handling and
// update policy; their names as the CLI, the benchmark and its JSON spell
// them; and which combinations exist.
#include <string>
#include <vector>

#include "tvray/skip/update_policy.hpp"
#include "tvray/volume/volume.hpp"

namespace tvray {

enum class Structure { Naive, Octree, KdTree, Macrocell, DistMap };
enum class Traversal { None, Restart, Backtrack, Stack, Dda, Leap };
enum class NodeLayout { None, Box8, Compact2 };
enum class SlabSearch { None, Scan, Summed };
// What a kd traversal does in a MIXED leaf (max depth reached with empty
// cells inside): composite it whole (the thesis) or walk its cells by DDA.
enum class MixedLeaves { None, Composite, Dda };

// Each parse_* throws tvray::Error naming `what` for a name it does not know.
Structure parse_structure(const std::string& name, const std::string& what = "structure");  // naive|octree|kdtree|macrocell|distmap
Traversal parse_traversal(const std::string& name, const std::string& what = "traversal");  // none|restart|backtrack|stack|dda|leap
NodeLayout parse_node_layout(const std::string& name, const std::string& what = "node layout");  // box8|compact2|none
SlabSearch parse_slab_search(const std::string& name, const std::string& what = "slab search");  // scan|summed|none
MixedLeaves parse_mixed_leaves(const std::string& name, const std::string& what = "mixed leaves");  // composite|dda|none
const char* structure_name(Structure s);
const char* traversal_name(Traversal t);
const char* node_layout_name(NodeLayout l);
const char* slab_search_name(SlabSearch s);
const char* mixed_leaves_name(MixedLeaves m);

struct SkipConfig {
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
SkipConfig auto_config(bool cpu, const Dims& cells);

// The traversals a structure has (the first is its default).
std::vector<Traversal> traversals_of(Structure s);
// Fills the defaults of a structure's unset fields and throws tvray::Error
// for combinations that do not exist (e.g. octree with backtrack).
SkipConfig normalized(SkipConfig c);
// Every structure x traversal x node layout x slab search x mixed-leaf
// handling for the given kd-tree depths, naive first.
std::vector<SkipConfig> all_configs(const std::vector<int>& kd_depths);

}  // namespace tvray
