// NIfTI-1 headers and data: the input as v.nii, gzipped as v.nii.gz (so the
// streamed inflation sees meaningful headers) and as the pair p.hdr + p.img.
#include "tests/fuzz/fuzz_volume_check.hpp"

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  using namespace tvray::fuzz;
  write_file(scratch("v.nii"), data, size);
  open_and_load(scratch("v.nii"));
  write_file(scratch("v.nii.gz"), gzip(data, size));
  open_and_load(scratch("v.nii.gz"));
  write_file(scratch("p.hdr"), data, size);
  write_file(scratch("p.img"), data, size);
  open_and_load(scratch("p.hdr"));
  return 0;
}
