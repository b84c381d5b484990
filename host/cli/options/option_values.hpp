#pragma once
// The option values the command line parses itself (CLI11 only splits the
// words): comma lists and image sizes. Kept apart from CLI11 so the fuzz
// target of tests/fuzz/ can call them alone.
#include <string>
#include <utility>
#include <vector>

namespace tvray {

// "a,b,,c" -> {"a", "b", "c"}: the comma lists of the command line.
std::vector<std::string> split_list(const std::string& text);
// "WxH" with W and H in 1..16384, digits only; throws tvray::Error naming `option`.
std::pair<int, int> parse_image_size(const std::string& text, const std::string& option);
// --sizes "512x512,1024x768": each as parse_image_size, at least one; throws tvray::Error.
std::vector<std::pair<int, int>> parse_sizes(const std::string& list);

}  // namespace tvray
