// NRRD headers, attached and detached, raw and gzip. The input is the .nrrd
// file; the bytes after its first blank line are also written as data.raw and,
// gzipped, as data.raw.gz, so a detached header naming either finds its data.
#include <cstring>

#include "tests/fuzz/fuzz_volume_check.hpp"

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  using namespace tvray::fuzz;
  const uint8_t* body = data + size;
  for (size_t i = 0; i + 1 < size; ++i)
    if (data[i] == '\n' && data[i + 1] == '\n') {
      body = data + i + 2;
      break;
    }
  const size_t body_size = size_t(data + size - body);
  // Only when named: writing and gzipping them for every input halves the speed.
  const std::string text(reinterpret_cast<const char*>(data), size);
  if (text.find("data.raw") != std::string::npos) write_file(scratch("data.raw"), body, body_size);
  if (text.find("data.raw.gz") != std::string::npos) write_file(scratch("data.raw.gz"), gzip(body, body_size));
  write_file(scratch("v.nrrd"), data, size);
  open_and_load(scratch("v.nrrd"));
  return 0;
}
