// The tvray binary end to end: success paths and every bad input the CLI
// must answer with one clear line naming the file and a non-zero exit.
#include <catch2/catch.hpp>

#include <sys/wait.h>

#include <cstdio>
#include <filesystem>
#include <fstream>
#include <nlohmann/json.hpp>
#include <sstream>

namespace fs = std::filesystem;

namespace {

struct Run {
  int status = -1;
  std::string out, err;
};

// Runs `tvray ARGS` with `env` prepended; captures stdout and stderr.
Run tvray(const std::string& args, const std::string& env = "") {
  const std::string dir = TVRAY_TEST_TMP;
  const std::string out_file = dir + "/stdout.txt", err_file = dir + "/stderr.txt";
  const std::string cmd = env + " " + TVRAY_BINARY + " " + args + " >" + out_file + " 2>" + err_file + " </dev/null";
  Run r;
  int raw = std::system(cmd.c_str());
  r.status = WIFEXITED(raw) ? WEXITSTATUS(raw) : 128 + WTERMSIG(raw);
  auto slurp = [](const std::string& p) {
    std::ifstream in(p);
    std::stringstream ss;
    ss << in.rdbuf();
    return ss.str();
  };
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
  CHECK(rec.contains("upload_ms"));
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
  for (std::string cmd : {"render", "devices", "info", "generate", "bench"}) {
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
    Run r = tvray("render " + kSmallRaw + " --frobnicate 3");
    CHECK(r.status != 0);
    CHECK_THAT(r.err, Catch::Contains("frobnicate"));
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
  // No image may be left behind by any failed run.
  CHECK_FALSE(fs::exists(tmp("bad/frame.raw")));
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
