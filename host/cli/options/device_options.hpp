#pragma once
// --device and the developer knobs of the commands that use OpenCL
// (host/cli/options/device_options.cpp): the one place that reads $TVRAY_DEVICE and
// $TVRAY_KERNEL_DIR.
#include <CLI/CLI.hpp>

#include <string>

#include "tvray/device/opencl.hpp"

namespace tvray {

struct DeviceOptions {
  std::string device, sample_batch, work_group;
  DeveloperOptions developer;
  void add(CLI::App* cmd, bool developer_flags = true);
  DeveloperOptions developer_options() const;  // validated; throws tvray::Error
  std::string selector() const;                // --device, else $TVRAY_DEVICE
  ClContext context() const { return ClContext(selector(), developer_options()); }
};

}  // namespace tvray
