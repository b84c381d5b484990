// Device limits end to end: a volume, a grid, a kd-tree or an image larger
// than the device allows is a one-line error with both sizes, and a volume
// beyond the device's 3-D image limits renders through the buffer sampler,
// said on stderr. PoCL's limits are set low with POCL_MEMORY_LIMIT=1 (1 GiB
// of global memory, 256 MiB at most in one allocation); its 3-D image
// limit is 2048 a side. Large inputs are sparse files: no disk is spent.
// Global memory itself is capped with the developer flag --device-memory,
// at sizes POCL_MEMORY_LIMIT's whole GiB cannot reach cheaply.
#include <catch2/catch.hpp>

#include <filesystem>
#include <fstream>
#include <nlohmann/json.hpp>

#include "cli_test_util.hpp"
#include "device_test_util.hpp"

namespace fs = std::filesystem;
using namespace tvray::test;

namespace {

const std::string kLowMemory = "POCL_MEMORY_LIMIT=1";
const std::string kMaxAlloc = "268435456 bytes";  // PoCL's largest allocation under kLowMemory

// An all-zero raw volume named in Open SciVis style (dims from the name),
// as a sparse file.
std::string sparse_volume(int x, int y, int z) {
  const std::string path =
      tmp("zeros_" + std::to_string(x) + "x" + std::to_string(y) + "x" + std::to_string(z) + "_uint8.raw");
  { std::ofstream(path, std::ios::binary | std::ios::trunc); }
  fs::resize_file(path, uint64_t(x) * y * z);
  return path;
}

// Whether the device tvray picks is PoCL with the low limits in force (the
// limits below are PoCL's; on another device the cases say nothing).
bool low_limits_in_force() {
  const Run r = run_tvray("devices", kLowMemory);
  const bool pocl = r.status == 0 && r.out.find("256 MiB max alloc") != std::string::npos;
  if (!pocl) WARN("not PoCL (or POCL_MEMORY_LIMIT had no effect): " << r.out);
  return pocl;
}

void require_no_images(const std::string& dir) {
  INFO(dir);
  CHECK((!fs::exists(dir) || fs::is_empty(dir)));
}

}  // namespace

TEST_CASE("a volume larger than the device's largest allocation: one line naming the file and both sizes",
          "[limits]") {
  if (!low_limits_in_force()) return;
  const std::string volume = sparse_volume(704, 704, 704);  // 348913664 bytes
  const std::string dir = tmp("too_big");
  fs::remove_all(dir);
  const Run r = run_tvray("render " + volume + " --range 0:255 --size 16x16 --stats " + tmp("s.jsonl") + " --out " + dir +
                          "/f.png",
                      kLowMemory);
  require_one_line_error(r, volume);
  CHECK_THAT(r.err, Catch::Contains("348913664 bytes") && Catch::Contains(kMaxAlloc));
  require_no_images(dir);
  fs::remove(volume);
}

TEST_CASE("an emptiness grid larger than the device's largest allocation: one line with both sizes", "[limits]") {
  if (!low_limits_in_force()) return;
  const std::string volume = sparse_volume(416, 416, 416);  // 1-voxel cells: 4 * 71991296 bytes per min/max array
  const std::string dir = tmp("grid_too_big");
  fs::remove_all(dir);
  const Run r = run_tvray("render " + volume + " --range 0:255 --size 16x16 --structure macrocell --cell-size 1 --stats " +
                          tmp("s.jsonl") + " --out " + dir + "/f.png",
                      kLowMemory);
  require_one_line_error(r, "emptiness grid: 416x416x416 cells");
  CHECK_THAT(r.err, Catch::Contains("287965184 bytes") && Catch::Contains(kMaxAlloc) &&
                        Catch::Contains("use larger cells"));
  require_no_images(dir);
  fs::remove(volume);
}

TEST_CASE("a kd-tree larger than the device's largest allocation: one line with both sizes and a depth that fits",
          "[limits]") {
  if (!low_limits_in_force()) return;
  const std::string volume = sparse_volume(16, 16, 16);
  const std::string dir = tmp("kd_too_big");
  fs::remove_all(dir);
  const Run r = run_tvray("render " + volume + " --range 0:255 --size 16x16 --structure kdtree --max-depth 27 --stats " +
                          tmp("s.jsonl") + " --out " + dir + "/f.png",
                      kLowMemory);
  // (2^28 - 1) slots of 8-byte box8 nodes; depth 24's 2^25 - 1 slots fit.
  require_one_line_error(r, "kd-tree: 2147483640 bytes");
  CHECK_THAT(r.err, Catch::Contains("max depth 27") && Catch::Contains(kMaxAlloc) &&
                        Catch::Contains("max depth 24 fits"));
  require_no_images(dir);
}

TEST_CASE("an image larger than the device's largest allocation: one line with both sizes", "[limits]") {
  if (!low_limits_in_force()) return;
  const std::string volume = sparse_volume(16, 16, 16);
  const std::string dir = tmp("image_too_big");
  fs::remove_all(dir);
  const Run r = run_tvray("render " + volume + " --range 0:255 --size 8192x8192 --structure naive --stats " +
                          tmp("s.jsonl") + " --out " + dir + "/f.png",
                      kLowMemory);
  require_one_line_error(r, "--size 8192x8192");
  CHECK_THAT(r.err, Catch::Contains("1073741824 bytes") && Catch::Contains(kMaxAlloc));
  require_no_images(dir);
}

TEST_CASE("a volume beyond the device's 3-D image limits renders through the buffer sampler and says so",
          "[limits]") {
  if (!low_limits_in_force()) return;
  // 4096 voxels along x: twice PoCL's 2048, and OpenCL's minimum limit.
  const std::string volume = tmp("ramp_4096x4x4_uint8.raw");
  {
    std::ofstream out(volume, std::ios::binary | std::ios::trunc);
    for (int i = 0; i < 4096 * 4 * 4; ++i) out.put(char((i % 4096) / 16));
  }
  for (const char* f : {"fallback.raw", "fallback.json", "fb.jsonl", "buffer.raw", "buffer.json", "b.jsonl"})
    fs::remove(tmp(f));
  const std::string common = "render " + volume + " --size 32x16 --tf grayscale --density 20 --structure naive ";
  const Run image = run_tvray(common + "--sampler image --out " + tmp("fallback.raw") + " --stats " + tmp("fb.jsonl"));
  INFO(image.err);
  REQUIRE(image.status == 0);
  CHECK_THAT(image.err,
             Catch::Contains("tvray: note: " + volume + ": 4096x4x4 voxels exceed the 3-D image limit 2048x2048x2048 "
                             "of device '") &&
                 Catch::Contains("': rendering with the buffer sampler\n"));
  CHECK(count_lines(image.err) == 2);  // the note and the summary
  std::ifstream stats(tmp("fb.jsonl"));
  std::string line;
  REQUIRE(std::getline(stats, line));
  CHECK(nlohmann::json::parse(line).at("sampler") == "buffer");
  const Run buffer = run_tvray(common + "--sampler buffer --out " + tmp("buffer.raw") + " --stats " + tmp("b.jsonl"));
  INFO(buffer.err);
  REQUIRE(buffer.status == 0);
  CHECK(buffer.err.find("note:") == std::string::npos);
  const std::string pixels = slurp(tmp("buffer.raw"));
  CHECK(pixels.size() == 32 * 16 * 16);
  CHECK(slurp(tmp("fallback.raw")) == pixels);
}

namespace {

// A 64^3 uint8 ramp along x: 262144 bytes.
std::string ramp_64() {
  const std::string path = tmp("ramp_64x64x64_uint8.raw");
  std::ofstream out(path, std::ios::binary | std::ios::trunc);
  for (int i = 0; i < 64 * 64 * 64; ++i) out.put(char((i % 64) * 4));
  return path;
}

}  // namespace

TEST_CASE("an image copy that does not fit beside the step's buffer: the buffer sampler, said", "[limits]") {
  const std::string volume = ramp_64();
  for (const char* f : {"copy.raw", "copy.json", "copy.jsonl", "copy_buffer.raw", "copy_buffer.json", "cb.jsonl"})
    fs::remove(tmp(f));
  const std::string common = "render " + volume + " --size 32x32 --structure naive --device-memory 400000 ";
  // The step's 262144 bytes and the transfer function's table leave no room for a second 262144.
  const Run image = run_tvray(common + "--sampler image --out " + tmp("copy.raw") + " --stats " + tmp("copy.jsonl"));
  INFO(image.err);
  REQUIRE(image.status == 0);
  CHECK_THAT(image.err, Catch::Contains("tvray: note: " + volume + ": its 3-D image copy of 262144 bytes") &&
                            Catch::Contains("400000 bytes (0.4 MiB) of global memory): rendering with the buffer "
                                            "sampler\n"));
  CHECK(count_lines(image.err) == 2);
  const Run buffer =
      run_tvray(common + "--sampler buffer --out " + tmp("copy_buffer.raw") + " --stats " + tmp("cb.jsonl"));
  INFO(buffer.err);
  REQUIRE(buffer.status == 0);
  CHECK(count_lines(buffer.err) == 1);
  CHECK(slurp(tmp("copy.raw")) == slurp(tmp("copy_buffer.raw")));
  // Nor does the padded layout's copy fit (the default on CPUs): the linear one, the same image.
  std::ifstream stats(tmp("cb.jsonl"));
  std::string line;
  REQUIRE(std::getline(stats, line));
  CHECK(nlohmann::json::parse(line).at("layout") == "linear");
  const Run roomy = run_tvray("render " + volume + " --size 32x32 --structure naive --sampler buffer --out " +
                              tmp("roomy.raw") + " --stats " + tmp("roomy.jsonl"));
  REQUIRE(roomy.status == 0);
  std::ifstream roomy_stats(tmp("roomy.jsonl"));
  REQUIRE(std::getline(roomy_stats, line));
  CHECK(nlohmann::json::parse(line).at("layout") == (device().is_cpu() ? "padded" : "linear"));
  CHECK(slurp(tmp("roomy.raw")) == slurp(tmp("copy_buffer.raw")));
}

TEST_CASE("an allocation past global memory beside what tvray holds: one line with the sizes", "[limits]") {
  const std::string volume = ramp_64();
  const std::string dir = tmp("past_global");
  fs::remove_all(dir);
  // 262144 bytes of step, the transfer function's table and the stride limits held: the 64x64 image's
  // 65536 bytes do not fit.
  const Run r = run_tvray("render " + volume + " --size 64x64 --structure naive --sampler buffer --device-memory 320000 "
                          "--stats " + tmp("s.jsonl") + " --out " + dir + "/f.png");
  require_one_line_error(r, "image: 65536 bytes");
  CHECK_THAT(r.err, Catch::Contains("do not fit beside the ") && Catch::Contains("320000 bytes (0.3 MiB) of global memory"));
  require_no_images(dir);
}
