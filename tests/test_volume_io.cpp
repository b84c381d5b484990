// Volume file I/O: round trips for every format and voxel type, time series,
// range scans, non-finite voxels, orientation (NRRD space directions, --flip,
// a sidecar's flip), and one test per kind of bad input.
#include <zlib.h>

#include <catch2/catch.hpp>
#include <cmath>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <functional>
#include <limits>
#include <nlohmann/json.hpp>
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

const VoxelType kTypes[] = {VoxelType::UInt8, VoxelType::UInt16, VoxelType::Int16, VoxelType::Float32};
const Dims kDims{7, 5, 3};

std::string tmp(const std::string& name) {
  fs::path dir = fs::path(TVRAY_TEST_TMP);
  fs::create_directories(dir);
  return (dir / name).string();
}

void write_text(const std::string& path, const std::string& text) {
  write_file(path, std::vector<uint8_t>(text.begin(), text.end()));
}

std::vector<uint8_t> concat(std::vector<uint8_t> a, const std::vector<uint8_t>& b) {
  a.insert(a.end(), b.begin(), b.end());
  return a;
}

std::vector<uint8_t> text_bytes(const std::string& s) { return std::vector<uint8_t>(s.begin(), s.end()); }

std::vector<uint8_t> swap_bytes(std::vector<uint8_t> b, size_t size) {
  for (size_t i = 0; i + size <= b.size(); i += size) std::reverse(b.begin() + long(i), b.begin() + long(i + size));
  return b;
}

// A value per voxel that differs between voxels and steps and covers the type's extremes.
double pattern_value(VoxelType t, uint64_t i, int seed) {
  switch (t) {
    case VoxelType::UInt8: return i == 0 ? 255 : double((i * 7 + uint64_t(seed) * 13) % 256);
    case VoxelType::UInt16: return i == 0 ? 65535 : double((i * 2741 + uint64_t(seed) * 977) % 65536);
    case VoxelType::Int16: return i == 0 ? -32768 : double(int64_t((i * 2741 + uint64_t(seed) * 977) % 65536) - 32768);
    case VoxelType::Float32: return double(float((double(i) - 40.0) * 0.375 + seed * 1.5 + (i == 1 ? 3.0e30 : 0.0)));
  }
  return 0;
}

Volume make_volume(VoxelType t, Dims d, int seed, std::array<double, 3> spacing = {1, 1, 1}) {
  Volume v;
  v.dims = d;
  v.type = t;
  v.spacing = spacing;
  v.bytes.resize(d.count() * voxel_size(t));
  for (uint64_t i = 0; i < d.count(); ++i) {
    double x = pattern_value(t, i, seed);
    uint8_t* p = v.bytes.data() + i * voxel_size(t);
    if (t == VoxelType::UInt8) {
      *p = uint8_t(x);
    } else if (t == VoxelType::UInt16) {
      uint16_t u = uint16_t(x);
      std::memcpy(p, &u, 2);
    } else if (t == VoxelType::Int16) {
      int16_t s = int16_t(x);
      std::memcpy(p, &s, 2);
    } else {
      float f = float(x);
      std::memcpy(p, &f, 4);
    }
  }
  return v;
}

// Every voxel of `v` must match the generated pattern.
void check_volume(const Volume& v, VoxelType t, Dims d, int seed) {
  REQUIRE(v.dims == d);
  REQUIRE(v.type == t);
  REQUIRE(v.bytes.size() == d.count() * voxel_size(t));
  uint64_t bad = 0, first_bad = 0;
  for (uint64_t i = 0; i < d.count(); ++i)
    if (v.value(i) != pattern_value(t, i, seed) && bad++ == 0) first_bad = i;
  INFO("first mismatch at voxel " << first_bad << ": got " << v.value(first_bad) << ", expected "
                                  << pattern_value(t, first_bad, seed));
  REQUIRE(bad == 0);
  REQUIRE(v.nonfinite_count == 0);
}

void check_spacing(const std::array<double, 3>& got, const std::array<double, 3>& want) {
  for (int i = 0; i < 3; ++i) REQUIRE(got[i] == Approx(want[i]).epsilon(1e-12));
}

const char* nrrd_type(VoxelType t, int spelling) {
  // Exercise several NRRD spellings of each type.
  static const char* names[4][3] = {{"uchar", "unsigned char", "uint8"},
                                    {"ushort", "unsigned short", "uint16"},
                                    {"short", "int16", "signed short"},
                                    {"float", "float", "float"}};
  return names[int(t)][spelling % 3];
}

SeriesSpec spec_of(const std::string& path) {
  SeriesSpec s;
  s.path = path;
  return s;
}

std::string tname(VoxelType t) { return voxel_type_name(t); }

}  // namespace

TEST_CASE("parse_dims, parse_voxel_type, parse_time_range, to_string", "[volume]") {
  Dims d = parse_dims("256,256,108", "--dims");
  REQUIRE(d == Dims{256, 256, 108});
  REQUIRE(parse_dims("180x90x19", "--dims") == Dims{180, 90, 19});
  REQUIRE(to_string(Dims{256, 256, 108}) == "256x256x108");
  REQUIRE(parse_dims(to_string(Dims{3, 4, 5}), "x") == Dims{3, 4, 5});
  REQUIRE_THROWS_WITH(parse_dims("10,10", "--dims"), Contains("--dims") && Contains("10,10"));
  REQUIRE_THROWS_WITH(parse_dims("a,b,c", "--dims"), Contains("--dims"));
  REQUIRE_THROWS_WITH(parse_dims("0,10,10", "--dims"), Contains("--dims") && Contains("zero"));
  REQUIRE_THROWS_WITH(parse_dims("100000,100000,1000", "--dims"), Contains("--dims") && Contains("2^40"));
  REQUIRE_THROWS_WITH(parse_dims("5000000000x1x1", "--dims"), Contains("2^40"));
  REQUIRE_THROWS_WITH(parse_dims("4294967295,4294967295,4294967295", "--dims"), Contains("2^40"));
  REQUIRE(parse_dims("1048576,1024,1024", "--dims").count() == (uint64_t(1) << 40));  // exactly the limit is fine

  REQUIRE(parse_voxel_type("uint8", "t") == VoxelType::UInt8);
  REQUIRE(parse_voxel_type("unsigned char", "t") == VoxelType::UInt8);
  REQUIRE(parse_voxel_type("uint8_t", "t") == VoxelType::UInt8);
  REQUIRE(parse_voxel_type("ushort", "t") == VoxelType::UInt16);
  REQUIRE(parse_voxel_type("unsigned short", "t") == VoxelType::UInt16);
  REQUIRE(parse_voxel_type("short", "t") == VoxelType::Int16);
  REQUIRE(parse_voxel_type("int16", "t") == VoxelType::Int16);
  REQUIRE(parse_voxel_type("float", "t") == VoxelType::Float32);
  REQUIRE(parse_voxel_type("float32", "t") == VoxelType::Float32);
  for (VoxelType t : kTypes) REQUIRE(parse_voxel_type(voxel_type_name(t), "t") == t);
  REQUIRE(voxel_size(VoxelType::UInt8) == 1);
  REQUIRE(voxel_size(VoxelType::UInt16) == 2);
  REQUIRE(voxel_size(VoxelType::Int16) == 2);
  REQUIRE(voxel_size(VoxelType::Float32) == 4);
  REQUIRE_THROWS_WITH(parse_voxel_type("complex64", "--type"), Contains("--type") && Contains("complex64"));
  REQUIRE_THROWS_WITH(parse_voxel_type("double", "a.nrrd"), Contains("a.nrrd") && Contains("double"));

  REQUIRE(parse_time_range("0:11") == std::array<int, 3>{0, 11, 1});
  REQUIRE(parse_time_range("2:10:4") == std::array<int, 3>{2, 10, 4});
  REQUIRE_THROWS_WITH(parse_time_range("5:2"), Contains("time range '5:2'"));
  REQUIRE_THROWS_WITH(parse_time_range("5:2", "--time"), Contains("--time '5:2'"));
  REQUIRE_THROWS_WITH(parse_time_range("1:3:0"), Contains("STRIDE"));
  REQUIRE_THROWS_WITH(parse_time_range("abc"), Contains("FIRST:LAST"));
  REQUIRE_THROWS_WITH(parse_time_range("3"), Contains("FIRST:LAST"));
}

TEST_CASE("raw files with explicit dims and type", "[volume]") {
  for (VoxelType t : kTypes) {
    INFO("type " << tname(t));
    std::string path = tmp("spec_" + tname(t) + ".raw");
    write_file(path, make_volume(t, kDims, 3).bytes);
    SeriesSpec spec = spec_of(path);
    spec.dims = kDims;
    spec.type = t;
    spec.spacing = std::array<double, 3>{0.5, 0.75, 2.0};
    VolumeSeries s = VolumeSeries::open(spec);
    REQUIRE(s.step_count() == 1);
    REQUIRE(s.time_index(0) == 0);
    REQUIRE(s.step_file(0) == path);
    REQUIRE(s.dims() == kDims);
    REQUIRE(s.type() == t);
    check_spacing(s.spacing(), {0.5, 0.75, 2.0});
    Volume v = s.load(0);
    check_volume(v, t, kDims, 3);
    check_spacing(v.spacing, {0.5, 0.75, 2.0});
    REQUIRE(v.source == path);
    // value(x, y, z) is x fastest.
    REQUIRE(v.value(2, 3, 1) == pattern_value(t, (1 * 5 + 3) * 7 + 2, 3));
  }
}

TEST_CASE("raw files with Open SciVis names, 3-D and 4-D", "[volume]") {
  for (VoxelType t : kTypes) {
    INFO("type " << tname(t));
    std::string path = tmp("head_ct_7x5x3_" + tname(t) + ".raw");
    write_file(path, make_volume(t, kDims, 1).bytes);
    VolumeSeries s = VolumeSeries::open(spec_of(path));
    REQUIRE(s.step_count() == 1);
    REQUIRE(s.type() == t);
    check_spacing(s.spacing(), {1, 1, 1});
    check_volume(s.load(0), t, kDims, 1);

    std::string path4 = tmp("ocean_temp_4d_7x5x3x4_" + tname(t) + ".raw");
    std::vector<uint8_t> all;
    for (int k = 0; k < 4; ++k) all = concat(all, make_volume(t, kDims, 10 + k).bytes);
    write_file(path4, all);
    VolumeSeries s4 = VolumeSeries::open(spec_of(path4));
    REQUIRE(s4.step_count() == 4);
    for (int k = 0; k < 4; ++k) {
      REQUIRE(s4.time_index(k) == k);
      check_volume(s4.load(k), t, kDims, 10 + k);
    }
    // --time indexes the steps of one file.
    SeriesSpec sel = spec_of(path4);
    sel.time = std::array<int, 3>{1, 3, 2};
    VolumeSeries s2 = VolumeSeries::open(sel);
    REQUIRE(s2.step_count() == 2);
    REQUIRE(s2.time_index(0) == 1);
    REQUIRE(s2.time_index(1) == 3);
    check_volume(s2.load(1), t, kDims, 13);
  }
}

TEST_CASE("raw files with JSON sidecars, single and multi-step", "[volume]") {
  for (VoxelType t : kTypes) {
    INFO("type " << tname(t));
    std::string path = tmp("side_" + tname(t) + ".raw");
    write_raw_with_sidecar({make_volume(t, kDims, 5, {0.9570312, 0.9570312, 1.5})}, path);
    std::string json_path = tmp("side_" + tname(t) + ".json");
    REQUIRE(fs::exists(json_path));
    REQUIRE_FALSE(fs::exists(path + ".tmp"));
    REQUIRE_FALSE(fs::exists(json_path + ".tmp"));
    nlohmann::json j = nlohmann::json::parse(std::ifstream(json_path));
    REQUIRE(j["dims"] == nlohmann::json({7, 5, 3}));
    REQUIRE(j["dtype"] == tname(t));
    REQUIRE(j["time_steps"] == 1);
    REQUIRE(j["spacing"][2].get<double>() == 1.5);

    VolumeSeries s = VolumeSeries::open(spec_of(path));
    REQUIRE(s.step_count() == 1);
    check_spacing(s.spacing(), {0.9570312, 0.9570312, 1.5});
    Volume v = s.load(0);
    check_volume(v, t, kDims, 5);
    check_spacing(v.spacing, {0.9570312, 0.9570312, 1.5});

    // The sidecar itself may be given as the volume.
    VolumeSeries sj = VolumeSeries::open(spec_of(json_path));
    check_volume(sj.load(0), t, kDims, 5);

    std::string multi = tmp("multi_" + tname(t) + ".raw");
    std::vector<Volume> steps;
    for (int k = 0; k < 3; ++k) steps.push_back(make_volume(t, kDims, 20 + k, {2.0, 2.0, 2.2}));
    write_raw_with_sidecar(steps, multi);
    VolumeSeries m = VolumeSeries::open(spec_of(multi));
    REQUIRE(m.step_count() == 3);
    check_spacing(m.spacing(), {2.0, 2.0, 2.2});
    for (int k = 0; k < 3; ++k) check_volume(m.load(k), t, kDims, 20 + k);
    SeriesSpec sel = spec_of(multi);
    sel.time = std::array<int, 3>{2, 2, 1};
    VolumeSeries one = VolumeSeries::open(sel);
    REQUIRE(one.step_count() == 1);
    REQUIRE(one.time_index(0) == 2);
    check_volume(one.load(0), t, kDims, 22);
  }
}

TEST_CASE("sidecar in the format of the real data sets, and precedence", "[volume]") {
  // The same keys and nesting as shared/data/real/*.json, with extra keys that must be ignored.
  std::string path = tmp("fmri_like_3x5x7x2_uint8.raw");  // the name is wrong on purpose: the sidecar wins
  std::vector<uint8_t> data = concat(make_volume(VoxelType::UInt16, kDims, 1).bytes,
                                     make_volume(VoxelType::UInt16, kDims, 2).bytes);
  write_file(path, data);
  nlohmann::json j = {
      {"file", "fmri_like_3x5x7x2_uint8.raw"},
      {"dims", {7, 5, 3}},
      {"dtype", "uint16"},
      {"endianness", "little"},
      {"layout", "x fastest, then y, then z, then t (volumes back to back)"},
      {"spacing", {2.0, 2.0, 2.1999990940093994}},
      {"time_steps", 2},
      {"bytes", data.size()},
      {"value_range", {0.0, 1162.0}},
      {"source", "test"},
      {"nifti_affine", {{-2.0, 0.0, 0.0, 117.8}, {0.0, 1.97, -0.35, -35.7}, {0.0, 0.32, 2.17, -7.2}, {0, 0, 0, 1}}},
      {"emptiness", {{"lo", 0.0}, {"hi", 1162.0}, {"empty_bricks_16^3_at_5pct", 0.39}}},
      {"depth_m", {0.0, 10.0, 20.0}},
  };
  write_text(tmp("fmri_like_3x5x7x2_uint8.json"), j.dump(2));
  VolumeSeries s = VolumeSeries::open(spec_of(path));
  REQUIRE(s.dims() == kDims);
  REQUIRE(s.type() == VoxelType::UInt16);
  REQUIRE(s.step_count() == 2);
  check_spacing(s.spacing(), {2.0, 2.0, 2.1999990940093994});
  check_volume(s.load(1), VoxelType::UInt16, kDims, 2);

  // Explicit options win over the sidecar.
  SeriesSpec spec = spec_of(path);
  spec.dims = Dims{3, 5, 7};
  spec.type = VoxelType::Int16;
  spec.spacing = std::array<double, 3>{1, 2, 3};
  VolumeSeries o = VolumeSeries::open(spec);
  REQUIRE(o.dims() == (Dims{3, 5, 7}));
  REQUIRE(o.type() == VoxelType::Int16);
  REQUIRE(o.step_count() == 2);
  check_spacing(o.spacing(), {1, 2, 3});
  Volume v = o.load(0);
  int16_t raw0;
  std::memcpy(&raw0, data.data() + 2 * 4, 2);
  REQUIRE(v.value(4) == raw0);
}

TEST_CASE("NRRD attached raw and gzip, detached, big endian, skips, 4-D", "[volume]") {
  int spelling = 0;
  for (VoxelType t : kTypes) {
    INFO("type " << tname(t));
    const std::string ty = nrrd_type(t, spelling++);
    const std::vector<uint8_t> le = make_volume(t, kDims, 7).bytes;
    const std::vector<uint8_t> be = swap_bytes(le, voxel_size(t));

    // Attached, raw encoding, spacings.
    std::string a = tmp("att_raw_" + tname(t) + ".nrrd");
    write_file(a, concat(text_bytes("NRRD0004\n# a comment\ntype: " + ty +
                                    "\ndimension: 3\nsizes: 7 5 3\nspacings: 0.5 0.25 3\nendian: little\n"
                                    "encoding: raw\ncontent:=key value pair\n\n"),
                         le));
    VolumeSeries sa = VolumeSeries::open(spec_of(a));
    check_spacing(sa.spacing(), {0.5, 0.25, 3});
    check_volume(sa.load(0), t, kDims, 7);

    // Attached gzip, space directions (lengths become the spacing; the oblique
    // second axis is nearest to A, so file order stays), CRLF line ends.
    std::string g = tmp("att_gz_" + tname(t) + ".nrrd");
    write_file(g, concat(text_bytes("NRRD0005\r\ntype: " + ty +
                                    "\r\ndimension: 3\r\nspace: right-anterior-superior\r\nsizes: 7 5 3\r\n"
                                    "space directions: (0.5,0,0) (0,4,3) (0,0,1.25)\r\nendian: little\r\n"
                                    "encoding: gzip\r\nspace origin: (0,0,0)\r\n\r\n"),
                         gzip(le)));
    VolumeSeries sg = VolumeSeries::open(spec_of(g));
    check_spacing(sg.spacing(), {0.5, 5.0, 1.25});
    check_volume(sg.load(0), t, kDims, 7);

    // Detached header, raw data file named relative to the header.
    std::string dh = tmp("det_" + tname(t) + ".nhdr");
    write_file(tmp("det_" + tname(t) + ".dat"), le);
    write_text(dh, "NRRD0004\ntype: " + ty + "\ndimension: 3\nsizes: 7 5 3\nspacings: 1 2 3\nencoding: raw\n"
                   "endian: little\ndata file: det_" + tname(t) + ".dat\n");
    VolumeSeries sd = VolumeSeries::open(spec_of(dh));
    REQUIRE(sd.step_file(0) == tmp("det_" + tname(t) + ".dat"));
    check_spacing(sd.spacing(), {1, 2, 3});
    check_volume(sd.load(0), t, kDims, 7);

    // Detached gzip with line skip before the stream and byte skip inside it.
    std::string dg = tmp("detgz_" + tname(t) + ".nhdr");
    write_file(tmp("detgz_" + tname(t) + ".raw.gz"),
               concat(text_bytes("first junk line\nsecond\n"), gzip(concat(text_bytes("12345"), le))));
    write_text(dg, "NRRD0004\ntype: " + ty + "\ndimension: 3\nsizes: 7 5 3\nencoding: gz\nendian: little\n"
                   "line skip: 2\nbyte skip: 5\ndatafile: detgz_" + tname(t) + ".raw.gz");  // no final newline
    check_volume(VolumeSeries::open(spec_of(dg)).load(0), t, kDims, 7);

    // Big endian: raw with line and byte skips, and gzip.
    std::string bd = tmp("big_" + tname(t) + ".nhdr");
    write_file(tmp("big_" + tname(t) + ".raw"), concat(text_bytes("header text\nXYZ"), be));
    write_text(bd, "NRRD0004\ntype: " + ty + "\ndimension: 3\nsizes: 7 5 3\nencoding: raw\nendian: big\n"
                   "line skip: 1\nbyte skip: 3\ndata file: ./big_" + tname(t) + ".raw\n");
    check_volume(VolumeSeries::open(spec_of(bd)).load(0), t, kDims, 7);
    std::string bg = tmp("big_gz_" + tname(t) + ".nrrd");
    write_file(bg, concat(text_bytes("NRRD0004\ntype: " + ty + "\ndimension: 3\nsizes: 7 5 3\nendian: big\n"
                                     "encoding: gzip\n\n"),
                          gzip(be)));
    check_volume(VolumeSeries::open(spec_of(bg)).load(0), t, kDims, 7);

    // byte skip -1: the data are the file's last bytes.
    std::string bs = tmp("tail_" + tname(t) + ".nhdr");
    write_file(tmp("tail_" + tname(t) + ".bin"), concat(text_bytes("some preamble of any length"), le));
    write_text(bs, "NRRD0004\ntype: " + ty + "\ndimension: 3\nsizes: 7 5 3\nencoding: raw\nendian: little\n"
                   "byte skip: -1\ndata file: tail_" + tname(t) + ".bin\n");
    check_volume(VolumeSeries::open(spec_of(bs)).load(0), t, kDims, 7);

    // 4-D: the 4th axis is time, raw and gzip.
    std::vector<uint8_t> all;
    for (int k = 0; k < 3; ++k) all = concat(all, make_volume(t, kDims, 30 + k).bytes);
    for (bool gz : {false, true}) {
      INFO("4-D gzip " << gz);
      std::string p4 = tmp(std::string("four_") + (gz ? "gz_" : "raw_") + tname(t) + ".nrrd");
      write_file(p4, concat(text_bytes("NRRD0004\ntype: " + ty + "\ndimension: 4\nsizes: 7 5 3 3\n"
                                       "spacings: 0.5 1 2 nan\nkinds: domain domain domain time\nendian: little\n"
                                       "encoding: " + (gz ? "gzip" : "raw") + "\n\n"),
                            gz ? gzip(all) : all));
      VolumeSeries s4 = VolumeSeries::open(spec_of(p4));
      REQUIRE(s4.step_count() == 3);
      check_spacing(s4.spacing(), {0.5, 1, 2});
      for (int k = 2; k >= 0; --k) check_volume(s4.load(k), t, kDims, 30 + k);
      SeriesSpec sel = spec_of(p4);
      sel.time = std::array<int, 3>{1, 2, 1};
      VolumeSeries s2 = VolumeSeries::open(sel);
      REQUIRE(s2.step_count() == 2);
      REQUIRE(s2.time_index(0) == 1);
      check_volume(s2.load(1), t, kDims, 32);
    }
  }
}

TEST_CASE("pattern series of files", "[volume]") {
  for (VoxelType t : kTypes) {
    INFO("type " << tname(t));
    fs::create_directories(tmp("pat_" + tname(t)));
    for (int k : {2, 4, 6, 8}) {
      char name[64];
      std::snprintf(name, sizeof name, "pat_%s/step_%03d.raw", tname(t).c_str(), k);
      write_raw_with_sidecar({make_volume(t, kDims, k, {1, 1, 4})}, tmp(name));
    }
    SeriesSpec spec = spec_of(tmp("pat_" + tname(t) + "/step_%03d.raw"));
    spec.time = std::array<int, 3>{2, 8, 2};
    VolumeSeries s = VolumeSeries::open(spec);
    REQUIRE(s.step_count() == 4);
    check_spacing(s.spacing(), {1, 1, 4});
    for (int i = 0; i < 4; ++i) {
      REQUIRE(s.time_index(i) == 2 + 2 * i);
      REQUIRE(fs::path(s.step_file(i)).filename().string() == "step_00" + std::to_string(2 + 2 * i) + ".raw");
      check_volume(s.load(i), t, kDims, 2 + 2 * i);
    }
    spec.time = std::array<int, 3>{4, 7, 3};  // steps 4 and 7; there is no step 7
    REQUIRE_THROWS_WITH(VolumeSeries::open(spec), Contains("step_007.raw") && Contains("not found"));
    spec.time = std::array<int, 3>{6, 8, 1};  // last inclusive: 6, 7, 8
    REQUIRE_THROWS_WITH(VolumeSeries::open(spec), Contains("step_007.raw"));
  }
  // A pattern of NRRD files with explicit dims in each header.
  for (int k = 0; k < 2; ++k) {
    Volume v = make_volume(VoxelType::Int16, kDims, k);
    write_file(tmp("nrrd_step" + std::to_string(k) + ".nrrd"),
               concat(text_bytes("NRRD0004\ntype: short\ndimension: 3\nsizes: 7 5 3\nendian: little\n"
                                 "encoding: gzip\n\n"),
                      gzip(v.bytes)));
  }
  SeriesSpec ns = spec_of(tmp("nrrd_step%d.nrrd"));
  ns.time = std::array<int, 3>{0, 1, 1};
  VolumeSeries s = VolumeSeries::open(ns);
  REQUIRE(s.step_count() == 2);
  check_volume(s.load(1), VoxelType::Int16, kDims, 1);
}

TEST_CASE("value ranges over volumes and series", "[volume]") {
  // More voxels than one scan chunk (2^20), with the extremes in the last chunk and last step.
  const Dims big{128, 128, 80};
  std::vector<Volume> steps;
  for (int k = 0; k < 3; ++k) {
    Volume v;
    v.dims = big;
    v.type = VoxelType::UInt16;
    v.bytes.resize(big.count() * 2);
    for (uint64_t i = 0; i < big.count(); ++i) {
      uint16_t x = uint16_t(1000 + (i * 31 + uint64_t(k)) % 5000);
      std::memcpy(v.bytes.data() + 2 * i, &x, 2);
    }
    steps.push_back(std::move(v));
  }
  uint16_t lo = 7, hi = 60001;
  std::memcpy(steps[2].bytes.data() + 2 * (big.count() - 3), &lo, 2);
  std::memcpy(steps[1].bytes.data() + 2 * (big.count() - 1), &hi, 2);
  std::string path = tmp("range_series.raw");
  write_raw_with_sidecar(steps, path);
  VolumeSeries s = VolumeSeries::open(spec_of(path));
  REQUIRE(s.step_count() == 3);
  ValueRange r = s.scan_range();
  REQUIRE(r.lo == 7);
  REQUIRE(r.hi == 60001);
  ValueRange r0 = s.load(0).finite_range();
  REQUIRE(r0.lo == 1000);
  REQUIRE(r0.hi == 5999);
  // The range of the selected steps only.
  SeriesSpec sel = spec_of(path);
  sel.time = std::array<int, 3>{0, 0, 1};
  ValueRange rs = VolumeSeries::open(sel).scan_range();
  REQUIRE(rs.lo == 1000);
  REQUIRE(rs.hi == 5999);

  // Negative int16 values through a big-endian gzip NRRD.
  Volume v = make_volume(VoxelType::Int16, kDims, 4);
  std::string g = tmp("range_int16.nrrd");
  write_file(g, concat(text_bytes("NRRD0004\ntype: short\ndimension: 3\nsizes: 7 5 3\nendian: big\nencoding: gzip\n\n"),
                       gzip(swap_bytes(v.bytes, 2))));
  double want_lo = 1e9, want_hi = -1e9;
  for (uint64_t i = 0; i < kDims.count(); ++i) {
    want_lo = std::min(want_lo, pattern_value(VoxelType::Int16, i, 4));
    want_hi = std::max(want_hi, pattern_value(VoxelType::Int16, i, 4));
  }
  REQUIRE(want_lo == -32768);
  ValueRange gr = VolumeSeries::open(spec_of(g)).scan_range();
  REQUIRE(gr.lo == want_lo);
  REQUIRE(gr.hi == want_hi);
}

TEST_CASE("non-finite float voxels are counted, stored as NaN, and rejected in strict mode", "[volume]") {
  Volume v = make_volume(VoxelType::Float32, kDims, 0);
  const float nan = std::numeric_limits<float>::signaling_NaN();
  const float inf = std::numeric_limits<float>::infinity();
  std::memcpy(v.bytes.data() + 4 * 5, &nan, 4);
  std::memcpy(v.bytes.data() + 4 * 17, &inf, 4);
  float minus_inf = -inf;
  std::memcpy(v.bytes.data() + 4 * 100, &minus_inf, 4);
  std::string path = tmp("nonfinite_7x5x3_float32.raw");
  write_file(path, v.bytes);

  VolumeSeries s = VolumeSeries::open(spec_of(path));
  Volume got = s.load(0);
  REQUIRE(got.nonfinite_count == 3);
  double lo = 1e300, hi = -1e300;
  for (uint64_t i = 0; i < kDims.count(); ++i) {
    if (i == 5 || i == 17 || i == 100) {
      REQUIRE(std::isnan(got.value(i)));
      uint32_t bits;
      std::memcpy(&bits, got.bytes.data() + 4 * i, 4);
      REQUIRE(bits == 0x7fc00000u);  // quiet NaN, Inf included
    } else {
      REQUIRE(got.value(i) == pattern_value(VoxelType::Float32, i, 0));
      lo = std::min(lo, got.value(i));
      hi = std::max(hi, got.value(i));
    }
  }
  ValueRange r = got.finite_range();
  REQUIRE(r.lo == lo);
  REQUIRE(r.hi == hi);
  ValueRange sr = s.scan_range();
  REQUIRE(sr.lo == lo);
  REQUIRE(sr.hi == hi);

  SeriesSpec strict = spec_of(path);
  strict.strict = true;
  VolumeSeries ss = VolumeSeries::open(strict);
  REQUIRE_THROWS_WITH(ss.load(0), Contains("nonfinite_7x5x3_float32.raw") && Contains("3 non-finite"));
  REQUIRE_THROWS_WITH(ss.scan_range(), Contains("nonfinite_7x5x3_float32.raw") && Contains("3 non-finite"));

  // Big-endian NaN through NRRD: the swap happens before the test.
  std::string n = tmp("nonfinite_be.nrrd");
  write_file(n, concat(text_bytes("NRRD0004\ntype: float\ndimension: 3\nsizes: 7 5 3\nendian: big\nencoding: raw\n\n"),
                       swap_bytes(v.bytes, 4)));
  REQUIRE(VolumeSeries::open(spec_of(n)).load(0).nonfinite_count == 3);

  // A volume with no finite voxel at all has range {0,0}.
  Volume all_nan;
  all_nan.dims = Dims{2, 1, 1};
  all_nan.type = VoxelType::Float32;
  all_nan.bytes.resize(8);
  std::memcpy(all_nan.bytes.data(), &nan, 4);
  std::memcpy(all_nan.bytes.data() + 4, &inf, 4);
  REQUIRE(all_nan.finite_range().lo == 0);
  REQUIRE(all_nan.finite_range().hi == 0);
}

TEST_CASE("bad input: missing files and raw sizes", "[volume][errors]") {
  REQUIRE_THROWS_AS(VolumeSeries::open(spec_of(tmp("nope.raw"))), tvray::Error);
  REQUIRE_THROWS_WITH(VolumeSeries::open(spec_of(tmp("nope.raw"))), Contains("nope.raw") && Contains("not found"));

  std::string vol = tmp("vol.raw");
  write_file(vol, std::vector<uint8_t>(1000, 1));
  SeriesSpec spec = spec_of(vol);
  spec.dims = Dims{10, 10, 11};
  spec.type = VoxelType::UInt8;
  REQUIRE_THROWS_WITH(VolumeSeries::open(spec), Contains("vol.raw: file has 1000 bytes but 10x10x11 uint8 needs 1100"));
  spec.type = VoxelType::UInt16;
  spec.dims = Dims{10, 10, 10};
  REQUIRE_THROWS_WITH(VolumeSeries::open(spec), Contains("vol.raw") && Contains("1000 bytes") && Contains("2000"));

  // No dims or type from anywhere.
  REQUIRE_THROWS_WITH(VolumeSeries::open(spec_of(vol)), Contains("vol.raw") && Contains("unknown dims: give dims X,Y,Z"));
  SeriesSpec named = spec_of(vol);
  named.names = {"--dims", "--type", "--spacing", "--time"};  // what the CLI passes
  REQUIRE_THROWS_WITH(VolumeSeries::open(named), Contains("vol.raw") && Contains("give --dims X,Y,Z"));
  SeriesSpec dims_only = spec_of(vol);
  dims_only.dims = Dims{10, 10, 10};
  REQUIRE_THROWS_WITH(VolumeSeries::open(dims_only), Contains("vol.raw") && Contains("give voxel type uint8|"));

  // A 4-D name whose step count does not fit the file.
  std::string four = tmp("short_10x10x5x3_uint8.raw");
  write_file(four, std::vector<uint8_t>(1000, 0));
  REQUIRE_THROWS_WITH(VolumeSeries::open(spec_of(four)),
                      Contains("short_10x10x5x3_uint8.raw") && Contains("1000 bytes") && Contains("1500"));
}

TEST_CASE("bad input: zero and overflowing dims, unknown types", "[volume][errors]") {
  std::string zero = tmp("zero_0x10x10_uint8.raw");
  write_file(zero, std::vector<uint8_t>(10, 0));
  REQUIRE_THROWS_WITH(VolumeSeries::open(spec_of(zero)), Contains("zero_0x10x10_uint8.raw") && Contains("zero"));

  std::string huge = tmp("huge_100000x100000x1000_uint8.raw");
  write_file(huge, std::vector<uint8_t>(10, 0));
  REQUIRE_THROWS_WITH(VolumeSeries::open(spec_of(huge)), Contains("huge_100000x100000x1000_uint8.raw") && Contains("2^40"));

  std::string hn = tmp("huge.nrrd");
  write_text(hn, "NRRD0004\ntype: uchar\ndimension: 3\nsizes: 4294967295 4294967295 4294967295\nencoding: raw\n\n");
  REQUIRE_THROWS_WITH(VolumeSeries::open(spec_of(hn)), Contains("huge.nrrd") && Contains("2^40"));
  std::string zn = tmp("zero.nrrd");
  write_text(zn, "NRRD0004\ntype: uchar\ndimension: 3\nsizes: 4 0 4\nencoding: raw\n\n");
  REQUIRE_THROWS_WITH(VolumeSeries::open(spec_of(zn)), Contains("zero.nrrd") && Contains("zero"));

  SeriesSpec zs = spec_of(zero);
  zs.dims = Dims{0, 1, 1};
  zs.type = VoxelType::UInt8;
  REQUIRE_THROWS_WITH(VolumeSeries::open(zs), Contains("dims") && Contains("zero"));
  zs.names.dims = "--dims";
  REQUIRE_THROWS_WITH(VolumeSeries::open(zs), Contains("--dims") && Contains("zero"));

  std::string f64 = tmp("vol_4x4x4_float64.raw");
  write_file(f64, std::vector<uint8_t>(512, 0));
  REQUIRE_THROWS_WITH(VolumeSeries::open(spec_of(f64)), Contains("vol_4x4x4_float64.raw") && Contains("float64"));
  SeriesSpec typed = spec_of(f64);
  typed.type = VoxelType::Float32;
  typed.dims = Dims{4, 4, 8};
  REQUIRE(VolumeSeries::open(typed).step_count() == 1);  // --type overrides the name's type

  std::string dn = tmp("double.nrrd");
  write_text(dn, "NRRD0004\ntype: double\ndimension: 3\nsizes: 2 2 2\nencoding: raw\n\n" + std::string(64, '\0'));
  REQUIRE_THROWS_WITH(VolumeSeries::open(spec_of(dn)), Contains("double.nrrd") && Contains("unsupported voxel type 'double'"));
  std::string in32 = tmp("int32.nrrd");
  write_text(in32, "NRRD0004\ntype: int32\ndimension: 3\nsizes: 2 2 2\nencoding: raw\n\n" + std::string(32, '\0'));
  REQUIRE_THROWS_WITH(VolumeSeries::open(spec_of(in32)), Contains("int32.nrrd") && Contains("unsupported voxel type 'int32'"));
}

TEST_CASE("bad input: malformed and unsupported NRRD", "[volume][errors]") {
  const std::string data(105, '\x01');
  auto nrrd = [&](const std::string& name, const std::string& header) {
    std::string p = tmp(name);
    write_text(p, header + "\n" + data);
    return p;
  };
  const std::string ok = "type: uchar\ndimension: 3\nsizes: 7 5 3\nencoding: raw\n";
  REQUIRE(VolumeSeries::open(spec_of(nrrd("fine.nrrd", "NRRD0004\n" + ok))).step_count() == 1);

  REQUIRE_THROWS_WITH(VolumeSeries::open(spec_of(nrrd("nomagic.nrrd", "NRRX0004\n" + ok))),
                      Contains("nomagic.nrrd") && Contains("not a NRRD"));
  REQUIRE_THROWS_WITH(VolumeSeries::open(spec_of(nrrd("nocolon.nrrd", "NRRD0004\n" + ok + "what is this\n"))),
                      Contains("nocolon.nrrd") && Contains("malformed NRRD header line 6"));
  REQUIRE_THROWS_WITH(VolumeSeries::open(spec_of(nrrd("nosizes.nrrd", "NRRD0004\ntype: uchar\ndimension: 3\nencoding: raw\n"))),
                      Contains("nosizes.nrrd") && Contains("sizes"));
  REQUIRE_THROWS_WITH(
      VolumeSeries::open(spec_of(nrrd("badsizes.nrrd", "NRRD0004\ntype: uchar\ndimension: 3\nsizes: 7 5\nencoding: raw\n"))),
      Contains("badsizes.nrrd") && Contains("sizes"));
  REQUIRE_THROWS_WITH(
      VolumeSeries::open(spec_of(nrrd("sizeword.nrrd", "NRRD0004\ntype: uchar\ndimension: 3\nsizes: 7 five 3\nencoding: raw\n"))),
      Contains("sizeword.nrrd") && Contains("sizes"));
  REQUIRE_THROWS_WITH(
      VolumeSeries::open(spec_of(nrrd("dim2.nrrd", "NRRD0004\ntype: uchar\ndimension: 2\nsizes: 7 15\nencoding: raw\n"))),
      Contains("dim2.nrrd") && Contains("dimension 2"));
  for (std::string enc : {"ascii", "hex", "bzip2"}) {
    REQUIRE_THROWS_WITH(VolumeSeries::open(spec_of(nrrd("enc_" + enc + ".nrrd",
                                                        "NRRD0004\ntype: uchar\ndimension: 3\nsizes: 7 5 3\nencoding: " +
                                                            enc + "\n"))),
                        Contains("enc_" + enc + ".nrrd") && Contains("encoding '" + enc + "' is not supported"));
  }
  REQUIRE_THROWS_WITH(VolumeSeries::open(spec_of(nrrd("enc_x.nrrd",
                                                      "NRRD0004\ntype: uchar\ndimension: 3\nsizes: 7 5 3\nencoding: zip9\n"))),
                      Contains("enc_x.nrrd") && Contains("unknown NRRD encoding"));
  REQUIRE_THROWS_WITH(
      VolumeSeries::open(spec_of(nrrd("endian.nrrd", "NRRD0004\n" + ok + "endian: middle\n"))),
      Contains("endian.nrrd") && Contains("'endian'"));
  REQUIRE_THROWS_WITH(
      VolumeSeries::open(spec_of(nrrd("kinds.nrrd", "NRRD0004\ntype: uchar\ndimension: 4\nsizes: 3 7 5 1\n"
                                                    "kinds: RGB-color domain domain domain\nencoding: raw\n"))),
      Contains("kinds.nrrd") && Contains("RGB-color"));
  REQUIRE_THROWS_WITH(VolumeSeries::open(spec_of(nrrd("list.nrrd", "NRRD0004\n" + ok + "data file: LIST\n"))),
                      Contains("list.nrrd") && Contains("several files"));
  REQUIRE_THROWS_WITH(VolumeSeries::open(spec_of(nrrd("dfmissing.nhdr", "NRRD0004\n" + ok + "data file: gone.raw\n"))),
                      Contains("gone.raw") && Contains("not found") && Contains("dfmissing.nhdr"));
  REQUIRE_THROWS_WITH(VolumeSeries::open(spec_of(nrrd("twice.nrrd", "NRRD0004\n" + ok + "sizes: 7 5 3\n"))),
                      Contains("twice.nrrd") && Contains("'sizes' twice"));
  REQUIRE_THROWS_WITH(
      VolumeSeries::open(spec_of(nrrd("sdir.nrrd", "NRRD0004\n" + ok + "space directions: (1,0,0) none (0,0,1)\n"))),
      Contains("sdir.nrrd") && Contains("space directions"));

  // Too little data after the header.
  std::string shortp = tmp("short.nrrd");
  write_text(shortp, "NRRD0004\n" + ok + "\n" + std::string(100, '\x01'));
  REQUIRE_THROWS_WITH(VolumeSeries::open(spec_of(shortp)),
                      Contains("short.nrrd") && Contains("100 bytes") && Contains("105"));
  // --dims contradicting the header.
  SeriesSpec sd = spec_of(tmp("fine.nrrd"));
  sd.dims = Dims{3, 5, 7};
  REQUIRE_THROWS_WITH(VolumeSeries::open(sd), Contains("fine.nrrd") && Contains("3x5x7") && Contains("7x5x3"));
  // gzip encoding over data that is not gzip.
  std::string notgz = tmp("notgz.nrrd");
  write_text(notgz, "NRRD0004\ntype: uchar\ndimension: 3\nsizes: 7 5 3\nencoding: gzip\n\n" + data);
  REQUIRE_THROWS_WITH(VolumeSeries::open(spec_of(notgz)), Contains("notgz.nrrd") && Contains("gzip header"));
}

TEST_CASE("bad input: truncated and corrupt gzip streams", "[volume][errors]") {
  Volume v = make_volume(VoxelType::Float32, Dims{40, 30, 20}, 2);
  std::vector<uint8_t> gz = gzip(v.bytes);
  const std::string header = "NRRD0004\ntype: float\ndimension: 3\nsizes: 40 30 20\nendian: little\nencoding: gzip\n\n";
  std::string full = tmp("full_gz.nrrd");
  write_file(full, concat(text_bytes(header), gz));
  check_volume(VolumeSeries::open(spec_of(full)).load(0), VoxelType::Float32, Dims{40, 30, 20}, 2);

  std::string cut = tmp("cut_gz.nrrd");
  write_file(cut, concat(text_bytes(header), std::vector<uint8_t>(gz.begin(), gz.begin() + long(gz.size() / 2))));
  VolumeSeries s = VolumeSeries::open(spec_of(cut));
  REQUIRE_THROWS_WITH(s.load(0), Contains("cut_gz.nrrd") && Contains("truncated gzip"));
  REQUIRE_THROWS_WITH(s.scan_range(), Contains("cut_gz.nrrd") && Contains("truncated gzip"));

  // A stream that is complete but too short for the header's sizes is reported the same way.
  std::string small = tmp("small_gz.nrrd");
  write_file(small, concat(text_bytes(header), gzip(std::vector<uint8_t>(1000, 0))));
  REQUIRE_THROWS_WITH(VolumeSeries::open(spec_of(small)).load(0),
                      Contains("small_gz.nrrd") && Contains("truncated") && Contains("1000"));

  // A damaged checksum in the gzip trailer, and an invalid deflate block type.
  std::vector<uint8_t> bad_crc = gz;
  bad_crc[bad_crc.size() - 8] ^= 0xff;
  std::string crc = tmp("crc_gz.nrrd");
  write_file(crc, concat(text_bytes(header), bad_crc));
  REQUIRE_THROWS_WITH(VolumeSeries::open(spec_of(crc)).load(0), Contains("crc_gz.nrrd") && Contains("corrupt gzip"));
  std::vector<uint8_t> bad_block = gz;
  bad_block[10] = 0xff;  // first byte after the 10-byte gzip header: BTYPE 11 is invalid
  std::string corrupt = tmp("corrupt_gz.nrrd");
  write_file(corrupt, concat(text_bytes(header), bad_block));
  REQUIRE_THROWS_WITH(VolumeSeries::open(spec_of(corrupt)).load(0),
                      Contains("corrupt_gz.nrrd") && Contains("corrupt gzip"));
  // Only the 8-byte trailer cut off: all voxels inflate, but the stream is still truncated.
  std::string notail = tmp("notail_gz.nrrd");
  write_file(notail, concat(text_bytes(header), std::vector<uint8_t>(gz.begin(), gz.end() - 8)));
  REQUIRE_THROWS_WITH(VolumeSeries::open(spec_of(notail)).load(0),
                      Contains("notail_gz.nrrd") && Contains("truncated gzip"));
}

TEST_CASE("bad input: sidecars that are malformed or disagree with the file", "[volume][errors]") {
  std::string raw = tmp("sc.raw");
  write_file(raw, std::vector<uint8_t>(1100, 3));
  std::string json = tmp("sc.json");

  write_text(json, "{ \"dims\": [10, 10, 11], \"dtype\": \"uint8\",");
  REQUIRE_THROWS_WITH(VolumeSeries::open(spec_of(raw)), Contains("sc.json") && Contains("malformed JSON"));
  write_text(json, "[1, 2, 3]");
  REQUIRE_THROWS_WITH(VolumeSeries::open(spec_of(raw)), Contains("sc.json") && Contains("malformed JSON"));
  write_text(json, R"({"dims": [10, 10], "dtype": "uint8"})");
  REQUIRE_THROWS_WITH(VolumeSeries::open(spec_of(raw)), Contains("sc.json") && Contains("'dims'"));
  write_text(json, R"({"dims": [10, 10, 11], "dtype": "uint8", "spacing": [1, -1, 1]})");
  REQUIRE_THROWS_WITH(VolumeSeries::open(spec_of(raw)), Contains("sc.json") && Contains("'spacing'"));
  write_text(json, R"({"dims": [10, 10, 11], "dtype": "int32"})");
  REQUIRE_THROWS_WITH(VolumeSeries::open(spec_of(raw)), Contains("sc.json") && Contains("unsupported voxel type 'int32'"));
  write_text(json, R"({"dims": [10, 10, 11], "dtype": "uint8", "time_steps": 0})");
  REQUIRE_THROWS_WITH(VolumeSeries::open(spec_of(raw)), Contains("sc.json") && Contains("time_steps"));

  write_text(json, R"({"dims": [10, 10, 10], "dtype": "uint8", "time_steps": 1})");
  REQUIRE_THROWS_WITH(VolumeSeries::open(spec_of(raw)),
                      Contains("sc.raw: file has 1100 bytes but 10x10x10 uint8 needs 1000") && Contains("sc.json"));
  write_text(json, R"({"dims": [10, 10, 11], "dtype": "uint8", "time_steps": 3})");
  REQUIRE_THROWS_WITH(VolumeSeries::open(spec_of(raw)),
                      Contains("sc.raw") && Contains("1100 bytes") && Contains("3 steps") && Contains("3300"));
  write_text(json, R"({"dims": [10, 10, 11], "dtype": "uint8", "bytes": 2200})");
  REQUIRE_THROWS_WITH(VolumeSeries::open(spec_of(raw)), Contains("sc.json") && Contains("2200") && Contains("1100"));

  write_text(json, R"({"dims": [10, 10, 11], "dtype": "uint8", "time_steps": 1, "bytes": 1100, "spacing": [1, 1, 2]})");
  VolumeSeries s = VolumeSeries::open(spec_of(raw));
  REQUIRE(s.dims() == (Dims{10, 10, 11}));
  check_spacing(s.spacing(), {1, 1, 2});
}

TEST_CASE("bad input: time ranges outside the series and patterns without --time", "[volume][errors]") {
  std::string path = tmp("ocean_7x5x3x12_uint8.raw");
  write_file(path, std::vector<uint8_t>(kDims.count() * 12, 9));
  SeriesSpec spec = spec_of(path);
  REQUIRE(VolumeSeries::open(spec).step_count() == 12);
  spec.time = parse_time_range("0:20");
  REQUIRE_THROWS_WITH(VolumeSeries::open(spec),
                      Contains("ocean_7x5x3x12_uint8.raw") && Contains("0:20") && Contains("12 steps"));
  spec.time = parse_time_range("11:11");
  REQUIRE(VolumeSeries::open(spec).time_index(0) == 11);
  spec.time = parse_time_range("0:11:5");
  VolumeSeries s = VolumeSeries::open(spec);
  REQUIRE(s.step_count() == 3);
  REQUIRE(s.time_index(2) == 10);
  REQUIRE_THROWS_AS(s.load(3), tvray::Error);

  SeriesSpec pattern = spec_of(tmp("series_%03d.raw"));
  REQUIRE_THROWS_WITH(VolumeSeries::open(pattern), Contains("series_%03d.raw") && Contains("needs time range FIRST:LAST"));
  SeriesSpec two = spec_of(tmp("series_%03d_%d.raw"));
  two.time = parse_time_range("0:1");
  REQUIRE_THROWS_WITH(VolumeSeries::open(two), Contains("exactly one integer conversion"));

  // A pattern whose file for step 7 is missing names that file.
  for (int k = 0; k < 10; ++k)
    if (k != 7) {
      char name[32];
      std::snprintf(name, sizeof name, "gap_%02d_7x5x3_uint8.raw", k);
      write_file(tmp(name), std::vector<uint8_t>(kDims.count(), uint8_t(k)));
    }
  SeriesSpec gap = spec_of(tmp("gap_%02d_7x5x3_uint8.raw"));
  gap.time = parse_time_range("0:9");
  REQUIRE_THROWS_WITH(VolumeSeries::open(gap), Contains("gap_07_7x5x3_uint8.raw") && Contains("not found"));
  gap.time = parse_time_range("0:6");
  VolumeSeries g = VolumeSeries::open(gap);
  REQUIRE(g.step_count() == 7);
  REQUIRE(g.load(6).value(0) == 6);
  // A multi-step file cannot be one step of a pattern.
  SeriesSpec multi = spec_of(tmp("ocean_7x5x3x%d_uint8.raw"));
  multi.time = parse_time_range("12:12");
  REQUIRE_THROWS_WITH(VolumeSeries::open(multi), Contains("ocean_7x5x3x12_uint8.raw") && Contains("12 time steps"));
}

TEST_CASE("bad input: steps of one series with different dims or types", "[volume][errors]") {
  fs::create_directories(tmp("mixed"));
  write_raw_with_sidecar({make_volume(VoxelType::UInt8, kDims, 0)}, tmp("mixed/t0.raw"));
  write_raw_with_sidecar({make_volume(VoxelType::UInt8, kDims, 1)}, tmp("mixed/t1.raw"));
  write_raw_with_sidecar({make_volume(VoxelType::UInt8, Dims{7, 5, 4}, 2)}, tmp("mixed/t2.raw"));
  write_raw_with_sidecar({make_volume(VoxelType::UInt16, kDims, 3)}, tmp("mixed/t3.raw"));
  SeriesSpec spec = spec_of(tmp("mixed/t%d.raw"));
  spec.time = parse_time_range("0:1");
  REQUIRE(VolumeSeries::open(spec).step_count() == 2);
  spec.time = parse_time_range("0:2");
  REQUIRE_THROWS_WITH(VolumeSeries::open(spec), Contains("t2.raw") && Contains("7x5x4") && Contains("7x5x3"));
  spec.time = parse_time_range("1:3:2");
  REQUIRE_THROWS_WITH(VolumeSeries::open(spec), Contains("t3.raw") && Contains("uint16") && Contains("uint8"));

  // The writer refuses mixed steps too.
  REQUIRE_THROWS_WITH(write_raw_with_sidecar({make_volume(VoxelType::UInt8, kDims, 0),
                                              make_volume(VoxelType::UInt8, Dims{7, 5, 4}, 0)},
                                             tmp("mixed/bad.raw")),
                      Contains("bad.raw") && Contains("7x5x4"));
  REQUIRE_FALSE(fs::exists(tmp("mixed/bad.raw")));
  REQUIRE_THROWS_AS(write_raw_with_sidecar({}, tmp("mixed/empty.raw")), tvray::Error);
}

TEST_CASE("error messages are one line naming the file", "[volume][errors]") {
  std::string raw = tmp("oneline.raw");
  write_file(raw, std::vector<uint8_t>(8, 0));
  write_text(tmp("oneline.json"), "{\n  \"dims\": [2, 2,\n  \"dtype\": \"uint8\"\n}\n");
  std::string hdr = tmp("oneline.nrrd");
  write_text(hdr, "NRRD0004\r\ntype: uchar\r\nbroken line\r\n\r\n");
  for (const std::string& path : {raw, hdr, tmp("missing_oneline.raw")}) {
    INFO(path);
    bool threw = false;
    try {
      VolumeSeries::open(spec_of(path));
    } catch (const tvray::Error& e) {
      threw = true;
      std::string m = e.what();
      REQUIRE(m.find('\n') == std::string::npos);
      REQUIRE(m.find('\r') == std::string::npos);
      REQUIRE(m.find(fs::path(path).stem().string()) != std::string::npos);
    }
    REQUIRE(threw);
  }
}

// What a new user met with a corrupted NRRD: the quoted 'spacings' field put a
// carriage return and raw bytes into the message. They come out escaped now.
TEST_CASE("error messages escape control and non-UTF-8 bytes of quoted fields and file names", "[volume][errors]") {
  std::string hdr = tmp("corrupt_spacings.nrrd");
  write_text(hdr, std::string("NRRD0004\ntype: uchar\ndimension: 3\nsizes: 2 2 2\nspacings: 1\r2 \xff\x1b[31m\x07\n"
                              "encoding: raw\n\n") + std::string(8, '\0'));
  REQUIRE_THROWS_WITH(VolumeSeries::open(spec_of(hdr)),
                      Contains("corrupt_spacings.nrrd: malformed NRRD 'spacings': '1\\r2 \\xff\\x1b[31m\\x07'"));

  // A file name with a line break and a byte that is not UTF-8 (Linux allows both).
  std::string odd = tmp("odd\nname\xfe.raw");
  write_file(odd, std::vector<uint8_t>(7, 0));
  try {
    VolumeSeries::open(spec_of(odd));
    FAIL("a raw file without dims opened");
  } catch (const tvray::Error& e) {
    const std::string m = e.what();
    REQUIRE_THAT(m, Contains("odd\\nname\\xfe.raw: unknown dims"));
    for (char c : m) REQUIRE(static_cast<unsigned char>(c) >= 0x20);
    REQUIRE(m.find('\xfe') == std::string::npos);
  }
}

TEST_CASE("read_into: any pieces and threads deliver load()'s bytes, byte order, NaNs and errors", "[volume][read]") {
  // Pieces of a few voxels make many of them per step, so piece borders fall
  // inside rows, between steps of a 4-D file and after the last voxel.
  const Dims d{13, 11, 7};  // 1001 voxels: no piece size divides it
  for (VoxelType t : kTypes) {
    INFO("type " << tname(t));
    Volume v0 = make_volume(t, d, 3), v1 = make_volume(t, d, 4);
    if (t == VoxelType::Float32) {
      const float inf = std::numeric_limits<float>::infinity(), nan = std::numeric_limits<float>::signaling_NaN();
      std::memcpy(v1.bytes.data() + 4 * 999, &inf, 4);
      std::memcpy(v1.bytes.data() + 4 * 12, &nan, 4);
    }
    // Two steps big endian in one NRRD with a header before them.
    const std::string path = tmp("read_into_" + tname(t) + ".nrrd");
    write_file(path, concat(text_bytes("NRRD0004\ntype: " + std::string(nrrd_type(t, 0)) +
                                       "\ndimension: 4\nsizes: 13 11 7 2\nendian: big\nencoding: raw\n\n"),
                            concat(swap_bytes(v0.bytes, voxel_size(t)), swap_bytes(v1.bytes, voxel_size(t)))));
    const VolumeSeries s = VolumeSeries::open(spec_of(path));
    REQUIRE(s.step_bytes() == d.count() * voxel_size(t));
    for (int step = 0; step < 2; ++step) {
      const Volume want = s.load(step);
      for (const uint64_t piece : {uint64_t(1), uint64_t(6), uint64_t(64), uint64_t(4096), uint64_t(1) << 22})
        for (const int threads : {1, 2, 5}) {
          INFO("step " << step << ", piece " << piece << ", threads " << threads);
          std::vector<uint8_t> got(size_t(s.step_bytes()) + 8, 0xAB);  // a guard after the step
          ReadOptions ro;
          ro.threads = threads;
          ro.piece_bytes = piece;
          const StepRead r = s.read_into(step, got.data(), ro);
          REQUIRE(std::memcmp(got.data(), want.bytes.data(), want.bytes.size()) == 0);
          for (size_t k = want.bytes.size(); k < got.size(); ++k) REQUIRE(got[k] == 0xAB);
          REQUIRE(r.nonfinite_count == want.nonfinite_count);
          REQUIRE(r.threads <= threads);
          REQUIRE_FALSE(r.inflated);
        }
    }
    if (t == VoxelType::Float32) REQUIRE(s.load(1).nonfinite_count == 2);

    // gzip: inflated on the calling thread, whatever the options say.
    const std::string gz = tmp("read_into_" + tname(t) + "_gz.nrrd");
    write_file(gz, concat(text_bytes("NRRD0004\ntype: " + std::string(nrrd_type(t, 0)) +
                                     "\ndimension: 3\nsizes: 13 11 7\nendian: little\nencoding: gzip\n\n"),
                          gzip(v0.bytes)));
    const VolumeSeries sg = VolumeSeries::open(spec_of(gz));
    std::vector<uint8_t> got(size_t(sg.step_bytes()));
    ReadOptions ro;
    ro.threads = 4;
    ro.piece_bytes = 64;
    const StepRead r = sg.read_into(0, got.data(), ro);
    REQUIRE(r.inflated);
    REQUIRE(got == v0.bytes);
  }

  // A step file cut after the series was opened: one line naming it and the sizes.
  const std::string cut = tmp("read_into_cut_13x11x7_uint16.raw");
  write_file(cut, make_volume(VoxelType::UInt16, d, 1).bytes);
  const VolumeSeries s = VolumeSeries::open(spec_of(cut));
  fs::resize_file(cut, 1000);
  std::vector<uint8_t> got(size_t(s.step_bytes()));
  ReadOptions ro;
  ro.threads = 3;
  ro.piece_bytes = 100;
  REQUIRE_THROWS_WITH(s.read_into(0, got.data(), ro),
                      Contains(cut) && Contains("ends early") && Contains("2002 bytes") && Contains("has only 1000"));
  fs::remove(cut);
  REQUIRE_THROWS_WITH(s.read_into(0, got.data(), ro), Contains(cut));
}

namespace {

using FileVoxel = std::function<std::array<uint32_t, 3>(uint32_t, uint32_t, uint32_t)>;

// Every voxel of every step of `s`: array voxel (x, y, z) holds voxel from(x, y, z)
// of `file_steps` (in file order, dims `file`); read_into on several threads
// and in small pieces gives load()'s bytes.
void check_oriented(const VolumeSeries& s, const std::vector<Volume>& file_steps, Dims want, const FileVoxel& from) {
  REQUIRE(s.dims() == want);
  REQUIRE(s.step_count() == int(file_steps.size()));
  for (int step = 0; step < s.step_count(); ++step) {
    const Volume& f = file_steps[size_t(step)];
    const Volume v = s.load(step);
    REQUIRE(v.dims == want);
    uint64_t bad = 0;
    for (uint32_t z = 0; z < want.z; ++z)
      for (uint32_t y = 0; y < want.y; ++y)
        for (uint32_t x = 0; x < want.x; ++x) {
          const std::array<uint32_t, 3> i = from(x, y, z);
          if (v.value(x, y, z) != f.value(i[0], i[1], i[2]) && bad++ == 0)
            FAIL_CHECK("step " << step << " voxel " << x << "," << y << "," << z);
        }
    CHECK(bad == 0);
    ReadOptions ro;
    ro.threads = 3;
    ro.piece_bytes = 40;
    std::vector<uint8_t> got(size_t(s.step_bytes()));
    s.read_into(step, got.data(), ro);
    CHECK(got == v.bytes);
  }
}

std::array<uint32_t, 3> same_voxel(uint32_t x, uint32_t y, uint32_t z) { return {x, y, z}; }

}  // namespace

TEST_CASE("NRRD space directions orient the voxels along RAS+", "[volume][orientation]") {
  for (VoxelType t : kTypes) {
    INFO("type " << tname(t));
    const Volume v0 = make_volume(t, kDims, 5), v1 = make_volume(t, kDims, 6);
    const std::string head = "NRRD0004\ntype: " + std::string(nrrd_type(t, 0)) + "\nendian: little\n";
    auto nrrd = [&](const std::string& name, const std::string& fields, bool gz = false, bool two_steps = false) {
      const std::string p = tmp(name + "_" + tname(t) + ".nrrd");
      const std::vector<uint8_t> data = two_steps ? concat(v0.bytes, v1.bytes) : v0.bytes;
      write_file(p, concat(text_bytes(head + fields + "encoding: " + (gz ? "gzip" : "raw") + "\n\n"),
                           gz ? gzip(data) : data));
      return VolumeSeries::open(spec_of(p));
    };
    const std::string dim3 = "dimension: 3\nsizes: 7 5 3\n";

    SECTION("RAS along the axes: file order, no reordering") {
      const VolumeSeries s = nrrd("ras_identity", dim3 + "space: RAS\nspace directions: (1,0,0) (0,1,0) (0,0,2)\n");
      CHECK(s.orientation().identity());
      CHECK(s.orientation().text() == "x+R y+A z+S");
      check_spacing(s.spacing(), {1, 1, 2});
      check_oriented(s, {v0}, kDims, same_voxel);
    }
    SECTION("LPS: x and y mirrored, raw and gzip, one step and two") {
      for (bool gz : {false, true}) {
        const VolumeSeries s =
            nrrd(std::string("lps") + (gz ? "_gz" : ""), "dimension: 4\nsizes: 7 5 3 2\nspace: left-posterior-superior\n"
                 "space directions: (1,0,0) (0,1,0) (0,0,1) none\n", gz, true);
        CHECK(s.orientation().text() == "x+R y+A z+S");
        CHECK(s.orientation().flipped == std::array<bool, 3>{true, true, false});
        check_oriented(s, {v0, v1}, kDims, [](uint32_t x, uint32_t y, uint32_t z) {
          return std::array<uint32_t, 3>{6 - x, 4 - y, z};
        });
      }
      // LPS vectors pointing to L and P are RAS's own axes.
      const VolumeSeries r = nrrd("lps_mirrored", dim3 + "space: LPS\nspace directions: (-1,0,0) (0,-1,0) (0,0,1)\n");
      CHECK(r.orientation().identity());
      check_oriented(r, {v0}, kDims, same_voxel);
      // LAS mirrors x only.
      const VolumeSeries l = nrrd("las", dim3 + "space: left-anterior-superior\nspace directions: (1,0,0) (0,1,0) (0,0,1)\n");
      check_oriented(l, {v0}, kDims, [](uint32_t x, uint32_t y, uint32_t z) { return std::array<uint32_t, 3>{6 - x, y, z}; });
    }
    SECTION("permuted axes permute dims, spacing and voxels") {
      const VolumeSeries s = nrrd("permuted", dim3 + "space: RAS\nspace directions: (0,2,0) (0,0,3) (1.5,0,0)\n");
      CHECK(s.orientation().file_axis == std::array<int, 3>{2, 0, 1});
      check_spacing(s.spacing(), {1.5, 2, 3});
      check_oriented(s, {v0}, Dims{3, 7, 5}, [](uint32_t x, uint32_t y, uint32_t z) {
        return std::array<uint32_t, 3>{y, z, x};
      });
    }
    SECTION("a world that is not anatomical keeps its axes' names") {
      const VolumeSeries s = nrrd("scanner", dim3 + "space: scanner-xyz\nspace directions: (1,0,0) (0,1,0) (0,0,-1)\n");
      CHECK(s.orientation().text() == "x+X y+Y z+Z");  // after the mirror of z
      check_oriented(s, {v0}, kDims, [](uint32_t x, uint32_t y, uint32_t z) { return std::array<uint32_t, 3>{x, y, 2 - z}; });
      // Without 'space' the vectors are in a world of their own: no mirroring.
      const VolumeSeries d = nrrd("space_dimension", dim3 + "space dimension: 3\nspace directions: (1,0,0) (0,1,0) (0,0,1)\n");
      CHECK(d.orientation().text() == "x+X y+Y z+Z");
      CHECK(d.orientation().identity());
    }
    SECTION("oblique directions: the nearest axes, and a note") {
      // 9.3 degrees about z, then LPS: the nearest axes are L and P.
      const double c = std::cos(9.3 * M_PI / 180), sn = std::sin(9.3 * M_PI / 180);
      char dirs[200];
      std::snprintf(dirs, sizeof dirs, "space directions: (%.17g,%.17g,0) (%.17g,%.17g,0) (0,0,1)\n", c, sn, -sn, c);
      const VolumeSeries s = nrrd("oblique", dim3 + "space: LPS\n" + dirs);
      CHECK_THAT(s.orientation().note, Contains(tmp("oblique_" + tname(t) + ".nrrd") +
                                                ": orientation is oblique (9.3\u00b0 from the axes)"));
      check_oriented(s, {v0}, kDims, [](uint32_t x, uint32_t y, uint32_t z) {
        return std::array<uint32_t, 3>{6 - x, 4 - y, z};
      });
      CHECK(nrrd("straight", dim3 + "space: LPS\nspace directions: (1,0,0) (0,1,0) (0,0,1)\n").orientation().note.empty());
    }
  }
}

TEST_CASE("bad input: degenerate NRRD space directions and unknown spaces", "[volume][errors][orientation]") {
  const std::string data(105, '\x01');
  auto open = [&](const std::string& name, const std::string& fields) {
    const std::string p = tmp(name);
    write_text(p, "NRRD0004\ntype: uchar\ndimension: 3\nsizes: 7 5 3\nencoding: raw\n" + fields + "\n" + data);
    return VolumeSeries::open(spec_of(p));
  };
  auto one_line = [](const std::string& m) { return m.find('\n') == std::string::npos; };
  const struct {
    const char* name;
    const char* fields;
    const char* problem;
  } bad[] = {
      {"sd_zero.nrrd", "space: RAS\nspace directions: (1,0,0) (0,0,0) (0,0,1)\n", "voxel axis 1 no direction (a zero column)"},
      {"sd_same.nrrd", "space: RAS\nspace directions: (1,0,0) (2,0,0) (0,0,1)\n", "voxel axes 0 and 1 run along the same direction"},
      {"sd_opposite.nrrd", "space: LPS\nspace directions: (0,0,1) (0,1,0) (0,0,-3)\n", "voxel axes 0 and 2 run along the same"},
      {"sd_plane.nrrd", "space: RAS\nspace directions: (1,0,0) (0,1,0) (1,1,0)\n", "lie in one plane"},
      {"sd_space.nrrd", "space: upside-down\nspace directions: (1,0,0) (0,1,0) (0,0,1)\n", "unknown NRRD space 'upside-down'"},
  };
  for (const auto& b : bad) {
    INFO(b.name);
    try {
      open(b.name, b.fields);
      FAIL("no error");
    } catch (const Error& e) {
      CHECK(one_line(e.what()));
      CHECK_THAT(e.what(), Contains(tmp(b.name)) && Contains(b.problem));
    }
  }
  // Vectors of two components give spacings only, as before.
  const VolumeSeries s = open("sd_2d.nrrd", "space dimension: 2\nspace directions: (2,0) (0,3) (0,4)\n");
  check_spacing(s.spacing(), {2, 3, 4});
  CHECK(s.orientation().text() == "file order");
}

TEST_CASE("--flip mirrors array axes of any format; a sidecar's flip those of its raw file", "[volume][orientation]") {
  const Dims d{7, 5, 3};
  const Volume v = make_volume(VoxelType::UInt16, d, 9);
  const std::string raw = tmp("flip_raw.raw");
  write_file(raw, v.bytes);
  SeriesSpec spec = spec_of(raw);
  spec.dims = d;
  spec.type = VoxelType::UInt16;
  CHECK(VolumeSeries::open(spec).orientation().text() == "file order");

  spec.flip = parse_flip("z", "--flip");
  const VolumeSeries z = VolumeSeries::open(spec);
  CHECK(z.orientation().text() == "file order, flipped z");
  CHECK_FALSE(z.orientation().from_header);
  check_oriented(z, {v}, d, [](uint32_t x, uint32_t y, uint32_t k) { return std::array<uint32_t, 3>{x, y, 2 - k}; });

  spec.flip = parse_flip("x,y,z", "--flip");
  CHECK(VolumeSeries::open(spec).orientation().text() == "file order, flipped x,y,z");
  check_oriented(VolumeSeries::open(spec), {v}, d, [](uint32_t x, uint32_t y, uint32_t k) {
    return std::array<uint32_t, 3>{6 - x, 4 - y, 2 - k};
  });

  // A sidecar saying z is stored mirrored (an ocean series, surface at index 0).
  write_raw_with_sidecar({v}, tmp("ocean.raw"), nlohmann::json{{"flip", {"z"}}});
  const VolumeSeries o = VolumeSeries::open(spec_of(tmp("ocean.raw")));
  CHECK(o.orientation().text() == "file order, flipped z");
  check_oriented(o, {v}, d, [](uint32_t x, uint32_t y, uint32_t k) { return std::array<uint32_t, 3>{x, y, 2 - k}; });
  SeriesSpec back = spec_of(tmp("ocean.raw"));
  back.flip = {false, false, true};  // --flip z undoes it
  CHECK(VolumeSeries::open(back).orientation().identity());

  // Each file of a pattern series is mirrored alike.
  fs::create_directories(tmp("flip_pat"));
  const Volume w = make_volume(VoxelType::UInt16, d, 10);
  write_raw_with_sidecar({v}, tmp("flip_pat/s_0.raw"));
  write_raw_with_sidecar({w}, tmp("flip_pat/s_1.raw"));
  SeriesSpec pat = spec_of(tmp("flip_pat/s_%d.raw"));
  pat.time = std::array<int, 3>{0, 1, 1};
  pat.flip = {true, false, false};
  check_oriented(VolumeSeries::open(pat), {v, w}, d, [](uint32_t x, uint32_t y, uint32_t k) {
    return std::array<uint32_t, 3>{6 - x, y, k};
  });
  // ... and files of different orientations are not one series.
  write_raw_with_sidecar({w}, tmp("flip_pat/s_1.raw"), nlohmann::json{{"flip", {"y"}}});
  REQUIRE_THROWS_WITH(VolumeSeries::open(pat), Contains("s_1.raw") && Contains("orientation file order, flipped x,y") &&
                                                   Contains("same orientation"));

  // parse_flip and the sidecar key: one-line errors naming the option or file.
  CHECK(parse_flip("x") == std::array<bool, 3>{true, false, false});
  CHECK(parse_flip(" Y , z ") == std::array<bool, 3>{false, true, true});
  for (const char* bad : {"", "w", "x,,z", "xz", "x,x", "-z"})
    REQUIRE_THROWS_WITH(parse_flip(bad, "--flip"), Contains("--flip") && !Contains("\n"));
  write_text(tmp("badflip.json"), R"({"dims": [7, 5, 3], "dtype": "uint16", "flip": ["up"]})");
  write_file(tmp("badflip.raw"), v.bytes);
  REQUIRE_THROWS_WITH(VolumeSeries::open(spec_of(tmp("badflip.raw"))), Contains("badflip.json") && Contains("'flip'"));
  write_text(tmp("badflip.json"), R"({"dims": [7, 5, 3], "dtype": "uint16", "flip": "z"})");
  REQUIRE_THROWS_WITH(VolumeSeries::open(spec_of(tmp("badflip.raw"))), Contains("badflip.json") && Contains("'flip' must be"));
}
