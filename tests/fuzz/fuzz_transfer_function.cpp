// ParaView transfer-function JSON: every accepted table is full-sized, each
// entry finite in [0, 1], and max_alpha over the whole range is its largest
// alpha; data positions span a finite range; each warning is one line.
#include <cmath>

#include "tests/fuzz/fuzz_util.hpp"
#include "tvray/base/transfer_function.hpp"

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  using namespace tvray::fuzz;
  const std::string text(reinterpret_cast<const char*>(data), size);
  expect_clean([&] {
    const tvray::TransferFunction tf = tvray::TransferFunction::from_paraview_json_text(text, "fuzz");
    if (tf.table.size() != size_t(tvray::TransferFunction::kTableSize)) broken("table size");
    float top = 0;
    for (const auto& e : tf.table)
      for (float c : e) {
        if (!(c >= 0 && c <= 1)) broken("entry outside [0, 1]");
        top = std::max(top, e[3]);
      }
    if (tf.max_alpha(0, 1) != top) broken("max_alpha(0, 1) is not the largest alpha");
    if (tf.positions && !(std::isfinite(tf.positions->lo) && std::isfinite(tf.positions->hi) &&
                          tf.positions->lo < tf.positions->hi))
      broken("positions not a finite range");
    for (const std::string& w : tf.warnings)
      if (w.find('\n') != std::string::npos || w.find('\r') != std::string::npos) broken("warning of several lines");
    const tvray::Material& m = tf.material;
    for (double k : {m.ambient, m.diffuse, m.specular, m.specular_power})
      if (!std::isfinite(k) || k < 0) broken("material coefficient negative or not finite");
  });
  return 0;
}
