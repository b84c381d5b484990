#pragma once
// One error type for everything a user can get wrong or the device can refuse.
// Its message is a complete one-line sentence naming the file or OpenCL call
// and the problem; main() prints it and exits non-zero.
#include <stdexcept>
#include <string>

#include "tvray/base/printable_text.hpp"

namespace tvray {

class Error : public std::runtime_error {
 public:
  // Every message passes printable_text, so a quoted header field, file name
  // or library message can never break the line or print raw bytes.
  explicit Error(const std::string& message) : std::runtime_error(printable_text(message)) {}
  explicit Error(const char* message) : std::runtime_error(printable_text(message)) {}
};

}  // namespace tvray
