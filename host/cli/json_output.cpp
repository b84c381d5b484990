#include "host/cli/json_output.hpp"

#include <cstdio>
#include <fstream>

#include "tvray/base/error.hpp"

namespace tvray {

void write_json_atomically(const nlohmann::json& doc, const std::string& path) {
  const std::string tmp = path + ".tmp";
  bool ok = false;
  {
    std::ofstream out(tmp);
    ok = static_cast<bool>(out << doc.dump(2) << "\n");
  }
  if (!ok || std::rename(tmp.c_str(), path.c_str()) != 0) {
    std::remove(tmp.c_str());
    throw Error(path + ": cannot write the benchmark JSON");
  }
}

}  // namespace tvray
