#include "host/cli/options/flag_names.hpp"

#include <utility>

namespace tvray {

namespace {

// Library name at the start of a core error -> the CLI's flag.
const std::pair<const char*, const char*> kFlagNames[] = {
    {"update policy ", "--update "},
    {"image size ", "--size "},
    {"kd-tree max depth ", "--max-depth "},
    {"traversal ", "--traversal "},
    {"image sampler: ", "--sampler image: "},
    {"adaptive tolerance: ", "--adaptive-tolerance: "},
    {"pre-integration does not combine with adaptive sampling", "--preintegrated does not combine with --adaptive"},
    {"quality configurations: ", "--configs: "},
    {"quality auto: ", "--quality auto: "},
};

}  // namespace

std::string with_flag_names(const std::string& message) {
  for (const auto& [library, flag] : kFlagNames) {
    const std::string name = library;
    if (message.rfind(name, 0) == 0) return flag + message.substr(name.size());
  }
  return message;
}

}  // namespace tvray
