// Streaming a series through the step pipeline: the read-ahead, the upload
// thread, residency and the asynchronous frame writer change when a step's
// bytes move, never which bytes a frame gets. Frames are byte-identical with
// and without residency and at every prefetch depth, for every structure and
// update policy; a resident step is read and uploaded once; without
// residency device memory stays flat; a step file that vanishes or shrinks
// mid-series, a full disk and a residency that cannot fit are one-line
// errors; a run's periods add up to its wall time.
#include <catch2/catch.hpp>

#include <array>
#include <chrono>
#include <cmath>
#include <limits>
#include <random>
#include <cstring>
#include <filesystem>
#include <nlohmann/json.hpp>
#include <sstream>

#include "cli_test_util.hpp"
#include "device_test_util.hpp"
#include "tvray/base/error.hpp"
#include "tvray/pipeline.hpp"
#include "tvray/render/renderer.hpp"
#include "tvray/tools/generate.hpp"

namespace fs = std::filesystem;
using namespace tvray;
using Catch::Contains;

namespace {

constexpr int kSteps = 6;

// A generated series of `kSteps` steps, one file per step (a pattern), so a
// test can take one file away.
std::string write_series(const std::string& name, const std::string& folder, Dims dims) {
  fs::create_directories(folder);
  GenerateParams gp;
  gp.name = name;
  gp.dims = dims;
  gp.steps = kSteps;
  Generator gen(&device(), gp);
  for (int t = 0; t < kSteps; ++t) {
    char file[64];
    std::snprintf(file, sizeof file, "/step_%02d.raw", t);
    write_generated_step(gen, t, folder + file);
  }
  return folder + "/step_%02d.raw";
}

VolumeSeries open_pattern(const std::string& pattern) {
  SeriesSpec spec;
  spec.path = pattern;
  spec.time = std::array<int, 3>{0, kSteps - 1, 1};
  return VolumeSeries::open(spec);
}

struct Scene {
  std::string name;
  VolumeSeries series;
  TransferFunction tf;
  RenderSettings settings;
};

const Scene& scene(const std::string& name) {
  static std::map<std::string, Scene> scenes;
  auto it = scenes.find(name);
  if (it != scenes.end()) return it->second;
  const std::string pattern = write_series(name, test::tmp(name), Dims{24, 20, 28});
  VolumeSeries series = open_pattern(pattern);
  RenderSettings st;
  st.width = 16;
  st.height = 12;
  st.range = series.scan_range();
  Scene s{name, series, TransferFunction::load(name), st};
  return scenes.emplace(name, std::move(s)).first->second;
}

std::vector<Camera> cameras() { return {Camera::orbit(30, 20, 3.2, 30), Camera::orbit(200, -50, 2.5, 40)}; }

struct Config {
  std::string label;
  SkipConfig structure;
};

std::vector<Config> configs() {
  std::vector<Config> out;
  for (Structure s : {Structure::Naive, Structure::Octree, Structure::Macrocell, Structure::DistMap}) {
    SkipConfig c;
    c.structure = s;
    out.push_back({structure_name(s), c});
  }
  for (const char* update : {"rebuild", "adapt", "local", "safe", "auto", "window:2"}) {
    SkipConfig c;
    c.structure = Structure::KdTree;
    c.update = parse_update(update);
    out.push_back({std::string("kdtree update ") + update, c});
  }
  return out;
}

// Every frame of a run over `steps`, in order.
std::vector<Image> frames(const Scene& s, const SkipConfig& structure, const std::vector<int>& steps, bool prefetch,
                          int depth, PipelineOptions::Residency resident, std::vector<StepTimes>* times = nullptr) {
  PipelineOptions po;
  po.sampler = SamplerKind::Buffer;
  po.cell_size = 4;
  po.structure = structure;
  po.prefetch = prefetch;
  po.prefetch_depth = depth;
  po.resident = resident;
  po.read.threads = 3;
  po.read.piece_bytes = 4096;  // many pieces a step
  StepPipeline pipeline(device(), s.series, steps, s.tf, s.settings, po);
  std::vector<Image> out;
  while (pipeline.next()) {
    for (const Camera& cam : cameras()) out.push_back(pipeline.render(cam, s.settings));
    const StepTimes& t = pipeline.finish_step();
    if (times) times->push_back(t);
  }
  return out;
}

bool same_bytes(const Image& a, const Image& b) {
  return a.width == b.width && a.height == b.height && a.rgba.size() == b.rgba.size() &&
         std::memcmp(a.rgba.data(), b.rgba.data(), a.rgba.size() * sizeof(float)) == 0;
}

std::vector<nlohmann::json> records(const std::string& path) {
  std::vector<nlohmann::json> out;
  std::istringstream in(test::slurp(path));
  for (std::string line; std::getline(in, line);) out.push_back(nlohmann::json::parse(line));
  return out;
}

}  // namespace

TEST_CASE("frames are byte-identical at every prefetch depth and with residency, for every structure and policy",
          "[stream][bitwise]") {
  using R = PipelineOptions::Residency;
  std::vector<int> once, twice;
  for (int i = 0; i < kSteps; ++i) once.push_back(i);
  twice = once;
  twice.insert(twice.end(), once.begin(), once.end());
  uint64_t compared = 0;
  for (const std::string name : {"lambda2", "blobs"}) {
    const Scene& s = scene(name);
    for (const Config& c : configs()) {
      INFO(name << ", " << c.label);
      // The reference: one step at a time, nothing ahead, nothing kept.
      const std::vector<Image> plain = frames(s, c.structure, once, false, 1, R::Off);
      const std::vector<Image> plain_twice = frames(s, c.structure, twice, false, 1, R::Off);
      REQUIRE(plain.size() == size_t(kSteps) * cameras().size());
      for (const int depth : {1, 8}) {
        INFO("prefetch depth " << depth);
        const std::vector<Image> ahead = frames(s, c.structure, once, true, depth, R::Off);
        REQUIRE(ahead.size() == plain.size());
        for (size_t k = 0; k < plain.size(); ++k, ++compared) CHECK(same_bytes(ahead[k], plain[k]));
        // Two passes: the second visits every step again, resident or read again.
        for (const R resident : {R::On, R::Off}) {
          INFO("resident " << (resident == R::On ? "on" : "off"));
          std::vector<StepTimes> times;
          const std::vector<Image> two = frames(s, c.structure, twice, true, depth, resident, &times);
          REQUIRE(two.size() == plain_twice.size());
          for (size_t k = 0; k < two.size(); ++k, ++compared) CHECK(same_bytes(two[k], plain_twice[k]));
          REQUIRE(times.size() == twice.size());
          for (size_t q = 0; q < times.size(); ++q) {
            const bool revisit = resident == R::On && q >= size_t(kSteps);
            CHECK(times[q].resident == revisit);
            if (revisit) CHECK(times[q].read_ms == 0);
            else CHECK(times[q].read_threads >= 1);
          }
        }
      }
    }
  }
  CHECK(compared == 2 * configs().size() * 2 * (kSteps + 2 * 2 * kSteps) * cameras().size());
}

TEST_CASE("residency reads each step once and holds it; without it device memory stays flat", "[stream][memory]") {
  using R = PipelineOptions::Residency;
  const Scene& s = scene("blobs");
  std::vector<int> passes;
  for (int k = 0; k < 10; ++k)
    for (int i = 0; i < kSteps; ++i) passes.push_back(i);
  PipelineOptions po;
  po.sampler = SamplerKind::Buffer;
  po.cell_size = 4;
  po.structure.structure = Structure::Macrocell;
  for (const R resident : {R::Off, R::On}) {
    po.resident = resident;
    StepPipeline pipeline(device(), s.series, passes, s.tf, s.settings, po);
    CHECK(pipeline.resident() == (resident == R::On));
    int64_t bytes_at_step_2 = -1;
    int reads = 0;
    size_t q = 0;
    for (; pipeline.next(); ++q) {
      pipeline.render(cameras()[0], s.settings);
      const StepTimes& t = pipeline.finish_step();
      reads += t.resident ? 0 : 1;
      const int64_t live = device().live_allocations().bytes;
      if (q == 2) bytes_at_step_2 = live;
      if (q > 2) {
        INFO("step " << q << ": " << live << " device bytes, " << bytes_at_step_2 << " at the third");
        REQUIRE(live == bytes_at_step_2);
      }
    }
    CHECK(q == passes.size());
    CHECK(reads == (resident == R::On ? kSteps : int(passes.size())));
  }

  // Auto: on where a step comes back and all fit, with a note; quiet otherwise.
  po.resident = R::Auto;
  {
    StepPipeline pipeline(device(), s.series, passes, s.tf, s.settings, po);
    CHECK(pipeline.resident());
    CHECK_THAT(pipeline.residency_note(), Contains("residency on") && Contains("6 step(s)"));
  }
  {
    StepPipeline pipeline(device(), s.series, {0, 1, 2, 3, 4, 5}, s.tf, s.settings, po);
    CHECK_FALSE(pipeline.resident());
    CHECK(pipeline.residency_note().empty());
  }
  // On, where the steps cannot fit: the sizes, before any work. Six float
  // steps (322,560 bytes) against 80 % of what a 400,000-byte device has
  // beside two steps at work; the pipeline's own buffers still fit.
  const Scene& f = scene("lambda2");
  std::vector<int> float_passes = passes;
  DeveloperOptions small;
  small.memory_limit = 400000;
  ClContext tight(device().info().name, small);
  po.resident = R::On;
  REQUIRE_THROWS_WITH(StepPipeline(tight, f.series, float_passes, f.tf, f.settings, po),
                      Contains("residency: 6 step(s)") && Contains("need 322560 bytes") &&
                          Contains(f.series.step_file(0)));
  po.resident = R::Auto;
  StepPipeline fallback(tight, f.series, float_passes, f.tf, f.settings, po);
  CHECK_FALSE(fallback.resident());
  CHECK_THAT(fallback.residency_note(), Contains("residency off"));
  while (fallback.next()) {
    fallback.render(cameras()[0], f.settings);
    fallback.finish_step();
  }
}

TEST_CASE("a step file that vanishes or shrinks mid-series: an error naming it, after every step before it",
          "[stream][errors]") {
  const std::string pattern = write_series("moving-sphere", test::tmp("vanishing"), Dims{16, 16, 16});
  for (const bool vanish : {true, false}) {
    for (const int depth : {1, 8}) {
      INFO((vanish ? "removed" : "cut") << ", prefetch depth " << depth);
      const std::string pattern_copy = write_series("moving-sphere", test::tmp("vanishing"), Dims{16, 16, 16});
      const VolumeSeries series = open_pattern(pattern_copy);
      const std::string victim = series.step_file(3);
      if (vanish)
        fs::remove(victim);
      else
        fs::resize_file(victim, series.step_bytes() / 2);
      RenderSettings st;
      st.width = st.height = 8;
      st.range = {0, 255};
      PipelineOptions po;
      po.prefetch_depth = depth;
      const TransferFunction tf = TransferFunction::load("grayscale");
      StepPipeline pipeline(device(), series, {0, 1, 2, 3, 4, 5}, tf, st, po);
      int done = 0;
      try {
        while (pipeline.next()) {
          pipeline.render(cameras()[0], st);
          pipeline.finish_step();
          ++done;
        }
        FAIL("no error for " << victim);
      } catch (const Error& e) {
        const std::string what = e.what();
        INFO(what);
        CHECK(done == 3);
        CHECK_THAT(what, Contains(victim));
        CHECK(what.find('\n') == std::string::npos);
        if (!vanish) CHECK_THAT(what, Contains("ends early"));
      }
    }
  }
  (void)pattern;
}

TEST_CASE("tvray render: periods add up to the run, frames stay whole on a full disk", "[stream][cli]") {
  const std::string pattern = scene("lambda2").series.step_file(0);
  const std::string series = fs::path(pattern).parent_path().string() + "/step_%02d.raw";
  const std::string out = test::tmp("periods");
  fs::remove_all(out);
  // Many small steps: start-up and the writer's last frame are a large part of the run.
  const auto start = std::chrono::steady_clock::now();
  const test::Run r = test::run_tvray("render '" + series + "' --time 0:5 --loop 20 --size 64x48 --out " + out +
                                      "/f_####.png --stats " + out + "/stats.jsonl --no-progress");
  const double wall_ms =
      std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - start).count();
  INFO(r.err);
  REQUIRE(r.status == 0);
  const std::vector<nlohmann::json> recs = records(out + "/stats.jsonl");
  REQUIRE(recs.size() == size_t(6 * 20));
  double periods = recs[0].at("startup_ms").get<double>();
  for (const nlohmann::json& rec : recs) {
    periods += rec.at("period_ms").get<double>();
    CHECK(rec.at("write_ms").get<double>() > 0);
    const std::string bound = rec.at("bound");
    CHECK((bound == "read" || bound == "upload" || bound == "render" || bound == "readback" || bound == "write"));
  }
  // Start-up counts from the process's start (to the kernel's 10 ms
  // ticks); what is left is the exit after the last frame (the pipeline's
  // threads, the device and the libraries let go: 45 ms alone, up to 160 ms
  // beside other tests on two cores), allowed for with 300 ms. A cost per
  // frame that no period held fails from about 3 ms a frame (360 ms of 120).
  INFO("start-up + periods " << periods << " ms, wall " << wall_ms << " ms");
  CHECK(periods <= wall_ms + 10);
  CHECK(periods >= 0.98 * wall_ms - 300);
  CHECK(recs.back().at("pass") == 19);

  // A disk that fills up (a file size limit: writes fail with EFBIG): one
  // line naming the frame, a non-zero exit, no partial frame and no
  // temporary. The limit (2 MiB) is above what PoCL writes for its kernels
  // and below a 512x512 float frame (4 MiB).
  const std::string full = test::tmp("full_disk");
  fs::remove_all(full);
  fs::create_directories(full);
  const test::Run f = test::run_tvray("render '" + series + "' --time 0:5 --size 512x512 --out " + full +
                                          "/f_####.raw --stats - --no-progress",
                                      "ulimit -f 2048; trap '' XFSZ;");
  test::require_one_line_error(f, full + "/f_0000.raw");
  for (const auto& entry : fs::directory_iterator(full)) {
    INFO(entry.path());
    CHECK(entry.path().filename().string().find(".tmp-") == std::string::npos);  // no temporary
    CHECK(entry.path().extension() != ".raw");                          // no frame: the first does not fit
  }
}

TEST_CASE("8-bit read-back: the device's display bytes are the host's, on hard values and real frames",
          "[stream][display]") {
  // Every rounding edge k/255 +- a few ulps and (k + 0.5)/255 itself, NaN
  // and infinite colours and alphas, alphas outside [0, 1], negatives.
  std::vector<float> values = {0.0f, -0.0f, 1.0f, -1.0f, 2.0f, 1e-30f, -1e-30f, 0.5f,
                               std::numeric_limits<float>::quiet_NaN(), std::numeric_limits<float>::infinity(),
                               -std::numeric_limits<float>::infinity(), std::numeric_limits<float>::denorm_min()};
  for (int k = 0; k <= 255; ++k)
    for (const float edge : {float(k) / 255.0f, (float(k) + 0.5f) / 255.0f}) {
      float v = edge;
      for (int u = 0; u < 3; ++u) v = std::nextafter(v, 2.0f);
      for (int u = 0; u < 7; ++u, v = std::nextafter(v, -1.0f)) values.push_back(v);
    }
  std::mt19937 rng(7);
  std::uniform_real_distribution<float> unit(-0.1f, 1.1f);
  Image img;
  for (size_t i = 0; i < values.size(); ++i)
    for (const float a : {values[i], values[(i * 7) % values.size()], unit(rng), 0.0f, 1.0f}) {
      img.rgba.insert(img.rgba.end(), {values[i], values[(i + 1) % values.size()], unit(rng), a});
    }
  img.width = int(img.rgba.size() / 4);
  img.height = 1;
  for (const std::array<float, 3> bg : {std::array<float, 3>{0, 0, 0}, {1, 1, 1}, {0.3f, 0.6f, 0.9f}, {0.1f, 0.2f, 0.7f}}) {
    INFO("background " << bg[0] << "," << bg[1] << "," << bg[2] << ", " << img.width << " pixels");
    const std::vector<uint8_t> host = display_rgb8(img, bg.data());
    const std::vector<uint8_t> dev = display_rgb8_on_device(device(), img, bg.data());
    REQUIRE(host.size() == dev.size());
    size_t differ = 0;
    for (size_t k = 0; k < host.size(); ++k) differ += host[k] != dev[k];
    CHECK(differ == 0);
  }

  // Real frames: the renderer's 8-bit read-back against the host's bytes of
  // its float frame, every structure, partly transparent over a background.
  const Scene& s = scene("lambda2");
  const float bg[3] = {0.25f, 0.5f, 0.75f};
  for (const Config& c : configs()) {
    INFO(c.label);
    PipelineOptions po;
    po.cell_size = 4;
    po.structure = c.structure;
    StepPipeline pipeline(device(), s.series, {0, 3}, s.tf, s.settings, po);
    while (pipeline.next()) {
      for (const Camera& cam : cameras()) {
        const Image f = pipeline.render(cam, s.settings);
        const Image b = pipeline.render(cam, s.settings, nullptr, bg);
        CHECK(b.rgba.empty());
        CHECK(b.rgb8 == display_rgb8(f, bg));
      }
      pipeline.finish_step();
    }
  }
}
