#pragma once
// One error type for everything a user can get wrong or the device can refuse.
// Its message is a complete one-line sentence naming the file or OpenCL call
// and the problem; main() prints it and exits non-zero.
#include <stdexcept>
#include <string>

namespace tvray {

class Error : public std::runtime_error {
 public:
  using std::runtime_error::runtime_error;
};

}  // namespace tvray
