// Orientation in the rendered image: a file whose header mirrors or permutes
// the axes (NIfTI sform, NRRD space directions, LPS) and a raw file read with
// --flip render bit for bit as a raw file holding the reordered voxels, and
// differently from the same file in file order, so a loader that ignored the
// orientation would fail here. Frames come through the step pipeline, the
// path the CLI renders, which reads each step straight into staging memory.
#include <catch2/catch.hpp>

#include <cmath>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <functional>
#include <string>
#include <vector>

#include "cli_test_util.hpp"
#include "device_test_util.hpp"
#include "render_test_util.hpp"
#include "tvray/pipeline.hpp"
#include "tvray/volume/volume.hpp"

namespace fs = std::filesystem;
using namespace tvray;

namespace {

const Dims kDims{20, 16, 12};

// Two blobs of different size off the centre: every mirror and permutation of
// the axes moves them in the image.
Volume asymmetric_volume() {
  return test::make_volume<uint8_t>(kDims, VoxelType::UInt8, [](double u, double v, double w) {
    const double a = (u - 0.7) * (u - 0.7) + (v - 0.35) * (v - 0.35) + (w - 0.3) * (w - 0.3);
    const double b = (u - 0.25) * (u - 0.25) + (v - 0.7) * (v - 0.7) + (w - 0.75) * (w - 0.75);
    return std::min(255.0, 240 * std::exp(-a / 0.02) + 160 * std::exp(-b / 0.01));
  });
}

// `v` reordered: voxel (x, y, z) of the result is v's voxel from(x, y, z).
Volume reordered(const Volume& v, Dims dims, std::array<double, 3> spacing,
                 const std::function<std::array<uint32_t, 3>(uint32_t, uint32_t, uint32_t)>& from) {
  Volume r;
  r.dims = dims;
  r.type = v.type;
  r.spacing = spacing;
  r.bytes.resize(dims.count());
  for (uint32_t z = 0; z < dims.z; ++z)
    for (uint32_t y = 0; y < dims.y; ++y)
      for (uint32_t x = 0; x < dims.x; ++x) {
        const std::array<uint32_t, 3> f = from(x, y, z);
        r.bytes[(uint64_t(z) * dims.y + y) * dims.x + x] = v.bytes[(uint64_t(f[2]) * v.dims.y + f[1]) * v.dims.x + f[0]];
      }
  return r;
}

template <class T>
void put(std::vector<uint8_t>& h, size_t off, T v) {
  std::memcpy(h.data() + off, &v, sizeof v);
}

// A little-endian uint8 .nii with an sform of rows `srow` (x fastest in the file).
std::string write_nifti(const std::string& name, const Volume& v, const float srow[3][4]) {
  std::vector<uint8_t> f(352, 0);
  put(f, 0, int32_t(348));
  const int16_t dim[8] = {3, int16_t(v.dims.x), int16_t(v.dims.y), int16_t(v.dims.z), 1, 1, 1, 1};
  for (int i = 0; i < 8; ++i) put(f, size_t(40 + 2 * i), dim[i]);
  put(f, 70, int16_t(2));  // uint8
  put(f, 72, int16_t(8));
  const float pixdim[4] = {1, float(v.spacing[0]), float(v.spacing[1]), float(v.spacing[2])};
  for (int i = 0; i < 4; ++i) put(f, size_t(76 + 4 * i), pixdim[i]);
  put(f, 108, float(352));
  put(f, 254, int16_t(1));  // sform_code: scanner
  for (int r = 0; r < 3; ++r)
    for (int c = 0; c < 4; ++c) put(f, size_t(280 + 16 * r + 4 * c), srow[r][c]);
  std::memcpy(f.data() + 344, "n+1", 4);
  f.insert(f.end(), v.bytes.begin(), v.bytes.end());
  const std::string path = test::tmp(name);
  std::ofstream(path, std::ios::binary).write(reinterpret_cast<const char*>(f.data()), std::streamsize(f.size()));
  return path;
}

std::string write_raw(const std::string& name, const Volume& v) {
  const std::string path = test::tmp(name);
  write_raw_with_sidecar({v}, path);
  return path;
}

VolumeSeries open(const std::string& path, std::array<bool, 3> flip = {false, false, false}) {
  SeriesSpec spec;
  spec.path = path;
  spec.flip = flip;
  return VolumeSeries::open(spec);
}

// Frames of step 0 from three sides, with the same settings for every series.
std::vector<Image> frames(const VolumeSeries& series) {
  RenderSettings st;
  st.width = 32;
  st.height = 24;
  st.range = {0, 255};
  const TransferFunction tf = test::ramp_tf(0.8f);
  PipelineOptions po;
  po.read.threads = 3;
  po.read.piece_bytes = 500;
  StepPipeline pipeline(device(), series, {0}, tf, st, po);
  std::vector<Image> out;
  REQUIRE(pipeline.next());
  for (const Camera& cam : {Camera::orbit(30, 20, 3.2, 30), Camera::orbit(120, -40, 3.0, 35), Camera::orbit(250, 70, 3.4, 30)})
    out.push_back(pipeline.render(cam, st));
  pipeline.finish_step();
  return out;
}

bool same_bytes(const std::vector<Image>& a, const std::vector<Image>& b) {
  if (a.size() != b.size()) return false;
  for (size_t i = 0; i < a.size(); ++i)
    if (a[i].width != b[i].width || a[i].height != b[i].height || a[i].rgba.size() != b[i].rgba.size() ||
        std::memcmp(a[i].rgba.data(), b[i].rgba.data(), a[i].rgba.size() * sizeof(float)) != 0)
      return false;
  return true;
}

}  // namespace

TEST_CASE("a NIfTI sform that mirrors x renders as the raw volume mirrored along x", "[orientation][device]") {
  fs::create_directories(TVRAY_TEST_TMP);
  Volume d = asymmetric_volume();
  d.spacing = {1, 1.25, 1.5};
  const float identity[3][4] = {{1, 0, 0, 0}, {0, 1.25f, 0, 0}, {0, 0, 1.5f, 0}};
  const float mirror_x[3][4] = {{-1, 0, 0, 0}, {0, 1.25f, 0, 0}, {0, 0, 1.5f, 0}};
  const std::vector<Image> plain = frames(open(write_nifti("orient_plain.nii", d, identity)));
  const std::vector<Image> mirrored = frames(open(write_nifti("orient_mirror_x.nii", d, mirror_x)));
  const Volume reversed = reordered(d, kDims, d.spacing, [](uint32_t x, uint32_t y, uint32_t z) {
    return std::array<uint32_t, 3>{kDims.x - 1 - x, y, z};
  });
  CHECK(same_bytes(plain, frames(open(write_raw("orient_plain_ref.raw", d)))));
  CHECK(same_bytes(mirrored, frames(open(write_raw("orient_mirror_x_ref.raw", reversed)))));
  CHECK_FALSE(same_bytes(mirrored, plain));
}

TEST_CASE("NRRD directions that permute the axes, and LPS, render as the reordered raw volume", "[orientation][device]") {
  fs::create_directories(TVRAY_TEST_TMP);
  const Volume d = asymmetric_volume();
  auto write_nrrd = [&](const std::string& name, const std::string& space, const std::string& directions) {
    const std::string path = test::tmp(name);
    std::ofstream out(path, std::ios::binary);
    out << "NRRD0004\ntype: uchar\ndimension: 3\nsizes: 20 16 12\nspace: " << space
        << "\nspace directions: " << directions << "\nencoding: raw\n\n";
    out.write(reinterpret_cast<const char*>(d.bytes.data()), std::streamsize(d.bytes.size()));
    return path;
  };
  // File i along S, j along R, k along A, spacings 1, 1.5, 2.
  const VolumeSeries permuted = open(write_nrrd("orient_permuted.nrrd", "RAS", "(0,0,1) (1.5,0,0) (0,2,0)"));
  REQUIRE(permuted.dims() == (Dims{16, 12, 20}));
  const Volume p = reordered(d, Dims{16, 12, 20}, {1.5, 2, 1}, [](uint32_t x, uint32_t y, uint32_t z) {
    return std::array<uint32_t, 3>{z, x, y};
  });
  const std::vector<Image> permuted_frames = frames(permuted);
  CHECK(same_bytes(permuted_frames, frames(open(write_raw("orient_permuted_ref.raw", p)))));
  const std::vector<Image> file_order = frames(open(write_raw("orient_file_order.raw", d)));
  CHECK_FALSE(same_bytes(permuted_frames, file_order));

  // LPS axes: R and A mirrored.
  const std::vector<Image> lps = frames(open(write_nrrd("orient_lps.nrrd", "left-posterior-superior", "(1,0,0) (0,1,0) (0,0,1)")));
  const Volume m = reordered(d, kDims, {1, 1, 1}, [](uint32_t x, uint32_t y, uint32_t z) {
    return std::array<uint32_t, 3>{kDims.x - 1 - x, kDims.y - 1 - y, z};
  });
  CHECK(same_bytes(lps, frames(open(write_raw("orient_lps_ref.raw", m)))));
  CHECK_FALSE(same_bytes(lps, file_order));
}

TEST_CASE("--flip z on a raw volume renders as the raw volume reversed along z", "[orientation][device]") {
  fs::create_directories(TVRAY_TEST_TMP);
  const Volume d = asymmetric_volume();
  const std::string path = write_raw("orient_ocean.raw", d);
  const std::vector<Image> flipped = frames(open(path, {false, false, true}));
  const Volume reversed = reordered(d, kDims, d.spacing, [](uint32_t x, uint32_t y, uint32_t z) {
    return std::array<uint32_t, 3>{x, y, kDims.z - 1 - z};
  });
  CHECK(same_bytes(flipped, frames(open(write_raw("orient_ocean_ref.raw", reversed)))));
  CHECK_FALSE(same_bytes(flipped, frames(open(path))));
}
