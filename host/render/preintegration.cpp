// The pre-integrated transfer function's table on the host: the shared
// functions of kernels/tvray_preintegrate.h instantiated in double.
#include "tvray/render/preintegration.hpp"

#include <algorithm>
#include <thread>

#include "host/base/kernel_math.hpp"
#include "tvray/base/error.hpp"

namespace tvray {
namespace f64 {
#define TVRAY_REAL double
#include "kernels/tvray_preintegrate.h"
#undef TVRAY_REAL
}  // namespace f64

std::vector<float> preintegration_prefix(const TransferFunction& tf, double density) {
  const int n = int(tf.table.size());
  if (n < 1) throw Error("transfer function '" + tf.name + "' has an empty table");
  std::vector<float> prefix(size_t(n) * 8, 0.0f);
  double sum[4] = {0, 0, 0, 0};  // extinction, extinction x r, g, b over pieces < e
  for (int e = 0; e < n; ++e) {
    for (int c = 0; c < 4; ++c) {
      const float hi = float(sum[c]);
      prefix[8 * size_t(e) + c] = hi;
      prefix[8 * size_t(e) + 4 + c] = float(sum[c] - double(hi));
    }
    if (e + 1 == n) break;
    const f64::tvray_rgba p = f64::tvray_preint_piece(tf.table.front().data(), n, e, density);
    sum[0] += p.a;
    sum[1] += p.a * p.r;
    sum[2] += p.a * p.g;
    sum[3] += p.a * p.b;
  }
  return prefix;
}

std::vector<std::array<float, 4>> preintegrated_table(const TransferFunction& tf, double density, double exponent) {
  const int n = int(tf.table.size());
  const std::vector<float> prefix = preintegration_prefix(tf, density);
  std::vector<std::array<float, 4>> table(size_t(n) * n);
  // Rows on all cores: a 1024-entry table composites ~6.7e7 chunks.
  auto rows = [&](int first, int stride) {
    for (int i = first; i < n; i += stride)
      for (int j = 0; j < n; ++j) {
        const f64::tvray_rgba e =
            f64::tvray_preint_entry(tf.table.front().data(), prefix.data(), i, j, density, exponent);
        table[size_t(i) * n + j] = {float(e.r), float(e.g), float(e.b), float(e.a)};
      }
  };
  const int threads = int(std::max(1u, std::thread::hardware_concurrency()));
  std::vector<std::thread> pool;
  for (int t = 0; t < threads; ++t) pool.emplace_back(rows, t, threads);
  for (auto& t : pool) t.join();
  return table;
}

}  // namespace tvray
