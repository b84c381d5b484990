// Volume file I/O: raw files (--dims/--type, Open SciVis names, JSON sidecar),
// NRRD (attached/detached, raw/gzip), NIfTI-1 (.nii, .nii.gz, .hdr/.img), time
// series, range scans and the raw + sidecar writer. Every user-facing failure
// is a one-line tvray::Error that names the file and the problem.
#include "tvray/volume.hpp"

#include <zlib.h>

#include <algorithm>
#include <cerrno>
#include <climits>
#include <cmath>
#include <cstdio>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <limits>
#include <map>
#include <memory>
#include <nlohmann/json.hpp>
#include <regex>
#include <sstream>
#include <type_traits>

#include "tvray/error.hpp"

namespace tvray {
namespace fs = std::filesystem;

namespace {

constexpr uint64_t kMaxVoxels = uint64_t(1) << 40;

#if defined(__BYTE_ORDER__) && __BYTE_ORDER__ == __ORDER_BIG_ENDIAN__
constexpr bool kHostBigEndian = true;
#else
constexpr bool kHostBigEndian = false;
#endif

[[noreturn]] void fail(const std::string& message) { throw Error(message); }

// Messages must stay on one line even when they quote zlib, JSON or file text.
std::string one_line(std::string s) {
  for (char& c : s)
    if (c == '\n' || c == '\r') c = ' ';
  return s;
}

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

// Digits only: no sign, no spaces, no overflow.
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

std::string time_text(const std::array<int, 3>& t) {
  std::string s = std::to_string(t[0]) + ":" + std::to_string(t[1]);
  if (t[2] != 1) s += ":" + std::to_string(t[2]);
  return s;
}

void check_time(const std::array<int, 3>& t) {
  if (t[0] < 0 || t[1] < t[0] || t[2] < 1)
    fail("--time " + time_text(t) + ": need 0 <= FIRST <= LAST and STRIDE >= 1");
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

struct FileCloser {
  void operator()(std::FILE* f) const {
    if (f) std::fclose(f);
  }
};
using FilePtr = std::unique_ptr<std::FILE, FileCloser>;

FilePtr open_read(const std::string& path) {
  FilePtr f(std::fopen(path.c_str(), "rb"));
  if (!f) fail(path + ": cannot open (" + std::strerror(errno) + ")");
  return f;
}

void seek(std::FILE* f, uint64_t offset, const std::string& path) {
  if (offset > uint64_t(std::numeric_limits<off_t>::max()) || fseeko(f, off_t(offset), SEEK_SET) != 0)
    fail(path + ": cannot seek to byte " + std::to_string(offset));
}

// ---- voxel processing -------------------------------------------------------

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

// Swaps to host order and turns every non-finite float into a quiet NaN, so
// the renderer needs a single test; returns how many were non-finite.
uint64_t fix_voxels(uint8_t* p, uint64_t count, VoxelType type, bool swap) {
  if (swap) byte_swap(p, count, voxel_size(type));
  if (type != VoxelType::Float32) return 0;
  uint64_t bad = 0;
  for (uint64_t i = 0; i < count; ++i) {
    uint32_t bits;
    std::memcpy(&bits, p + 4 * i, 4);
    if ((bits & 0x7f800000u) == 0x7f800000u) {
      const uint32_t qnan = 0x7fc00000u;
      std::memcpy(p + 4 * i, &qnan, 4);
      ++bad;
    }
  }
  return bad;
}

struct RangeAcc {
  double lo = std::numeric_limits<double>::infinity();
  double hi = -std::numeric_limits<double>::infinity();

  template <class T>
  void add_typed(const uint8_t* p, uint64_t count) {
    if (count == 0) return;
    if constexpr (std::is_floating_point_v<T>) {
      for (uint64_t i = 0; i < count; ++i) {
        T v;
        std::memcpy(&v, p + i * sizeof(T), sizeof(T));
        if (!std::isfinite(v)) continue;
        lo = std::min(lo, double(v));
        hi = std::max(hi, double(v));
      }
    } else {
      T mn = std::numeric_limits<T>::max(), mx = std::numeric_limits<T>::lowest();
      for (uint64_t i = 0; i < count; ++i) {
        T v;
        std::memcpy(&v, p + i * sizeof(T), sizeof(T));
        mn = std::min(mn, v);
        mx = std::max(mx, v);
      }
      lo = std::min(lo, double(mn));
      hi = std::max(hi, double(mx));
    }
  }
  void add(const uint8_t* p, uint64_t count, VoxelType type) {
    switch (type) {
      case VoxelType::UInt8: add_typed<uint8_t>(p, count); break;
      case VoxelType::UInt16: add_typed<uint16_t>(p, count); break;
      case VoxelType::Int16: add_typed<int16_t>(p, count); break;
      case VoxelType::Float32: add_typed<float>(p, count); break;
    }
  }
  ValueRange result() const {
    if (lo > hi) return {0, 0};  // no finite voxel at all
    return {lo, hi};
  }
};

// Delivers one step's voxel bytes in order, from a raw file or an inflated
// gzip stream, so load() and scan_range() share the reading and its errors.
class StepReader {
 public:
  StepReader(const VolumeSeries::Step& step, uint64_t step_bytes)
      : step_(step), total_(step_bytes), file_(open_read(step.file)) {
    seek(file_.get(), step.offset, step.file);
    if (step.gzip) {
      zs_ = z_stream{};
      if (inflateInit2(&zs_, 15 + 32) != Z_OK) fail(step.file + ": cannot initialise zlib");
      zlib_ready_ = true;
      in_.resize(1 << 18);
      std::vector<uint8_t> junk(1 << 16);
      for (uint64_t left = step.gzip_skip; left > 0;) {
        size_t n = size_t(std::min<uint64_t>(left, junk.size()));
        inflate_into(junk.data(), n);
        left -= n;
      }
    }
  }
  ~StepReader() {
    if (zlib_ready_) inflateEnd(&zs_);
  }
  StepReader(const StepReader&) = delete;
  StepReader& operator=(const StepReader&) = delete;

  void read(uint8_t* dst, size_t n) {
    if (step_.gzip) {
      inflate_into(dst, n);
    } else {
      size_t got = std::fread(dst, 1, n, file_.get());
      if (got < n)
        fail(step_.file + ": ends early: a step of " + std::to_string(total_) + " bytes at byte " +
             std::to_string(step_.offset) + " has only " + std::to_string(done_ + got) +
             " (was the file changed after opening?)");
    }
    done_ += n;
  }

  // After the last wanted byte: if the gzip stream ends here, let zlib check its
  // trailer, so a corrupt or cut stream is not silently accepted.
  void finish() {
    if (!step_.gzip) return;
    uint8_t extra[256];
    for (;;) {
      if (stream_end_) return;
      if (zs_.avail_in == 0 && !eof_) {
        size_t got = std::fread(in_.data(), 1, in_.size(), file_.get());
        if (got == 0) eof_ = true;
        zs_.next_in = in_.data();
        zs_.avail_in = uInt(got);
      }
      zs_.next_out = extra;
      zs_.avail_out = sizeof extra;
      int rc = inflate(&zs_, Z_NO_FLUSH);
      if (rc == Z_STREAM_END || zs_.avail_out < sizeof extra) return;  // checked, or more data follows (later steps)
      if (rc == Z_BUF_ERROR || rc == Z_OK) {
        if (eof_ && zs_.avail_in == 0)
          fail(step_.file + ": truncated gzip stream: its end and checksum are missing");
        continue;
      }
      fail(step_.file + ": corrupt gzip stream (" + (zs_.msg ? std::string(zs_.msg) : "zlib error " + std::to_string(rc)) + ")");
    }
  }

 private:
  void inflate_into(uint8_t* dst, size_t n) {
    size_t produced = 0;
    while (produced < n) {
      if (zs_.avail_in == 0 && !eof_) {
        size_t got = std::fread(in_.data(), 1, in_.size(), file_.get());
        if (got == 0) {
          if (std::ferror(file_.get())) fail(step_.file + ": read error (" + std::strerror(errno) + ")");
          eof_ = true;
        }
        zs_.next_in = in_.data();
        zs_.avail_in = uInt(got);
      }
      if (stream_end_) {
        // Concatenated gzip members are legal; anything else after the end is short data.
        if (zs_.avail_in == 0) {
          if (eof_) truncated();
          continue;
        }
        inflateReset(&zs_);
        stream_end_ = false;
      }
      size_t want = std::min<size_t>(n - produced, size_t(1) << 30);
      zs_.next_out = dst + produced;
      zs_.avail_out = uInt(want);
      int rc = inflate(&zs_, Z_NO_FLUSH);
      size_t made = want - zs_.avail_out;
      produced += made;
      inflated_ += made;
      if (rc == Z_STREAM_END) {
        stream_end_ = true;
      } else if (rc == Z_BUF_ERROR || (rc == Z_OK && made == 0 && zs_.avail_in == 0)) {
        if (eof_ && zs_.avail_in == 0) truncated();
      } else if (rc != Z_OK) {
        fail(step_.file + ": corrupt gzip stream (" + (zs_.msg ? std::string(zs_.msg) : "zlib error " + std::to_string(rc)) +
             ")");
      }
    }
  }
  [[noreturn]] void truncated() {
    fail(step_.file + ": truncated gzip stream: it inflates to only " + std::to_string(inflated_) + " bytes but " +
         std::to_string(step_.gzip_skip + total_) + " are needed");
  }

  const VolumeSeries::Step& step_;
  uint64_t total_ = 0, done_ = 0, inflated_ = 0;
  FilePtr file_;
  z_stream zs_{};
  bool zlib_ready_ = false, eof_ = false, stream_end_ = false;
  std::vector<uint8_t> in_;
};

// ---- file descriptions --------------------------------------------------------

// Where one file's voxels are and what they are; a series is built from these.
struct FileLayout {
  Dims dims;
  VoxelType type = VoxelType::UInt8;
  std::array<double, 3> spacing{1, 1, 1};
  uint64_t steps = 1;
  std::string data_file;
  uint64_t offset = 0;
  bool gzip = false;
  uint64_t gzip_skip = 0;
  bool big_endian = false;
  // Set when the file's voxels are not `type` (NIfTI with scl_slope/scl_inter:
  // stored as this, delivered as float32); steps are this far apart.
  std::optional<VoxelType> stored;
};

std::string sidecar_path_for(const std::string& raw_path) {
  return fs::path(raw_path).replace_extension(".json").string();
}

struct Sidecar {
  std::string path;
  std::optional<Dims> dims;
  std::optional<VoxelType> type;
  std::optional<std::array<double, 3>> spacing;
  std::optional<uint64_t> steps;
  std::optional<uint64_t> bytes;
  bool big_endian = false;
  std::string file;  // the "file" key: the raw file it describes
};

bool json_positive_int(const nlohmann::json& j, uint64_t& out) {
  if (j.is_number_unsigned()) {
    out = j.get<uint64_t>();
    return out > 0;
  }
  if (j.is_number_integer()) {
    int64_t v = j.get<int64_t>();
    out = uint64_t(v);
    return v > 0;
  }
  return false;
}

Sidecar read_sidecar(const std::string& path) {
  Sidecar sc;
  sc.path = path;
  std::ifstream in(path, std::ios::binary);
  if (!in) fail(path + ": cannot open sidecar (" + std::strerror(errno) + ")");
  std::stringstream text;
  text << in.rdbuf();
  nlohmann::json j;
  try {
    j = nlohmann::json::parse(text.str());
  } catch (const nlohmann::json::exception& e) {
    fail(path + ": malformed JSON sidecar (" + one_line(e.what()) + ")");
  }
  if (!j.is_object()) fail(path + ": malformed JSON sidecar (expected an object with dims, dtype, spacing, time_steps)");

  std::optional<uint64_t> fourth;
  if (j.contains("dims")) {
    const auto& d = j["dims"];
    uint64_t v[4] = {0, 0, 0, 0};
    bool ok = d.is_array() && (d.size() == 3 || d.size() == 4);
    for (size_t i = 0; ok && i < d.size(); ++i) ok = json_positive_int(d[i], v[i]) && v[i] <= UINT32_MAX;
    if (!ok) fail(path + ": 'dims' must be an array of 3 positive integers [x, y, z]");
    sc.dims = Dims{uint32_t(v[0]), uint32_t(v[1]), uint32_t(v[2])};
    check_dims(*sc.dims, path);
    if (d.size() == 4) fourth = v[3];
  }
  const char* type_key = j.contains("dtype") ? "dtype" : (j.contains("type") ? "type" : nullptr);
  if (type_key) {
    if (!j[type_key].is_string()) fail(path + ": '" + type_key + "' must be a string such as \"uint16\"");
    sc.type = parse_voxel_type(j[type_key].get<std::string>(), path);
  }
  if (j.contains("spacing")) {
    const auto& s = j["spacing"];
    bool ok = s.is_array() && s.size() == 3;
    std::array<double, 3> sp{};
    for (size_t i = 0; ok && i < 3; ++i) {
      ok = s[i].is_number();
      if (ok) sp[i] = s[i].get<double>();
      ok = ok && std::isfinite(sp[i]) && sp[i] > 0;
    }
    if (!ok) fail(path + ": 'spacing' must be an array of 3 positive numbers");
    sc.spacing = sp;
  }
  if (j.contains("time_steps")) {
    uint64_t t = 0;
    if (!json_positive_int(j["time_steps"], t) || t > uint64_t(INT_MAX))
      fail(path + ": 'time_steps' must be a positive integer");
    sc.steps = t;
  }
  if (fourth) {
    if (sc.steps && *sc.steps != *fourth)
      fail(path + ": 'dims' has " + std::to_string(*fourth) + " time steps but 'time_steps' says " +
           std::to_string(*sc.steps));
    if (*fourth > uint64_t(INT_MAX)) fail(path + ": too many time steps in 'dims'");
    sc.steps = fourth;
  }
  const char* endian_key = j.contains("endianness") ? "endianness" : (j.contains("endian") ? "endian" : nullptr);
  if (endian_key) {
    std::string e = j[endian_key].is_string() ? lower(j[endian_key].get<std::string>()) : "";
    if (e != "little" && e != "big") fail(path + ": '" + endian_key + "' must be \"little\" or \"big\"");
    sc.big_endian = e == "big";
  }
  if (j.contains("bytes")) {
    const auto& b = j["bytes"];
    if (!b.is_number_integer() || (b.is_number_integer() && !b.is_number_unsigned() && b.get<int64_t>() < 0))
      fail(path + ": 'bytes' must be a non-negative integer");
    sc.bytes = b.get<uint64_t>();
  }
  if (j.contains("file") && j["file"].is_string()) sc.file = j["file"].get<std::string>();
  return sc;
}

// NAME_XxYxZ_TYPE or NAME_XxYxZxT_TYPE (the Open SciVis naming).
struct NameInfo {
  bool matched = false;
  uint64_t x = 0, y = 0, z = 0, t = 1;
  std::string type;
};

NameInfo parse_scivis_name(const std::string& path) {
  static const std::regex re(R"(^.*_([0-9]+)x([0-9]+)x([0-9]+)(?:x([0-9]+))?_([A-Za-z0-9]+)$)");
  NameInfo info;
  std::string stem = fs::path(path).stem().string();
  std::smatch m;
  if (!std::regex_match(stem, m, re)) return info;
  bool ok = parse_u64(m[1], info.x) && parse_u64(m[2], info.y) && parse_u64(m[3], info.z);
  if (m[4].matched) ok = ok && parse_u64(m[4], info.t);
  if (!ok || info.x > UINT32_MAX || info.y > UINT32_MAX || info.z > UINT32_MAX)
    fail(path + ": dims in the file name exceed the limit of 2^40 voxels");
  if (info.t == 0) fail(path + ": the file name gives 0 time steps");
  if (info.t > uint64_t(INT_MAX)) fail(path + ": the file name gives too many time steps");
  info.type = m[5];
  info.matched = true;
  return info;
}

FileLayout describe_raw(const std::string& path, const SeriesSpec& spec, std::string sidecar_path) {
  uint64_t size = file_size_of(path);
  if (sidecar_path.empty()) sidecar_path = sidecar_path_for(path);
  std::optional<Sidecar> sc;
  if (sidecar_path != path && is_regular_file(sidecar_path)) sc = read_sidecar(sidecar_path);
  NameInfo name = parse_scivis_name(path);

  // Precedence: explicit options, then the sidecar, then the file name.
  FileLayout L;
  L.data_file = path;
  std::string dims_from, type_from;
  if (spec.dims) {
    L.dims = *spec.dims;
    dims_from = "--dims";
  } else if (sc && sc->dims) {
    L.dims = *sc->dims;
    dims_from = sc->path;
  } else if (name.matched) {
    L.dims = Dims{uint32_t(name.x), uint32_t(name.y), uint32_t(name.z)};
    dims_from = "the file name";
  } else {
    fail(path + ": unknown dims: give --dims X,Y,Z, name the file NAME_XxYxZ_TYPE.raw or put a NAME.json sidecar beside it");
  }
  check_dims(L.dims, dims_from == "--dims" ? "--dims" : path);
  if (spec.type) {
    L.type = *spec.type;
    type_from = "--type";
  } else if (sc && sc->type) {
    L.type = *sc->type;
    type_from = sc->path;
  } else if (name.matched) {
    L.type = parse_voxel_type(name.type, path);
    type_from = "the file name";
  } else {
    fail(path + ": unknown voxel type: give --type uint8|uint16|int16|float32, name the file NAME_XxYxZ_TYPE.raw or put a "
                "NAME.json sidecar beside it");
  }
  if (sc && sc->steps)
    L.steps = *sc->steps;
  else if (name.matched)
    L.steps = name.t;
  if (spec.spacing)
    L.spacing = *spec.spacing;
  else if (sc && sc->spacing)
    L.spacing = *sc->spacing;
  L.big_endian = sc && sc->big_endian;

  if (sc && sc->bytes && *sc->bytes != size)
    fail(sc->path + ": says the data has " + std::to_string(*sc->bytes) + " bytes but " + path + " has " +
         std::to_string(size));
  uint64_t needed = checked_mul(checked_mul(L.dims.count(), voxel_size(L.type), path), L.steps, path);
  if (size != needed) {
    std::string from = "dims from " + dims_from + ", type from " + type_from;
    if (L.steps != 1) from += ", steps from " + (sc && sc->steps ? sc->path : std::string("the file name"));
    fail(path + ": file has " + std::to_string(size) + " bytes but " + describe(L.dims, L.type, L.steps) + " needs " +
         std::to_string(needed) + " (" + from + ")");
  }
  return L;
}

// A .json given as the volume: the raw file is its "file" key, else NAME.raw.
FileLayout describe_sidecar_file(const std::string& json_path, const SeriesSpec& spec) {
  file_size_of(json_path);
  Sidecar sc = read_sidecar(json_path);
  fs::path raw = sc.file.empty() ? fs::path(json_path).replace_extension(".raw")
                                 : fs::path(json_path).parent_path() / sc.file;
  if (!is_regular_file(raw.string())) fail(raw.string() + ": file not found (the data file of " + json_path + ")");
  return describe_raw(raw.string(), spec, json_path);
}

// Reads "(a,b,c) none (d,e,f)" into one entry per axis: the vector's length, or -1 for none.
std::vector<double> parse_space_directions(const std::string& value, const std::string& path) {
  std::vector<double> out;
  size_t i = 0;
  while (i < value.size()) {
    if (std::isspace(static_cast<unsigned char>(value[i]))) {
      ++i;
      continue;
    }
    if (value[i] == '(') {
      size_t close = value.find(')', i);
      if (close == std::string::npos) fail(path + ": malformed NRRD 'space directions': missing ')'");
      double sum = 0;
      for (const std::string& c : split_any(value.substr(i + 1, close - i - 1), ",")) {
        double v;
        if (!parse_double(c, v) || !std::isfinite(v))
          fail(path + ": malformed NRRD 'space directions': '" + value + "'");
        sum += v * v;
      }
      out.push_back(std::sqrt(sum));
      i = close + 1;
    } else {
      size_t end = i;
      while (end < value.size() && !std::isspace(static_cast<unsigned char>(value[end]))) ++end;
      std::string word = value.substr(i, end - i);
      if (lower(word) != "none") fail(path + ": malformed NRRD 'space directions': '" + value + "'");
      out.push_back(-1);
      i = end;
    }
  }
  return out;
}

FileLayout describe_nrrd(const std::string& path, const SeriesSpec& spec) {
  uint64_t header_file_size = file_size_of(path);
  FilePtr in = open_read(path);
  // Lines are read with a cap, so a binary file misnamed .nrrd fails fast.
  const uint64_t kMaxHeader = 1 << 20;
  uint64_t pos = 0;
  auto read_line = [&](std::string& line) {
    line.clear();
    int c;
    while ((c = std::fgetc(in.get())) != EOF) {
      if (++pos > kMaxHeader) fail(path + ": NRRD header is longer than 1 MiB or lacks the blank line before the data");
      if (c == '\n') break;
      line += char(c);
    }
    if (!line.empty() && line.back() == '\r') line.pop_back();
    return c != EOF || !line.empty();
  };
  std::string line;
  read_line(line);
  if (line.size() != 8 || line.compare(0, 7, "NRRD000") != 0 || line[7] < '1' || line[7] > '9')
    fail(path + ": not a NRRD file (the first line must be NRRD0001..NRRD0005)");

  std::map<std::string, std::string> fields;
  bool blank_line = false;
  int line_no = 1;
  while (read_line(line)) {
    ++line_no;
    if (line.empty()) {
      blank_line = true;
      break;
    }
    if (line[0] == '#') continue;
    size_t colon = line.find(':');
    if (colon == std::string::npos || colon == 0)
      fail(path + ": malformed NRRD header line " + std::to_string(line_no) + ": '" + one_line(line) + "'");
    if (colon + 1 < line.size() && line[colon + 1] == '=') continue;  // key:=value pairs carry no layout
    std::string key = lower(trim(line.substr(0, colon)));
    if (key == "datafile") key = "data file";
    if (fields.count(key)) fail(path + ": NRRD header has field '" + key + "' twice");
    fields[key] = trim(line.substr(colon + 1));
  }
  in.reset();
  uint64_t data_start = blank_line ? pos : header_file_size;

  auto need = [&](const char* key) -> const std::string& {
    auto it = fields.find(key);
    if (it == fields.end()) fail(path + ": NRRD header lacks the '" + std::string(key) + "' field");
    return it->second;
  };
  auto get_int = [&](const char* key, int64_t fallback, int64_t min) {
    auto it = fields.find(key);
    if (it == fields.end()) return fallback;
    int64_t v;
    if (!parse_i64(it->second, v) || v < min)
      fail(path + ": malformed NRRD '" + std::string(key) + "': '" + it->second + "'");
    return v;
  };

  FileLayout L;
  int64_t dimension;
  if (!parse_i64(need("dimension"), dimension)) fail(path + ": malformed NRRD 'dimension': '" + fields["dimension"] + "'");
  if (dimension != 3 && dimension != 4)
    fail(path + ": NRRD dimension " + std::to_string(dimension) +
         " is not supported (need 3, or 4 with time as the 4th axis)");
  L.type = parse_voxel_type(need("type"), path);

  std::vector<std::string> sizes = split_ws(need("sizes"));
  if (int64_t(sizes.size()) != dimension)
    fail(path + ": NRRD 'sizes' has " + std::to_string(sizes.size()) + " values but dimension is " +
         std::to_string(dimension));
  uint64_t n[4] = {1, 1, 1, 1};
  for (size_t i = 0; i < sizes.size(); ++i)
    if (!parse_u64(sizes[i], n[i]) || n[i] > UINT32_MAX)
      fail(path + ": malformed NRRD 'sizes': '" + fields["sizes"] + "'");
  if (n[3] == 0 || n[3] > uint64_t(INT_MAX)) fail(path + ": NRRD time axis has " + sizes.back() + " steps");
  L.dims = Dims{uint32_t(n[0]), uint32_t(n[1]), uint32_t(n[2])};
  check_dims(L.dims, path);
  L.steps = n[3];

  if (fields.count("kinds")) {
    std::vector<std::string> kinds = split_ws(fields["kinds"]);
    if (int64_t(kinds.size()) != dimension) fail(path + ": NRRD 'kinds' has " + std::to_string(kinds.size()) + " values but dimension is " + std::to_string(dimension));
    for (int i = 0; i < 3; ++i) {
      std::string k = lower(kinds[size_t(i)]);
      if (k != "domain" && k != "space" && k != "none" && k != "???")
        fail(path + ": NRRD axis " + std::to_string(i) + " has kind '" + kinds[size_t(i)] +
             "'; only scalar volumes with x, y, z (and time as axis 3) are supported");
    }
  }

  std::string encoding = lower(need("encoding"));
  if (encoding == "raw") {
    L.gzip = false;
  } else if (encoding == "gzip" || encoding == "gz") {
    L.gzip = true;
  } else if (encoding == "ascii" || encoding == "text" || encoding == "txt" || encoding == "hex" ||
             encoding == "bzip2" || encoding == "bz2" || encoding == "zrl") {
    fail(path + ": NRRD encoding '" + encoding + "' is not supported (use raw or gzip)");
  } else {
    fail(path + ": unknown NRRD encoding '" + encoding + "'");
  }
  if (fields.count("endian")) {
    std::string e = lower(fields["endian"]);
    if (e != "little" && e != "big") fail(path + ": malformed NRRD 'endian': '" + fields["endian"] + "'");
    L.big_endian = e == "big";
  }

  // Space directions (their lengths) win over spacings; unknown spacings stay 1.
  if (fields.count("space directions")) {
    std::vector<double> len = parse_space_directions(fields["space directions"], path);
    if (int64_t(len.size()) != dimension)
      fail(path + ": NRRD 'space directions' has " + std::to_string(len.size()) + " entries but dimension is " +
           std::to_string(dimension));
    for (int i = 0; i < 3; ++i) {
      if (len[size_t(i)] < 0) fail(path + ": NRRD 'space directions' gives no direction for spatial axis " + std::to_string(i));
      if (len[size_t(i)] > 0) L.spacing[size_t(i)] = len[size_t(i)];
    }
  } else if (fields.count("spacings")) {
    std::vector<std::string> sp = split_ws(fields["spacings"]);
    if (int64_t(sp.size()) != dimension)
      fail(path + ": NRRD 'spacings' has " + std::to_string(sp.size()) + " values but dimension is " +
           std::to_string(dimension));
    for (int i = 0; i < 3; ++i) {
      double v;
      if (!parse_double(sp[size_t(i)], v)) fail(path + ": malformed NRRD 'spacings': '" + fields["spacings"] + "'");
      if (std::isfinite(v) && v != 0) L.spacing[size_t(i)] = std::fabs(v);
    }
  }

  int64_t line_skip = get_int("line skip", 0, 0);
  int64_t byte_skip = get_int("byte skip", 0, -1);

  if (fields.count("data file")) {
    const std::string& df = fields["data file"];
    std::vector<std::string> parts = split_ws(df);
    if (df == "LIST" || lower(df).rfind("list", 0) == 0 || (parts.size() >= 4 && parts[0].find('%') != std::string::npos))
      fail(path + ": NRRD 'data file' lists several files; only one data file is supported");
    fs::path p(df);
    if (p.is_relative()) p = fs::path(path).parent_path() / p;
    L.data_file = p.string();
    std::error_code ec;
    if (!fs::exists(L.data_file, ec)) fail(L.data_file + ": file not found (the data file of " + path + ")");
    L.offset = 0;
  } else {
    if (!blank_line) fail(path + ": NRRD header has no 'data file' and no blank line before attached data");
    L.data_file = path;
    L.offset = data_start;
  }
  uint64_t data_size = file_size_of(L.data_file);

  if (line_skip > 0) {
    FilePtr f = open_read(L.data_file);
    seek(f.get(), L.offset, L.data_file);
    for (int64_t lines = 0; lines < line_skip;) {
      int c = std::fgetc(f.get());
      if (c == EOF) fail(L.data_file + ": NRRD 'line skip' " + std::to_string(line_skip) + " runs past the end of the file");
      ++L.offset;
      if (c == '\n') ++lines;
    }
  }

  if (spec.dims && *spec.dims != L.dims)
    fail(path + ": --dims " + to_string(*spec.dims) + " differ from the NRRD header's sizes " + to_string(L.dims));
  if (spec.type && *spec.type != L.type)
    fail(path + ": --type " + voxel_type_name(*spec.type) + " differs from the NRRD header's type " +
         voxel_type_name(L.type));
  if (spec.spacing) L.spacing = *spec.spacing;

  uint64_t needed = checked_mul(checked_mul(L.dims.count(), voxel_size(L.type), path), L.steps, path);
  std::string where = L.data_file == path ? path : L.data_file + " (data of " + path + ")";
  if (!L.gzip) {
    if (byte_skip == -1) {
      // -1: the data are the last bytes of the file.
      if (data_size < needed || data_size - needed < L.offset)
        fail(where + ": file has " + std::to_string(data_size) + " bytes but " + describe(L.dims, L.type, L.steps) +
             " needs " + std::to_string(needed));
      L.offset = data_size - needed;
    } else {
      L.offset += uint64_t(byte_skip);
    }
    uint64_t avail = data_size > L.offset ? data_size - L.offset : 0;
    if (avail < needed)
      fail(where + ": has " + std::to_string(avail) + " bytes of data from byte " + std::to_string(L.offset) + " but " +
           describe(L.dims, L.type, L.steps) + " needs " + std::to_string(needed));
  } else {
    if (byte_skip < 0) fail(path + ": NRRD 'byte skip: -1' is not supported with gzip encoding");
    L.gzip_skip = uint64_t(byte_skip);
    // Inflating would read the voxels; here only check that a gzip (or zlib) stream starts.
    FilePtr f = open_read(L.data_file);
    seek(f.get(), L.offset, L.data_file);
    unsigned char magic[2] = {0, 0};
    size_t got = std::fread(magic, 1, 2, f.get());
    bool is_gzip = got == 2 && magic[0] == 0x1f && magic[1] == 0x8b;
    bool is_zlib = got == 2 && (magic[0] & 0x0f) == 8 && ((magic[0] << 8) | magic[1]) % 31 == 0;
    if (!is_gzip && !is_zlib) fail(where + ": gzip-encoded data do not start with a gzip header at byte " + std::to_string(L.offset));
  }
  return L;
}

// ---- NIfTI-1 ------------------------------------------------------------------
// Single files (.nii, magic "n+1"), gzip-compressed ones (.nii.gz, inflated as a
// stream) and .hdr/.img pairs (magic "ni1"). Rules:
//  - byte order from sizeof_hdr (348 as read, or byte-swapped: big endian);
//  - dim[0] 3 (one volume) or 4 (dim[4] time steps); dim[5..7] are ignored;
//  - datatypes 2 uint8, 4 int16, 16 float32, 512 uint16, anything else is an error;
//  - spacing |pixdim[1..3]|; a zero or non-finite pixdim counts as 1 (as NRRD's unknown spacings);
//  - scl_slope 0 or non-finite means unscaled (the NIfTI rule); any other slope
//    with (slope, inter) != (1, 0) gives physical values: stored * slope + inter,
//    computed in double and delivered as float32 (a non-finite inter counts as 0);
//  - orientation (qform/sform) is not applied: voxels are rendered in file order.

constexpr size_t kNiftiHeaderSize = 348;

struct NiftiHeader {
  std::string header_file, data_file;
  bool gzip = false;  // header and data are one gzip stream
  bool big_endian = false;
  Dims dims;
  uint64_t steps = 1;
  VoxelType stored = VoxelType::UInt8;
  std::array<double, 3> spacing{1, 1, 1};
  uint64_t vox_offset = 0;
  bool scaled = false;
  double slope = 1, inter = 0;
};

bool has_suffix(const std::string& s, const std::string& suffix) {
  return s.size() >= suffix.size() && lower(s.substr(s.size() - suffix.size())) == suffix;
}

bool starts_with_gzip_magic(const std::string& path) {
  FilePtr f = open_read(path);
  unsigned char m[2] = {0, 0};
  return std::fread(m, 1, 2, f.get()) == 2 && m[0] == 0x1f && m[1] == 0x8b;
}

// The first `n` bytes of a file, inflated if it is gzip (zlib's gzread reads
// plain files as they are). Sets `error` if zlib reports one.
std::vector<uint8_t> read_head(const std::string& path, size_t n, std::string& error) {
  std::vector<uint8_t> buf(n);
  gzFile g = gzopen(path.c_str(), "rb");
  if (!g) fail(path + ": cannot open (" + std::strerror(errno) + ")");
  int got = gzread(g, buf.data(), unsigned(n));
  if (got < int(n)) {
    int code = Z_OK;
    const char* msg = gzerror(g, &code);
    if (code != Z_OK && msg) {
      error = msg;
      if (error.rfind(path + ": ", 0) == 0) error.erase(0, path.size() + 2);  // zlib prefixes the path
    }
  }
  gzclose(g);
  buf.resize(got > 0 ? size_t(got) : 0);
  return buf;
}

uint32_t bswap32(uint32_t v) {
  return (v >> 24) | ((v >> 8) & 0xff00u) | ((v << 8) & 0xff0000u) | (v << 24);
}

// Header fields in the file's byte order.
struct HeaderView {
  const uint8_t* p;
  bool swap;
  uint32_t u32(size_t off) const {
    uint32_t v;
    std::memcpy(&v, p + off, 4);
    return swap ? bswap32(v) : v;
  }
  int32_t i32(size_t off) const { return int32_t(u32(off)); }
  int16_t i16(size_t off) const {
    uint16_t v;
    std::memcpy(&v, p + off, 2);
    if (swap) v = uint16_t((v >> 8) | (v << 8));
    return int16_t(v);
  }
  double f32(size_t off) const {
    uint32_t bits = u32(off);
    float v;
    std::memcpy(&v, &bits, 4);
    return v;
  }
};

// 0: not NIfTI-1 sized; 1: native order; 2: swapped.
int nifti_order(const std::vector<uint8_t>& h) {
  if (h.size() < 4) return 0;
  uint32_t v;
  std::memcpy(&v, h.data(), 4);
  if (v == kNiftiHeaderSize) return 1;
  if (bswap32(v) == kNiftiHeaderSize) return 2;
  return 0;
}

// Sniffs a whole NIfTI-1 header: sizeof_hdr 348 and a NIfTI magic at byte 344,
// so raw data is never mistaken for it.
bool looks_like_nifti(const std::string& path) {
  std::error_code ec;
  if (!fs::is_regular_file(path, ec) || fs::file_size(path, ec) < 32) return false;
  std::string error;
  std::vector<uint8_t> h = read_head(path, kNiftiHeaderSize, error);
  if (h.size() < kNiftiHeaderSize || nifti_order(h) == 0) return false;
  return std::memcmp(h.data() + 344, "n+1\0", 4) == 0 || std::memcmp(h.data() + 344, "ni1\0", 4) == 0;
}

std::string printable(const uint8_t* p, size_t n) {
  std::string s;
  char buf[8];
  for (size_t i = 0; i < n; ++i) {
    if (p[i] >= 0x20 && p[i] < 0x7f && p[i] != '\\') {
      s += char(p[i]);
    } else {
      std::snprintf(buf, sizeof buf, "\\x%02x", p[i]);
      s += buf;
    }
  }
  return s;
}

const char* nifti_datatype_name(int code) {
  switch (code) {
    case 0: return "unknown";
    case 1: return "binary";
    case 2: return "uint8";
    case 4: return "int16";
    case 8: return "int32";
    case 16: return "float32";
    case 32: return "complex64";
    case 64: return "float64";
    case 128: return "RGB24";
    case 256: return "int8";
    case 512: return "uint16";
    case 768: return "uint32";
    case 1024: return "int64";
    case 1280: return "uint64";
    case 1536: return "float128";
    case 1792: return "complex128";
    case 2048: return "complex256";
    case 2304: return "RGBA32";
  }
  return "not a NIfTI datatype";
}

std::string number_text(double v) {
  std::ostringstream s;
  s << v;
  return s.str();
}

// Reads and checks a NIfTI-1 header; `path` is the .nii, .nii.gz or .hdr.
NiftiHeader read_nifti_header(const std::string& path) {
  NiftiHeader H;
  H.header_file = path;
  H.gzip = starts_with_gzip_magic(path);
  std::string zerr;
  std::vector<uint8_t> h = read_head(path, kNiftiHeaderSize, zerr);
  if (h.size() < kNiftiHeaderSize) {
    if (H.gzip && !zerr.empty())
      fail(path + ": truncated gzip stream: the NIfTI header inflates to only " + std::to_string(h.size()) + " of " +
           std::to_string(kNiftiHeaderSize) + " bytes (" + one_line(zerr) + ")");
    fail(path + ": truncated NIfTI header: the " + (H.gzip ? "inflated " : "") + "file has " +
         std::to_string(h.size()) + " bytes, the header needs " + std::to_string(kNiftiHeaderSize));
  }
  int order = nifti_order(h);
  if (order == 0) {
    uint32_t v;
    std::memcpy(&v, h.data(), 4);
    if (v == 540 || bswap32(v) == 540) fail(path + ": NIfTI-2 files are not supported (sizeof_hdr 540; convert to NIfTI-1)");
    fail(path + ": not a NIfTI-1 file: sizeof_hdr is " + std::to_string(v) + " in either byte order, not 348");
  }
  const HeaderView hv{h.data(), order == 2};
  H.big_endian = kHostBigEndian != (order == 2);

  bool pair = std::memcmp(h.data() + 344, "ni1\0", 4) == 0;
  if (!pair && std::memcmp(h.data() + 344, "n+1\0", 4) != 0)
    fail(path + ": bad NIfTI magic '" + printable(h.data() + 344, 4) +
         "' at byte 344 (expected \"n+1\" for a .nii file or \"ni1\" for a .hdr/.img pair; Analyze 7.5 is not supported)");

  int dim0 = hv.i16(40);
  if (dim0 < 3 || dim0 > 4)
    fail(path + ": NIfTI dim[0] = " + std::to_string(dim0) +
         " is not supported (need 3 for a volume or 4 for a time series of volumes)");
  int64_t dim[5] = {dim0, 0, 0, 0, 1};
  for (int i = 1; i <= dim0; ++i) {
    dim[i] = hv.i16(size_t(40 + 2 * i));
    if (dim[i] <= 0)
      fail(path + ": NIfTI dim[" + std::to_string(i) + "] = " + std::to_string(dim[i]) + " (every dimension must be positive)");
  }
  H.dims = Dims{uint32_t(dim[1]), uint32_t(dim[2]), uint32_t(dim[3])};
  check_dims(H.dims, path);
  H.steps = uint64_t(dim[4]);

  int datatype = hv.i16(70);
  switch (datatype) {
    case 2: H.stored = VoxelType::UInt8; break;
    case 4: H.stored = VoxelType::Int16; break;
    case 16: H.stored = VoxelType::Float32; break;
    case 512: H.stored = VoxelType::UInt16; break;
    default:
      fail(path + ": NIfTI datatype " + std::to_string(datatype) + " (" + nifti_datatype_name(datatype) +
           ") is not supported (supported: 2 uint8, 4 int16, 16 float32, 512 uint16)");
  }

  for (int i = 0; i < 3; ++i) {
    double v = std::fabs(hv.f32(size_t(76 + 4 * (i + 1))));
    H.spacing[size_t(i)] = std::isfinite(v) && v > 0 ? v : 1.0;
  }

  double off = hv.f32(108);
  double min_off = pair ? 0 : 352;  // a single file holds the header and the 4-byte extension flag first
  if (!std::isfinite(off) || off < min_off || off != std::floor(off) || off > 9e15)
    fail(path + ": NIfTI vox_offset " + number_text(off) + " is invalid (need a whole number >= " +
         number_text(min_off) + ")");
  H.vox_offset = uint64_t(off);

  double slope = hv.f32(112), inter = hv.f32(116);
  if (!std::isfinite(inter)) inter = 0;
  if (std::isfinite(slope) && slope != 0 && !(slope == 1 && inter == 0)) {
    H.scaled = true;
    H.slope = slope;
    H.inter = inter;
  }

  if (pair) {
    if (H.gzip) fail(path + ": gzip-compressed .hdr/.img pairs are not supported (gunzip both files)");
    std::string ext = fs::path(path).extension().string();
    fs::path img = fs::path(path).replace_extension(ext == ".HDR" ? ".IMG" : ".img");
    if (img.string() == path) fail(path + ": has the \"ni1\" magic of a .hdr/.img pair but is itself named .img");
    H.data_file = img.string();
    if (!is_regular_file(H.data_file))
      fail(H.data_file + ": file not found (the data file of the NIfTI header " + path + ")");
  } else {
    H.data_file = path;
  }
  return H;
}

FileLayout describe_nifti(const std::string& path, const SeriesSpec& spec) {
  NiftiHeader H = read_nifti_header(path);
  FileLayout L;
  L.dims = H.dims;
  L.steps = H.steps;
  L.type = H.scaled ? VoxelType::Float32 : H.stored;
  if (H.scaled) L.stored = H.stored;
  L.spacing = H.spacing;
  L.data_file = H.data_file;
  L.big_endian = H.big_endian;
  if (spec.dims && *spec.dims != L.dims)
    fail(path + ": --dims " + to_string(*spec.dims) + " differ from the NIfTI header's " + to_string(L.dims));
  if (spec.type && *spec.type != L.type)
    fail(path + ": --type " + voxel_type_name(*spec.type) + " differs from the NIfTI data's " + voxel_type_name(L.type) +
         (H.scaled ? " (scaled by scl_slope/scl_inter)" : ""));
  if (spec.spacing) L.spacing = *spec.spacing;

  uint64_t data = checked_mul(checked_mul(L.dims.count(), voxel_size(H.stored), path), L.steps, path);
  if (H.gzip) {
    // The inflated size is only known by inflating; a short stream fails on load.
    L.gzip = true;
    L.offset = 0;
    L.gzip_skip = H.vox_offset;
  } else {
    uint64_t size = file_size_of(L.data_file);
    if (H.vox_offset > UINT64_MAX - data) fail(path + ": NIfTI data size overflows 64 bits");
    if (size < H.vox_offset + data)
      fail(L.data_file + ": file has " + std::to_string(size) + " bytes but the NIfTI header needs " +
           std::to_string(H.vox_offset + data) + " (vox_offset " + std::to_string(H.vox_offset) + " + " +
           std::to_string(data) + " bytes of " + describe(L.dims, H.stored, L.steps) + ")");
    L.offset = H.vox_offset;
  }
  return L;
}

// The NIfTI header behind a step, if its values must be scaled on load. The
// public Step has no room for the scaling, so load() re-reads the 348-byte
// header (cheap next to the voxels) and checks that it still fits the series.
std::optional<NiftiHeader> nifti_scaling(const VolumeSeries::Step& st, const Dims& dims, VoxelType type) {
  if (type != VoxelType::Float32) return std::nullopt;  // scaled data are always float32
  std::string header = st.file;
  if (lower(fs::path(st.file).extension().string()) == ".img") {
    std::string ext = fs::path(st.file).extension().string();
    header = fs::path(st.file).replace_extension(ext == ".IMG" ? ".HDR" : ".hdr").string();
  }
  if (!looks_like_nifti(header)) return std::nullopt;
  NiftiHeader H = read_nifti_header(header);
  if (!H.scaled || H.data_file != st.file) return std::nullopt;
  if (H.dims != dims)
    fail(header + ": NIfTI header now gives dims " + to_string(H.dims) + " instead of " + to_string(dims) +
         " (was the file changed after opening?)");
  return H;
}

template <class T>
void scale_to_float_typed(uint8_t* p, uint64_t count, double slope, double inter) {
  // Backwards, so the float32 results (at least as wide) never overwrite unread input.
  for (uint64_t i = count; i-- > 0;) {
    T raw;
    std::memcpy(&raw, p + i * sizeof(T), sizeof(T));
    float f = float(double(raw) * slope + inter);
    std::memcpy(p + 4 * i, &f, 4);
  }
}

// In place: `count` stored voxels (host order) at the start of `p` become
// float32 physical values; returns how many are non-finite (made quiet NaN).
uint64_t scale_to_float(uint8_t* p, uint64_t count, VoxelType stored, double slope, double inter) {
  switch (stored) {
    case VoxelType::UInt8: scale_to_float_typed<uint8_t>(p, count, slope, inter); break;
    case VoxelType::UInt16: scale_to_float_typed<uint16_t>(p, count, slope, inter); break;
    case VoxelType::Int16: scale_to_float_typed<int16_t>(p, count, slope, inter); break;
    case VoxelType::Float32: scale_to_float_typed<float>(p, count, slope, inter); break;
  }
  return fix_voxels(p, count, VoxelType::Float32, false);
}

FileLayout describe_file(const std::string& path, const SeriesSpec& spec) {
  file_size_of(path);  // missing or not a file: one clear message first
  std::string ext = lower(fs::path(path).extension().string());
  if (ext == ".nrrd" || ext == ".nhdr") return describe_nrrd(path, spec);
  if (ext == ".json") return describe_sidecar_file(path, spec);
  if (ext == ".nii" || has_suffix(path, ".nii.gz")) return describe_nifti(path, spec);
  // .hdr/.img: NIfTI only if the header says so (other formats use these names too).
  if (ext == ".hdr" && looks_like_nifti(path)) return describe_nifti(path, spec);
  if (ext == ".img") {
    fs::path hdr = fs::path(path).replace_extension(fs::path(path).extension() == ".IMG" ? ".HDR" : ".hdr");
    if (looks_like_nifti(hdr.string())) return describe_nifti(hdr.string(), spec);
  }
  // NRRD and NIfTI files under other names are still NRRD and NIfTI.
  {
    FilePtr f = open_read(path);
    char magic[8] = {};
    if (std::fread(magic, 1, 8, f.get()) == 8 && std::memcmp(magic, "NRRD000", 7) == 0) return describe_nrrd(path, spec);
  }
  if (looks_like_nifti(path)) return describe_nifti(path, spec);
  return describe_raw(path, spec, "");
}

// Counts printf integer conversions (%d, %03d, %i, %u); '%%' is a literal.
int count_int_conversions(const std::string& p, bool& other) {
  int count = 0;
  other = false;
  for (size_t i = 0; i < p.size(); ++i) {
    if (p[i] != '%') continue;
    if (i + 1 < p.size() && p[i + 1] == '%') {
      ++i;
      continue;
    }
    size_t j = i + 1;
    while (j < p.size() && std::strchr("-+ #0", p[j])) ++j;
    while (j < p.size() && std::isdigit(static_cast<unsigned char>(p[j]))) ++j;
    if (j < p.size() && (p[j] == 'd' || p[j] == 'i' || p[j] == 'u'))
      ++count;
    else
      other = true;
    i = j;
  }
  return count;
}

std::string format_pattern(const std::string& pattern, int t) {
  std::vector<char> buf(pattern.size() + 64);
  int n = std::snprintf(buf.data(), buf.size(), pattern.c_str(), t);
  if (n < 0 || size_t(n) >= buf.size()) fail(pattern + ": cannot format the file pattern with " + std::to_string(t));
  return std::string(buf.data(), size_t(n));
}

void check_spacing(const std::array<double, 3>& s) {
  for (double v : s)
    if (!std::isfinite(v) || v <= 0) fail("--spacing: values must be positive numbers");
}

}  // namespace

// ---- public functions ----------------------------------------------------------

size_t voxel_size(VoxelType type) {
  switch (type) {
    case VoxelType::UInt8: return 1;
    case VoxelType::UInt16: return 2;
    case VoxelType::Int16: return 2;
    case VoxelType::Float32: return 4;
  }
  return 1;
}

const char* voxel_type_name(VoxelType type) {
  switch (type) {
    case VoxelType::UInt8: return "uint8";
    case VoxelType::UInt16: return "uint16";
    case VoxelType::Int16: return "int16";
    case VoxelType::Float32: return "float32";
  }
  return "?";
}

VoxelType parse_voxel_type(const std::string& name, const std::string& context) {
  // NRRD allows several spellings; collapse spaces so "unsigned  short" matches too.
  std::string key;
  for (const std::string& w : split_ws(lower(name))) key += (key.empty() ? "" : " ") + w;
  static const std::pair<const char*, VoxelType> names[] = {
      {"uint8", VoxelType::UInt8},          {"uchar", VoxelType::UInt8},
      {"unsigned char", VoxelType::UInt8},  {"uint8_t", VoxelType::UInt8},
      {"uint16", VoxelType::UInt16},        {"ushort", VoxelType::UInt16},
      {"unsigned short", VoxelType::UInt16}, {"unsigned short int", VoxelType::UInt16},
      {"uint16_t", VoxelType::UInt16},      {"int16", VoxelType::Int16},
      {"short", VoxelType::Int16},          {"short int", VoxelType::Int16},
      {"signed short", VoxelType::Int16},   {"signed short int", VoxelType::Int16},
      {"int16_t", VoxelType::Int16},        {"float32", VoxelType::Float32},
      {"float", VoxelType::Float32},
  };
  for (const auto& [n, t] : names)
    if (key == n) return t;
  if (key.empty()) fail(context + ": missing voxel type (supported: uint8, uint16, int16, float32)");
  fail(context + ": unsupported voxel type '" + one_line(name) + "' (supported: uint8, uint16, int16, float32)");
}

std::string to_string(const Dims& d) {
  return std::to_string(d.x) + "x" + std::to_string(d.y) + "x" + std::to_string(d.z);
}

Dims parse_dims(const std::string& text, const std::string& context) {
  std::vector<std::string> parts = split_any(trim(text), text.find(',') != std::string::npos ? "," : "xX");
  uint64_t v[3] = {0, 0, 0};
  bool ok = parts.size() == 3;
  for (size_t i = 0; ok && i < 3; ++i) ok = parse_u64(trim(parts[i]), v[i]);
  if (!ok) fail(context + ": dims '" + one_line(text) + "' must be three integers X,Y,Z or XxYxZ");
  if (v[0] > UINT32_MAX || v[1] > UINT32_MAX || v[2] > UINT32_MAX)
    fail(context + ": dims '" + one_line(text) + "' exceed the limit of 2^40 voxels");
  Dims d{uint32_t(v[0]), uint32_t(v[1]), uint32_t(v[2])};
  check_dims(d, context);
  return d;
}

std::array<int, 3> parse_time_range(const std::string& text) {
  std::vector<std::string> parts = split_any(trim(text), ":");
  std::array<int, 3> t{0, 0, 1};
  bool ok = parts.size() == 2 || parts.size() == 3;
  for (size_t i = 0; ok && i < parts.size(); ++i) {
    int64_t v;
    ok = parse_i64(parts[i], v) && v >= INT_MIN && v <= INT_MAX;
    if (ok) t[i] = int(v);
  }
  if (!ok) fail("--time '" + one_line(text) + "': expected FIRST:LAST[:STRIDE] with integers");
  if (t[0] < 0 || t[1] < t[0] || t[2] < 1)
    fail("--time '" + one_line(text) + "': need 0 <= FIRST <= LAST and STRIDE >= 1");
  return t;
}

double Volume::value(uint64_t index) const {
  const uint8_t* p = bytes.data() + index * voxel_size(type);
  switch (type) {
    case VoxelType::UInt8: return *p;
    case VoxelType::UInt16: {
      uint16_t v;
      std::memcpy(&v, p, 2);
      return v;
    }
    case VoxelType::Int16: {
      int16_t v;
      std::memcpy(&v, p, 2);
      return v;
    }
    case VoxelType::Float32: {
      float v;
      std::memcpy(&v, p, 4);
      return v;
    }
  }
  return 0;
}

ValueRange Volume::finite_range() const {
  RangeAcc acc;
  acc.add(bytes.data(), std::min<uint64_t>(dims.count(), bytes.size() / voxel_size(type)), type);
  return acc.result();
}

// Builds series; the friend of VolumeSeries that fills its private fields.
class SeriesBuilder {
 public:
  static VolumeSeries open(const SeriesSpec& spec) {
    if (spec.path.empty()) fail("no volume file given");
    if (spec.dims) check_dims(*spec.dims, "--dims");
    if (spec.spacing) check_spacing(*spec.spacing);
    if (spec.time) check_time(*spec.time);
    bool other = false;
    int conversions = count_int_conversions(spec.path, other);
    if (conversions > 0 && (other || conversions > 1))
      fail(spec.path + ": a file pattern must hold exactly one integer conversion such as %03d");
    return conversions == 1 ? open_pattern(spec) : open_single(spec);
  }

 private:
  static VolumeSeries open_pattern(const SeriesSpec& spec) {
    if (!spec.time)
      fail(spec.path + ": a file name pattern needs --time FIRST:LAST[:STRIDE] to say which steps to read");
    VolumeSeries s;
    s.strict_ = spec.strict;
    std::string first_file;
    const auto& t = *spec.time;
    for (int64_t i = t[0]; i <= t[1]; i += t[2]) {
      std::string file = format_pattern(spec.path, int(i));
      std::error_code ec;
      if (!fs::exists(file, ec))
        fail(file + ": file not found (step " + std::to_string(i) + " of pattern " + spec.path + ", --time " +
             time_text(t) + ")");
      FileLayout L = describe_file(file, spec);
      if (L.steps != 1)
        fail(file + ": holds " + std::to_string(L.steps) + " time steps, but each file of a pattern series must hold one");
      if (first_file.empty()) {
        first_file = file;
        s.dims_ = L.dims;
        s.type_ = L.type;
        s.spacing_ = L.spacing;
      } else {
        check_same(s, L, file, first_file);
      }
      s.steps_.push_back(step_of(L, 0, int(i)));
    }
    return s;
  }

  static VolumeSeries open_single(const SeriesSpec& spec) {
    FileLayout L = describe_file(spec.path, spec);
    VolumeSeries s;
    s.strict_ = spec.strict;
    s.dims_ = L.dims;
    s.type_ = L.type;
    s.spacing_ = L.spacing;
    if (spec.time) {
      const auto& t = *spec.time;
      if (uint64_t(t[1]) >= L.steps)
        fail(spec.path + ": --time " + time_text(t) + " is outside the series' " + std::to_string(L.steps) +
             (L.steps == 1 ? " step" : " steps") + " (valid indices 0.." + std::to_string(L.steps - 1) + ")");
      for (int64_t i = t[0]; i <= t[1]; i += t[2]) s.steps_.push_back(step_of(L, uint64_t(i), int(i)));
    } else {
      for (uint64_t i = 0; i < L.steps; ++i) s.steps_.push_back(step_of(L, i, int(i)));
    }
    return s;
  }

  static VolumeSeries::Step step_of(const FileLayout& L, uint64_t index, int time_index) {
    uint64_t step_bytes = L.dims.count() * voxel_size(L.stored.value_or(L.type));
    VolumeSeries::Step st;
    st.file = L.data_file;
    st.gzip = L.gzip;
    st.big_endian = L.big_endian;
    st.time_index = time_index;
    // A gzip stream can only be read from its start, so later steps skip inside it.
    if (L.gzip) {
      st.offset = L.offset;
      st.gzip_skip = L.gzip_skip + index * step_bytes;
    } else {
      st.offset = L.offset + index * step_bytes;
    }
    return st;
  }

  static void check_same(const VolumeSeries& s, const FileLayout& L, const std::string& file,
                         const std::string& first_file) {
    if (L.dims != s.dims_)
      fail(file + ": dims " + to_string(L.dims) + " differ from " + to_string(s.dims_) + " of " + first_file +
           " (all steps of a series must have the same dims and type)");
    if (L.type != s.type_)
      fail(file + ": type " + voxel_type_name(L.type) + " differs from " + voxel_type_name(s.type_) + " of " +
           first_file + " (all steps of a series must have the same dims and type)");
  }
};

VolumeSeries VolumeSeries::open(const SeriesSpec& spec) { return SeriesBuilder::open(spec); }

Volume VolumeSeries::load(int i) const {
  if (i < 0 || i >= step_count())
    fail("volume series: step " + std::to_string(i) + " is out of range (the series has " +
         std::to_string(step_count()) + " steps)");
  const Step& st = steps_[size_t(i)];
  Volume v;
  v.dims = dims_;
  v.type = type_;
  v.spacing = spacing_;
  v.source = st.file;
  uint64_t count = dims_.count();
  uint64_t nbytes = count * voxel_size(type_);
  try {
    v.bytes.resize(size_t(nbytes));
  } catch (const std::bad_alloc&) {
    fail(st.file + ": cannot allocate " + std::to_string(nbytes) + " bytes for a " + to_string(dims_) + " " +
         voxel_type_name(type_) + " volume");
  }
  // Scaled NIfTI: read the stored voxels into the front, widen to float32 in place.
  std::optional<NiftiHeader> scaling = nifti_scaling(st, dims_, type_);
  VoxelType stored = scaling ? scaling->stored : type_;
  uint64_t stored_bytes = count * voxel_size(stored);
  StepReader reader(st, stored_bytes);
  reader.read(v.bytes.data(), size_t(stored_bytes));
  reader.finish();
  v.nonfinite_count = fix_voxels(v.bytes.data(), count, stored, st.big_endian != kHostBigEndian);
  if (scaling) v.nonfinite_count = scale_to_float(v.bytes.data(), count, stored, scaling->slope, scaling->inter);
  if (strict_ && v.nonfinite_count > 0)
    fail(st.file + ": " + std::to_string(v.nonfinite_count) + " non-finite voxels (NaN or Inf) in time step " +
         std::to_string(st.time_index) + "; strict mode rejects them");
  return v;
}

ValueRange VolumeSeries::scan_range() const {
  // Streams each step in chunks, so a long series never sits in memory at once.
  RangeAcc acc;
  const size_t vsize = voxel_size(type_);
  const uint64_t count = dims_.count();
  std::vector<uint8_t> buf(size_t(std::min<uint64_t>(count, uint64_t(1) << 20)) * vsize);
  for (const Step& st : steps_) {
    std::optional<NiftiHeader> scaling = nifti_scaling(st, dims_, type_);
    VoxelType stored = scaling ? scaling->stored : type_;
    const size_t ssize = voxel_size(stored);  // <= vsize: scaled data widen to float32
    StepReader reader(st, count * ssize);
    uint64_t bad = 0;
    for (uint64_t done = 0; done < count;) {
      uint64_t n = std::min<uint64_t>(count - done, buf.size() / vsize);
      reader.read(buf.data(), size_t(n * ssize));
      uint64_t nonfinite = fix_voxels(buf.data(), n, stored, st.big_endian != kHostBigEndian);
      if (scaling) nonfinite = scale_to_float(buf.data(), n, stored, scaling->slope, scaling->inter);
      bad += nonfinite;
      acc.add(buf.data(), n, type_);
      done += n;
    }
    reader.finish();
    if (strict_ && bad > 0)
      fail(st.file + ": " + std::to_string(bad) + " non-finite voxels (NaN or Inf) in time step " +
           std::to_string(st.time_index) + "; strict mode rejects them");
  }
  return acc.result();
}

std::string suggested_transfer_function(const VolumeSeries& series) {
  if (series.step_count() == 0) return "";
  const std::string path = sidecar_path_for(series.step_file(0));
  if (path == series.step_file(0) || !fs::is_regular_file(path)) return "";
  std::ifstream in(path);
  // The sidecar was validated when the series was opened; a hint is optional.
  const nlohmann::json j = nlohmann::json::parse(in, nullptr, false);
  if (!j.is_object() || !j.contains("transfer_function") || !j["transfer_function"].is_string()) return "";
  return j["transfer_function"].get<std::string>();
}

void write_raw_with_sidecar(const std::vector<Volume>& steps, const std::string& raw_path) {
  write_raw_with_sidecar(steps, raw_path, nlohmann::json::object());
}

void write_raw_with_sidecar(const std::vector<Volume>& steps, const std::string& raw_path,
                            const nlohmann::json& extra) {
  if (!extra.is_null() && !extra.is_object()) fail(raw_path + ": extra sidecar keys must be a JSON object");
  if (steps.empty()) fail(raw_path + ": no volumes to write");
  const Volume& first = steps[0];
  check_dims(first.dims, raw_path);
  const uint64_t step_bytes = first.dims.count() * voxel_size(first.type);
  RangeAcc acc;
  for (size_t i = 0; i < steps.size(); ++i) {
    const Volume& v = steps[i];
    if (v.dims != first.dims || v.type != first.type)
      fail(raw_path + ": step " + std::to_string(i) + " is " + to_string(v.dims) + " " + voxel_type_name(v.type) +
           " but step 0 is " + to_string(first.dims) + " " + voxel_type_name(first.type));
    if (v.bytes.size() != step_bytes)
      fail(raw_path + ": step " + std::to_string(i) + " holds " + std::to_string(v.bytes.size()) + " bytes but " +
           describe(v.dims, v.type, 1) + " needs " + std::to_string(step_bytes));
    acc.add(v.bytes.data(), v.dims.count(), v.type);
  }
  std::string json_path = sidecar_path_for(raw_path);
  if (json_path == raw_path) fail(raw_path + ": the raw file must not end in .json");
  const std::string raw_tmp = raw_path + ".tmp", json_tmp = json_path + ".tmp";
  auto cleanup = [&]() {
    std::remove(raw_tmp.c_str());
    std::remove(json_tmp.c_str());
  };

  {
    FilePtr f(std::fopen(raw_tmp.c_str(), "wb"));
    if (!f) fail(raw_tmp + ": cannot create (" + std::strerror(errno) + ")");
    std::vector<uint8_t> swapped;
    for (const Volume& v : steps) {
      const uint8_t* data = v.bytes.data();
      if (kHostBigEndian && voxel_size(v.type) > 1) {  // files are little endian
        swapped = v.bytes;
        byte_swap(swapped.data(), v.dims.count(), voxel_size(v.type));
        data = swapped.data();
      }
      if (std::fwrite(data, 1, v.bytes.size(), f.get()) != v.bytes.size()) {
        int err = errno;
        f.reset();
        cleanup();
        fail(raw_tmp + ": write failed (" + std::strerror(err) + ")");
      }
    }
    if (std::fclose(f.release()) != 0) {
      int err = errno;
      cleanup();
      fail(raw_tmp + ": write failed (" + std::strerror(err) + ")");
    }
  }

  ValueRange r = acc.result();
  nlohmann::json j = {
      {"file", fs::path(raw_path).filename().string()},
      {"dims", {first.dims.x, first.dims.y, first.dims.z}},
      {"dtype", voxel_type_name(first.type)},
      {"endianness", "little"},
      {"layout", steps.size() > 1 ? "x fastest, then y, then z, then t (volumes back to back)"
                                  : "x fastest, then y, then z"},
      {"spacing", {first.spacing[0], first.spacing[1], first.spacing[2]}},
      {"time_steps", steps.size()},
      {"bytes", step_bytes * steps.size()},
      {"value_range", {r.lo, r.hi}},
  };
  if (extra.is_object())
    for (const auto& item : extra.items()) {
      if (j.contains(item.key())) {
        cleanup();
        fail(raw_path + ": extra sidecar key '" + item.key() + "' would replace the writer's own");
      }
      j[item.key()] = item.value();
    }
  {
    std::ofstream out(json_tmp, std::ios::binary | std::ios::trunc);
    out << j.dump(2) << "\n";
    out.close();
    if (!out) {
      cleanup();
      fail(json_tmp + ": cannot write the sidecar");
    }
  }
  std::error_code ec;
  fs::rename(raw_tmp, raw_path, ec);
  if (ec) {
    cleanup();
    fail(raw_path + ": cannot rename " + raw_tmp + " (" + ec.message() + ")");
  }
  fs::rename(json_tmp, json_path, ec);
  if (ec) {
    cleanup();
    fail(json_path + ": cannot rename " + json_tmp + " (" + ec.message() + ")");
  }
}

}  // namespace tvray
