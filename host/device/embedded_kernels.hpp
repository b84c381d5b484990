#pragma once
// The kernels/*.cl sources with their shared headers inlined, generated at
// build time by cmake/embed_kernels.cpp.
#include <string>
#include <vector>

namespace tvray {

struct EmbeddedKernel {
  std::string name;    // file name under kernels/, e.g. "render_naive.cl"
  std::string source;  // preprocessed: local includes inlined, #line markers kept
};
const std::vector<EmbeddedKernel>& embedded_kernels();

}  // namespace tvray
