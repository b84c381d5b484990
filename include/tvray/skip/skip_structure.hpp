#pragma once
// One empty-space skipping structure behind one interface (thesis chapter 4):
// built from the emptiness grid of a step, updated from the previous step
// (by default: rebuilt), bound to the render kernel as a SkipView. One host
// type per structure, each in host/core/structures/, registered once in
// host/skip/registry.cpp; EmptySpaceSkipping holds them.
#include <cstdint>
#include <memory>
#include <string>
#include <utility>
#include <vector>

#include "tvray/skip/skipping.hpp"

namespace tvray {

class SkipStructure {
 public:
  virtual ~SkipStructure() = default;
  // From the grid's current classification.
  virtual void build(const EmptinessGrid& grid, const SkipConfig& config) = 0;
  // From the structure of the previous step (if any) to the grid's new
  // classification under config.update; `window` is the occupancy window of
  // `--update window:K` (nullptr if none is set). The default rebuilds;
  // the kd-tree adapts (thesis 4.4).
  virtual void update(const EmptinessGrid& grid, const SkipConfig& config, const OccupancyWindow* window) {
    (void)window;
    build(grid, config);
  }
  // A render of the current step with this structure took `ms`: what
  // `--update auto` weighs a degraded tree's cost with.
  virtual void rendered(double ms) { (void)ms; }
  // What the render kernel reads (after build or update).
  virtual SkipView bind(const EmptinessGrid& grid, const SkipConfig& config) const = 0;
  virtual uint64_t bytes(const EmptinessGrid& grid, const SkipConfig& config) const = 0;
  // The last build's phases (ms, by name, with the grid phases it reads
  // beyond min/max and classification) and, for kd-trees, its depths.
  virtual void report(const EmptinessGrid& grid, BuildReport& out) const = 0;
};

// What one structure is: its name, its traversals with the kernel's method
// for each (the first is the default), which configurations share one
// built instance, and how to make one.
struct StructureInfo {
  Structure structure;
  const char* name;
  std::vector<std::pair<Traversal, int>> methods;  // traversal, TVRAY_SKIP_* (kernels/tvray_skip_method.h)
  // Configurations with the same key share one built instance (a kd-tree's
  // nodes serve every traversal and node layout of its depth and search).
  std::string (*instance_key)(const SkipConfig& config);
  std::unique_ptr<SkipStructure> (*make)(ClContext& cl);
};

// Every structure, naive first, in the order the benchmark lists them.
const std::vector<const StructureInfo*>& registered_structures();
const StructureInfo& structure_info(Structure s);

}  // namespace tvray
