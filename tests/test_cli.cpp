// The tvray binary end to end: success paths and every bad input the CLI
// must answer with one clear line naming the file and a non-zero exit.
#include <catch2/catch.hpp>

#include <sys/wait.h>

#include <algorithm>
#include <cstdio>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <limits>
#include <map>
#include <nlohmann/json.hpp>
#include <set>
#include <sstream>
#include <vector>

namespace fs = std::filesystem;

namespace {

struct Run {
  int status = -1;
  std::string out, err;
};

// The whole file as bytes ("" if it cannot be read).
std::string slurp(const std::string& path) {
  std::ifstream in(path, std::ios::binary);
  std::stringstream ss;
  ss << in.rdbuf();
  return ss.str();
}

// Runs `tvray ARGS` with `env` prepended; captures stdout and stderr.
Run tvray(const std::string& args, const std::string& env = "") {
  const std::string dir = TVRAY_TEST_TMP;
  const std::string out_file = dir + "/stdout.txt", err_file = dir + "/stderr.txt";
  const std::string cmd = env + " " + TVRAY_BINARY + " " + args + " >" + out_file + " 2>" + err_file + " </dev/null";
  Run r;
  int raw = std::system(cmd.c_str());
  r.status = WIFEXITED(raw) ? WEXITSTATUS(raw) : 128 + WTERMSIG(raw);
  r.out = slurp(out_file);
  r.err = slurp(err_file);
  return r;
}

std::string tmp(const std::string& name) { return std::string(TVRAY_TEST_TMP) + "/" + name; }

void write_bytes(const std::string& path, size_t n, unsigned char value = 0) {
  std::ofstream out(path, std::ios::binary);
  std::string bytes(n, char(value));
  out << bytes;
}

int count_lines(const std::string& s) {
  int n = 0;
  for (char c : s) n += c == '\n';
  return n;
}

// The error contract: non-zero exit, exactly one line on stderr, containing `needle`.
void require_one_line_error(const Run& r, const std::string& needle) {
  INFO("stderr: " << r.err);
  CHECK(r.status != 0);
  CHECK(r.status < 128);  // a clean exit, not a crash
  CHECK(count_lines(r.err) == 1);
  CHECK_THAT(r.err, Catch::Contains(needle));
}

const std::string kSmallRaw = tmp("small_16x16x16_uint8.raw");

struct SmallVolume {
  SmallVolume() {
    // A sphere of value 200 in a 16^3 uint8 volume, named in Open SciVis style.
    std::ofstream out(kSmallRaw, std::ios::binary);
    for (int z = 0; z < 16; ++z)
      for (int y = 0; y < 16; ++y)
        for (int x = 0; x < 16; ++x) {
          double dx = x - 7.5, dy = y - 7.5, dz = z - 7.5;
          out.put(char(dx * dx + dy * dy + dz * dz < 36 ? 200 : 0));
        }
  }
};

// Soft blobs at 32^3, one step, written once per run by `tvray generate`: about
// two thirds of the 8^3 cells are empty under the blobs transfer function the
// sidecar names, so every skipping structure has something to skip.
const std::string& blobs_volume() {
  static const std::string path = [] {
    const std::string p = tmp("blobs_32x32x32_uint8.raw");
    Run r = tvray("generate blobs --dims 32,32,32 --steps 1 --out " + p);
    INFO(r.err);
    REQUIRE(r.status == 0);
    return p;
  }();
  return path;
}

nlohmann::json read_json(const std::string& path) {
  INFO(path);
  REQUIRE(fs::exists(path));
  return nlohmann::json::parse(slurp(path));
}

// The first (only) record of a JSON-lines stats file.
nlohmann::json first_stats_record(const std::string& path) {
  std::ifstream in(path);
  std::string line;
  INFO(path);
  REQUIRE(std::getline(in, line));
  return nlohmann::json::parse(line);
}

// A failed run leaves nothing in its output folder (the folder itself may exist).
void require_no_output(const std::string& dir) {
  INFO(dir);
  CHECK((!fs::exists(dir) || fs::is_empty(dir)));
}

}  // namespace

TEST_CASE("render writes an image and a stats record; reruns keep it unless --force", "[cli]") {
  SmallVolume vol;
  const std::string out = tmp("render_ok/frame.raw");
  fs::remove_all(tmp("render_ok"));
  Run r = tvray("render " + kSmallRaw + " --size 32x24 --out " + out + " --no-progress");
  INFO(r.err);
  REQUIRE(r.status == 0);
  REQUIRE(fs::exists(out));
  CHECK(fs::file_size(out) == 32 * 24 * 4 * sizeof(float));
  std::ifstream stats(tmp("render_ok/stats.jsonl"));
  std::string line;
  REQUIRE(std::getline(stats, line));
  auto rec = nlohmann::json::parse(line);
  CHECK(rec["width"] == 32);
  CHECK(rec["height"] == 24);
  CHECK(rec["samples"].get<uint64_t>() > 0);
  CHECK(rec["render_ms"].get<double>() >= 0);
  CHECK(rec.contains("device"));
  // The step pipeline's phases (host/pipeline/pipeline.cpp), each a number >= 0.
  for (const char* key : {"read_ms", "upload_ms", "grid_ms", "build_ms", "render_ms", "readback_ms", "wall_ms",
                          "upload_hidden_fraction"}) {
    INFO(key);
    REQUIRE(rec[key].is_number());
    CHECK(rec[key].get<double>() >= 0);
  }
  CHECK(rec["step"] == 0);
  CHECK(rec["upload_hidden_fraction"] == 0);  // the first step has nothing to hide behind
  CHECK(rec["read_ms"].get<double>() > 0);
  CHECK(rec["wall_ms"].get<double>() >= rec["render_ms"].get<double>());
  // The default structure is auto: a skipping structure the stats name.
  CHECK(rec["structure_choice"] == "auto");
  CHECK(rec["structure"].is_string());
  CHECK(rec["traversal"].is_string());
  // No temporary files left beside the image.
  for (auto& e : fs::directory_iterator(tmp("render_ok")))
    CHECK_THAT(e.path().filename().string(), !Catch::Contains("tmp"));

  // Rerun keeps the existing image (the file is not rewritten).
  const auto before = fs::last_write_time(out);
  Run again = tvray("render " + kSmallRaw + " --size 32x24 --out " + out + " --no-progress");
  REQUIRE(again.status == 0);
  CHECK_THAT(again.err, Catch::Contains("kept"));
  CHECK(fs::last_write_time(out) == before);
  Run forced = tvray("render " + kSmallRaw + " --size 32x24 --out " + out + " --no-progress --force");
  REQUIRE(forced.status == 0);
}

TEST_CASE("devices lists at least one device", "[cli]") {
  Run r = tvray("devices");
  REQUIRE(r.status == 0);
  CHECK_THAT(r.out, Catch::Contains("0: "));
}

TEST_CASE("every command's --help shows a worked example", "[cli]") {
  for (std::string cmd : {"render", "devices", "info", "generate", "bench", "quality"}) {
    Run r = tvray(cmd + " --help");
    INFO(cmd);
    CHECK(r.status == 0);
    CHECK_THAT(r.out, Catch::Contains("Example"));
  }
}

TEST_CASE("bad input gets one clear line and a non-zero exit", "[cli][bad-input]") {
  SmallVolume vol;
  fs::remove_all(tmp("bad"));
  const std::string out = " --out " + tmp("bad/frame.raw") + " --no-progress";
  SECTION("missing file") { require_one_line_error(tvray("render " + tmp("nope.raw") + out), "nope.raw"); }
  SECTION("raw size differs from dims x type size") {
    write_bytes(tmp("short_10x10x11_uint8.raw"), 1000);
    Run r = tvray("render " + tmp("short_10x10x11_uint8.raw") + out);
    require_one_line_error(r, "short_10x10x11_uint8.raw");
    CHECK_THAT(r.err, Catch::Contains("1000") && Catch::Contains("1100"));
  }
  SECTION("zero dimension") {
    write_bytes(tmp("z.raw"), 10);
    require_one_line_error(tvray("render " + tmp("z.raw") + " --dims 10,0,1 --type uint8" + out), "--dims");
  }
  SECTION("unknown type") {
    write_bytes(tmp("t.raw"), 8);
    require_one_line_error(tvray("render " + tmp("t.raw") + " --dims 2,2,2 --type int64" + out), "int64");
  }
  SECTION("unknown option") {
    require_one_line_error(tvray("render " + kSmallRaw + " --frobnicate 3"), "frobnicate");
  }
  SECTION("malformed transfer function") {
    std::ofstream(tmp("tf_bad.json")) << "{\"RGBPoints\": [0, 1, 0]}";
    require_one_line_error(tvray("render " + kSmallRaw + " --tf " + tmp("tf_bad.json") + out), "tf_bad.json");
  }
  SECTION("time range outside the series") {
    require_one_line_error(tvray("render " + kSmallRaw + " --time 0:5" + out), "small_16x16x16_uint8.raw");
  }
  SECTION("NaN voxels rejected with --strict, counted") {
    std::ofstream f(tmp("nan_2x2x2_float32.raw"), std::ios::binary);
    float v[8] = {1, 2, NAN, 4, 5, INFINITY, 7, 8};
    f.write(reinterpret_cast<char*>(v), sizeof v);
    f.close();
    Run r = tvray("render " + tmp("nan_2x2x2_float32.raw") + " --strict" + out);
    require_one_line_error(r, "nan_2x2x2_float32.raw");
    CHECK_THAT(r.err, Catch::Contains("2"));
    Run ok = tvray("render " + tmp("nan_2x2x2_float32.raw") + " --size 8x8 --force --no-progress --out " +
                   tmp("nan_ok/frame.raw"));
    CHECK(ok.status == 0);
    CHECK_THAT(ok.err, Catch::Contains("non-finite"));
  }
  SECTION("no OpenCL platform") {
    fs::create_directories(tmp("no_icd"));
    Run r = tvray("render " + kSmallRaw + out, "OCL_ICD_VENDORS=" + tmp("no_icd") + " OPENCL_VENDOR_PATH=" + tmp("no_icd"));
    require_one_line_error(r, "OpenCL");
  }
  SECTION("no device matching --device") {
    require_one_line_error(tvray("render " + kSmallRaw + " --device no-such-gpu" + out), "no-such-gpu");
  }
  SECTION("output folder not writable") {
    write_bytes(tmp("a_file"), 1);
    Run r = tvray("render " + kSmallRaw + " --out " + tmp("a_file") + "/x/frame.raw --no-progress");
    require_one_line_error(r, "a_file");
  }
  SECTION("bad camera file") {
    std::ofstream(tmp("cam.json")) << "{\"eye\": [1, 2], \"target\": [0,0,0]}";
    require_one_line_error(tvray("render " + kSmallRaw + " --camera " + tmp("cam.json") + out), "cam.json");
  }
  SECTION("bad --size") { require_one_line_error(tvray("render " + kSmallRaw + " --size 0x5" + out), "--size"); }
  SECTION("unknown --adaptive mode") {
    require_one_line_error(tvray("render " + kSmallRaw + " --adaptive sometimes" + out), "sometimes");
  }
  SECTION("--adaptive-max-stride not a power of two") {
    require_one_line_error(tvray("render " + kSmallRaw + " --adaptive thesis --adaptive-max-stride 6" + out),
                           "--adaptive-max-stride");
  }
  SECTION("negative --adaptive-tolerance") {
    require_one_line_error(tvray("render " + kSmallRaw + " --adaptive bounded --adaptive-tolerance -1" + out),
                           "--adaptive-tolerance");
  }
  // No image may be left behind by any failed run.
  CHECK_FALSE(fs::exists(tmp("bad/frame.raw")));
}

TEST_CASE("render --adaptive bounded builds the grid for naive and records the mode", "[cli][adaptive]") {
  SmallVolume vol;
  fs::remove_all(tmp("render_adaptive"));
  Run r = tvray("render " + kSmallRaw + " --size 32x24 --adaptive bounded --adaptive-max-stride 4 --out " +
                tmp("render_adaptive/frame.raw") + " --no-progress");
  INFO(r.err);
  REQUIRE(r.status == 0);
  const nlohmann::json rec = first_stats_record(tmp("render_adaptive/stats.jsonl"));
  CHECK(rec["adaptive"] == "bounded");
  CHECK(rec["max_stride"] == 4);
  CHECK(rec["build_phases"].contains("stride_limits"));
  CHECK(rec["samples"].get<uint64_t>() > 0);
}

TEST_CASE("info reports dims, type, range and emptiness", "[cli]") {
  SmallVolume vol;
  Run r = tvray("info " + kSmallRaw + " --json");
  INFO(r.err);
  REQUIRE(r.status == 0);
  auto j = nlohmann::json::parse(r.out);
  CHECK(j["dims"] == nlohmann::json({16, 16, 16}));
  CHECK(j["type"] == "uint8");
  CHECK(j["range"][1] == 200);
  const double empty = j["steps"][0]["empty_fraction"].get<double>();
  // 2x2x2 cells of 8^3; the sphere of radius 6 around the centre touches all of them.
  CHECK(empty == 0.0);
}

TEST_CASE("render --flip z renders the volume reversed along z; info and the stats say which way is up", "[cli][orientation]") {
  // A ball near z = 0 (an ocean series' surface at index 0), and the same voxels reversed along z.
  auto write_ball = [](const std::string& path, bool reversed) {
    std::ofstream out(path, std::ios::binary);
    for (int z = 0; z < 16; ++z)
      for (int y = 0; y < 16; ++y)
        for (int x = 0; x < 16; ++x) {
          const int k = reversed ? 15 - z : z;
          const double dx = x - 9.5, dy = y - 6.5, dz = k - 4.0;
          out.put(char(dx * dx + dy * dy + dz * dz < 16 ? 200 : 0));
        }
  };
  const std::string ocean = tmp("ocean_16x16x16_uint8.raw"), reversed = tmp("oceanrev_16x16x16_uint8.raw");
  write_ball(ocean, false);
  write_ball(reversed, true);
  fs::remove_all(tmp("flip"));
  const std::string opts = " --size 32x24 --no-progress --range 0:255 --out ";
  Run flipped = tvray("render " + ocean + " --flip z" + opts + tmp("flip/flipped.raw"));
  Run reference = tvray("render " + reversed + opts + tmp("flip/reference.raw"));
  Run plain = tvray("render " + ocean + opts + tmp("flip/plain.raw"));
  INFO(flipped.err << reference.err << plain.err);
  REQUIRE(flipped.status == 0);
  REQUIRE(reference.status == 0);
  REQUIRE(plain.status == 0);
  CHECK(slurp(tmp("flip/flipped.raw")) == slurp(tmp("flip/reference.raw")));
  CHECK(slurp(tmp("flip/flipped.raw")) != slurp(tmp("flip/plain.raw")));
  std::ifstream stats(tmp("flip/stats.jsonl"));
  std::string line;
  REQUIRE(std::getline(stats, line));
  CHECK(nlohmann::json::parse(line)["orientation"] == "file order, flipped z");
  // A frame made without --flip is not kept for a rerun with it: the flip changes the pixels.
  Run rerun = tvray("render " + ocean + " --flip z" + opts + tmp("flip/plain.raw"));
  REQUIRE(rerun.status == 0);
  CHECK(slurp(tmp("flip/plain.raw")) == slurp(tmp("flip/reference.raw")));

  Run info = tvray("info " + ocean + " --flip z --json");
  REQUIRE(info.status == 0);
  const auto j = nlohmann::json::parse(info.out);
  CHECK(j["orientation"]["text"] == "file order, flipped z");
  CHECK(j["orientation"]["flipped"] == nlohmann::json({false, false, true}));
  CHECK(j["orientation"]["file_axis"] == nlohmann::json({0, 1, 2}));
  CHECK(j["orientation"]["from_header"] == false);
  CHECK_THAT(tvray("info " + ocean).out, Catch::Contains("orientation file order (z is up)"));

  require_one_line_error(tvray("render " + ocean + " --flip up" + opts + tmp("flip/bad.raw")), "--flip");
  require_one_line_error(tvray("info " + ocean + " --flip z,z"), "--flip");
}

TEST_CASE("an oblique or degenerate header orientation: one note, or one error naming the file", "[cli][orientation]") {
  auto write_nrrd = [](const std::string& name, const std::string& directions) {
    const std::string path = tmp(name);
    std::ofstream out(path, std::ios::binary);
    out << "NRRD0004\ntype: uchar\ndimension: 3\nsizes: 8 8 8\nspace: RAS\nspace directions: " << directions
        << "\nencoding: raw\n\n"
        << std::string(512, char(100));
    return path;
  };
  // 9 degrees about z.
  const std::string oblique = write_nrrd("oblique.nrrd", "(0.98768834,0.15643447,0) (-0.15643447,0.98768834,0) (0,0,1)");
  Run info = tvray("info " + oblique);
  INFO(info.err);
  REQUIRE(info.status == 0);
  CHECK(count_lines(info.err) == 1);
  CHECK_THAT(info.err, Catch::StartsWith("tvray: note: " + oblique + ": orientation is oblique (9") &&
                           Catch::Contains("rendered along the nearest axes"));
  CHECK_THAT(info.out, Catch::Contains("orientation x+R y+A z+S (z is up)"));
  Run render = tvray("render " + oblique + " --size 8x8 --no-progress --force --out " + tmp("oblique/frame.raw"));
  INFO(render.err);
  REQUIRE(render.status == 0);
  const size_t first = render.err.find("is oblique");
  CHECK(first != std::string::npos);
  CHECK(render.err.find("is oblique", first + 1) == std::string::npos);  // once

  const std::string degenerate = write_nrrd("degenerate.nrrd", "(1,0,0) (0,1,0) (0,2,0)");
  require_one_line_error(tvray("info " + degenerate), degenerate);
}

TEST_CASE("render --structure: every structure and traversal gives the naive image bit for bit", "[cli][skip]") {
  const std::string vol = blobs_volume();
  const std::string dir = tmp("ess_render");
  fs::remove_all(dir);
  auto render = [&](const std::string& name, const std::string& options) {
    return tvray("render " + vol + " " + options + " --size 32x24 --out " + dir + "/" + name + ".raw --stats " + dir +
                 "/" + name + ".jsonl --no-progress");
  };
  Run naive = render("naive", "--structure naive");
  INFO(naive.err);
  // --structure auto, the default, picks a skipping structure on every device class and renders the
  // naive image bit for bit.
  {
    Run automatic = render("auto", "");
    INFO(automatic.err);
    REQUIRE(automatic.status == 0);
    const auto rec = first_stats_record(dir + "/auto.jsonl");
    CHECK(rec["structure_choice"] == "auto");
    CHECK(rec["structure"] != "naive");
    CHECK(rec["traversal"] != "none");
    CHECK((slurp(dir + "/auto.raw") == slurp(dir + "/naive.raw")));
    const auto naive_rec = first_stats_record(dir + "/naive.jsonl");
    CHECK(naive_rec["structure_choice"] == "given");
    CHECK(rec["samples"].get<uint64_t>() < naive_rec["samples"].get<uint64_t>());
  }
  REQUIRE(naive.status == 0);
  const std::string naive_bytes = slurp(dir + "/naive.raw");
  REQUIRE(naive_bytes.size() == 32 * 24 * 4 * sizeof(float));
  const auto naive_rec = first_stats_record(dir + "/naive.jsonl");
  CHECK(naive_rec["structure"] == "naive");
  CHECK(naive_rec["build_ms"].is_number());
  CHECK(naive_rec["build_phases"].is_object());
  const uint64_t naive_samples = naive_rec["samples"].get<uint64_t>();

  // Options, then the configuration label the stats record must carry.
  const std::vector<std::pair<std::string, std::string>> configs = {
      {"--structure octree --traversal stack", "octree/stack"},
      {"--structure octree --traversal restart --cell-size 4", "octree/restart"},
      {"--structure octree", "octree/stack"},  // the first traversal is the default
      {"--structure kdtree --traversal stack", "kdtree/stack/box8/summed/24"},
      {"--structure kdtree --traversal stack --node-layout compact2 --slab-search scan --max-depth 14",
       "kdtree/stack/compact2/scan/14"},
      {"--structure kdtree --traversal restart --node-layout box8 --max-depth 6", "kdtree/restart/box8/summed/6"},
      {"--structure kdtree --traversal restart --node-layout compact2 --cell-size 4",
       "kdtree/restart/compact2/summed/24"},
      {"--structure kdtree --traversal backtrack --node-layout box8 --slab-search scan --max-depth 18",
       "kdtree/backtrack/box8/scan/18"},
      {"--structure kdtree --traversal backtrack --node-layout compact2 --max-depth 6 --cell-size 4",
       "kdtree/backtrack/compact2/summed/6"},
      {"--structure kdtree --traversal stack --max-depth 3 --mixed-leaves dda", "kdtree/stack/box8/summed/3+dda"},
      {"--structure kdtree --traversal backtrack --node-layout compact2 --max-depth 3 --mixed-leaves dda",
       "kdtree/backtrack/compact2/summed/3+dda"},
      {"--structure macrocell --traversal dda", "macrocell/dda"},
      {"--structure macrocell --cell-size 4", "macrocell/dda"},
      {"--structure distmap --traversal leap", "distmap/leap"},
      {"--structure distmap --cell-size 4", "distmap/leap"},
  };
  int n = 0;
  for (const auto& [options, label] : configs) {
    const std::string name = "config" + std::to_string(n++);
    Run r = render(name, options);
    INFO(options << "\nstderr: " << r.err);
    REQUIRE(r.status == 0);
    // The skippers sample the naive renderer's lattice: the same bytes, not just close.
    const std::string bytes = slurp(dir + "/" + name + ".raw");
    CHECK(bytes.size() == naive_bytes.size());
    CHECK((bytes == naive_bytes));
    const auto rec = first_stats_record(dir + "/" + name + ".jsonl");
    CHECK(rec["structure"] == label);
    REQUIRE(rec["build_ms"].is_number());
    CHECK(rec["build_ms"].get<double>() >= 0);
    REQUIRE(rec["build_phases"].is_object());
    CHECK_FALSE(rec["build_phases"].empty());
    CHECK(rec["build_phases"].contains("minmax"));
    CHECK(rec["samples"].get<uint64_t>() > 0);
    CHECK(rec["samples"].get<uint64_t>() <= naive_samples);
    CHECK(rec["visited"].get<uint64_t>() > 0);
  }
}

// The step pipeline reads and uploads step t+1 while step t renders, into
// the other of two device volumes: every image must still be its own step's.
TEST_CASE("a series rendered through the step pipeline equals each step rendered alone", "[cli][pipeline]") {
  const std::string dir = tmp("pipeline");
  fs::remove_all(dir);
  fs::create_directories(dir);
  const std::string pattern = dir + "/blobs_%d.raw";
  Run g = tvray("generate blobs --dims 40,36,32 --steps 4 --seed 3 --out " + pattern);
  INFO(g.err);
  REQUIRE(g.status == 0);
  const std::string common = " --time 0:3 --range 0:255 --size 24x20 --no-progress";
  for (const char* structure : {"naive", "kdtree"}) {
    INFO(structure);
    const std::string series_dir = dir + "/" + structure;
    Run all = tvray("render " + pattern + common + " --structure " + structure + " --out " + series_dir +
                    "/f_####.raw --stats " + series_dir + "/stats.jsonl");
    INFO(all.err);
    REQUIRE(all.status == 0);
    std::ifstream stats(series_dir + "/stats.jsonl");
    std::string line;
    int records = 0;
    std::set<std::string> images;
    while (std::getline(stats, line)) {
      const auto rec = nlohmann::json::parse(line);
      CHECK(rec["step"] == records);
      CHECK(rec["upload_hidden_fraction"].get<double>() >= 0);
      CHECK(rec["upload_hidden_fraction"].get<double>() <= 1);
      ++records;
    }
    CHECK(records == 4);
    for (int t = 0; t < 4; ++t) {
      char name[32];
      std::snprintf(name, sizeof name, "/f_%04d.raw", t);
      // Alone: one step, no pipelining.
      const std::string alone = series_dir + "/alone" + name;
      Run one = tvray("render " + pattern + " --time " + std::to_string(t) + ":" + std::to_string(t) +
                      " --range 0:255 --size 24x20 --no-progress --structure " + structure + " --out " + alone +
                      " --stats " + series_dir + "/alone.jsonl");
      INFO(one.err);
      REQUIRE(one.status == 0);
      const std::string in_series = slurp(series_dir + name);
      REQUIRE(in_series.size() == 24 * 20 * 4 * sizeof(float));
      CHECK((in_series == slurp(alone)));
      images.insert(in_series);
    }
    CHECK(images.size() == 4);  // the steps differ, so a stale step would show
  }
  SECTION("a truncated step is refused before any image is written") {
    fs::resize_file(dir + "/blobs_2.raw", 1000);
    const std::string series_dir = dir + "/truncated";
    Run r = tvray("render " + pattern + common + " --out " + series_dir + "/f_####.raw");
    require_one_line_error(r, "blobs_2.raw");
    require_no_output(series_dir);
  }
  SECTION("a step that fails while it is read ahead fails after the steps before it are written") {
    // Float steps of 8^3 with a NaN in step 2: --strict rejects it when the
    // step is loaded, which the pipeline does on its reader thread.
    for (int t = 0; t < 4; ++t) {
      std::vector<float> v(512, float(t));
      if (t == 2) v[100] = std::numeric_limits<float>::quiet_NaN();
      std::ofstream f(dir + "/float_" + std::to_string(t) + ".raw", std::ios::binary);
      f.write(reinterpret_cast<const char*>(v.data()), std::streamsize(v.size() * sizeof(float)));
    }
    const std::string series_dir = dir + "/nan";
    Run r = tvray("render " + dir + "/float_%d.raw --dims 8,8,8 --type float32 --strict --time 0:3 --range 0:3 "
                  "--size 8x8 --no-progress --out " + series_dir + "/f_####.raw");
    CHECK(r.status != 0);
    CHECK_THAT(r.err, Catch::Contains("float_2.raw"));
    CHECK(fs::exists(series_dir + "/f_0000.raw"));
    CHECK(fs::exists(series_dir + "/f_0001.raw"));
    CHECK(!fs::exists(series_dir + "/f_0002.raw"));
  }
}

TEST_CASE("render --view boxes and heat draw the work per pixel", "[cli][skip]") {
  const std::string vol = blobs_volume();
  const std::string dir = tmp("ess_view");
  fs::remove_all(dir);
  const std::string common = " --size 32x24 --no-progress --stats " + dir + "/stats.jsonl";
  SECTION("boxes and heat") {
    Run plain = tvray("render " + vol + " --structure kdtree" + common + " --out " + dir + "/image.raw");
    INFO(plain.err);
    REQUIRE(plain.status == 0);
    const std::string image = slurp(dir + "/image.raw");
    REQUIRE(image.size() == 32 * 24 * 4 * sizeof(float));
    int n = 0;
    for (std::string options :
         {"--structure kdtree --view boxes", "--structure octree --traversal restart --view boxes",
          "--structure kdtree --view heat", "--structure naive --view heat"}) {
      const std::string out = dir + "/view" + std::to_string(n++) + ".raw";
      Run r = tvray("render " + vol + " " + options + common + " --out " + out);
      INFO(options << "\nstderr: " << r.err);
      REQUIRE(r.status == 0);
      const std::string bytes = slurp(out);
      CHECK(bytes.size() == 32 * 24 * 4 * sizeof(float));
      auto sidecar = read_json(fs::path(out).replace_extension(".json").string());
      CHECK(sidecar["width"] == 32);
      CHECK(sidecar["height"] == 24);
      CHECK((bytes != image));
      // Not a blank picture: the volume has both empty and filled regions.
      std::vector<float> px(bytes.size() / sizeof(float));
      std::memcpy(px.data(), bytes.data(), px.size() * sizeof(float));
      CHECK(*std::max_element(px.begin(), px.end()) > 0.0f);
      CHECK(*std::min_element(px.begin(), px.end()) < *std::max_element(px.begin(), px.end()));
    }
  }
  SECTION("boxes of the naive renderer") {
    Run r = tvray("render " + vol + " --view boxes --structure naive --size 32x24 --no-progress --out " + dir +
                  "/bad/x.raw");
    require_one_line_error(r, "--view boxes");
    CHECK_THAT(r.err, Catch::Contains("naive"));
    require_no_output(dir + "/bad");
  }
  SECTION("unknown view") {
    Run r = tvray("render " + vol + " --view nonsense --structure kdtree --size 32x24 --no-progress --out " + dir +
                  "/bad/x.raw");
    require_one_line_error(r, "nonsense");
    CHECK_THAT(r.err, Catch::Contains("--view"));
    require_no_output(dir + "/bad");
  }
}

TEST_CASE("render rejects unknown structure names and combinations", "[cli][skip][bad-input]") {
  const std::string vol = blobs_volume();
  fs::remove_all(tmp("ess_bad"));
  const std::string out = " --size 32x32 --out " + tmp("ess_bad/frame.raw") + " --no-progress";
  SECTION("unknown structure") {
    Run r = tvray("render " + vol + " --structure bvh" + out);
    require_one_line_error(r, "'bvh'");
    CHECK_THAT(r.err, Catch::Contains("--structure"));
  }
  SECTION("traversal the structure does not have") {
    Run r = tvray("render " + vol + " --structure octree --traversal backtrack" + out);
    require_one_line_error(r, "backtrack");
    CHECK_THAT(r.err, Catch::Contains("octree"));
  }
  SECTION("traversal with the naive renderer") {
    require_one_line_error(tvray("render " + vol + " --structure naive --traversal dda" + out), "dda");
  }
  SECTION("traversal with the automatic choice") {
    Run r = tvray("render " + vol + " --traversal dda" + out);
    require_one_line_error(r, "dda");
    CHECK_THAT(r.err, Catch::Contains("auto"));
  }
  SECTION("unknown traversal") {
    require_one_line_error(tvray("render " + vol + " --structure kdtree --traversal zigzag" + out), "zigzag");
  }
  SECTION("unknown node layout") {
    Run r = tvray("render " + vol + " --structure kdtree --node-layout x" + out);
    require_one_line_error(r, "--node-layout");
    CHECK_THAT(r.err, Catch::Contains("'x'"));
  }
  SECTION("unknown slab search") {
    require_one_line_error(tvray("render " + vol + " --structure kdtree --slab-search binary" + out), "binary");
  }
  SECTION("unknown mixed-leaf mode") {
    require_one_line_error(tvray("render " + vol + " --structure kdtree --mixed-leaves split" + out), "split");
  }
  SECTION("kd-tree deeper than it may be") {
    Run r = tvray("render " + vol + " --structure kdtree --max-depth 40" + out);
    require_one_line_error(r, "--max-depth");
    CHECK_THAT(r.err, Catch::Contains("40"));
  }
  SECTION("unknown update policy, bad window") {
    require_one_line_error(tvray("render " + vol + " --structure kdtree --update refit" + out), "refit");
    require_one_line_error(tvray("render " + vol + " --structure kdtree --update window:0" + out), "window");
    require_one_line_error(tvray("render " + vol + " --structure kdtree --update window:x" + out), "window");
  }
  SECTION("adaptation of a structure that only rebuilds") {
    Run r = tvray("render " + vol + " --structure macrocell --update adapt" + out);
    require_one_line_error(r, "--update adapt");
    CHECK_THAT(r.err, Catch::Contains("macrocell"));
  }
  // No image, sidecar or stats file may be left behind by any failed run.
  require_no_output(tmp("ess_bad"));
}

namespace {

const std::string kBenchSmall = " --max-depths 6 --sizes 24x24 --orbit 2 --repeat 1 --build-repeat 1";

}  // namespace

TEST_CASE("bench measures every structure configuration against the naive renderer", "[cli][skip][bench]") {
  const std::string vol = blobs_volume();
  const std::string dir = tmp("ess_bench");
  fs::remove_all(dir);
  fs::create_directories(dir);
  const std::string json_path = dir + "/bench.json";
  Run r = tvray("bench " + vol + " --structures naive,octree,kdtree,macrocell,distmap" + kBenchSmall + " --json " +
                json_path);
  INFO(r.err);
  REQUIRE(r.status == 0);
  const auto doc = read_json(json_path);
  CHECK_FALSE(fs::exists(json_path + ".tmp"));
  CHECK(doc["cameras"] == 2);
  const auto& results = doc["results"];
  REQUIRE(results.is_array());
  // naive 1 + octree 2 traversals + kd-tree 3 traversals x 2 node layouts x 2
  // slab searches x 2 mixed-leaf modes x 1 depth + macrocell 1 + distmap 1.
  REQUIRE(results.size() == 1 + 2 + 3 * 2 * 2 * 2 + 1 + 1);
  std::map<std::string, int> per_structure;
  std::set<std::string> distinct;
  double naive_samples = -1;
  for (const auto& e : results) {
    INFO(e.dump());
    for (const char* field :
         {"structure", "traversal", "node_layout", "slab_search", "mixed_leaves", "max_depth", "build_ms", "render_ms",
          "samples", "ideal_samples", "bitwise_equal_naive", "nodes_visited_per_ray", "structure_bytes"})
      CHECK(e.contains(field));
    per_structure[e["structure"].get<std::string>()]++;
    distinct.insert(e["structure"].get<std::string>() + "/" + e["traversal"].get<std::string>() + "/" +
                    e["node_layout"].get<std::string>() + "/" + e["slab_search"].get<std::string>() + "/" +
                    e["mixed_leaves"].get<std::string>() + "/" + std::to_string(e["max_depth"].get<int>()));
    CHECK(e["bitwise_equal_naive"] == true);
    CHECK(e["build_ms"].get<double>() >= 0);
    CHECK(e["render_ms"].get<double>() >= 0);
    CHECK(e["ideal_samples"].get<double>() > 0);
    CHECK(e["ideal_samples"].get<double>() <= e["samples"].get<double>());
    // A warp costs its busiest lane's samples times its lanes: never fewer
    // than the samples, and the ideal (cell-exact) frame pads the least.
    CHECK(e["simd_samples"].get<double>() >= e["samples"].get<double>());
    CHECK(e["ideal_simd_samples"].get<double>() <= e["simd_samples"].get<double>());
    CHECK(e["naive_simd_samples"].get<double>() >= e["simd_samples"].get<double>());
    CHECK(e["simd_visits"].get<double>() >= e["nodes_visited"].get<double>());
    if (e["structure"] == "naive") {
      CHECK(e["simd_samples"] == e["naive_simd_samples"]);
      naive_samples = e["samples"].get<double>();
      CHECK(e["structure_bytes"] == 0);
    } else {
      CHECK(e["structure_bytes"].get<uint64_t>() > 0);
      CHECK(e["nodes_visited_per_ray"].get<double>() > 0);
    }
    if (e["structure"] == "kdtree") {
      CHECK(e["max_depth"] == 6);
      // One construct_depth launch per depth from the root, each over at
      // most twice the live nodes of the depth above.
      const auto& live = e["kd_live"];
      REQUIRE(live.size() == e["kd_depth_ms"].size());
      REQUIRE(live.size() >= 1);
      CHECK(live.size() <= 7);
      CHECK(live[0] == 1);
      for (size_t d = 1; d < live.size(); ++d) CHECK(live[d].get<int>() <= 2 * live[d - 1].get<int>());
    } else {
      CHECK(e["kd_live"].empty());
    }
    // Walking MIXED leaves by DDA takes exactly the ideal samples.
    if (e["mixed_leaves"] == "dda") CHECK(e["samples"].get<double>() == e["ideal_samples"].get<double>());
    // Every ray samples at least the cell-exact lattice samples, so no
    // configuration's longest ray is shorter than the ideal one.
    CHECK(e["ray_samples_max"].get<uint32_t>() >= e["ideal_ray_samples_max"].get<uint32_t>());
    CHECK(double(e["ray_samples_max"].get<uint32_t>()) * 24 * 24 >= e["samples"].get<double>());
    if (e["mixed_leaves"] == "dda" || e["structure"] == "macrocell" || e["structure"] == "distmap")
      CHECK(e["ray_samples_max"] == e["ideal_ray_samples_max"]);
    // Every batch read composites at least one sample, and a ray's batches
    // hold all its samples: ceil(longest / batch) <= chain <= longest. The
    // naive ray is one interval, so its chain is exactly that ceiling.
    const uint32_t batch = e["sample_batch"].get<uint32_t>(), longest = e["ray_samples_max"].get<uint32_t>();
    const uint32_t chain = e["ray_reads_max"].get<uint32_t>();
    REQUIRE(batch >= 1);
    CHECK(chain <= longest);
    CHECK(chain >= (longest + batch - 1) / batch);
    if (e["structure"] == "naive") CHECK(chain == (longest + batch - 1) / batch);
  }
  CHECK(distinct.size() == results.size());
  CHECK(per_structure ==
        std::map<std::string, int>{{"naive", 1}, {"octree", 2}, {"kdtree", 24}, {"macrocell", 1}, {"distmap", 1}});
  REQUIRE(naive_samples > 0);
  for (const auto& e : results) {
    INFO(e.dump());
    CHECK(e["samples"].get<double>() <= naive_samples);
  }
}

TEST_CASE("bench lists select configurations; cameras come from a file", "[cli][skip][bench]") {
  const std::string vol = blobs_volume();
  const std::string dir = tmp("ess_bench_lists");
  fs::remove_all(dir);
  fs::create_directories(dir);
  const std::string json_path = dir + "/bench.json";
  SECTION("one kd-tree configuration") {
    Run r =
        tvray("bench " + vol + " --traversals stack --structures kdtree --node-layouts compact2 --slab-searches scan" +
              " --mixed-leaves dda" + kBenchSmall + " --json " + json_path);
    INFO(r.err);
    REQUIRE(r.status == 0);
    const auto results = read_json(json_path)["results"];
    REQUIRE(results.size() == 1);
    CHECK(results[0]["structure"] == "kdtree");
    CHECK(results[0]["traversal"] == "stack");
    CHECK(results[0]["node_layout"] == "compact2");
    CHECK(results[0]["slab_search"] == "scan");
    CHECK(results[0]["mixed_leaves"] == "dda");
    CHECK(results[0]["max_depth"] == 6);
    CHECK(results[0]["bitwise_equal_naive"] == true);
  }
  SECTION("warps follow the work-group shape the render ran with") {
    // 1x1 work-groups: every warp holds one ray, so warp-padded counts are
    // the plain counts. A 16x2 tiling assumed regardless would pad them.
    Run r = tvray("bench " + vol + " --structures naive,distmap --work-group 1x1" + kBenchSmall + " --json " +
                  json_path);
    INFO(r.err);
    REQUIRE(r.status == 0);
    const auto results = read_json(json_path)["results"];
    REQUIRE(results.size() == 2);
    for (const auto& e : results) {
      INFO(e.dump());
      CHECK(e["simd_samples"] == e["samples"]);
      CHECK(e["ideal_simd_samples"] == e["ideal_samples"]);
      CHECK(e["simd_visits"] == e["nodes_visited"]);
      CHECK(e["bitwise_equal_naive"] == true);
    }
  }
  SECTION("a ray's chain of sample reads is counted in batches") {
    // Batch 1: one read per sample, so the longest chain is the longest ray.
    // Batch 4 for the skippers: a ray of runs n_i reads sum ceil(n_i / 4).
    for (const char* batches : {"1,1", "1,4"}) {
      Run r = tvray("bench " + vol + " --structures naive,kdtree,distmap --traversals none,stack,leap" +
                    " --node-layouts box8 --slab-searches summed --sample-batch " + batches + kBenchSmall +
                    " --json " + json_path);
      INFO(batches << ": " << r.err);
      REQUIRE(r.status == 0);
      const auto results = read_json(json_path)["results"];
      REQUIRE(results.size() == 4);
      for (const auto& e : results) {
        INFO(e.dump());
        const uint32_t longest = e["ray_samples_max"].get<uint32_t>(), chain = e["ray_reads_max"].get<uint32_t>();
        REQUIRE(longest > 0);
        if (e["structure"] == "naive" || std::string(batches) == "1,1") {
          CHECK(e["sample_batch"] == 1);
          CHECK(chain == longest);
        } else {
          CHECK(e["sample_batch"] == 4);
          CHECK(chain >= (longest + 3) / 4);
          CHECK(chain < longest);
        }
      }
    }
  }
  SECTION("sampling options: a per-ray sample bound stops rays and is reported") {
    Run r = tvray("bench " + vol + " --structures naive,distmap --max-samples 3 --step 0.05 --opacity-unit 0.05" +
                  " --ert 0.9" + kBenchSmall + " --json " + json_path);
    INFO(r.err);
    REQUIRE(r.status == 0);
    CHECK(r.err.find("hit a loop bound") != std::string::npos);
    const auto results = read_json(json_path)["results"];
    REQUIRE(results.size() == 2);
    for (const auto& e : results) {
      INFO(e.dump());
      CHECK(e["ray_samples_max"].get<uint32_t>() <= 3);
      CHECK(e["samples"].get<double>() > 0);
    }
    CHECK(results[1]["bound_hits"].get<uint64_t>() > 0);
  }
  SECTION("a camera list: look-at, orbit, orthographic") {
    const std::string cams = dir + "/cameras.json";
    std::ofstream(cams)
        << "[{\"eye\": [3, 1.5, 1], \"target\": [0, 0, 0], \"up\": [0, 0, 1], \"fov\": 35},\n"
           " {\"azimuth\": 120, \"elevation\": -25, \"distance\": 4},\n"
           " {\"azimuth\": 250, \"elevation\": 60, \"distance\": 4, \"projection\": \"orthographic\"}]\n";
    Run r = tvray("bench " + vol + " --structures naive,octree,macrocell,distmap --cameras " + cams + kBenchSmall +
                  " --json " + json_path);
    INFO(r.err);
    REQUIRE(r.status == 0);
    const auto doc = read_json(json_path);
    CHECK(doc["cameras"] == 3);
    REQUIRE(doc["results"].size() == 5);
    for (const auto& e : doc["results"]) {
      INFO(e.dump());
      CHECK(e["bitwise_equal_naive"] == true);
      CHECK(e["render_ms_per_camera"].size() == 3);
    }
  }
  // A failed run leaves no JSON and no temporary beside it.
  auto require_bench_error = [&](const std::string& options, const std::string& needle) {
    Run r = tvray("bench " + vol + options + " --json " + json_path);
    require_one_line_error(r, needle);
    CHECK_FALSE(fs::exists(json_path));
    CHECK_FALSE(fs::exists(json_path + ".tmp"));
    return r;
  };
  SECTION("malformed camera list") {
    const std::string cams = dir + "/cameras_bad.json";
    std::ofstream(cams) << "[{\"eye\": [3, 1, 1]},\n {\"azimuth\": \n";
    require_bench_error(" --cameras " + cams + kBenchSmall, "cameras_bad.json");
  }
  SECTION("camera list that is not a list") {
    const std::string cams = dir + "/cameras_object.json";
    std::ofstream(cams) << "{\"eye\": [3, 1, 1]}";
    require_bench_error(" --cameras " + cams + kBenchSmall, "cameras_object.json");
  }
  SECTION("bad camera in the list") {
    const std::string cams = dir + "/cameras_entry.json";
    std::ofstream(cams) << "[{\"azimuth\": 10}, {\"eye\": [3, 1]}]";
    Run r = require_bench_error(" --cameras " + cams + kBenchSmall, "cameras_entry.json");
    CHECK_THAT(r.err, Catch::Contains("eye"));
  }
  SECTION("missing camera list") {
    require_bench_error(" --cameras " + dir + "/no_cameras.json" + kBenchSmall, "no_cameras.json");
  }
  SECTION("negative sample bound") { require_bench_error(" --max-samples -1" + kBenchSmall, "--max-samples"); }
  SECTION("unknown structure") { require_bench_error(" --structures nonsense" + kBenchSmall, "nonsense"); }
  SECTION("unknown traversal") { require_bench_error(" --traversals nonsense" + kBenchSmall, "nonsense"); }
  SECTION("unknown node layout") { require_bench_error(" --node-layouts box16" + kBenchSmall, "box16"); }
  SECTION("unknown mixed-leaf mode") { require_bench_error(" --mixed-leaves split" + kBenchSmall, "--mixed-leaves"); }
  SECTION("lists that select nothing") {
    require_bench_error(" --structures octree --traversals leap" + kBenchSmall, "select no configuration");
  }
  SECTION("kd-tree deeper than it may be") {
    require_bench_error(" --structures kdtree --max-depths 40 --sizes 24x24 --orbit 1 --repeat 1 --build-repeat 1",
                        "40");
  }
  SECTION("depth that is not a number") {
    Run r = require_bench_error(
        " --structures kdtree --max-depths 6,deep --sizes 24x24 --orbit 1 --repeat 1 --build-repeat 1", "--max-depths");
    CHECK_THAT(r.err, Catch::Contains("deep"));
  }
}

TEST_CASE("bench --updates runs every update policy over a series, step by step", "[cli][bench][adapt]") {
  const std::string pattern = tmp("series_rt/rt_%02d.raw");
  fs::remove_all(tmp("series_rt"));
  fs::create_directories(tmp("series_rt"));
  Run g = tvray("generate rayleigh-taylor --dims 32,32,64 --steps 6 --out " + pattern);
  INFO(g.err);
  REQUIRE(g.status == 0);
  const std::string json_path = tmp("series_rt/series.json"), views = tmp("series_rt/views");
  Run r = tvray("bench " + pattern + " --time 1:4 --updates rebuild,adapt,local,safe,auto,window:2 --sizes 24x24 "
                "--orbit 1 --repeat 1 --cell-size 4 --max-depth 10 --json " + json_path + " --box-views " + views);
  INFO(r.err);
  REQUIRE(r.status == 0);
  const nlohmann::json doc = read_json(json_path);
  CHECK(doc["steps"] == 4);
  CHECK(doc["updates"].size() == 6);
  // One row per step for naive, every policy, the macrocell DDA and the distance map.
  REQUIRE(doc["series"].size() == 4 * (1 + 6 + 2));
  std::map<std::string, int> rows;
  for (const auto& row : doc["series"]) {
    for (const char* key : {"update", "structure", "step", "upload_ms", "grid_ms", "update_ms", "render_ms", "samples",
                            "ideal_samples", "empty_leaf_violations", "bitwise_equal_naive", "nodes"})
      CHECK(row.contains(key));
    const std::string update = row["update"];
    ++rows[update];
    CHECK(row["step"].get<int>() >= 1);
    CHECK(row["step"].get<int>() <= 4);
    if (update == "safe" || update == "auto" || update.rfind("window", 0) == 0 ||
        row["structure"] != doc["kd"]) {  // the never-skip policies and everything rebuilt
      CHECK(row["empty_leaf_violations"] == 0);
      CHECK(row["bitwise_equal_naive"] == true);
    }
    if (row["structure"] == doc["kd"] && row["empty_leaf_violations"].get<uint64_t>() == 0)
      CHECK(row["samples"].get<double>() >= row["ideal_samples"].get<double>());
  }
  CHECK(rows["rebuild"] == 4 * 4);  // naive, the kd-tree rebuilt, macrocell, distmap
  CHECK(rows["window:2"] == 4);
  // A box view per non-naive row.
  int pngs = 0;
  for (const auto& e : fs::directory_iterator(views))  // .png, or .raw + .json sidecar without OpenImageIO
    pngs += e.path().filename().string().rfind("boxes_", 0) == 0 && e.path().extension() != ".json";
  CHECK(pngs == 4 * (6 + 2));
  // --updates' settings need --updates.
  require_one_line_error(tvray("bench " + pattern + " --time 1:4 --max-depth 10 --sizes 24x24"), "--max-depth");
}

TEST_CASE("quality reports each configuration's speed and error against the reference", "[cli][quality]") {
  const std::string dir = tmp("quality");
  fs::remove_all(dir);
  const std::string json_path = dir + "/q.json", images = dir + "/images";
  Run r = tvray("quality " + blobs_volume() + " --sizes 24x16 --configs default,step=2,structure=naive --repeat 1 "
                "--json " + json_path + " --images " + images);
  INFO(r.err);
  REQUIRE(r.status == 0);
  CHECK_THAT(r.out, Catch::Contains("step=2") && Catch::Contains("psnr"));
  CHECK_THAT(r.err, Catch::Contains("reference step/"));
  const nlohmann::json doc = read_json(json_path);
  REQUIRE(doc["results"].size() == 3);
  for (const auto& row : doc["results"])
    for (const char* key : {"config", "render_ms", "samples", "psnr", "ssim", "max_abs", "frac_over_1", "frac_over_4"})
      CHECK(row.contains(key));
  CHECK(doc["results"][0]["config"] == "default");
  CHECK(doc["results"][2]["psnr"] == doc["results"][0]["psnr"]);  // skipping is lossless
  CHECK(doc["reference"].contains("convergence"));
  // The images the plot script reads: the reference, each configuration and its error.
  REQUIRE(doc.contains("images"));
  for (const char* name : {"reference", "default", "step=2", "step=2.error"}) {
    INFO(name);
    REQUIRE(doc["images"].contains(name));
    CHECK(fs::exists(doc["images"][name].get<std::string>()));
  }
  // A configuration list from a file.
  std::ofstream(dir + "/configs.json") << R"(["ert=0.99"])";
  Run f = tvray("quality " + blobs_volume() + " --sizes 16x16 --configs " + dir + "/configs.json --repeat 1");
  INFO(f.err);
  CHECK(f.status == 0);
  CHECK_THAT(f.out, Catch::Contains("ert=0.99"));
  // Bad configurations: one line naming the configuration and the key, nothing written.
  const std::string bad_json = dir + "/bad.json";
  require_one_line_error(tvray("quality " + blobs_volume() + " --configs default,shading=on --json " + bad_json),
                         "shading");
  require_one_line_error(tvray("quality " + blobs_volume() + " --configs step=zero"), "step=zero");
  require_one_line_error(tvray("quality " + blobs_volume() + " --configs default --sizes 8x8,16x16"), "--sizes");
  require_one_line_error(tvray("quality " + blobs_volume() + " --configs " + dir + "/none.json"), "none.json");
  CHECK_FALSE(fs::exists(bad_json));
}

TEST_CASE("render --quality auto picks the cheapest candidate within the target and says so", "[cli][quality]") {
  const std::string dir = tmp("quality_auto");
  fs::remove_all(dir);
  Run r = tvray("render " + blobs_volume() + " --quality auto --size 24x24 --no-progress --out " + dir + "/f.raw");
  INFO(r.err);
  REQUIRE(r.status == 0);
  CHECK_THAT(r.err, Catch::Contains("--quality auto picked"));
  const nlohmann::json rec = first_stats_record(dir + "/stats.jsonl");
  REQUIRE(rec.contains("quality_config"));
  CHECK_THAT(r.err, Catch::Contains(rec["quality_config"].get<std::string>()));
  // An unreachable target takes the most accurate candidate and says that none reached it.
  Run hard = tvray("render " + blobs_volume() + " --quality auto --quality-target 199 --size 16x16 --no-progress --force "
                   "--out " + dir + "/g.raw");
  INFO(hard.err);
  CHECK(hard.status == 0);
  CHECK_THAT(hard.err, Catch::Contains("not reached"));
  require_one_line_error(tvray("render " + blobs_volume() + " --quality best --out " + dir + "/h.raw"), "--quality");
  CHECK_FALSE(fs::exists(dir + "/h.raw"));
}

TEST_CASE("bench --baseline still measures the naive renderer per sampler and layout", "[cli][bench]") {
  const std::string vol = blobs_volume();
  const std::string dir = tmp("bench_baseline");
  fs::remove_all(dir);
  fs::create_directories(dir);
  SECTION("--baseline") {
    Run r = tvray("bench " + vol + " --baseline --sizes 24x24 --orbit 2 --repeat 1 --json " + dir + "/b.json");
    INFO(r.err);
    REQUIRE(r.status == 0);
    const auto results = read_json(dir + "/b.json")["results"];
    REQUIRE(results.size() >= 3);  // buffer x (linear, bricked, padded), and image where the device has images
    std::set<std::string> layouts;
    for (const auto& e : results) {
      INFO(e.dump());
      CHECK(e["structure"] == "naive");
      REQUIRE(e.contains("sampler"));
      REQUIRE(e.contains("layout"));
      CHECK_FALSE(e.contains("bitwise_equal_naive"));
      CHECK(e["samples"].get<double>() > 0);
      if (e["sampler"] == "buffer") layouts.insert(e["layout"].get<std::string>());
    }
    CHECK(layouts == std::set<std::string>{"linear", "bricked", "padded"});
  }
  SECTION("a structure option next to the baseline is an error, not ignored") {
    for (const std::string& args : {std::string(" --baseline --structures octree"),
                                    std::string(" --samplers buffer --max-depths 18"),
                                    std::string(" --layouts bricked --cameras cams.json")}) {
      INFO(args);
      Run r = tvray("bench " + vol + args + " --sizes 24x24 --orbit 1 --repeat 1 --json " + dir + "/x.json");
      require_one_line_error(r, "excludes");
      CHECK_FALSE(fs::exists(dir + "/x.json"));
    }
  }
  SECTION("--samplers implies the baseline") {
    Run r = tvray("bench " + vol + " --samplers buffer --sizes 24x24 --orbit 2 --repeat 1 --json " + dir + "/b.json");
    INFO(r.err);
    REQUIRE(r.status == 0);
    const auto results = read_json(dir + "/b.json")["results"];
    REQUIRE(results.size() == 3);  // linear, bricked, padded
    for (const auto& e : results) {
      INFO(e.dump());
      CHECK(e["sampler"] == "buffer");
      CHECK(e.contains("layout"));
      CHECK_FALSE(e.contains("bitwise_equal_naive"));
    }
  }
}

namespace {

// kBenchSmall as a suite's "args" list.
nlohmann::json bench_small_args() {
  nlohmann::json args = nlohmann::json::array();
  std::stringstream ss(kBenchSmall);
  std::string word;
  while (ss >> word) args.push_back(word);
  return args;
}

// The field names of an object, sorted.
std::set<std::string> keys(const nlohmann::json& object) {
  std::set<std::string> out;
  for (const auto& item : object.items()) out.insert(item.key());
  return out;
}

}  // namespace

TEST_CASE("bench --suite runs a list of benches, records each run and keeps what finished", "[cli][bench][suite]") {
  const std::string vol = blobs_volume();
  const std::string dir = tmp("bench_suite");
  fs::remove_all(dir);
  fs::create_directories(dir + "/suites");
  const std::string suite_path = dir + "/suites/suite.json", out = dir + "/out/suite.json";
  nlohmann::json structures = bench_small_args();
  for (const char* a : {"--structures", "naive,kdtree,distmap", "--traversals", "none,stack,leap", "--node-layouts",
                        "box8", "--slab-searches", "summed", "--mixed-leaves", "dda"})
    structures.push_back(a);
  const nlohmann::json baseline = {"--baseline", "--sizes", "24x24", "--orbit", "2", "--repeat", "1"};
  const auto write_suite = [&](const nlohmann::json& suite) { std::ofstream(suite_path) << suite.dump(2); };
  // The input of a run is relative to the suite file's folder.
  const std::string relative_vol = "../../" + fs::path(vol).filename().string();
  const nlohmann::json two = {{"name", "two"},
                              {"runs",
                               {{{"name", "structures"}, {"input", vol}, {"args", structures}},
                                {{"name", "baseline"}, {"input", relative_vol}, {"args", baseline}}}}};

  SECTION("two runs: each result is the document the single bench writes") {
    write_suite(two);
    Run r = tvray("bench --suite " + suite_path + " --json " + out);
    INFO(r.err);
    REQUIRE(r.status == 0);
    const auto doc = read_json(out);
    CHECK_FALSE(fs::exists(out + ".tmp"));
    CHECK(doc["suite"] == "two");
    CHECK(doc["complete"] == true);
    CHECK(doc["device"].is_string());
    REQUIRE(doc["runs"].size() == 2);
    std::vector<std::string> single_args;
    for (const nlohmann::json& args : {structures, baseline}) {
      std::string line;
      for (const auto& a : args) line += " " + a.get<std::string>();
      single_args.push_back(line);
    }
    for (size_t i = 0; i < 2; ++i) {
      const auto& run = doc["runs"][i];
      INFO(run.dump());
      CHECK(run["name"] == two["runs"][i]["name"]);
      CHECK(run["args"] == two["runs"][i]["args"]);
      CHECK(run["status"] == "ok");
      CHECK_FALSE(run.contains("error"));
      CHECK(run["seconds"].get<double>() >= 0);
      CHECK(fs::equivalent(run["input"].get<std::string>(), vol));
      CHECK(run["result"]["device"] == doc["device"]);
      // The same run alone: the same fields and the same work, row by row.
      const std::string single = dir + "/single_" + std::to_string(i) + ".json";
      Run s = tvray("bench " + vol + single_args[i] + " --json " + single);
      INFO(s.err);
      REQUIRE(s.status == 0);
      const auto alone = read_json(single);
      const auto& result = run["result"];
      CHECK(keys(result) == keys(alone));
      CHECK(result["input"] == run["input"]);
      REQUIRE(result["results"].size() == alone["results"].size());
      for (size_t k = 0; k < alone["results"].size(); ++k) {
        const auto &a = alone["results"][k], &b = result["results"][k];
        CHECK(keys(a) == keys(b));
        for (const char* field : {"structure", "traversal", "sampler", "width", "height", "samples"})
          CHECK(a[field] == b[field]);
        if (i == 0) CHECK(b["bitwise_equal_naive"] == true);
      }
    }
    CHECK(doc["runs"][0]["result"]["results"].size() == 3);
    CHECK(doc["runs"][1]["result"]["results"][0]["structure"] == "naive");
    // Each run's table, headed by its name.
    CHECK_THAT(r.out, Catch::Contains("== structures (1/2)") && Catch::Contains("== baseline (2/2)"));
  }
  SECTION("a run that fails is recorded with its error; the others still run; the exit is non-zero") {
    write_suite({{"name", "broken"},
                 {"runs",
                  {{{"name", "missing"}, {"input", "no_such_volume.raw"}, {"args", baseline}},
                   {{"name", "bad_option"}, {"input", vol}, {"args", {"--frobnicate", "3"}}},
                   {{"name", "fine"}, {"input", vol}, {"args", baseline}}}}});
    Run r = tvray("bench --suite " + suite_path + " --json " + out);
    INFO(r.err);
    CHECK(r.status == 1);
    const auto doc = read_json(out);
    const auto& runs = doc["runs"];
    REQUIRE(runs.size() == 3);
    CHECK(runs[0]["status"] == "failed");
    CHECK_THAT(runs[0]["error"].get<std::string>(), Catch::Contains("no_such_volume.raw"));
    CHECK_FALSE(runs[0].contains("result"));
    CHECK(runs[1]["status"] == "failed");
    CHECK_THAT(runs[1]["error"].get<std::string>(), Catch::Contains("frobnicate"));
    CHECK(runs[2]["status"] == "ok");
    CHECK(runs[2]["result"]["results"].size() >= 2);
    CHECK(doc["complete"] == true);
    CHECK_THAT(r.err, Catch::Contains("no_such_volume.raw") && Catch::Contains("1 ok, 2 failed"));
  }
  SECTION("a time limit of 0 starts nothing and still writes the suite's JSON") {
    write_suite(two);
    Run r = tvray("bench --suite " + suite_path + " --time-limit 0 --json " + out);
    INFO(r.err);
    CHECK(r.status == 0);
    const auto doc = read_json(out);
    CHECK(doc["time_limit_s"] == 0);
    REQUIRE(doc["runs"].size() == 2);
    for (const auto& run : doc["runs"]) {
      INFO(run.dump());
      CHECK(run["status"] == "skipped (time limit)");
      CHECK_FALSE(run.contains("result"));
    }
    CHECK(r.out.find("==") == std::string::npos);
  }
  SECTION("the file's time limit: the first run starts, a later one only if it can end in time") {
    nlohmann::json suite = two;
    suite["time_limit_s"] = 0.001;  // any run takes longer: the second may not start
    write_suite(suite);
    Run r = tvray("bench --suite " + suite_path + " --json " + out);
    INFO(r.err);
    CHECK(r.status == 0);
    const auto doc = read_json(out);
    REQUIRE(doc["runs"].size() == 2);
    CHECK(doc["runs"][0]["status"] == "ok");
    CHECK(doc["runs"][0]["result"]["results"].size() == 3);
    CHECK(doc["runs"][1]["status"] == "skipped (time limit)");
    // --time-limit overrides the file's.
    Run all = tvray("bench --suite " + suite_path + " --time-limit 600 --json " + out);
    INFO(all.err);
    CHECK(all.status == 0);
    CHECK(read_json(out)["runs"][1]["status"] == "ok");
  }
  SECTION("generate makes a missing input with tvray generate's options") {
    const std::string made = dir + "/suites/gen/blobs_16.raw";
    write_suite({{"name", "generated"},
                 {"runs",
                  {{{"name", "blobs16"},
                    {"input", "gen/blobs_16.raw"},
                    {"generate", {"blobs", "--dims", "16,16,16", "--steps", "1"}},
                    {"args", baseline}}}}});
    Run r = tvray("bench --suite " + suite_path + " --json " + out);
    INFO(r.err);
    REQUIRE(r.status == 0);
    CHECK(fs::file_size(made) == 16 * 16 * 16);
    const auto doc = read_json(out);
    CHECK(doc["runs"][0]["status"] == "ok");
    CHECK(doc["runs"][0]["result"]["dims"] == nlohmann::json({16, 16, 16}));
  }
  SECTION("--suite takes no run options; --time-limit needs --suite; a bad suite file is one line") {
    write_suite(two);
    Run r = tvray("bench --suite " + suite_path + " --structures naive --json " + out);
    require_one_line_error(r, "excludes");
    CHECK_THAT(r.err, Catch::Contains("--structures"));
    require_one_line_error(tvray("bench " + vol + " --suite " + suite_path + " --json " + out), "excludes");
    require_one_line_error(tvray("bench " + vol + " --time-limit 5" + kBenchSmall), "--suite");
    require_one_line_error(tvray("bench" + kBenchSmall), "--suite");
    std::ofstream(suite_path) << "{\"name\": \"x\", \"runs\": [{\"name\": \"a\", \"input\": }]}";
    require_one_line_error(tvray("bench --suite " + suite_path + " --json " + out), "suite.json");
    write_suite({{"name", "x"}, {"runs", {{{"name", "a"}, {"input", vol}, {"arg", baseline}}}}});
    require_one_line_error(tvray("bench --suite " + suite_path + " --json " + out), "arg");
    require_one_line_error(tvray("bench --suite " + dir + "/no_suite.json --json " + out), "no_suite.json");
    CHECK_FALSE(fs::exists(out));
  }
}

TEST_CASE("render --shade: auto follows the TF's Shade, off is the unshaded image, bad values fail", "[cli][shading]") {
  SmallVolume vol;
  fs::remove_all(tmp("shade"));
  const std::string base = "render " + kSmallRaw + " --size 24x20 --tf ct-bone --range 0:255 --no-progress";
  auto render = [&](const std::string& name, const std::string& shade) {
    const std::string dir = tmp("shade/" + name);
    Run r = tvray(base + shade + " --out " + dir + "/f.raw");
    INFO(r.err);
    REQUIRE(r.status == 0);
    return std::make_pair(slurp(dir + "/f.raw"), first_stats_record(dir + "/stats.jsonl"));
  };
  const auto [auto_image, auto_stats] = render("auto", "");
  const auto [on_image, on_stats] = render("on", " --shade on");
  const auto [off_image, off_stats] = render("off", " --shade off");
  CHECK(auto_stats["shading"] == true);  // ct-bone's "Shade" is true
  CHECK(on_stats["shading"] == true);
  CHECK(off_stats["shading"] == false);
  CHECK(auto_image == on_image);
  CHECK(auto_image != off_image);
  require_one_line_error(tvray(base + " --shade maybe --out " + tmp("shade/bad/f.raw")), "--shade");
}

TEST_CASE("tvray tf: the positions' range and units, warnings on stderr", "[tf]") {
  SECTION("a CT preset in HU, a normalised one without positions") {
    const Run ct = tvray("tf ct-bone");
    INFO(ct.err);
    REQUIRE(ct.status == 0);
    CHECK(ct.err.empty());
    const nlohmann::json bone = nlohmann::json::parse(ct.out);
    CHECK(bone["positions"] == nlohmann::json::array({-1024.0, 3071.0}));
    CHECK(bone["units"] == "HU");
    CHECK(bone["table"].size() == 1024);
    const nlohmann::json gray = nlohmann::json::parse(tvray("tf grayscale").out);
    CHECK(gray["positions"].is_null());
    CHECK(gray["units"] == "");
  }
  SECTION("a ParaView export: data positions; NanColor and an unknown key warned, exit 0") {
    const std::string path = tmp("tf_export.json");
    std::ofstream(path) << R"([{"Name": "a", "NanColor": [1, 1, 0], "Discretize": 1,
                               "RGBPoints": [1200, 0, 0, 0, 1600, 1, 1, 1]},
                              {"Name": "b", "RGBPoints": [-5, 0, 0, 0, 5, 1, 1, 1]}])";
    const Run r = tvray("tf " + path + ":a");
    INFO(r.err);
    REQUIRE(r.status == 0);
    CHECK(count_lines(r.err) == 2);
    CHECK_THAT(r.err, Catch::Contains("tvray: warning: transfer function '" + path + "': NaN voxels are rendered "
                                      "transparent; NanColor is not used"));
    CHECK_THAT(r.err, Catch::Contains("tvray: warning: transfer function '" + path + "': unknown key \"Discretize\""));
    const nlohmann::json a = nlohmann::json::parse(r.out);
    CHECK(a["name"] == "a");
    CHECK(a["positions"] == nlohmann::json::array({1200.0, 1600.0}));
    CHECK(nlohmann::json::parse(tvray("tf " + path + ":b").out)["positions"] == nlohmann::json::array({-5.0, 5.0}));
    require_one_line_error(tvray("tf " + path), "holds 2 colormaps ('a', 'b')");
  }
}
