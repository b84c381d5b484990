// The helpers host/volume/format.hpp declares for the volume formats.
#include "host/volume/format.hpp"

#include <cctype>
#include <cerrno>
#include <filesystem>
#include <sstream>

#include "tvray/base/error.hpp"

namespace tvray::detail {
namespace fs = std::filesystem;

[[noreturn]] void fail(const std::string& message) { throw Error(message); }

std::string lower(std::string s) {
  for (char& c : s) c = char(std::tolower(static_cast<unsigned char>(c)));
  return s;
}

std::string trim(const std::string& s) {
  size_t b = 0, e = s.size();
  while (b < e && std::isspace(static_cast<unsigned char>(s[b]))) ++b;
  while (e > b && std::isspace(static_cast<unsigned char>(s[e - 1]))) --e;
  return s.substr(b, e - b);
}

std::vector<std::string> split_ws(const std::string& s) {
  std::vector<std::string> out;
  std::istringstream in(s);
  std::string tok;
  while (in >> tok) out.push_back(tok);
  return out;
}

std::vector<std::string> split_any(const std::string& s, const std::string& seps) {
  std::vector<std::string> out(1);
  for (char c : s) {
    if (seps.find(c) != std::string::npos)
      out.emplace_back();
    else
      out.back() += c;
  }
  return out;
}

bool parse_u64(const std::string& s, uint64_t& out) {
  if (s.empty() || s.size() > 20) return false;
  uint64_t v = 0;
  for (char c : s) {
    if (c < '0' || c > '9') return false;
    uint64_t d = uint64_t(c - '0');
    if (v > (UINT64_MAX - d) / 10) return false;
    v = v * 10 + d;
  }
  out = v;
  return true;
}

bool parse_i64(const std::string& s, int64_t& out) {
  std::string t = trim(s);
  bool neg = !t.empty() && t[0] == '-';
  uint64_t v = 0;
  if (!parse_u64(neg ? t.substr(1) : t, v) || v > uint64_t(INT64_MAX)) return false;
  out = neg ? -int64_t(v) : int64_t(v);
  return true;
}

bool parse_double(const std::string& s, double& out) {
  std::string t = trim(s);
  if (t.empty()) return false;
  char* end = nullptr;
  errno = 0;
  out = std::strtod(t.c_str(), &end);
  return end == t.c_str() + t.size();
}

uint64_t checked_mul(uint64_t a, uint64_t b, const std::string& context) {
  if (a != 0 && b > UINT64_MAX / a) fail(context + ": data size overflows 64 bits");
  return a * b;
}

// Dims::count() itself can overflow for three huge uint32 values, so check in steps.
void check_dims(const Dims& d, const std::string& context) {
  if (d.x == 0 || d.y == 0 || d.z == 0) fail(context + ": dims " + to_string(d) + " have a zero dimension");
  uint64_t xy = uint64_t(d.x) * d.y;
  if (xy > kMaxVoxels || d.z > kMaxVoxels / xy)
    fail(context + ": dims " + to_string(d) + " exceed the limit of 2^40 voxels");
}

std::string describe(const Dims& d, VoxelType t, uint64_t steps) {
  std::string s = to_string(d) + " " + voxel_type_name(t);
  if (steps != 1) s += " x " + std::to_string(steps) + " steps";
  return s;
}

bool is_regular_file(const std::string& path) {
  std::error_code ec;
  return fs::is_regular_file(path, ec);
}

uint64_t file_size_of(const std::string& path) {
  std::error_code ec;
  if (!fs::exists(path, ec)) fail(path + ": file not found");
  if (!fs::is_regular_file(path, ec)) fail(path + ": not a regular file");
  uint64_t size = fs::file_size(path, ec);
  if (ec) fail(path + ": cannot read its size (" + ec.message() + ")");
  return size;
}

FilePtr open_read(const std::string& path) {
  FilePtr f(std::fopen(path.c_str(), "rb"));
  if (!f) fail(path + ": cannot open (" + std::strerror(errno) + ")");
  return f;
}

void seek(std::FILE* f, uint64_t offset, const std::string& path) {
  if (offset > uint64_t(std::numeric_limits<off_t>::max()) || fseeko(f, off_t(offset), SEEK_SET) != 0)
    fail(path + ": cannot seek to byte " + std::to_string(offset));
}

void byte_swap(uint8_t* p, uint64_t count, size_t size) {
  if (size == 2) {
    for (uint64_t i = 0; i < count; ++i, p += 2) std::swap(p[0], p[1]);
  } else if (size == 4) {
    for (uint64_t i = 0; i < count; ++i, p += 4) {
      std::swap(p[0], p[3]);
      std::swap(p[1], p[2]);
    }
  }
}

uint64_t fix_voxels(uint8_t* p, uint64_t count, VoxelType type, bool swap) {
  if (swap) byte_swap(p, count, voxel_size(type));
  if (type != VoxelType::Float32) return 0;
  // Counting first, without a store, lets the compiler vectorise the pass
  // every step takes; the rare step with non-finite voxels takes a second.
  uint64_t bad = 0;
  for (uint64_t i = 0; i < count; ++i) {
    uint32_t bits;
    std::memcpy(&bits, p + 4 * i, 4);
    bad += (bits & 0x7f800000u) == 0x7f800000u;
  }
  if (bad == 0) return 0;
  for (uint64_t i = 0; i < count; ++i) {
    uint32_t bits;
    std::memcpy(&bits, p + 4 * i, 4);
    if ((bits & 0x7f800000u) == 0x7f800000u) {
      const uint32_t qnan = 0x7fc00000u;
      std::memcpy(p + 4 * i, &qnan, 4);
    }
  }
  return bad;
}

}  // namespace tvray::detail
