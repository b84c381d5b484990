// Open SciVis file names (NAME_XxYxZ[xT]_TYPE.raw): the input is the path.
#include <climits>

#include "host/volume/format.hpp"
#include "tests/fuzz/fuzz_util.hpp"

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  using namespace tvray::fuzz;
  const std::string path(reinterpret_cast<const char*>(data), size);
  expect_clean([&] {
    const tvray::detail::NameInfo info = tvray::detail::parse_scivis_name(path);
    if (!info.matched) return;
    if (info.x > UINT32_MAX || info.y > UINT32_MAX || info.z > UINT32_MAX) broken("dims beyond uint32");
    if (info.t < 1 || info.t > uint64_t(INT_MAX)) broken("time steps out of range");
    if (info.type.empty()) broken("matched without a type");
    tvray::parse_voxel_type(info.type, path);
  });
  return 0;
}
