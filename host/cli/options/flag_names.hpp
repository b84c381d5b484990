#pragma once
// The core's errors name what is wrong in the library's terms ("update
// policy adapt: ..."); the CLI says it in its own flags. One table of the
// library's names for the settings the CLI fills from a flag.
#include <string>

namespace tvray {

// `message` with a leading library name of a
// setting the CLI fills from a flag replaced by that flag: "update policy
// adapt: ..." -> "--update adapt: ...". Other messages are returned as they are.
std::string with_flag_names(const std::string& message);

}  // namespace tvray
