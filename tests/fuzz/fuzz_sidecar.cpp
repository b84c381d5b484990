// The JSON sidecar: the input as v.json beside a 64-byte v.raw (4x4x4 uint8,
// 2x2x2 float32 x 2 steps, ... fit it), opened through the raw file and as
// the volume itself.
#include "tests/fuzz/fuzz_volume_check.hpp"

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  using namespace tvray::fuzz;
  static const bool raw_written = [] {
    std::vector<uint8_t> raw(64);
    for (size_t i = 0; i < raw.size(); ++i) raw[i] = uint8_t(i * 37);
    write_file(scratch("v.raw"), raw);
    return true;
  }();
  (void)raw_written;
  write_file(scratch("v.json"), data, size);
  open_and_load(scratch("v.raw"));
  open_and_load(scratch("v.json"));
  return 0;
}
