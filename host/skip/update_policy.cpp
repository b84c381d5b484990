#include "tvray/skip/update_policy.hpp"

#include "tvray/base/error.hpp"

namespace tvray {

std::string UpdatePolicy::name() const {
  switch (mode) {
    case UpdateMode::Rebuild: return "rebuild";
    case UpdateMode::Adapt: return "adapt";
    case UpdateMode::Local: return "local";
    case UpdateMode::Safe: return "safe";
    case UpdateMode::Auto: return "auto";
    case UpdateMode::Window: return "window:" + std::to_string(window);
  }
  return "rebuild";
}

UpdatePolicy parse_update(const std::string& name, const std::string& what) {
  UpdatePolicy p;
  if (name == "rebuild") p.mode = UpdateMode::Rebuild;
  else if (name == "adapt") p.mode = UpdateMode::Adapt;
  else if (name == "local") p.mode = UpdateMode::Local;
  else if (name == "safe") p.mode = UpdateMode::Safe;
  else if (name == "auto") p.mode = UpdateMode::Auto;
  else if (name.rfind("window:", 0) == 0) {
    const std::string k = name.substr(7);
    size_t used = 0;
    int v = 0;
    try {
      v = std::stoi(k, &used);
    } catch (const std::exception&) {
      used = 0;
    }
    if (k.empty() || used != k.size() || v < 1 || v > 4096)
      throw Error(what + " " + name + ": the window must be a step count 1 .. 4096 (window:4)");
    p.mode = UpdateMode::Window;
    p.window = v;
  } else {
    throw Error(what + " " + name + ": unknown mode (rebuild, adapt, local, safe, auto, window:K)");
  }
  return p;
}

}  // namespace tvray
