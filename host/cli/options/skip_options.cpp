// The options `tvray render` and `tvray bench` take to pick a skipping
// configuration, and the debug views of a skipping render.
#include "host/cli/options/skip_options.hpp"

#include <algorithm>
#include <cmath>

#include "host/cli/options/series_options.hpp"
#include "tvray/base/error.hpp"

namespace tvray {

void SkipOptions::add(CLI::App* cmd, bool with_view) {
  cmd->add_option("--structure", structure,
                  "Empty-space skipping: auto (the fastest measured on this device class; the image is the naive "
                  "one)|naive|octree|kdtree|macrocell|distmap")
      ->capture_default_str();
  cmd->add_option("--traversal", traversal,
                  "octree: stack|restart; kdtree: stack|restart|backtrack; macrocell: dda; distmap: leap "
                  "(default: the first)");
  cmd->add_option("--node-layout", node_layout, "kd-tree nodes: box8 (8 bytes, with box) or compact2 (2 bytes)")
      ->capture_default_str();
  cmd->add_option("--slab-search", slab_search, "kd-tree build: summed (O(1) per slab) or scan (thesis)")
      ->capture_default_str();
  cmd->add_option("--max-depth", max_depth, "kd-tree max depth (thesis: 14, 18, 24)")->capture_default_str();
  cmd->add_option("--mixed-leaves", mixed_leaves,
                  "kd-tree leaves at max depth that hold empty cells: composite (thesis: sample them whole) or dda "
                  "(walk their cells on the emptiness grid)")
      ->capture_default_str();
  cmd->add_option("--cell-size", cell_size, "Emptiness cell size in voxels (thesis 4.6: 8)")
      ->capture_default_str()
      ->check(CLI::Range(1, 256));
  cmd->add_option("--update", update,
                  "kd-tree from step to step: auto (safe adaptation while the tree stays good, else rebuild)|"
                  "rebuild|adapt (thesis 4.4; may skip new data)|local (+ local rebuild, 4.4.1; may skip new "
                  "data)|safe (never skips data)|window:K (one tree over K steps' occupancy)")
      ->capture_default_str();
  add_policy_options(cmd, policy);
  if (with_view)
    cmd->add_option("--view", view,
                    "image | boxes (red: empty boxes crossed, blue-green: filled boxes) | heat (samples + boxes "
                    "visited per pixel)")
        ->capture_default_str();
}

void SkipOptions::add_policy_options(CLI::App* cmd, UpdatePolicy& policy, CLI::Option* needs) {
  std::vector<CLI::Option*> added;
  added.push_back(
      cmd->add_option("--adapt-range", policy.adapt_range, "kd adaptation: slabs scanned each side of the old plane")
          ->capture_default_str()
          ->check(CLI::Range(1, 256)));
  added.push_back(cmd->add_option("--local-rebuild-cells", policy.local_min_cells,
                                  "kd local rebuild: a not-really-full node of at least this many cells is rebuilt")
                      ->capture_default_str()
                      ->check(CLI::Range(1u, 1u << 24)));
  added.push_back(cmd->add_option("--auto-bound", policy.auto_bound,
                                  "--update auto rebuilds when the tree samples this many times the cells per "
                                  "occupied cell of its last build")
                      ->capture_default_str()
                      ->check(CLI::Range(1.0, 100.0)));
  if (needs)
    for (CLI::Option* o : added) o->needs(needs);
}

UpdatePolicy SkipOptions::update_policy() const {
  UpdatePolicy p = parse_update(update, "--update");
  p.adapt_range = policy.adapt_range;
  p.local_min_cells = policy.local_min_cells;
  p.auto_bound = policy.auto_bound;
  return p;
}

SkipConfig SkipOptions::config() const {
  SkipConfig c;
  if (is_auto() && !traversal.empty())
    throw Error("--traversal " + traversal + ": --structure auto chooses its own; name a structure to pick one");
  c.structure = is_auto() ? Structure::Naive : parse_structure(structure, "--structure");
  c.traversal = traversal.empty() ? Traversal::None : parse_traversal(traversal, "--traversal");
  c.node_layout = parse_node_layout(node_layout, "--node-layout");
  c.slab_search = parse_slab_search(slab_search, "--slab-search");
  c.max_depth = max_depth;
  c.mixed_leaves = parse_mixed_leaves(mixed_leaves, "--mixed-leaves");
  if (max_depth < 1 || max_depth > 27)
    throw Error("--max-depth " + std::to_string(max_depth) + ": a kd-tree's depth must be 1 .. 27");
  if (view != "image" && view != "boxes" && view != "heat")
    throw Error("--view: unknown view '" + view + "' (image, boxes, heat)");
  // auto: the pipeline normalizes the update policy with the structure it picks.
  if (is_auto()) {
    c = normalized(c);
    c.update = update_policy();
    return c;
  }
  c.update = update_policy();
  return normalized(c);
}

Image debug_view(const FrameStats& st, int width, int height, const std::string& view, double heat_full_scale) {
  Image img;
  img.width = width;
  img.height = height;
  const size_t n = size_t(width) * height;
  img.rgba.assign(n * 4, 0.0f);
  if (st.pixel_samples.size() != n) throw Error("debug view: the render kept no per-pixel counts");
  const bool skipping = st.pixel_visited.size() == n;
  if (view == "boxes") {
    if (!skipping) throw Error("--view boxes needs a --structure other than naive");
    uint32_t max_empty = 1, max_filled = 1;
    for (size_t i = 0; i < n; ++i) {
      max_empty = std::max(max_empty, st.pixel_empty_boxes[i]);
      max_filled = std::max(max_filled, st.pixel_filled_boxes[i]);
    }
    for (size_t i = 0; i < n; ++i) {
      const float e = std::sqrt(float(st.pixel_empty_boxes[i]) / float(max_empty));
      const float f = std::sqrt(float(st.pixel_filled_boxes[i]) / float(max_filled));
      img.rgba[4 * i + 0] = e;
      img.rgba[4 * i + 1] = 0.8f * f;
      img.rgba[4 * i + 2] = f;
      img.rgba[4 * i + 3] = std::max(e, f) > 0 ? 1.0f : 0.0f;
    }
    return img;
  }
  // heat: samples plus boxes visited, black -> red -> yellow -> white.
  std::vector<float> cost(n);
  float max_cost = heat_full_scale > 0 ? float(heat_full_scale) : 1.0f;
  for (size_t i = 0; i < n; ++i) {
    cost[i] = float(st.pixel_samples[i]) + (skipping ? float(st.pixel_visited[i]) : 0.0f);
    if (!(heat_full_scale > 0)) max_cost = std::max(max_cost, cost[i]);
  }
  for (size_t i = 0; i < n; ++i) {
    const float x = 3.0f * cost[i] / max_cost;
    img.rgba[4 * i + 0] = std::min(x, 1.0f);
    img.rgba[4 * i + 1] = std::clamp(x - 1.0f, 0.0f, 1.0f);
    img.rgba[4 * i + 2] = std::clamp(x - 2.0f, 0.0f, 1.0f);
    img.rgba[4 * i + 3] = 1.0f;
  }
  return img;
}

}  // namespace tvray
