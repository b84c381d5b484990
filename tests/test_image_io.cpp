// Image output: pattern expansion, the raw + JSON format, PNG/EXR round trips
// through OpenImageIO (when built with it), and failures that leave nothing behind.
#include <catch2/catch.hpp>

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <iterator>
#include <string>
#include <vector>

#include <nlohmann/json.hpp>

#include "tvray/base/error.hpp"
#include "tvray/io/image_io.hpp"

#ifdef TVRAY_WITH_OIIO
#include <OpenImageIO/imageio.h>
#endif

namespace fs = std::filesystem;

namespace {

// A fresh, empty folder for one test case.
fs::path fresh_dir(const std::string& name) {
  fs::path dir = fs::path(TVRAY_TEST_TMP) / name;
  fs::remove_all(dir);
  fs::create_directories(dir);
  return dir;
}

std::vector<std::string> names_in(const fs::path& dir) {
  std::vector<std::string> names;
  for (const auto& e : fs::directory_iterator(dir)) names.push_back(e.path().filename().string());
  std::sort(names.begin(), names.end());
  return names;
}

bool has_temp_files(const fs::path& dir) {
  for (const auto& name : names_in(dir))
    if (name.find(".tmp-") != std::string::npos || name.find("probe") != std::string::npos) return true;
  return false;
}

// Premultiplied test pattern with varied alpha, out-of-range and exact values.
tvray::Image test_image(int w, int h) {
  tvray::Image img;
  img.width = w;
  img.height = h;
  img.rgba.resize(size_t(4) * w * h);
  for (int y = 0; y < h; ++y)
    for (int x = 0; x < w; ++x) {
      float* p = &img.rgba[(size_t(y) * w + x) * 4];
      float a = float(x) / float(w - 1);
      p[0] = a * float(y) / float(h - 1);
      p[1] = a * 0.5f;
      p[2] = (x + y) % 3 == 0 ? 1.7f : 0.01f * float(x);  // > 1 must clamp in PNG
      p[3] = a;
    }
  return img;
}

std::string read_text(const fs::path& p) {
  std::ifstream in(p, std::ios::binary);
  return std::string(std::istreambuf_iterator<char>(in), {});
}

#ifdef TVRAY_WITH_OIIO
float clamp01(float v) { return v < 0 ? 0 : v > 1 ? 1 : v; }
#endif

}  // namespace

TEST_CASE("output patterns: printf conversions", "[image_io]") {
  using tvray::expand_output_pattern;
  CHECK(expand_output_pattern("out/frame_%04d.png", 7, true) == "out/frame_0007.png");
  CHECK(expand_output_pattern("frame_%d.png", 12, true) == "frame_12.png");
  CHECK(expand_output_pattern("frame_%d.png", 12, false) == "frame_12.png");
  CHECK(expand_output_pattern("f%03d.exr", 12345, true) == "f12345.exr");  // wider than the field: all digits
  CHECK(expand_output_pattern("f%3d.exr", 5, true) == "f  5.exr");
  CHECK(expand_output_pattern("100%%_%02d.png", 3, true) == "100%_03.png");
  CHECK(expand_output_pattern("t%05d", 0, true) == "t00000");
}

TEST_CASE("output patterns: runs of #", "[image_io]") {
  using tvray::expand_output_pattern;
  CHECK(expand_output_pattern("frame_###.png", 4, true) == "frame_004.png");
  CHECK(expand_output_pattern("frame_#.png", 42, true) == "frame_42.png");
  CHECK(expand_output_pattern("a/b/######.raw", 123, false) == "a/b/000123.raw");
}

TEST_CASE("output patterns: no placeholder", "[image_io]") {
  using tvray::expand_output_pattern;
  CHECK(expand_output_pattern("render.png", 3, false) == "render.png");
  CHECK(expand_output_pattern("render.png", 3, true) == "render_0003.png");
  CHECK(expand_output_pattern("out.d/render.png", 12, true) == "out.d/render_0012.png");
  CHECK(expand_output_pattern("out.d/render", 12, true) == "out.d/render_0012");
  CHECK(expand_output_pattern("x.tar.exr", 1, true) == "x.tar_0001.exr");
}

TEST_CASE("output patterns: errors", "[image_io]") {
  using tvray::expand_output_pattern;
  CHECK_THROWS_AS(expand_output_pattern("frame_%s.png", 1, true), tvray::Error);
  CHECK_THROWS_AS(expand_output_pattern("frame_%f.png", 1, true), tvray::Error);
  CHECK_THROWS_AS(expand_output_pattern("frame_%x.png", 1, true), tvray::Error);
  CHECK_THROWS_AS(expand_output_pattern("50%.png", 1, true), tvray::Error);
  CHECK_THROWS_AS(expand_output_pattern("frame%", 1, true), tvray::Error);
  CHECK_THROWS_AS(expand_output_pattern("a%d_%d.png", 1, true), tvray::Error);
  CHECK_THROWS_AS(expand_output_pattern("a%d_##.png", 1, true), tvray::Error);
  CHECK_THROWS_AS(expand_output_pattern("a##_##.png", 1, true), tvray::Error);
  CHECK_THROWS_AS(expand_output_pattern("a%04d.png", -1, true), tvray::Error);
  CHECK_THROWS_AS(expand_output_pattern("render.png", -2, false), tvray::Error);
  try {
    expand_output_pattern("frame_%s.png", 1, true);
  } catch (const tvray::Error& e) {
    CHECK(std::string(e.what()).find("frame_%s.png") != std::string::npos);
  }
}

TEST_CASE("supported formats follow the build", "[image_io]") {
  CHECK(tvray::image_format_supported("raw"));
  CHECK(tvray::image_format_supported(".RAW"));
  CHECK_FALSE(tvray::image_format_supported("bmp"));
  CHECK_FALSE(tvray::image_format_supported(""));
#ifdef TVRAY_WITH_OIIO
  CHECK(tvray::image_format_supported("png"));
  CHECK(tvray::image_format_supported(".EXR"));
#else
  CHECK_FALSE(tvray::image_format_supported("png"));
  CHECK_FALSE(tvray::image_format_supported("exr"));
#endif
  CHECK(tvray::raw_sidecar_path("a/frame_0001.raw") == "a/frame_0001.json");
}

TEST_CASE("raw output round trips bytes and sidecar", "[image_io]") {
  fs::path dir = fresh_dir("raw");
  tvray::Image img = test_image(7, 5);
  img.rgba[3] = -0.25f;  // raw keeps any float as written
  const float bg[3] = {0.2f, 0.3f, 0.4f};
  fs::path out = dir / "frame_0003.raw";
  tvray::write_image(img, out.string(), bg);

  std::string bytes = read_text(out);
  REQUIRE(bytes.size() == img.rgba.size() * 4);
  for (size_t i = 0; i < img.rgba.size(); ++i) {
    // Decode little endian explicitly, independent of the host.
    const unsigned char* b = reinterpret_cast<const unsigned char*>(bytes.data()) + i * 4;
    uint32_t u = uint32_t(b[0]) | uint32_t(b[1]) << 8 | uint32_t(b[2]) << 16 | uint32_t(b[3]) << 24;
    float f;
    std::memcpy(&f, &u, 4);
    INFO("float " << i);
    REQUIRE(f == img.rgba[i]);
  }

  auto meta = nlohmann::json::parse(read_text(dir / "frame_0003.json"));
  CHECK(meta.at("width") == 7);
  CHECK(meta.at("height") == 5);
  CHECK(meta.at("channels") == 4);
  CHECK(meta.at("type") == "float32");
  CHECK(meta.at("premultiplied") == true);
  CHECK(meta.at("origin") == "top-left");
  CHECK(names_in(dir) == std::vector<std::string>{"frame_0003.json", "frame_0003.raw"});

  // Overwriting replaces both files completely.
  tvray::Image small = test_image(3, 2);
  tvray::write_image(small, out.string(), bg);
  CHECK(fs::file_size(out) == small.rgba.size() * 4);
  CHECK(nlohmann::json::parse(read_text(dir / "frame_0003.json")).at("width") == 3);
  CHECK_FALSE(has_temp_files(dir));
}

#ifdef TVRAY_WITH_OIIO
TEST_CASE("PNG output is the colour over the background, 8-bit, opaque", "[image_io]") {
  fs::path dir = fresh_dir("png");
  tvray::Image img = test_image(16, 9);
  img.rgba[0] = std::nanf("");  // must not turn into garbage
  const float bg[3] = {0.1f, 0.6f, 0.9f};
  fs::path out = dir / "Frame.PNG";  // extension is case-insensitive
  tvray::write_image(img, out.string(), bg);
  CHECK(names_in(dir) == std::vector<std::string>{"Frame.PNG"});

  auto in = OIIO::ImageInput::open(out.string());
  REQUIRE(in);
  const OIIO::ImageSpec& spec = in->spec();
  CHECK(std::string(in->format_name()) == "png");
  REQUIRE(spec.width == 16);
  REQUIRE(spec.height == 9);
  REQUIRE(spec.nchannels == 3);  // opaque: no alpha channel
  CHECK(spec.format == OIIO::TypeDesc::UINT8);
  std::vector<uint8_t> px(size_t(16) * 9 * 3);
  REQUIRE(in->read_image(0, 0, 0, 3, OIIO::TypeDesc::UINT8, px.data()));
  in->close();

  // Red grows with the row in the source, so this also checks row 0 is the top.
  for (size_t i = 0; i < size_t(16) * 9; ++i) {
    const float* s = &img.rgba[i * 4];
    for (int c = 0; c < 3; ++c) {
      float expect = std::isnan(s[c]) ? clamp01((1 - s[3]) * bg[c]) : clamp01(s[c] + (1 - s[3]) * bg[c]);
      INFO("pixel " << i << " channel " << c);
      CHECK(std::fabs(px[i * 3 + c] / 255.0f - expect) <= 1.0f / 255.0f + 1e-6f);
    }
  }
}

TEST_CASE("EXR output keeps premultiplied RGBA within half precision", "[image_io]") {
  fs::path dir = fresh_dir("exr");
  tvray::Image img = test_image(12, 10);
  img.rgba[2] = 123.5f;  // HDR values survive
  const float bg[3] = {1, 1, 1};
  fs::path out = dir / "beauty.exr";
  tvray::write_image(img, out.string(), bg);
  CHECK(names_in(dir) == std::vector<std::string>{"beauty.exr"});

  auto in = OIIO::ImageInput::open(out.string());
  REQUIRE(in);
  const OIIO::ImageSpec& spec = in->spec();
  CHECK(std::string(in->format_name()) == "openexr");
  REQUIRE(spec.width == 12);
  REQUIRE(spec.height == 10);
  REQUIRE(spec.nchannels == 4);
  CHECK(spec.alpha_channel == 3);
  std::vector<float> px(img.rgba.size());
  REQUIRE(in->read_image(0, 0, 0, 4, OIIO::TypeDesc::FLOAT, px.data()));
  in->close();
  for (size_t i = 0; i < px.size(); ++i) {
    INFO("float " << i);
    // Half has an 11-bit significand: relative error <= 2^-11.
    CHECK(std::fabs(px[i] - img.rgba[i]) <= std::fabs(img.rgba[i]) * 0x1.0p-11f + 1e-7f);
  }
}
#else
TEST_CASE("without OpenImageIO, PNG and EXR are refused with a pointer to .raw", "[image_io]") {
  fs::path dir = fresh_dir("nooiio");
  tvray::Image img = test_image(4, 4);
  const float bg[3] = {0, 0, 0};
  for (const char* name : {"a.png", "b.EXR"}) {
    std::string path = (dir / name).string();
    try {
      tvray::write_image(img, path, bg);
      FAIL("no error for " << name);
    } catch (const tvray::Error& e) {
      std::string msg = e.what();
      CHECK(msg.find(path) != std::string::npos);
      CHECK(msg.find("OpenImageIO") != std::string::npos);
      CHECK(msg.find(".raw") != std::string::npos);
    }
  }
  CHECK(names_in(dir).empty());
}
#endif

TEST_CASE("unknown extensions list the supported formats", "[image_io]") {
  fs::path dir = fresh_dir("unknown");
  tvray::Image img = test_image(4, 4);
  const float bg[3] = {0, 0, 0};
  for (const char* name : {"a.bmp", "noextension"}) {
    std::string path = (dir / name).string();
    try {
      tvray::write_image(img, path, bg);
      FAIL("no error for " << name);
    } catch (const tvray::Error& e) {
      std::string msg = e.what();
      CHECK(msg.find(path) != std::string::npos);
      CHECK(msg.find(".raw") != std::string::npos);
#ifdef TVRAY_WITH_OIIO
      CHECK(msg.find(".png") != std::string::npos);
      CHECK(msg.find(".exr") != std::string::npos);
#endif
      CHECK(msg.find('\n') == std::string::npos);
    }
  }
  CHECK(names_in(dir).empty());
}

TEST_CASE("malformed images are errors naming the file", "[image_io]") {
  fs::path dir = fresh_dir("malformed");
  const float bg[3] = {0, 0, 0};
  tvray::Image img = test_image(4, 4);
  img.rgba.pop_back();
  std::string path = (dir / "x.raw").string();
  CHECK_THROWS_WITH(tvray::write_image(img, path, bg), Catch::Contains(path));
  tvray::Image empty;
  CHECK_THROWS_AS(tvray::write_image(empty, path, bg), tvray::Error);
  CHECK(names_in(dir).empty());
}

TEST_CASE("an unwritable folder is an error naming it and leaves no file", "[image_io]") {
  // Tests run as root, where permission bits stop nothing: use a path whose
  // "folder" is a regular file.
  fs::path dir = fresh_dir("unwritable");
  fs::path blocker = dir / "somefile.txt";
  std::ofstream(blocker) << "not a folder\n";
  const float bg[3] = {0, 0, 0};
  tvray::Image img = test_image(4, 4);

  std::vector<std::string> names = {"out.raw"};
#ifdef TVRAY_WITH_OIIO
  names.push_back("out.png");
  names.push_back("out.exr");
#endif
  for (const auto& name : names) {
    std::string path = (blocker / name).string();
    INFO(path);
    try {
      tvray::write_image(img, path, bg);
      FAIL("no error");
    } catch (const tvray::Error& e) {
      std::string msg = e.what();
      CHECK(msg.find(blocker.string()) != std::string::npos);
      CHECK(msg.find('\n') == std::string::npos);
    }
    CHECK_FALSE(fs::exists(path));
  }

  for (const auto& sub : {blocker / "out.png", blocker / "deeper" / "out.png"}) {
    try {
      tvray::ensure_output_folder(sub.string());
      FAIL("no error for " << sub);
    } catch (const tvray::Error& e) {
      CHECK(std::string(e.what()).find(blocker.string()) != std::string::npos);
    }
  }
  CHECK(names_in(dir) == std::vector<std::string>{"somefile.txt"});
  CHECK(read_text(blocker) == "not a folder\n");

  // /proc refuses new files even for root.
  CHECK_THROWS_WITH(tvray::ensure_output_folder("/proc/tvray-out/frame.png"), Catch::Contains("/proc/tvray-out"));
}

TEST_CASE("ensure_output_folder creates missing folders and leaves no probe", "[image_io]") {
  fs::path dir = fresh_dir("ensure");
  fs::path nested = dir / "a" / "b";
  tvray::ensure_output_folder((nested / "frame_%04d.png").string());
  CHECK(fs::is_directory(nested));
  CHECK(names_in(nested).empty());
  tvray::ensure_output_folder((nested / "frame.png").string());  // existing folder is fine
  CHECK(names_in(nested).empty());
}

TEST_CASE("a failed rename removes the temporary and keeps the folder clean", "[image_io]") {
  // A folder where the image should go makes the final rename fail after the
  // temporary was fully written.
  fs::path dir = fresh_dir("rename");
  const float bg[3] = {0, 0, 0};
  tvray::Image img = test_image(4, 4);
  std::vector<std::string> names = {"x.raw"};
#ifdef TVRAY_WITH_OIIO
  names.push_back("x.png");
  names.push_back("x.exr");
#endif
  for (const auto& name : names) {
    fs::create_directories(dir / name / "occupied");
    INFO(name);
    CHECK_THROWS_WITH(tvray::write_image(img, (dir / name).string(), bg), Catch::Contains((dir / name).string()));
    CHECK_FALSE(has_temp_files(dir));
    CHECK(fs::is_directory(dir / name / "occupied"));
    fs::remove_all(dir / name);
  }
  // A raw whose sidecar cannot be placed fails and leaves neither.
  fs::create_directories(dir / "y.json" / "occupied");
  CHECK_THROWS_AS(tvray::write_image(img, (dir / "y.raw").string(), bg), tvray::Error);
  CHECK_FALSE(fs::exists(dir / "y.raw"));
  CHECK_FALSE(has_temp_files(dir));
}
