// The device and developer options of the commands that use OpenCL: the one
// place that reads TVRAY_DEVICE and TVRAY_KERNEL_DIR (the core reads no
// environment variable) and fills tvray::DeveloperOptions from flags.
#include <cstdio>
#include <cstdlib>

#include "host/cli/options/device_options.hpp"
#include "tvray/base/error.hpp"

namespace tvray {

void DeviceOptions::add(CLI::App* cmd, bool developer_flags) {
  cmd->add_option("--device", device, "OpenCL device index or name substring (default $TVRAY_DEVICE, a GPU, device 0)");
  if (!developer_flags) return;
  const char* group = "Developer (docs/tuning.md)";
  cmd->add_option("--sample-batch", sample_batch,
                  "Samples the compositing loop reads at once: N, or N,M for naive and skipping (default per device)")
      ->group(group);
  cmd->add_option("--work-group", work_group, "Render work-group shape WxH in pixels (default 32x4 CPU, 16x8 GPU)")
      ->group(group);
  cmd->add_option("--band-pixels", developer.band_pixels,
                  "Pixels per render launch of a frame in row bands, between which Ctrl-C is honoured (default: "
                  "16384 first, then about 100 ms a band, CPU; 4096x4096 first, GPU)")
      ->check(CLI::PositiveNumber)
      ->group(group);
  cmd->add_option("--kd-group-nodes", developer.kd_group_nodes,
                  "kd-tree summed build: a work-group per node at depths with at most N live nodes (default 4096 "
                  "GPU, 0 CPU)")
      ->group(group);
  cmd->add_option("--build-options", developer.build_options, "Extra OpenCL compiler options for every program")
      ->group(group);
  cmd->add_flag("--build-log", developer.build_log, "Print build logs and each kernel's private/local memory")
      ->group(group);
  cmd->add_option("--dump-binaries", developer.dump_binaries, "Write each program binary (NVIDIA: PTX) into DIR")
      ->group(group);
  cmd->add_option("--device-memory", developer.memory_limit,
                  "Believe the device has at most BYTES of global memory, none allocatable in larger pieces "
                  "(tests the device-limit errors and fallbacks)")
      ->check(CLI::PositiveNumber)
      ->group(group);
  cmd->add_option("--kernel-dir", developer.kernel_dir,
                  "Build kernels from DIR instead of the embedded copies (default $TVRAY_KERNEL_DIR)")
      ->group(group);
}

DeveloperOptions DeviceOptions::developer_options() const {
  DeveloperOptions d = developer;
  if (!sample_batch.empty()) {
    int a = 0, b = 0;
    char tail = 0;
    const int n = std::sscanf(sample_batch.c_str(), "%d,%d%c", &a, &b, &tail);
    const bool one = n == 1 && std::sscanf(sample_batch.c_str(), "%d%c", &a, &tail) == 1;
    if (!(one || n == 2) || a < 1 || a > 64 || (n == 2 && (b < 1 || b > 64)))
      throw Error("--sample-batch: expected N or N,M with 1..64, got '" + sample_batch + "'");
    d.sample_batch_naive = a;
    d.sample_batch_skipping = n == 2 ? b : a;
  }
  if (!work_group.empty()) {
    int w = 0, h = 0;
    char tail = 0;
    if (std::sscanf(work_group.c_str(), "%dx%d%c", &w, &h, &tail) != 2 || w < 1 || h < 1 || w * h > 4096)
      throw Error("--work-group: expected WxH with W*H <= 4096, got '" + work_group + "'");
    d.group_w = w;
    d.group_h = h;
  }
  if (d.kernel_dir.empty())
    if (const char* dir = std::getenv("TVRAY_KERNEL_DIR")) d.kernel_dir = dir;
  return d;
}

std::string DeviceOptions::selector() const {
  if (!device.empty()) return device;
  const char* env = std::getenv("TVRAY_DEVICE");
  return env ? env : "";
}

}  // namespace tvray
