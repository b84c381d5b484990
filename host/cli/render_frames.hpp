#pragma once
// What `tvray render` decides around the step pipeline
// (host/cli/render_frames.cpp): the device, range and output checks, which
// steps a run renders (a rerun resumes; several ranks split the rest), and
// the debug view and stats record of each frame.
#include <nlohmann/json.hpp>

#include <functional>
#include <map>
#include <string>
#include <vector>

#include "host/cli/options/device_options.hpp"
#include "host/ranks/rank_group.hpp"
#include "tvray/pipeline.hpp"

namespace tvray {

struct RenderPlan {
  std::vector<int> todo;  // this rank's step indices, in order
  int kept = 0;           // steps whose image exists with the same settings, kept
  size_t total = 0;       // steps all ranks render together
  // Rank 0: existing frames rendered anew, counted by why (the differing
  // settings, or "no tvray settings recorded").
  std::map<std::string, int> redone;
};

// Rank 0 decides: a step whose image exists is kept when the settings it
// records (frame_settings.hpp) are `wanted(i)`, unless `force`; with several
// ranks what is left is split into contiguous ranges of about equal
// predicted cost (from the stats of earlier runs in `stats_path`), one per
// rank, and broadcast.
RenderPlan plan_render(const VolumeSeries& series, const std::string& out_pattern, bool is_series, bool force,
                       const std::function<nlohmann::json(int)>& wanted, const std::string& stats_path,
                       RankGroup& world);
// Frames under `out_pattern` that this run does not render or keep (steps
// outside --time) whose run settings (all but "frame") differ from `common`.
int other_settings_frames(const std::string& out_pattern, const std::vector<std::string>& run_outputs,
                          const nlohmann::json& common);
// --out DIR/ (or an existing folder): DIR/frame_####.EXT with the default extension.
std::string output_pattern(const std::string& given, const std::string& default_name);

// The device a rank of a multi-rank run takes unless --device or
// $TVRAY_DEVICE names one: its rank on the host modulo the host's GPUs
// (none: the default device, PoCL on a CPU).
std::string rank_device(const DeviceOptions& d, const RankGroup& world);
// One PoCL kernel cache per rank of the host (they race on a shared one).
void separate_kernel_caches(const RankGroup& world);
// Checks the output pattern before any work: a format this build writes,
// and one file per step. Returns the first step's file.
std::string check_output(const std::string& pattern, const VolumeSeries& series, bool is_series);
// --range (auto, LO:HI or P%:Q%); what reads the steps runs on rank 0 alone, which tells the others.
ValueRange render_range(const std::string& range, const VolumeSeries& series, RankGroup& world,
                        const DeviceOptions& device);
// --view boxes|heat of a frame rendered with per-pixel counts.
Image debug_view_of(const FrameStats& stats, const Image& image, const VolumeView& volume, const std::string& view,
                    double step_setting);

// The stats record of the frame just finished (pipeline.finish_step()'s
// `times`), with the device memory tvray holds and the process's RSS.
nlohmann::json frame_record(const StepTimes& times, const FrameStats& frame, StepPipeline& pipeline,
                            ClContext& cl, const VolumeSeries& series, const std::string& out,
                            const Image& image, const RenderSettings& settings, const TransferFunction& tf,
                            bool auto_structure);

}  // namespace tvray
