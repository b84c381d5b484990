#include "host/cli/input_warnings.hpp"

#include <cstdio>

#include "tvray/base/printable_text.hpp"

namespace tvray {

void print_input_warnings(const SidecarHints& hints, const TransferFunction& tf) {
  if (!hints.unread_keys.empty()) {
    std::string keys;
    for (const std::string& k : hints.unread_keys) keys += (keys.empty() ? "" : ", ") + k;
    std::fprintf(stderr, "tvray: warning: %s: keys tvray does not read (ignored): %s\n",
                 printable_text(hints.path).c_str(), printable_text(keys).c_str());
  }
  for (const std::string& w : tf.warnings) std::fprintf(stderr, "tvray: warning: %s\n", printable_text(w).c_str());
}

}  // namespace tvray
