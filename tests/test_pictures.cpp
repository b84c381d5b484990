// What a user meets first (issue 36), end to end through the tvray binary:
// reruns that keep a frame only when its settings are the same, stats
// records a frame can be reproduced from, output names and formats, the
// bounds of every numeric option and ParaView camera files.
#include <catch2/catch.hpp>

#include <filesystem>
#include <fstream>
#include <nlohmann/json.hpp>
#include <string>
#include <vector>

#include "cli_test_util.hpp"
#include "tvray/io/image_io.hpp"
#include "tvray/io/pvcc_camera.hpp"

namespace fs = std::filesystem;
using namespace tvray::test;
using nlohmann::json;

namespace {

// A 4-step blobs series at 24^3, written once per run.
const std::string& blobs_series() {
  static const std::string path = [] {
    const std::string p = tmp("blobs_24x24x24x4_uint8.raw");
    Run r = run_tvray("generate blobs --dims 24,24,24 --steps 4 --out " + p);
    INFO(r.err);
    REQUIRE(r.status == 0);
    return p;
  }();
  return path;
}

std::vector<json> stats_records(const std::string& path) {
  std::vector<json> records;
  std::ifstream in(path);
  for (std::string line; std::getline(in, line);) records.push_back(json::parse(line));
  return records;
}

// Each frame's modification time, to tell kept frames from rendered ones.
std::vector<fs::file_time_type> mtimes(const std::vector<std::string>& files) {
  std::vector<fs::file_time_type> t;
  for (const std::string& f : files) t.push_back(fs::last_write_time(f));
  return t;
}

std::string ext_for_tests() { return tvray::image_format_supported("png") ? "png" : "raw"; }

}  // namespace

TEST_CASE("a rerun keeps a frame only when its settings are the same, and says why it renders the others",
          "[cli][pictures][resume]") {
  const std::string dir = tmp("resume");
  fs::remove_all(dir);
  const std::string ext = ext_for_tests();
  const std::string base = "render " + blobs_series() + " --size 24x20 --no-progress --out " + dir + "/f_####." + ext;
  std::vector<std::string> frames;
  for (int i = 0; i < 4; ++i) frames.push_back(dir + "/f_000" + std::to_string(i) + "." + ext);

  Run first = run_tvray(base);
  INFO(first.err);
  REQUIRE(first.status == 0);
  for (const std::string& f : frames) REQUIRE(fs::exists(f));

  // Every stats record holds the settings its frame holds.
  const std::vector<json> records = stats_records(dir + "/stats.jsonl");
  REQUIRE(records.size() == 4);
  for (const json& rec : records) {
    REQUIRE(rec.contains("settings"));
    CHECK(json::parse(tvray::read_image_description(rec["output"].get<std::string>())) == rec["settings"]);
  }

  SECTION("the same settings keep every frame") {
    const auto before = mtimes(frames);
    Run again = run_tvray(base);
    REQUIRE(again.status == 0);
    CHECK_THAT(again.err, Catch::Contains("0 image(s) written, 4 kept"));
    CHECK(mtimes(frames) == before);
  }
  SECTION("a camera orbiting per step re-renders exactly the frames it moves (not step 0)") {
    const auto before = mtimes(frames);
    Run orbit = run_tvray(base + " --orbit-step 15");
    INFO(orbit.err);
    REQUIRE(orbit.status == 0);
    CHECK_THAT(orbit.err, Catch::Contains("3 existing frame(s) rendered anew: other camera"));
    CHECK_THAT(orbit.err, Catch::Contains("3 image(s) written, 1 kept"));
    const auto after = mtimes(frames);
    CHECK(after[0] == before[0]);
    for (int i = 1; i < 4; ++i) CHECK(after[size_t(i)] != before[size_t(i)]);
  }
  SECTION("a changed transfer function or size re-renders every frame and names the setting") {
    Run tf = run_tvray(base + " --tf grayscale");
    INFO(tf.err);
    REQUIRE(tf.status == 0);
    CHECK_THAT(tf.err, Catch::Contains("4 existing frame(s) rendered anew: other tf"));
    Run size = run_tvray("render " + blobs_series() + " --tf grayscale --size 20x20 --no-progress --out " + dir +
                         "/f_####." + ext);
    REQUIRE(size.status == 0);
    CHECK_THAT(size.err, Catch::Contains("rendered anew: other width"));
  }
  SECTION("a run over some steps says that other frames under the pattern have other settings") {
    Run part = run_tvray(base + " --time 0:1 --density 2");
    INFO(part.err);
    REQUIRE(part.status == 0);
    CHECK_THAT(part.err, Catch::Contains("2 existing frame(s) rendered anew: other density"));
    CHECK_THAT(part.err, Catch::Contains("note: 2 other frame(s) matching"));
  }
  SECTION("a frame without recorded settings, or of a changed input, is rendered anew") {
    const auto before = mtimes(frames);
    fs::copy_file(frames[1], frames[2], fs::copy_options::overwrite_existing);  // frame 2 now holds frame 1's settings
    std::ofstream(frames[3], std::ios::trunc) << "not a frame";
    Run redo = run_tvray(base);
    INFO(redo.err);
    REQUIRE(redo.status == 0);
    CHECK_THAT(redo.err, Catch::Contains("1 existing frame(s) rendered anew: no tvray settings recorded"));
    CHECK_THAT(redo.err, Catch::Contains("1 existing frame(s) rendered anew: other step"));
    CHECK(mtimes(frames)[0] == before[0]);
    // Regenerated data (a newer input file) is other data.
    fs::last_write_time(blobs_series(), fs::last_write_time(blobs_series()) + std::chrono::seconds(1));
    Run touched = run_tvray(base);
    REQUIRE(touched.status == 0);
    CHECK_THAT(touched.err, Catch::Contains("4 existing frame(s) rendered anew: other input"));
  }
}

TEST_CASE("a stats record holds what its frame needs to be rendered again, byte for byte", "[cli][pictures][stats]") {
  const std::string dir = tmp("reproduce");
  fs::remove_all(dir);
  const std::string ext = ext_for_tests();
  Run r = run_tvray("render " + blobs_series() + " --time 2:2 --size 30x22 --azimuth 70 --elevation -15 --fov 40 "
                    "--density 1.5 --ert 0.95 --tf viridis --range 10:200 --no-progress --out " + dir + "/a." + ext);
  INFO(r.err);
  REQUIRE(r.status == 0);
  const json s = stats_records(dir + "/stats.jsonl").at(0).at("settings");
  CHECK(s["tf"]["source"] == "viridis");
  CHECK(s["tf"]["hash"].get<std::string>().size() == 16);
  CHECK(s["tf_range"] == json::array({10.0, 200.0}));
  CHECK(s["density"] == 1.5);
  CHECK(s["ert"] == 0.95);
  CHECK(s["width"] == 30);
  CHECK(s["frame"]["step"] == 2);
  CHECK(s["frame"]["camera"]["fov"] == 40.0);
  // The recorded camera and settings, given back, render the same bytes.
  std::ofstream(dir + "/camera.json") << s["frame"]["camera"].dump();
  const std::string range = std::to_string(s["tf_range"][0].get<double>()) + ":" +
                            std::to_string(s["tf_range"][1].get<double>());
  Run again = run_tvray("render " + blobs_series() + " --time 2:2 --size 30x22 --camera " + dir + "/camera.json" +
                        " --density 1.5 --ert 0.95 --tf viridis --range " + range + " --no-progress --out " + dir +
                        "/b." + ext);
  INFO(again.err);
  REQUIRE(again.status == 0);
  CHECK(slurp(dir + "/a." + ext) == slurp(dir + "/b." + ext));
}

TEST_CASE("--out names a folder or a format; 8-bit frames can keep their alpha", "[cli][pictures][output]") {
  const std::string dir = tmp("outputs");
  fs::remove_all(dir);
  const std::string in = "render " + blobs_series() + " --time 0:0 --size 16x12 --no-progress ";
  SECTION("DIR/ means DIR/frame_####") {
    Run r = run_tvray(in + "--out " + dir + "/folder/");
    INFO(r.err);
    REQUIRE(r.status == 0);
    CHECK(fs::exists(dir + "/folder/frame_0000." + ext_for_tests()));
  }
  SECTION("a name without an extension is one line naming --out") {
    require_one_line_error(run_tvray(in + "--out " + dir + "/noext"), "--out");
    CHECK_FALSE(fs::exists(dir + "/noext"));
  }
  if (!tvray::image_format_supported("png")) return;
  SECTION("JPEG and TIFF through OpenImageIO, with their settings") {
    for (const char* ext : {"jpg", "tif"}) {
      const std::string out = dir + "/a." + ext;
      Run r = run_tvray(in + "--out " + out);
      INFO(ext << ": " << r.err);
      REQUIRE(r.status == 0);
      CHECK(json::parse(tvray::read_image_description(out))["width"] == 16);
    }
  }
  SECTION("--background none: PNG with an alpha channel; JPEG refused") {
    Run r = run_tvray(in + "--background none --out " + dir + "/alpha.png");
    INFO(r.err);
    REQUIRE(r.status == 0);
    const std::string png = slurp(dir + "/alpha.png");
    REQUIRE(png.size() > 26);
    CHECK(int(png[25]) == 6);  // IHDR colour type 6: RGBA
    Run opaque = run_tvray(in + "--out " + dir + "/opaque.png");
    REQUIRE(opaque.status == 0);
    CHECK(int(slurp(dir + "/opaque.png")[25]) == 2);  // RGB
    require_one_line_error(run_tvray(in + "--background none --out " + dir + "/x.jpg"), "JPEG");
  }
}

TEST_CASE("every numeric option of render is range-checked with one line naming it", "[cli][pictures][bad-input]") {
  const std::string dir = tmp("bounds");
  fs::remove_all(dir);
  const std::string in = "render " + blobs_series() + " --time 0:0 --size 8x8 --no-progress --out " + dir + "/f.raw ";
  const std::vector<std::pair<std::string, std::string>> bad = {
      {"--fov", "0"},          {"--fov", "180"},        {"--fov", "nan"},       {"--elevation", "91"},
      {"--elevation", "-90.5"}, {"--azimuth", "inf"},   {"--distance", "0"},    {"--distance", "-2"},
      {"--density", "-1"},     {"--density", "0"},      {"--step", "0"},        {"--step", "-0.1"},
      {"--opacity-unit", "0"}, {"--ert", "0"},          {"--ert", "1.5"},       {"--tf-scale", "0"},
      {"--tf-offset", "inf"},  {"--orbit-step", "nan"}, {"--background", "2,0,0"}, {"--background", "0,0"}};
  for (const auto& [option, value] : bad) {
    INFO(option << " " << value);
    require_one_line_error(run_tvray(in + option + " " + value), option);
  }
  CHECK_FALSE(fs::exists(dir + "/f.raw"));
  // The bounds themselves, where closed, are accepted.
  Run edge = run_tvray(in + "--ert 1 --elevation 90 --force");
  INFO(edge.err);
  CHECK(edge.status == 0);
}

TEST_CASE("a ParaView camera file renders what the same camera in tvray's JSON renders", "[cli][pictures][camera]") {
  if (!tvray::pvcc_supported()) return;
  const std::string dir = tmp("pvcc");
  fs::remove_all(dir);
  fs::create_directories(dir);
  // The 24^3 series at spacing 1: ParaView's voxel centres run 0..23, so
  // tvray's point p is ParaView's 12 p + 11.5 (centre 11.5, half side 12).
  const auto pv = [](double v) { return std::to_string(12 * v + 11.5); };
  const auto element = [](int i, const std::string& v) {
    return "<Element index=\"" + std::to_string(i) + "\" value=\"" + v + "\"/>";
  };
  const auto property = [&](const std::string& name, const std::vector<std::string>& v) {
    std::string p = "<Property name=\"" + name + "\" id=\"1." + name + "\" number_of_elements=\"" +
                    std::to_string(v.size()) + "\">";
    for (size_t i = 0; i < v.size(); ++i) p += element(int(i), v[i]);
    return p + "</Property>";
  };
  std::ofstream(dir + "/view.pvcc")
      << "<?xml version=\"1.0\"?>\n<PVCameraConfiguration description=\"ParaView camera configuration\" "
         "version=\"1.0\"><Proxy group=\"views\" type=\"RenderView\" id=\"1\" servers=\"21\">"
      << property("CameraPosition", {pv(2.5), pv(-1.5), pv(0.75)}) << property("CameraFocalPoint", {pv(0), pv(0), pv(0)})
      << property("CameraViewUp", {"0", "0", "1"}) << property("CameraViewAngle", {"35"})
      << property("CameraParallelProjection", {"0"}) << "</Proxy></PVCameraConfiguration>\n";
  std::ofstream(dir + "/view.json") << R"({"eye": [2.5, -1.5, 0.75], "target": [0, 0, 0], "up": [0, 0, 1], "fov": 35})";
  const std::string in = "render " + blobs_series() + " --time 1:1 --size 20x16 --no-progress --camera ";
  Run a = run_tvray(in + dir + "/view.pvcc --out " + dir + "/a.raw");
  INFO(a.err);
  REQUIRE(a.status == 0);
  Run b = run_tvray(in + dir + "/view.json --out " + dir + "/b.raw");
  REQUIRE(b.status == 0);
  CHECK(slurp(dir + "/a.raw") == slurp(dir + "/b.raw"));
  // A file without the camera's position is one line naming it.
  std::ofstream(dir + "/broken.pvcc") << "<PVCameraConfiguration><Proxy group=\"views\"/></PVCameraConfiguration>";
  require_one_line_error(run_tvray(in + dir + "/broken.pvcc --out " + dir + "/c.raw"), "broken.pvcc");
  std::ofstream(dir + "/notxml.pvcc") << "{\"eye\": [1, 2, 3]}";
  require_one_line_error(run_tvray(in + dir + "/notxml.pvcc --out " + dir + "/c.raw"), "notxml.pvcc");
}
