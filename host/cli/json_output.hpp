#pragma once
// JSON documents the commands write (--json of bench and quality).
#include <nlohmann/json.hpp>

#include <string>

namespace tvray {

// Writes PATH.tmp and renames it; removes the temporary and throws naming
// the file on failure, so no half-written JSON is left.
void write_json_atomically(const nlohmann::json& doc, const std::string& path);

}  // namespace tvray
