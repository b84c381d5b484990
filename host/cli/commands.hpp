#pragma once
// Sub-commands that live in their own files.
#include <CLI/CLI.hpp>

#include <string>

namespace tvray {

// `tvray generate NAME ...`: writes generated data sets (raw + JSON sidecar).
class GenerateCommand {
 public:
  explicit GenerateCommand(CLI::App& app);
  bool parsed() const { return cmd_->parsed(); }
  int run();

 private:
  CLI::App* cmd_;
  std::string name_, dims_ = "96,96,96", out_;
  int steps_ = 8;
  uint32_t seed_ = 1;
};

}  // namespace tvray
