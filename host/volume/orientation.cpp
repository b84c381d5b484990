// Volume orientation: from a header's direction matrix to the nearest signed
// axis permutation, composed with --flip, and the reordering of a step's
// voxels from file order into array order (x, y, z along world +x, +y, +z).
// Only axis permutations and mirrors: an oblique volume is rendered along its
// nearest axes (with a note), never resampled, so voxels stay exact.
#include <algorithm>
#include <cmath>
#include <cstring>
#include <iomanip>
#include <sstream>
#include <thread>
#include <vector>

#include "host/volume/format.hpp"
#include "tvray/base/printable_text.hpp"

namespace tvray {

bool Orientation::identity() const {
  return file_axis == std::array<int, 3>{0, 1, 2} && flipped == std::array<bool, 3>{false, false, false};
}

std::string Orientation::text() const {
  static const char* const kAxis = "xyz";
  std::string s;
  if (!from_header) {
    s = "file order";
    std::string flips;
    for (int a = 0; a < 3; ++a)
      if (flipped[size_t(a)]) flips += std::string(flips.empty() ? "" : ",") + kAxis[a];
    if (!flips.empty()) s += ", flipped " + flips;
    return s;
  }
  // Array axis a runs along world axis a; one that the series' flip mirrors toward its minus end.
  static const char* const kAnatomical[3][2] = {{"R", "L"}, {"A", "P"}, {"S", "I"}};
  static const char* const kGeneric[3][2] = {{"+X", "-X"}, {"+Y", "-Y"}, {"+Z", "-Z"}};
  for (int a = 0; a < 3; ++a) {
    if (a) s += " ";
    s += kAxis[a];
    s += anatomical ? std::string("+") + kAnatomical[a][flip[size_t(a)]] : kGeneric[a][flip[size_t(a)]];
  }
  return s;
}

std::array<bool, 3> parse_flip(const std::string& text, const std::string& what) {
  std::array<bool, 3> flip{false, false, false};
  const std::vector<std::string> parts = detail::split_any(detail::trim(text), ",");
  for (const std::string& part : parts) {
    const std::string axis = detail::lower(detail::trim(part));
    const int a = axis == "x" ? 0 : axis == "y" ? 1 : axis == "z" ? 2 : -1;
    if (a < 0) detail::fail(what + ": expected array axes x, y, z separated by commas (e.g. z or x,z), got '" + text + "'");
    if (flip[size_t(a)]) detail::fail(what + ": names axis " + axis + " twice in '" + text + "'");
    flip[size_t(a)] = true;
  }
  return flip;
}

namespace detail {

namespace {

// Below this the header's axes count as exact: float32 sforms and quaternions
// are rounded near 1e-7, far below it.
constexpr double kObliqueDegrees = 0.01;

std::string degrees_text(double degrees) {
  std::ostringstream s;
  s << std::setprecision(degrees < 1 ? 2 : 3) << degrees;
  return s.str();
}

}  // namespace

HeaderOrientation nearest_axes(const DirectionMatrix& m, bool anatomical, const std::string& file,
                               const std::string& what) {
  // Unit columns, so that components are cosines to the world axes.
  DirectionMatrix u{};
  for (int c = 0; c < 3; ++c) {
    double big = 0;
    for (int r = 0; r < 3; ++r) {
      if (!std::isfinite(m[size_t(r)][size_t(c)]))
        fail(file + ": " + what + " has a non-finite entry for voxel axis " + std::to_string(c));
      big = std::max(big, std::fabs(m[size_t(r)][size_t(c)]));
    }
    if (big == 0) fail(file + ": " + what + " gives voxel axis " + std::to_string(c) + " no direction (a zero column)");
    double sum = 0;  // scaled by the largest component: no overflow or underflow
    for (int r = 0; r < 3; ++r) sum += (m[size_t(r)][size_t(c)] / big) * (m[size_t(r)][size_t(c)] / big);
    const double length = std::sqrt(sum);
    for (int r = 0; r < 3; ++r) u[size_t(r)][size_t(c)] = m[size_t(r)][size_t(c)] / big / length;
  }
  // Dependent columns (parallel or in one plane) span no volume.
  for (int a = 0; a < 3; ++a)
    for (int b = a + 1; b < 3; ++b) {
      double dot = 0;
      for (int r = 0; r < 3; ++r) dot += u[size_t(r)][size_t(a)] * u[size_t(r)][size_t(b)];
      if (std::fabs(dot) > 1 - 1e-9)
        fail(file + ": " + what + " is degenerate: voxel axes " + std::to_string(a) + " and " + std::to_string(b) +
             " run along the same direction");
    }
  const double det = u[0][0] * (u[1][1] * u[2][2] - u[2][1] * u[1][2]) -
                     u[0][1] * (u[1][0] * u[2][2] - u[2][0] * u[1][2]) +
                     u[0][2] * (u[1][0] * u[2][1] - u[2][0] * u[1][1]);
  if (!(std::fabs(det) > 1e-9)) fail(file + ": " + what + " is degenerate: its voxel axes lie in one plane");

  // The permutation (file axis -> world axis) that keeps the most of the columns.
  std::array<int, 3> perm{0, 1, 2}, best = perm;
  double best_sum = -1;
  do {
    double sum = 0;
    for (int c = 0; c < 3; ++c) sum += std::fabs(u[size_t(perm[size_t(c)])][size_t(c)]);
    if (sum > best_sum + 1e-12) {
      best_sum = sum;
      best = perm;
    }
  } while (std::next_permutation(perm.begin(), perm.end()));

  HeaderOrientation h;
  h.from_header = true;
  h.anatomical = anatomical;
  double worst = 0;  // the largest angle between a voxel axis and its world axis
  for (int c = 0; c < 3; ++c) {
    const double cosine = u[size_t(best[size_t(c)])][size_t(c)];
    h.world_axis[size_t(c)] = best[size_t(c)];
    h.negative[size_t(c)] = cosine < 0;
    worst = std::max(worst, std::acos(std::min(1.0, std::fabs(cosine))) * 180.0 / M_PI);
  }
  if (worst > kObliqueDegrees)
    h.note = printable_text(file) + ": orientation is oblique (" + degrees_text(worst) + "\u00b0 from the axes); rendered along the nearest axes";
  return h;
}

Orientation orient(const HeaderOrientation& header, const std::array<bool, 3>& flip) {
  Orientation o;
  o.from_header = header.from_header;
  o.anatomical = header.anatomical;
  o.note = header.note;
  for (int i = 0; i < 3; ++i) {
    const size_t a = size_t(header.world_axis[size_t(i)]);
    o.file_axis[a] = i;
    o.flipped[a] = header.negative[size_t(i)];
  }
  for (size_t a = 0; a < 3; ++a) o.flipped[a] = o.flipped[a] != flip[a];
  o.flip = flip;
  return o;
}

Dims oriented_dims(const Dims& f, const Orientation& o) {
  const uint32_t n[3] = {f.x, f.y, f.z};
  return Dims{n[o.file_axis[0]], n[o.file_axis[1]], n[o.file_axis[2]]};
}

std::array<double, 3> oriented_spacing(const std::array<double, 3>& s, const Orientation& o) {
  return {s[size_t(o.file_axis[0])], s[size_t(o.file_axis[1])], s[size_t(o.file_axis[2])]};
}

namespace {

template <class T>
void reorient_slices(const uint8_t* src, uint8_t* dst, const Dims& d, const int64_t step[3], int64_t start,
                     uint32_t z_begin, uint32_t z_end) {
  for (uint32_t z = z_begin; z < z_end; ++z)
    for (uint32_t y = 0; y < d.y; ++y) {
      const int64_t row = start + int64_t(z) * step[2] + int64_t(y) * step[1];
      uint8_t* out = dst + ((uint64_t(z) * d.y + y) * d.x) * sizeof(T);
      if (step[0] == 1) {
        std::memcpy(out, src + row * int64_t(sizeof(T)), size_t(d.x) * sizeof(T));
        continue;
      }
      for (uint32_t x = 0; x < d.x; ++x) {
        T v;
        std::memcpy(&v, src + (row + int64_t(x) * step[0]) * int64_t(sizeof(T)), sizeof(T));
        std::memcpy(out + uint64_t(x) * sizeof(T), &v, sizeof(T));
      }
    }
}

}  // namespace

void reorient(const uint8_t* src, uint8_t* dst, const Dims& file_dims, const Orientation& o, size_t voxel_bytes,
              int threads) {
  const Dims d = oriented_dims(file_dims, o);
  // Voxel strides of the file's axes; array axis a walks file axis file_axis[a],
  // backwards from its far end where flipped.
  const int64_t file_stride[3] = {1, int64_t(file_dims.x), int64_t(file_dims.x) * int64_t(file_dims.y)};
  const uint32_t n[3] = {d.x, d.y, d.z};
  int64_t step[3], start = 0;
  for (int a = 0; a < 3; ++a) {
    const int64_t s = file_stride[o.file_axis[size_t(a)]];
    step[a] = o.flipped[size_t(a)] ? -s : s;
    if (o.flipped[size_t(a)]) start += int64_t(n[a] - 1) * s;
  }
  const auto run = [&](uint32_t z0, uint32_t z1) {
    switch (voxel_bytes) {
      case 1: reorient_slices<uint8_t>(src, dst, d, step, start, z0, z1); break;
      case 2: reorient_slices<uint16_t>(src, dst, d, step, start, z0, z1); break;
      default: reorient_slices<uint32_t>(src, dst, d, step, start, z0, z1); break;
    }
  };
  const uint32_t workers = uint32_t(std::clamp<int64_t>(threads, 1, int64_t(d.z)));
  if (workers == 1) {
    run(0, d.z);
    return;
  }
  std::vector<std::thread> pool;
  pool.reserve(workers - 1);
  for (uint32_t t = 1; t < workers; ++t)
    pool.emplace_back(run, uint32_t(uint64_t(d.z) * t / workers), uint32_t(uint64_t(d.z) * (t + 1) / workers));
  run(0, uint32_t(uint64_t(d.z) / workers));
  for (std::thread& t : pool) t.join();
}

}  // namespace detail
}  // namespace tvray
