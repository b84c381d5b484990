// The inputs under tests/fuzz/regressions/ that broke a parser (found with the
// fuzz targets' checks, tests/fuzz/), each with what it must give now.
#include <catch2/catch.hpp>
#include <cmath>
#include <string>

#include "tvray/base/error.hpp"
#include "tvray/base/transfer_function.hpp"
#include "tvray/render/camera.hpp"
#include "tvray/volume/volume.hpp"

using namespace tvray;
using Catch::Contains;

namespace {

std::string regression(const std::string& name) { return std::string(TVRAY_FUZZ_REGRESSIONS) + "/" + name; }

bool finite(const Vec3d& v) { return std::isfinite(v[0]) && std::isfinite(v[1]) && std::isfinite(v[2]); }

}  // namespace

// RGBPoints at -1e308 and 1e308: hi - lo overflowed, the last position became
// inf/inf = NaN, the table got NaN entries and the lookup could read past the nodes.
TEST_CASE("a transfer function spanning -1e308 .. 1e308 is a plain ramp", "[fuzz][transfer_function]") {
  const TransferFunction tf = TransferFunction::from_paraview_json(regression("transfer_function_positions_overflow.json"));
  REQUIRE(tf.table.size() == size_t(TransferFunction::kTableSize));
  for (const auto& e : tf.table)
    for (float c : e) REQUIRE((c >= 0 && c <= 1));
  const auto& last = tf.table.back();
  REQUIRE(tf.table.front() == std::array<float, 4>{0, 0, 0, 0});
  REQUIRE(last == std::array<float, 4>{1, 1, 1, 1});
  const float mid = tf.table[TransferFunction::kTableSize / 2][0];
  REQUIRE(mid == Approx(0.5).margin(1e-3));
  REQUIRE(tf.max_alpha(0, 1) == 1.0f);
}

// eye 1e308 and target -1e308: their difference overflowed and the frame was NaN.
TEST_CASE("a camera whose eye - target overflows is refused", "[fuzz][camera]") {
  const std::string path = regression("camera_eye_target_overflow.json");
  REQUIRE_THROWS_WITH(Camera::from_json_file(path), Contains("camera_eye_target_overflow.json") &&
                                                        Contains("key \"eye\"") && Contains("too far from target"));
}

// up 1e308 (its squared length overflowed) and parallel_scale 1e308: the half
// width overflowed (at 16x9 already, by the order of its product) and the
// frame's right vector was infinite; at 32x9 no order fits a double.
TEST_CASE("a huge up vector works, a view too wide for doubles is refused", "[fuzz][camera]") {
  const Camera cam = Camera::from_json_file(regression("camera_huge_up_and_scale.json"));
  REQUIRE_THROWS_WITH(camera_frame(cam, 32, 9), Contains("too wide for double precision"));
  const CameraFrame f = camera_frame(cam, 9, 16);
  REQUIRE((finite(f.forward) && finite(f.right) && finite(f.up)));
  REQUIRE(f.up[2] == Approx(1e308));  // the view's up is +z, half the view height long
}

// space directions (1e200,0,0): the squared length overflowed to an infinite spacing.
TEST_CASE("a NRRD space direction of length 1e200 gives that spacing", "[fuzz][nrrd]") {
  SeriesSpec spec;
  spec.path = regression("nrrd_space_direction_1e200.nrrd");
  const VolumeSeries s = VolumeSeries::open(spec);
  REQUIRE(s.spacing() == std::array<double, 3>{1e200, 1, 1});
  REQUIRE(s.load(0).bytes == std::vector<uint8_t>{'x'});
}

// A .nii.gz whose vox_offset (1476395008) lies past the end of its stream: the
// step reader threw from its constructor while skipping to the voxels and
// leaked zlib's inflate state (the sanitizer build's leak check catches that).
TEST_CASE("a .nii.gz whose vox_offset lies past its end fails cleanly on load", "[fuzz][nifti]") {
  SeriesSpec spec;
  spec.path = regression("nifti_gzip_skip_past_end.nii.gz");
  const VolumeSeries s = VolumeSeries::open(spec);
  REQUIRE_THROWS_WITH(s.load(0), Contains("nifti_gzip_skip_past_end.nii.gz: truncated gzip stream"));
  REQUIRE_THROWS_WITH(s.scan_range(), Contains("truncated gzip stream"));
}
