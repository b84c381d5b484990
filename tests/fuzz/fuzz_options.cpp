// The option values parsed outside CLI11: --time, --size, --sizes, --dims and
// --type. Accepted values must be what the options promise.
#include <climits>

#include "host/cli/options/option_values.hpp"
#include "tests/fuzz/fuzz_util.hpp"
#include "tvray/volume/volume.hpp"

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  using namespace tvray::fuzz;
  const std::string text(reinterpret_cast<const char*>(data), size);
  const auto side_ok = [](std::pair<int, int> s) {
    return s.first >= 1 && s.first <= 16384 && s.second >= 1 && s.second <= 16384;
  };
  expect_clean([&] {
    const std::array<int, 3> t = tvray::parse_time_range(text);
    if (t[0] < 0 || t[1] < t[0] || t[2] < 1) broken("--time range accepted out of order");
  });
  expect_clean([&] {
    if (!side_ok(tvray::parse_image_size(text, "--size"))) broken("--size out of range");
  });
  expect_clean([&] {
    const auto sizes = tvray::parse_sizes(text);
    if (sizes.empty()) broken("--sizes empty");
    for (const auto& s : sizes)
      if (!side_ok(s)) broken("--sizes out of range");
  });
  expect_clean([&] {
    const tvray::Dims d = tvray::parse_dims(text, "--dims");
    if (d.x == 0 || d.y == 0 || d.z == 0 || d.count() > (uint64_t(1) << 40)) broken("--dims out of range");
  });
  expect_clean([&] { tvray::parse_voxel_type(text, "--type"); });
  return 0;
}
