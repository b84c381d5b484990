#pragma once
// The OpenCL device every test program runs on: $TVRAY_DEVICE (an index or a
// name substring, as `tvray --device` takes), else the first GPU, else device
// 0 (PoCL in CI). Kernels come from $TVRAY_KERNEL_DIR where that is set (a
// GPU check of edited kernels without a rebuild). The tests read these, not
// the core library.
#include <cstdlib>
#include <string>

#include "tvray/device/opencl.hpp"

inline tvray::ClContext& device() {
  static tvray::ClContext ctx = [] {
    const char* selector = std::getenv("TVRAY_DEVICE");
    tvray::DeveloperOptions developer;
    if (const char* dir = std::getenv("TVRAY_KERNEL_DIR")) developer.kernel_dir = dir;
    return tvray::ClContext(selector ? selector : "", developer);
  }();
  return ctx;
}
