// NIfTI-1 loading: round trips for 3-D and 4-D, every supported datatype,
// .nii and .nii.gz, both byte orders, scl_slope/scl_inter, time selection,
// .hdr/.img pairs, detection by magic, orientation (sform, qform, qfac, oblique
// and degenerate matrices), and one test per kind of bad header.
// The files are written here by a small writer, independent of the loader.
#include <zlib.h>

#include <algorithm>
#include <catch2/catch.hpp>
#include <cmath>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <functional>
#include <limits>
#include <string>
#include <vector>

#include "file_test_util.hpp"
#include "tvray/base/error.hpp"
#include "tvray/volume/volume.hpp"

using namespace tvray;
using Catch::Contains;
namespace fs = std::filesystem;

namespace {

using tvray::test::gzip;
using tvray::test::write_file;

std::string tmp(const std::string& name) {
  fs::path dir = fs::path(TVRAY_TEST_TMP);
  fs::create_directories(dir);
  return (dir / name).string();
}

// NIfTI datatype codes and the stored types they map to.
struct Code {
  int16_t code;
  VoxelType type;
  const char* name;
};
const Code kCodes[] = {{2, VoxelType::UInt8, "uint8"},
                       {4, VoxelType::Int16, "int16"},
                       {16, VoxelType::Float32, "float32"},
                       {512, VoxelType::UInt16, "uint16"}};

// Stored value per voxel that differs between voxels and steps and hits the type's extremes.
double stored_value(VoxelType t, uint64_t i, uint64_t step) {
  uint64_t k = i + 1000 * step;
  switch (t) {
    case VoxelType::UInt8: return i == 0 ? 255 : double((k * 7 + 3) % 256);
    case VoxelType::UInt16: return i == 0 ? 65535 : double((k * 2741) % 65536);
    case VoxelType::Int16: return i == 0 ? -32768 : double(int64_t((k * 2741) % 65536) - 32768);
    case VoxelType::Float32: return double(float((double(k) - 40.0) * 0.375));
  }
  return 0;
}

// Everything the writer puts in a header; defaults make a valid little-endian .nii.
struct Nifti {
  int16_t dim[8] = {3, 6, 5, 4, 1, 1, 1, 1};
  int16_t datatype = 4;
  VoxelType stored = VoxelType::Int16;
  float pixdim[8] = {1, 0.5f, 0.75f, 2.5f, 1, 1, 1, 1};
  float vox_offset = 352;
  float slope = 0, inter = 0;
  int32_t sizeof_hdr = 348;
  char magic[4] = {'n', '+', '1', '\0'};
  bool big_endian = false;
  // Orientation: none by default (file order).
  int16_t qform_code = 0, sform_code = 0;
  float quatern[3] = {0, 0, 0};  // b, c, d
  float srow[3][4] = {{0, 0, 0, 0}, {0, 0, 0, 0}, {0, 0, 0, 0}};

  // Bad dims (the error tests) write no voxels.
  uint64_t voxels() const { return dim[1] > 0 && dim[2] > 0 && dim[3] > 0 ? uint64_t(dim[1]) * dim[2] * dim[3] : 0; }
  uint64_t steps() const { return dim[0] >= 4 ? uint64_t(std::max<int16_t>(dim[4], 0)) : 1; }
  void set_type(const Code& c) {
    datatype = c.code;
    stored = c.type;
  }

  template <class T>
  void put(std::vector<uint8_t>& b, size_t off, T v) const {
    uint8_t tmp[sizeof(T)];
    std::memcpy(tmp, &v, sizeof(T));
    bool host_big = false;
#if defined(__BYTE_ORDER__) && __BYTE_ORDER__ == __ORDER_BIG_ENDIAN__
    host_big = true;
#endif
    if (big_endian != host_big) std::reverse(tmp, tmp + sizeof(T));
    std::memcpy(b.data() + off, tmp, sizeof(T));
  }

  std::vector<uint8_t> header() const {
    std::vector<uint8_t> h(348, 0);
    put(h, 0, sizeof_hdr);
    for (int i = 0; i < 8; ++i) put(h, size_t(40 + 2 * i), dim[i]);
    put(h, 70, datatype);
    put(h, 72, int16_t(voxel_size(stored) * 8));
    for (int i = 0; i < 8; ++i) put(h, size_t(76 + 4 * i), pixdim[i]);
    put(h, 108, vox_offset);
    put(h, 112, slope);
    put(h, 116, inter);
    put(h, 252, qform_code);
    put(h, 254, sform_code);
    for (int i = 0; i < 3; ++i) put(h, size_t(256 + 4 * i), quatern[i]);
    for (int r = 0; r < 3; ++r)
      for (int c = 0; c < 4; ++c) put(h, size_t(280 + 16 * r + 4 * c), srow[r][c]);
    std::memcpy(h.data() + 344, magic, 4);
    return h;
  }

  std::vector<uint8_t> data() const {
    std::vector<uint8_t> d;
    for (uint64_t s = 0; s < steps(); ++s)
      for (uint64_t i = 0; i < voxels(); ++i) {
        double v = stored_value(stored, i, s);
        size_t at = d.size();
        d.resize(at + voxel_size(stored));
        switch (stored) {
          case VoxelType::UInt8: d[at] = uint8_t(v); break;
          case VoxelType::UInt16: put(d, at, uint16_t(v)); break;
          case VoxelType::Int16: put(d, at, int16_t(v)); break;
          case VoxelType::Float32: put(d, at, float(v)); break;
        }
      }
    return d;
  }

  // Header, extension flag and padding up to vox_offset, then the voxels.
  std::vector<uint8_t> file() const {
    std::vector<uint8_t> f = header();
    f.resize(std::max<size_t>(352, size_t(vox_offset)), 0);
    std::vector<uint8_t> d = data();
    f.insert(f.end(), d.begin(), d.end());
    return f;
  }
  std::string write(const std::string& name, bool gz = false) const {
    std::string path = tmp(name);
    write_file(path, gz ? gzip(file()) : file());
    return path;
  }
};

SeriesSpec spec_of(const std::string& path) {
  SeriesSpec s;
  s.path = path;
  return s;
}

// Physical value the loader must give for a voxel (scaled in double, then float32).
double expected_value(const Nifti& n, uint64_t i, uint64_t step) {
  double raw = stored_value(n.stored, i, step);
  bool scaled = std::isfinite(n.slope) && n.slope != 0 && !(n.slope == 1 && n.inter == 0);
  return scaled ? double(float(raw * double(n.slope) + (std::isfinite(n.inter) ? double(n.inter) : 0.0))) : raw;
}

// Opens the file, checks header-derived fields and every voxel of every selected step.
void check_round_trip(const Nifti& n, const std::string& path, std::vector<int> want_steps = {}) {
  SeriesSpec spec = spec_of(path);
  if (!want_steps.empty() && want_steps.size() < n.steps()) {
    int stride = want_steps.size() > 1 ? want_steps[1] - want_steps[0] : 1;
    spec.time = std::array<int, 3>{want_steps.front(), want_steps.back(), stride};
  }
  if (want_steps.empty())
    for (uint64_t s = 0; s < n.steps(); ++s) want_steps.push_back(int(s));
  VolumeSeries s = VolumeSeries::open(spec);
  bool scaled = n.slope != 0 && !(n.slope == 1 && n.inter == 0);
  CHECK(s.dims() == Dims{uint32_t(n.dim[1]), uint32_t(n.dim[2]), uint32_t(n.dim[3])});
  CHECK(s.type() == (scaled ? VoxelType::Float32 : n.stored));
  REQUIRE(s.step_count() == int(want_steps.size()));
  for (int k = 0; k < 3; ++k) CHECK(s.spacing()[size_t(k)] == Approx(std::fabs(n.pixdim[k + 1])));
  double lo = std::numeric_limits<double>::infinity(), hi = -lo;
  for (int i = 0; i < s.step_count(); ++i) {
    CHECK(s.time_index(i) == want_steps[size_t(i)]);
    Volume v = s.load(i);
    REQUIRE(v.bytes.size() == n.voxels() * voxel_size(s.type()));
    uint64_t mismatches = 0;
    for (uint64_t j = 0; j < n.voxels(); ++j) {
      double want = expected_value(n, j, uint64_t(want_steps[size_t(i)]));
      lo = std::min(lo, want);
      hi = std::max(hi, want);
      if (v.value(j) != want) {
        if (mismatches++ == 0) FAIL_CHECK("voxel " << j << " of step " << i << ": " << v.value(j) << " != " << want);
      }
    }
    CHECK(mismatches == 0);
  }
  ValueRange r = s.scan_range();
  CHECK(r.lo == lo);
  CHECK(r.hi == hi);
}

}  // namespace

TEST_CASE("NIfTI 3-D round trip for every datatype, .nii and .nii.gz, both byte orders") {
  for (const Code& c : kCodes)
    for (bool gz : {false, true})
      for (bool big : {false, true}) {
        Nifti n;
        n.set_type(c);
        n.big_endian = big;
        std::string name = std::string("vol3d_") + c.name + (big ? "_be" : "_le") + (gz ? ".nii.gz" : ".nii");
        INFO(name);
        check_round_trip(n, n.write(name, gz));
      }
}

TEST_CASE("NIfTI 4-D series for every datatype, with time selection") {
  for (const Code& c : kCodes)
    for (bool gz : {false, true}) {
      Nifti n;
      n.set_type(c);
      n.dim[0] = 4;
      n.dim[4] = 5;
      n.big_endian = c.code == 512;  // one big-endian series too
      std::string path = n.write(std::string("vol4d_") + c.name + (gz ? ".nii.gz" : ".nii"), gz);
      INFO(path);
      check_round_trip(n, path);                 // all steps
      check_round_trip(n, path, {1, 2, 3});      // --time 1:3
      check_round_trip(n, path, {0, 2, 4});      // --time 0:4:2
      check_round_trip(n, path, {4});            // the last one alone
      SeriesSpec spec = spec_of(path);
      spec.time = std::array<int, 3>{3, 5, 1};
      REQUIRE_THROWS_WITH(VolumeSeries::open(spec), Contains(path) && Contains("outside") && Contains("5 steps"));
    }
}

TEST_CASE("NIfTI dim[0] = 4 with one step, dims beyond dim[0] ignored") {
  Nifti n;
  n.dim[0] = 4;
  n.dim[4] = 1;
  check_round_trip(n, n.write("onestep4d.nii"));
  Nifti m;
  m.dim[4] = 0;  // dim[0] = 3: dim[4..7] mean nothing
  m.dim[5] = -7;
  check_round_trip(m, m.write("ignored_dims.nii"));
}

TEST_CASE("NIfTI scl_slope/scl_inter give float32 physical values") {
  struct Case {
    float slope, inter;
    bool scaled;
  };
  const Case cases[] = {{0.5f, -10.0f, true}, {2.0f, 0.0f, true},  {1.0f, 5.0f, true},
                        {-0.25f, 3.0f, true}, {1.0f, 0.0f, false}, {0.0f, 7.0f, false},
                        {std::numeric_limits<float>::quiet_NaN(), 4.0f, false}};
  for (const Code& c : kCodes)
    for (const Case& k : cases)
      for (bool gz : {false, true}) {
        Nifti n;
        n.set_type(c);
        n.slope = k.slope;
        n.inter = k.inter;
        n.dim[0] = 4;
        n.dim[4] = 3;
        n.big_endian = c.code == 4;
        std::string path = n.write("scaled_" + std::string(c.name) + (gz ? ".nii.gz" : ".nii"), gz);
        INFO(path << " slope " << k.slope << " inter " << k.inter);
        VolumeSeries s = VolumeSeries::open(spec_of(path));
        CHECK(s.type() == (k.scaled ? VoxelType::Float32 : c.type));
        if (std::isnan(k.slope)) {
          // A NaN slope means unscaled: the stored values come back as they are.
          Volume v = s.load(1);
          for (uint64_t j = 0; j < n.voxels(); ++j) REQUIRE(v.value(j) == stored_value(c.type, j, 1));
          continue;
        }
        check_round_trip(n, path);
        check_round_trip(n, path, {2});  // a later step of a scaled gzip stream skips stored bytes
      }
  // Known numbers, not just the formula: int16 -32768 * 0.5 - 10 = -16394.
  Nifti n;
  n.slope = 0.5f;
  n.inter = -10.0f;
  Volume v = VolumeSeries::open(spec_of(n.write("scaled_known.nii"))).load(0);
  CHECK(v.type == VoxelType::Float32);
  CHECK(v.value(0) == -16394.0);
  CHECK(v.value(1) == (2741.0 - 32768.0) * 0.5 - 10.0);
}

TEST_CASE("NIfTI scaling to non-finite values counts them and strict mode rejects them") {
  Nifti n;
  n.set_type(kCodes[2]);  // float32
  n.slope = 3.0e38f;      // overflows float32 for |raw| > 1.13
  std::string path = n.write("overflow.nii");
  Volume v = VolumeSeries::open(spec_of(path)).load(0);
  CHECK(v.nonfinite_count > 0);
  CHECK(std::isnan(v.value(0)));  // raw -15, scaled -4.5e39: not a float32
  SeriesSpec strict = spec_of(path);
  strict.strict = true;
  REQUIRE_THROWS_WITH(VolumeSeries::open(strict).load(0), Contains(path) && Contains("non-finite"));
}

TEST_CASE("NIfTI header details: vox_offset, pixdim, extensions, options") {
  SECTION("vox_offset past an extension") {
    Nifti n;
    n.vox_offset = 480;
    std::vector<uint8_t> f = n.file();
    f[348] = 1;  // extension flag; the bytes up to vox_offset are skipped
    std::string path = tmp("extension.nii");
    write_file(path, f);
    check_round_trip(n, path);
    write_file(tmp("extension.nii.gz"), gzip(f));
    check_round_trip(n, tmp("extension.nii.gz"));
  }
  SECTION("negative pixdim is its absolute value; zero or NaN counts as 1") {
    Nifti n;
    n.pixdim[1] = -1.5f;
    n.pixdim[2] = 0.0f;
    n.pixdim[3] = std::numeric_limits<float>::quiet_NaN();
    VolumeSeries s = VolumeSeries::open(spec_of(n.write("pixdim.nii")));
    CHECK(s.spacing()[0] == 1.5);
    CHECK(s.spacing()[1] == 1.0);
    CHECK(s.spacing()[2] == 1.0);
  }
  SECTION("--spacing wins; --dims and --type must agree with the header") {
    Nifti n;
    std::string path = n.write("options.nii");
    SeriesSpec spec = spec_of(path);
    spec.spacing = std::array<double, 3>{3, 4, 5};
    CHECK(VolumeSeries::open(spec).spacing()[2] == 5);
    spec = spec_of(path);
    spec.type = VoxelType::Int16;
    spec.dims = Dims{6, 5, 4};
    CHECK(VolumeSeries::open(spec).type() == VoxelType::Int16);
    spec.type = VoxelType::UInt8;
    REQUIRE_THROWS_WITH(VolumeSeries::open(spec), Contains(path) && Contains("voxel type uint8") && Contains("int16"));
    spec = spec_of(path);
    spec.dims = Dims{6, 5, 3};
    REQUIRE_THROWS_WITH(VolumeSeries::open(spec), Contains(path) && Contains("dims 6x5x3"));
    spec.names.dims = "--dims";  // the CLI's name for the field
    REQUIRE_THROWS_WITH(VolumeSeries::open(spec), Contains(path) && Contains("--dims 6x5x3"));
  }
  SECTION("a longer file than needed is fine") {
    Nifti n;
    std::vector<uint8_t> f = n.file();
    f.resize(f.size() + 100, 0xAB);
    write_file(tmp("trailing.nii"), f);
    check_round_trip(n, tmp("trailing.nii"));
  }
}

TEST_CASE("NIfTI is detected by magic under other names, and in .hdr/.img pairs") {
  SECTION("plain and gzip files without a NIfTI name") {
    Nifti n;
    n.set_type(kCodes[2]);
    n.dim[0] = 4;
    n.dim[4] = 2;
    check_round_trip(n, n.write("magic_only.dat"));
    check_round_trip(n, n.write("magic_only_gz.bin", true));
    check_round_trip(n, n.write("no_extension", true), {1});
  }
  SECTION(".hdr/.img pair, opened by either name") {
    for (bool big : {false, true}) {
      Nifti n;
      n.set_type(kCodes[3]);
      n.big_endian = big;
      n.dim[0] = 4;
      n.dim[4] = 3;
      std::memcpy(n.magic, "ni1", 4);
      n.vox_offset = 0;
      n.slope = 0.25f;
      n.inter = 1.0f;
      std::string base = std::string("pair_") + (big ? "be" : "le");
      write_file(tmp(base + ".hdr"), n.header());
      write_file(tmp(base + ".img"), n.data());
      check_round_trip(n, tmp(base + ".hdr"));
      check_round_trip(n, tmp(base + ".img"), {0, 2});
    }
  }
  SECTION("a pair without its .img") {
    Nifti n;
    std::memcpy(n.magic, "ni1", 4);
    write_file(tmp("lonely.hdr"), n.header());
    fs::remove(tmp("lonely.img"));
    REQUIRE_THROWS_WITH(VolumeSeries::open(spec_of(tmp("lonely.hdr"))),
                        Contains("lonely.img") && Contains("not found") && Contains("lonely.hdr"));
  }
  SECTION("raw files are still raw even if they are 348+ bytes") {
    std::vector<uint8_t> raw(12 * 5 * 4 * 2, 0);
    raw[0] = 0x5c;  // 348 little endian in the first bytes, but no magic
    raw[1] = 0x01;
    std::string path = tmp("plain_12x5x4_int16.raw");
    write_file(path, raw);
    VolumeSeries s = VolumeSeries::open(spec_of(path));
    CHECK(s.type() == VoxelType::Int16);
    CHECK(s.load(0).value(0) == 348);
  }
}

TEST_CASE("NIfTI bad headers give one-line errors naming the file and the problem") {
  auto expect_error = [](const std::string& path, const std::vector<std::string>& parts, bool on_load = false) {
    INFO(path);
    try {
      VolumeSeries s = VolumeSeries::open(spec_of(path));
      if (on_load) s.load(s.step_count() - 1);
      FAIL("no error for " << path);
    } catch (const Error& e) {
      std::string msg = e.what();
      INFO(msg);
      CHECK(msg.find('\n') == std::string::npos);
      CHECK(msg.find(path) != std::string::npos);
      for (const std::string& p : parts) CHECK(msg.find(p) != std::string::npos);
    }
  };
  Nifti good;

  SECTION("truncated header") {
    std::vector<uint8_t> f = good.file();
    f.resize(200);
    write_file(tmp("short_header.nii"), f);
    expect_error(tmp("short_header.nii"), {"truncated NIfTI header", "200", "348"});
    write_file(tmp("short_header.nii.gz"), gzip(f));
    expect_error(tmp("short_header.nii.gz"), {"truncated NIfTI header", "inflated", "200", "348"});
    std::vector<uint8_t> z = gzip(good.file());
    z.resize(12);  // the gzip header and hardly any deflate data
    write_file(tmp("cut_header.nii.gz"), z);
    expect_error(tmp("cut_header.nii.gz"), {"header", "348"});
    write_file(tmp("empty.nii"), {});
    expect_error(tmp("empty.nii"), {"truncated NIfTI header", "0 bytes"});
  }
  SECTION("bad sizeof_hdr and bad magic") {
    Nifti n;
    n.sizeof_hdr = 123;
    expect_error(n.write("bad_size.nii"), {"sizeof_hdr", "123", "348"});
    n.sizeof_hdr = 540;
    expect_error(n.write("nifti2.nii"), {"NIfTI-2"});
    Nifti m;
    std::memcpy(m.magic, "n+2", 4);
    expect_error(m.write("bad_magic.nii"), {"bad NIfTI magic", "n+2\\x00"});
    std::memset(m.magic, 0, 4);  // Analyze 7.5
    expect_error(m.write("analyze.nii.gz", true), {"bad NIfTI magic", "Analyze"});
  }
  SECTION("dim[0] outside 3..4") {
    for (int16_t d0 : {int16_t(0), int16_t(2), int16_t(5), int16_t(-3)}) {
      Nifti n;
      n.dim[0] = d0;
      expect_error(n.write("dim0_" + std::to_string(d0 + 10) + ".nii"), {"dim[0] = " + std::to_string(d0), "3", "4"});
    }
  }
  SECTION("a zero or negative dimension") {
    for (int i = 1; i <= 4; ++i)
      for (int16_t v : {int16_t(0), int16_t(-2)}) {
        Nifti n;
        n.dim[0] = 4;
        n.dim[i] = v;
        expect_error(n.write("baddim_" + std::to_string(i) + "_" + std::to_string(-v) + ".nii"),
                     {"dim[" + std::to_string(i) + "] = " + std::to_string(v), "positive"});
      }
  }
  SECTION("file shorter than vox_offset + data size") {
    std::vector<uint8_t> f = good.file();  // 352 + 6*5*4*2 = 592 bytes
    f.resize(f.size() - 1);
    write_file(tmp("short_data.nii"), f);
    expect_error(tmp("short_data.nii"), {"591 bytes", "592", "vox_offset 352"});
    Nifti far = good;
    far.vox_offset = 100000;
    std::vector<uint8_t> g = good.file();
    std::vector<uint8_t> h = far.header();
    std::copy(h.begin(), h.end(), g.begin());
    write_file(tmp("far_offset.nii"), g);
    expect_error(tmp("far_offset.nii"), {"592 bytes", "100240"});
  }
  SECTION("vox_offset below 352 or not whole") {
    Nifti n;
    n.vox_offset = 348;
    expect_error(n.write("low_offset.nii"), {"vox_offset 348", "352"});
    n.vox_offset = 360.5f;
    expect_error(n.write("frac_offset.nii"), {"vox_offset 360.5"});
  }
  SECTION("truncated gzip stream") {
    Nifti n;
    n.dim[0] = 4;
    n.dim[4] = 3;
    std::vector<uint8_t> z = gzip(n.file());
    std::vector<uint8_t> cut(z.begin(), z.begin() + long(z.size() * 2 / 3));
    write_file(tmp("cut.nii.gz"), cut);
    expect_error(tmp("cut.nii.gz"), {"truncated gzip"}, true);
    // A complete stream whose data are short is caught on load too, with both sizes.
    std::vector<uint8_t> f = n.file();
    f.resize(f.size() - 10);
    write_file(tmp("short_stream.nii.gz"), gzip(f));
    expect_error(tmp("short_stream.nii.gz"), {"inflates to only " + std::to_string(f.size()), std::to_string(f.size() + 10)},
                 true);
  }
  SECTION("unsupported datatypes") {
    const std::pair<int16_t, const char*> bad[] = {{8, "int32"},   {64, "float64"}, {32, "complex64"},
                                                   {128, "RGB24"}, {256, "int8"},   {0, "unknown"},
                                                   {3, "not a NIfTI datatype"}};
    for (const auto& [code, name] : bad) {
      Nifti n;
      n.datatype = code;
      expect_error(n.write("dtype_" + std::to_string(code) + ".nii.gz", true),
                   {"datatype " + std::to_string(code), name, "not supported"});
    }
  }
  SECTION("ni1 magic in a gzip file") {
    Nifti n;
    std::memcpy(n.magic, "ni1", 4);
    expect_error(n.write("pair_gz.hdr", true), {"gzip", "pairs"});
  }
  SECTION("a degenerate orientation matrix") {
    Nifti n;
    n.sform_code = 1;
    n.srow[0][0] = 1;
    n.srow[1][1] = 1;  // voxel axis 2 has no direction
    expect_error(n.write("sform_zero_column.nii"), {"NIfTI sform", "voxel axis 2", "zero column"});
    n.srow[0][2] = 1;  // axes 0 and 2 both along R
    expect_error(n.write("sform_same_axis.nii"), {"NIfTI sform", "degenerate", "voxel axes 0 and 2"});
    n.srow[0][2] = 0.5f;
    n.srow[1][2] = 0.5f;  // axis 2 in the plane of axes 0 and 1
    expect_error(n.write("sform_coplanar.nii.gz", true), {"NIfTI sform", "degenerate", "one plane"});
    n.srow[2][2] = std::numeric_limits<float>::quiet_NaN();
    expect_error(n.write("sform_nan.nii"), {"NIfTI sform", "non-finite"});
    Nifti q;
    q.qform_code = 1;
    q.quatern[0] = std::numeric_limits<float>::infinity();
    expect_error(q.write("qform_inf.nii"), {"NIfTI qform", "non-finite"});
  }
}

namespace {

using FileVoxel = std::function<std::array<uint32_t, 3>(uint32_t, uint32_t, uint32_t)>;

// Every voxel of every step: array voxel (x, y, z) of the loaded series holds
// file voxel from(x, y, z) (file axes i, j, k); read_into over several threads
// and small pieces delivers the same bytes.
void check_oriented(const Nifti& n, const std::string& path, Dims want, std::array<double, 3> spacing,
                    const FileVoxel& from, const std::string& text) {
  INFO(path);
  VolumeSeries s = VolumeSeries::open(spec_of(path));
  CHECK(s.orientation().text() == text);
  REQUIRE(s.dims() == want);
  for (int k = 0; k < 3; ++k) CHECK(s.spacing()[size_t(k)] == Approx(spacing[size_t(k)]));
  REQUIRE(s.step_count() == int(n.steps()));
  const uint32_t fx = uint32_t(n.dim[1]), fy = uint32_t(n.dim[2]);
  for (int step = 0; step < s.step_count(); ++step) {
    const Volume v = s.load(step);
    uint64_t mismatches = 0;
    for (uint32_t z = 0; z < want.z; ++z)
      for (uint32_t y = 0; y < want.y; ++y)
        for (uint32_t x = 0; x < want.x; ++x) {
          const std::array<uint32_t, 3> f = from(x, y, z);
          const double expected = expected_value(n, (uint64_t(f[2]) * fy + f[1]) * fx + f[0], uint64_t(step));
          if (v.value(x, y, z) != expected && mismatches++ == 0)
            FAIL_CHECK("step " << step << " voxel " << x << "," << y << "," << z << ": " << v.value(x, y, z)
                               << " != " << expected);
        }
    CHECK(mismatches == 0);
    ReadOptions ro;
    ro.threads = 3;
    ro.piece_bytes = 64;
    std::vector<uint8_t> into(size_t(s.step_bytes()));
    s.read_into(step, into.data(), ro);
    CHECK(into == v.bytes);
  }
}

// An sform of the default spacings 0.5, 0.75, 2.5 along the axes.
Nifti with_sform(float xx, float yy, float zz) {
  Nifti n;
  n.sform_code = 1;
  n.srow[0][0] = xx;
  n.srow[1][1] = yy;
  n.srow[2][2] = zz;
  return n;
}

}  // namespace

TEST_CASE("NIfTI orientation: the sform, else the qform, reorders voxels along RAS+") {
  const Dims file{6, 5, 4};
  const std::array<double, 3> sp{0.5, 0.75, 2.5};
  const FileVoxel same = [](uint32_t x, uint32_t y, uint32_t z) { return std::array<uint32_t, 3>{x, y, z}; };

  SECTION("no orientation codes: file order, read without reordering") {
    Nifti n;
    n.srow[0][0] = -1;  // ignored: sform_code 0
    const std::string path = n.write("orient_none.nii");
    check_oriented(n, path, file, sp, same, "file order");
    CHECK(VolumeSeries::open(spec_of(path)).orientation().identity());
    CHECK_FALSE(VolumeSeries::open(spec_of(path)).orientation().from_header);
  }
  SECTION("an identity sform: RAS+ already, no reordering") {
    Nifti n = with_sform(0.5f, 0.75f, 2.5f);
    const std::string path = n.write("orient_identity.nii");
    check_oriented(n, path, file, sp, same, "x+R y+A z+S");
    const Orientation o = VolumeSeries::open(spec_of(path)).orientation();
    CHECK(o.identity());
    CHECK(o.from_header);
    CHECK(o.note.empty());
  }
  SECTION("an sform flipping x: the data reversed along x, every byte order, gzip, scaling and 4-D") {
    for (bool gz : {false, true})
      for (bool big : {false, true})
        for (bool scaled : {false, true}) {
          Nifti n = with_sform(-0.5f, 0.75f, 2.5f);
          n.big_endian = big;
          n.dim[0] = 4;
          n.dim[4] = 2;  // two steps back to back
          if (scaled) n.slope = 2, n.inter = -3;
          const std::string path = n.write(std::string("orient_flipx_") + (big ? "be" : "le") + (scaled ? "_scaled" : "") +
                                           (gz ? ".nii.gz" : ".nii"), gz);
          check_oriented(n, path, file, sp, [](uint32_t x, uint32_t y, uint32_t z) {
            return std::array<uint32_t, 3>{5 - x, y, z};
          }, "x+R y+A z+S");
          CHECK_FALSE(VolumeSeries::open(spec_of(path)).orientation().identity());
        }
  }
  SECTION("an sform permuting the axes permutes dims, spacing and voxels") {
    Nifti n;
    n.sform_code = 2;
    n.srow[1][0] = 0.5f;   // file i runs along A
    n.srow[2][1] = 0.75f;  // j along S
    n.srow[0][2] = 2.5f;   // k along R
    const std::string path = n.write("orient_permuted.nii");
    check_oriented(n, path, Dims{4, 6, 5}, {2.5, 0.5, 0.75}, [](uint32_t x, uint32_t y, uint32_t z) {
      return std::array<uint32_t, 3>{y, z, x};
    }, "x+R y+A z+S");
    const Orientation o = VolumeSeries::open(spec_of(path)).orientation();
    CHECK(o.file_axis == std::array<int, 3>{2, 0, 1});
    CHECK(o.flipped == std::array<bool, 3>{false, false, false});
  }
  SECTION("the sform wins over the qform") {
    Nifti n = with_sform(-0.5f, 0.75f, 2.5f);
    n.qform_code = 1;
    n.pixdim[0] = -1;  // the qform alone would flip z
    check_oriented(n, n.write("orient_sform_first.nii"), file, sp, [](uint32_t x, uint32_t y, uint32_t z) {
      return std::array<uint32_t, 3>{5 - x, y, z};
    }, "x+R y+A z+S");
  }
  SECTION("qform: qfac -1 flips z, a half turn about z flips x and y") {
    Nifti n;
    n.qform_code = 1;
    n.pixdim[0] = -1;
    check_oriented(n, n.write("orient_qfac.nii"), file, sp, [](uint32_t x, uint32_t y, uint32_t z) {
      return std::array<uint32_t, 3>{x, y, 3 - z};
    }, "x+R y+A z+S");
    Nifti h;
    h.qform_code = 1;
    h.quatern[2] = 1;  // d = 1: 180 degrees about z
    check_oriented(h, h.write("orient_half_turn.nii.gz", true), file, sp, [](uint32_t x, uint32_t y, uint32_t z) {
      return std::array<uint32_t, 3>{5 - x, 4 - y, z};
    }, "x+R y+A z+S");
    // A quarter turn about z (b = c = 0, d = sin 45): file i along A, j along L.
    Nifti q;
    q.qform_code = 1;
    q.quatern[2] = float(std::sqrt(0.5));
    check_oriented(q, q.write("orient_quarter_turn.nii"), Dims{5, 6, 4}, {0.75, 0.5, 2.5},
                   [](uint32_t x, uint32_t y, uint32_t z) { return std::array<uint32_t, 3>{y, 4 - x, z}; },
                   "x+R y+A z+S");
  }
  SECTION("an oblique sform: the nearest axes and a note naming the file and the angle") {
    const double t = 9.3 * M_PI / 180;
    Nifti n = with_sform(float(0.5 * std::cos(t)), float(0.75 * std::cos(t)), 2.5f);
    n.srow[0][1] = float(-0.75 * std::sin(t));
    n.srow[1][0] = float(0.5 * std::sin(t));
    n.srow[2][2] = -2.5f;  // and z mirrored
    const std::string path = n.write("orient_oblique.nii");
    check_oriented(n, path, file, sp, [](uint32_t x, uint32_t y, uint32_t z) {
      return std::array<uint32_t, 3>{x, y, 3 - z};
    }, "x+R y+A z+S");
    const std::string note = VolumeSeries::open(spec_of(path)).orientation().note;
    CHECK(note == path + ": orientation is oblique (9.3\u00b0 from the axes); rendered along the nearest axes");
    CHECK(VolumeSeries::open(spec_of(with_sform(1, 1, 1).write("orient_straight.nii"))).orientation().note.empty());
  }
  SECTION("--flip mirrors array axes after the header's orientation") {
    Nifti n = with_sform(-0.5f, 0.75f, 2.5f);
    SeriesSpec spec = spec_of(n.write("orient_flip_after.nii"));
    spec.flip = {true, false, true};
    const VolumeSeries s = VolumeSeries::open(spec);
    CHECK(s.orientation().text() == "x+L y+A z+I");
    const Volume v = s.load(0);
    for (uint32_t z = 0; z < 4; ++z)
      for (uint32_t y = 0; y < 5; ++y)
        for (uint32_t x = 0; x < 6; ++x) REQUIRE(v.value(x, y, z) == expected_value(n, (uint64_t(3 - z) * 5 + y) * 6 + x, 0));
  }
}

