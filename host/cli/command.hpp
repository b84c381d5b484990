#pragma once
// The one way to write a `tvray` subcommand: a Command adds its options to
// its own CLI11 subcommand when it is made and, when that subcommand was the
// one parsed, runs with the values parsed. Each subcommand is one file of
// host/cli (render_command.cpp, bench_command.cpp, ...); main.cpp only
// dispatches. run() throws tvray::Error for a bad input (main prints it as
// one line) and returns the exit status.
#include <CLI/CLI.hpp>

#include <memory>
#include <string>
#include <vector>

namespace tvray {

class Command {
 public:
  virtual ~Command() = default;
  bool parsed() const { return app_->parsed(); }
  virtual int run() = 0;

 protected:
  explicit Command(CLI::App* app) : app_(app) {}
  CLI::App* app_;  // owned by the parent parser
};

// `args`: the whole command line less the program name (render --ranks passes it on).
std::unique_ptr<Command> make_render_command(CLI::App& app, const std::vector<std::string>& args);
std::unique_ptr<Command> make_devices_command(CLI::App& app);
std::unique_ptr<Command> make_info_command(CLI::App& app);
std::unique_ptr<Command> make_tf_command(CLI::App& app);
std::unique_ptr<Command> make_generate_command(CLI::App& app);
std::unique_ptr<Command> make_bench_command(CLI::App& app);
std::unique_ptr<Command> make_quality_command(CLI::App& app);

}  // namespace tvray
