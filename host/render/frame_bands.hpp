#pragma once
// A frame's work-group rows as bands, one render launch each
// (host/render/frame_bands.cpp). OpenCL cannot cancel a running kernel, so
// a frame is only as interruptible as its longest launch: between bands
// Renderer::render asks its stop check. Pixels are independent, so any
// split renders the same image.
//
// The rule: the first band holds first_band_pixels() (on GPUs 4096^2, so
// every frame up to that size stays one launch, as before; on CPUs 16384
// pixels, tens of ms on PoCL); each later band is sized from the device
// time of the one before to take about kBandTargetMs, growing at most
// kBandGrowth times a band. Bands take the frame's work-group rows in a
// scattered order (kernels/tvray_band.h), so each one samples the whole
// frame and costs what the band before predicts: in frame order a run of
// cheap empty rows would grow the bands until one met the dense middle.
// A frame the renderer expects to take under kOneLaunchMs (from the
// device time per pixel of its frame before) is one launch: bands cost
// PoCL up to a third more device time on a 512^2 frame, and a frame that
// short is finished within a second anyway. DeveloperOptions::band_pixels
// fixes the size instead (tests force many bands).
#include <cstddef>
#include <cstdint>

namespace tvray {

constexpr double kBandTargetMs = 100;
constexpr double kBandGrowth = 4;
constexpr double kOneLaunchMs = 400;

uint64_t first_band_pixels(bool cpu);

// The step through a frame's `groups` work-group rows that band order
// takes (tvray_band.h): coprime with `groups`, near its golden section so
// that consecutive rows land far apart; 1 (frame order) for one row or a
// count whose products would overflow the kernel's 32 bits.
int band_scatter(size_t groups);

class FrameBands {
 public:
  // `width`: the launch's global width (whole work-groups); `groups`: the
  // frame's work-group rows of `group_h` rows each; `forced_pixels` > 0:
  // every band holds about that many pixels; `predicted_ms` >= 0: what the
  // frame is expected to take (below kOneLaunchMs: one launch).
  FrameBands(size_t width, size_t groups, size_t group_h, bool cpu, uint64_t forced_pixels,
             double predicted_ms = -1);
  size_t first_group() const { return first_; }  // the next band's first work-group row, in band order
  size_t groups() const { return groups_next_; }  // the next band's work-group rows
  bool last() const { return first_ + groups_next_ >= groups_; }
  int scatter() const { return scatter_; }  // tvray_render_params::band_scatter for every band
  // The band just launched took `band_ms` (device time): on to the next one, sized from it.
  void advance(double band_ms);

 private:
  size_t groups_for(double pixels) const;
  size_t width_, groups_, group_h_;
  bool fixed_;
  size_t first_ = 0, groups_next_ = 0;
  int scatter_ = 1;
};

}  // namespace tvray
