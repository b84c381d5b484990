// The kd-tree of thesis 4.2 over the grid's occupancy (tvray::KdTree), one
// instance per max depth, slab search and update policy; every traversal
// (kd-stack, kd-restart, kd-backtrack) and node layout of that depth reads its
// nodes. The one structure that follows a series (thesis 4.4): update()
// adapts the previous step's tree, rebuilds it, or keeps a window's tree.
#include <algorithm>
#include <string>

#include "host/skip/structures.hpp"
#include "kernels/tvray_skip_method.h"
#include "tvray/base/error.hpp"
#include "tvray/skip/emptiness_grid.hpp"
#include "tvray/skip/kdtree.hpp"
#include "tvray/skip/occupancy_window.hpp"

namespace tvray {

namespace {

KdAdaptParams adapt_params(const UpdatePolicy& u, KdAdaptRules rules) {
  KdAdaptParams p;
  p.rules = rules;
  p.range = u.adapt_range;
  p.local_min_cells = u.local_min_cells;
  return p;
}

// `--update auto` builds this many steps after adapting was measured to cost
// more than it saves before it tries adapting again, and at most kAutoRetryMax.
constexpr int kAutoRetryAfter = 8;
constexpr int kAutoRetryMax = 64;

class KdTreeStructure final : public SkipStructure {
 public:
  explicit KdTreeStructure(ClContext& cl) : tree_(cl) {}

  void build(const EmptinessGrid& grid, const SkipConfig& config) override {
    tree_.build(grid, config.max_depth, config.slab_search);
    search_ = config.slab_search;
    built_ = true;
    action_ = "build";
    reason_ = "";
    last_build_ms_ = tree_.times().total_ms();
    build_quality_ = tree_.stats().filled_per_occupied();
  }

  void update(const EmptinessGrid& grid, const SkipConfig& config, const OccupancyWindow* window) override {
    const UpdatePolicy& u = config.update;
    const bool can_adapt = built_ && tree_.max_depth() == config.max_depth && same_cells(grid.cells());
    switch (u.mode) {
      case UpdateMode::Rebuild: build(grid, config); return;
      case UpdateMode::Adapt:
      case UpdateMode::Local:
      case UpdateMode::Safe:
        if (!can_adapt) return build(grid, config);
        adapt(grid, u, u.mode == UpdateMode::Adapt ? KdAdaptRules::Adapt
                       : u.mode == UpdateMode::Local ? KdAdaptRules::Local
                                                     : KdAdaptRules::Safe);
        return;
      case UpdateMode::Auto: return update_auto(grid, config, can_adapt);
      case UpdateMode::Window:
        if (!window)
          throw Error("update policy " + u.name() + ": no occupancy window is set for this step (the series pipeline and "
                      "the series benchmark set it)");
        if (built_ && window->generation() == window_generation_) {
          action_ = "keep";
          reason_ = "";
          return;
        }
        build(window->grid(), config);
        window_generation_ = window->generation();
        return;
    }
  }

  SkipView bind(const EmptinessGrid& grid, const SkipConfig& config) const override {
    SkipView v = grid_view(grid, config);
    const bool box8 = config.node_layout == NodeLayout::Box8;
    v.bytes = box8 ? &tree_.box8_buffer() : &tree_.compact2_buffer();
    v.node_stride = box8 ? 8 : 2;
    v.depth = config.max_depth;
    if (config.traversal == Traversal::Stack) v.stack_capacity = config.max_depth + 1;
    // The step's own occupancy: exact for MIXED leaves of any tree of this
    // step, a window's included (its cells empty now are empty).
    if (config.mixed_leaves == MixedLeaves::Dda) v.mixed_cells = &grid.occupied_buffer();
    return v;
  }
  uint64_t bytes(const EmptinessGrid& grid, const SkipConfig& config) const override {
    const uint64_t nodes = uint64_t(tree_.slot_count()) * (config.node_layout == NodeLayout::Box8 ? 8u : 2u);
    return nodes + (config.mixed_leaves == MixedLeaves::Dda ? grid.cells().count() : 0u);
  }
  void report(const EmptinessGrid& grid, BuildReport& out) const override {
    out.phases.push_back({"summed", grid.times().summed_ms});  // the slab search reads the grid's summed table
    const bool built = action_ == "build";
    const double ms = action_ == "keep" ? 0.0 : tree_.times().total_ms();
    out.phases.push_back({std::string("kdtree_") + (built ? slab_search_name(search_) : action_.c_str()), ms});
    if (action_ != "keep") {
      out.kd_depth_ms = tree_.times().depth_ms;
      out.kd_live = tree_.times().live;
    }
    out.update_action = action_;
    out.update_reason = reason_;
    out.kd_stats = tree_.stats();
    out.has_kd_stats = true;
  }

 private:
  KdTree tree_;
  SlabSearch search_ = SlabSearch::Summed;
  bool built_ = false;
  std::string action_, reason_;
  uint64_t window_generation_ = 0;
  // `--update auto`'s measures: the last build's time and quality, the last
  // adaptation's time, whether it degraded the tree past the bound.
  double last_build_ms_ = -1, last_adapt_ms_ = -1;
  double build_quality_ = 1, current_quality_ = 1;  // of the last build, of the tree now
  double adapt_penalty_ = -1;                        // q / q0 - 1 after the last adaptation (< 0: none yet)
  double render_ms_ = 0, last_render_ms_ = -1;       // this step's renders so far, the last step's
  int cheaper_streak_ = 0;                           // builds in a row because adapting cost more
  int retry_after_ = kAutoRetryAfter;

  bool same_cells(const Dims& c) const {
    return c.x == tree_.cells().x && c.y == tree_.cells().y && c.z == tree_.cells().z;
  }

  void adapt(const EmptinessGrid& grid, const UpdatePolicy& u, KdAdaptRules rules) {
    tree_.adapt(grid, adapt_params(u, rules));
    action_ = rules == KdAdaptRules::Adapt ? "adapt" : rules == KdAdaptRules::Local ? "local" : "safe";
    reason_ = "";
  }

  // `--update auto`, decided before the step's work from the measures of
  // the steps before. A tree's quality is its cells sampled per occupied
  // cell (KdTreeStats::filled_per_occupied); a ray's work grows with the
  // cells it samples, so an adaptation that left the tree at q against its
  // build's q0 costs about render_ms * (q / q0 - 1) per step, and saves
  // build_ms - adapt_ms. Safe adaptation while the last one measured saved
  // more than it cost and the tree stays within auto_bound * q0; else a
  // build ("quality", "cheaper"). After `retry` builds for "cheaper" it
  // adapts once more (the data may have changed), and the wait doubles each
  // time that adaptation costs more again.
  void update_auto(const EmptinessGrid& grid, const SkipConfig& config, bool can_adapt) {
    const UpdatePolicy& u = config.update;
    const char* why = nullptr;
    if (!can_adapt) {
      why = "first";
    } else if (current_quality_ > build_quality_ * u.auto_bound) {
      why = "quality";
    } else if (adapt_penalty_ >= 0 && last_render_ms_ >= 0) {
      const double cost = last_render_ms_ * adapt_penalty_, saving = last_build_ms_ - last_adapt_ms_;
      if (cost >= saving) {
        if (cheaper_streak_ < retry_after_) {
          why = "cheaper";
          ++cheaper_streak_;
        } else {
          cheaper_streak_ = 0;  // adapt once more
          retry_after_ = std::min(2 * retry_after_, kAutoRetryMax);
        }
      } else {
        retry_after_ = kAutoRetryAfter;
      }
    }
    render_ms_ = 0;
    if (why) {
      if (std::string(why) != "cheaper") cheaper_streak_ = 0;
      build(grid, config);
      current_quality_ = build_quality_;
      reason_ = why;
      return;
    }
    adapt(grid, u, KdAdaptRules::Safe);
    last_adapt_ms_ = tree_.times().total_ms();
    current_quality_ = tree_.stats().filled_per_occupied();
    adapt_penalty_ = std::max(0.0, current_quality_ / build_quality_ - 1.0);
    reason_ = "adapt";
  }

 public:
  void rendered(double ms) override {
    render_ms_ += ms;
    last_render_ms_ = render_ms_;  // this step's renders so far
  }
};

std::string kd_key(const SkipConfig& c) {
  std::string key = std::string("kdtree/") + std::to_string(c.max_depth) + "/" + slab_search_name(c.slab_search);
  if (!c.update.rebuilds()) key += "/" + c.update.name();
  return key;
}

}  // namespace

const StructureInfo kKdTreeInfo = {
    Structure::KdTree, "kdtree",
    {{Traversal::Stack, TVRAY_SKIP_KD_STACK},
     {Traversal::Restart, TVRAY_SKIP_KD_RESTART},
     {Traversal::Backtrack, TVRAY_SKIP_KD_BACKTRACK}},
    kd_key, [](ClContext& cl) -> std::unique_ptr<SkipStructure> { return std::make_unique<KdTreeStructure>(cl); }};

}  // namespace tvray
