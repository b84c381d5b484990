#pragma once
// Empty-space skipping for one time step (thesis chapter 4): the emptiness
// grid and the structures built over it, and the names the CLI, the benchmark
// and its JSON use for each configuration.
#include <cstdint>
#include <memory>
#include <string>
#include <utility>
#include <vector>

#include "tvray/base/render_settings.hpp"
#include "tvray/base/transfer_function.hpp"
#include "tvray/device/opencl.hpp"
#include "tvray/skip/emptiness_grid.hpp"
#include "tvray/skip/kdtree.hpp"
#include "tvray/skip/skip_config.hpp"
#include "tvray/volume/volume.hpp"

namespace tvray {

class OccupancyWindow;

// What the skipping render kernel needs of a built structure (non-owning).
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
  BuildReport prepare(const SkipConfig& config, bool rebuild = false);
  // The window that configurations with `--update window:K` build over
  // (non-owning; nullptr: none). Set it to the window covering the current
  // step before prepare().
  void set_window(const OccupancyWindow* window);
  // prepare() first. nullptr for naive.
  bool view(const SkipConfig& config, SkipView& out) const;
  // A render with `config`'s structure took `ms` (device time): the cost
  // `--update auto` weighs adapting against rebuilding with.
  void record_render(const SkipConfig& config, double ms);
  uint64_t structure_bytes(const SkipConfig& config) const;
  const EmptinessGrid& grid() const;
  int cell_size() const;

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

}  // namespace tvray
