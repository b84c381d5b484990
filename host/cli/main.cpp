// tvray: command-line batch rendering of volume time series. main() only
// parses and dispatches: each subcommand is one file of host/cli
// (command.hpp says how one is written).
#include <CLI/CLI.hpp>

#include <cstdio>
#include <exception>
#include <memory>
#include <string>
#include <vector>

#include "host/cli/command.hpp"
#include "host/cli/options/flag_names.hpp"
#include "host/cli/run_clock.hpp"
#include "host/ranks/rank_group.hpp"
#include "tvray/base/printable_text.hpp"

int main(int argc, char** argv) {
  using namespace tvray;
  run_start();
  CLI::App app{"tvray: GPU/CPU volume ray casting of time series through OpenCL"};
  app.require_subcommand(1);
  app.footer("Run 'tvray COMMAND --help' for a worked example of each command.");
  const std::vector<std::string> args(argv + 1, argv + argc);
  std::vector<std::unique_ptr<Command>> commands;
  commands.push_back(make_render_command(app, args));
  commands.push_back(make_devices_command(app));
  commands.push_back(make_info_command(app));
  commands.push_back(make_tf_command(app));
  commands.push_back(make_generate_command(app));
  commands.push_back(make_bench_command(app));
  commands.push_back(make_quality_command(app));
  try {
    app.parse(argc, argv);
  } catch (const CLI::ParseError& e) {
    if (e.get_exit_code() == 0) return app.exit(e);  // --help
    // One line, like every other error (CLI11's own adds a second).
    std::fprintf(stderr, "tvray: error: %s (see --help)\n", printable_text(e.what()).c_str());
    return e.get_exit_code();
  }
  try {
    for (const auto& command : commands)
      if (command->parsed()) return command->run();
  } catch (const std::exception& e) {
    // tvray::Error is escaped already; others (filesystem, JSON) may quote raw
    // paths. The core names settings in its own terms; the user typed flags.
    const std::string message = printable_text(with_flag_names(e.what()));
    if (RankGroup::world().distributed()) {
      // A rank that returned would leave rank 0 waiting for it: end the job.
      std::fprintf(stderr, "tvray: rank %d: error: %s\n", RankGroup::world().rank(), message.c_str());
      RankGroup::world().abort(1);
    }
    std::fprintf(stderr, "tvray: error: %s\n", message.c_str());
    return 1;
  }
  return 1;
}
