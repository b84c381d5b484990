// `tvray devices`: the OpenCL platforms and devices, one line each.
#include <cstdio>

#include "host/cli/command.hpp"
#include "tvray/device/opencl.hpp"

namespace tvray {
namespace {

class DevicesCommand : public Command {
 public:
  explicit DevicesCommand(CLI::App& app) : Command(app.add_subcommand("devices", "List OpenCL platforms and devices")) {
    app_->footer(
        "Example:\n  tvray devices\n  tvray render ... --device pthread   # or TVRAY_DEVICE=pthread: choose a device by name");
  }

  int run() override {
    for (const auto& d : list_devices()) {
      std::printf("%d: %s / %s [%s] %s, %u compute units, %.0f MiB global, %.0f MiB max alloc, images %s\n", d.index,
                  d.platform.c_str(), d.name.c_str(), d.type.c_str(), d.version.c_str(), d.compute_units,
                  d.global_mem / 1048576.0, d.max_alloc / 1048576.0, d.image_support ? "yes" : "no");
    }
    return 0;
  }
};

}  // namespace

std::unique_ptr<Command> make_devices_command(CLI::App& app) { return std::make_unique<DevicesCommand>(app); }

}  // namespace tvray
