#pragma once
// The options that pick a skipping configuration (render and bench,
// host/cli/options/skip_options.cpp), and the debug views of a skipping render.
#include <CLI/CLI.hpp>

#include <string>

#include "tvray/base/image.hpp"
#include "tvray/render/renderer.hpp"
#include "tvray/skip/skip_config.hpp"

namespace tvray {

struct SkipOptions {
  std::string structure = "auto", traversal, node_layout = "box8", slab_search = "summed", view = "image";
  std::string mixed_leaves = "composite";
  int max_depth = 24, cell_size = 8;
  std::string update = "auto";
  UpdatePolicy policy;  // --adapt-range, --local-rebuild-cells, --auto-bound
  void add(CLI::App* cmd, bool with_view);
  // --adapt-range, --local-rebuild-cells, --auto-bound into `policy` (render and bench).
  static void add_policy_options(CLI::App* cmd, UpdatePolicy& policy, CLI::Option* needs = nullptr);
  // --update and its settings, validated.
  UpdatePolicy update_policy() const;
  // Validated; throws tvray::Error on bad names or combinations. For auto
  // (resolved per device by StepPipeline) the structure is Naive.
  SkipConfig config() const;
  bool is_auto() const { return structure == "auto"; }
};

// The --view image of a render that kept its per-pixel counts: "boxes"
// (thesis fig 5.1: red for empty boxes crossed, blue-green for filled ones) or
// "heat" (samples plus boxes visited per pixel; white at heat_full_scale, so
// that heat maps of different structures compare; <= 0: the image's maximum).
Image debug_view(const FrameStats& stats, int width, int height, const std::string& view,
                 double heat_full_scale = 0);

}  // namespace tvray
