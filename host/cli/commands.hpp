#pragma once
// Sub-commands that live in their own files.
#include <CLI/CLI.hpp>

#include <cstdint>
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
  std::string time_, name_, dims_, out_, device_;
  int steps_ = 0;  // 0: the data set's default
  uint32_t seed_ = 1;
  bool list_ = false;
};

}  // namespace tvray
