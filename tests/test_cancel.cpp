// Stopping inside a frame and the pixel budget (issue 36): a frame rendered
// in row bands is bitwise the frame of one launch, with the same counters,
// for every structure, with shading and adaptive sampling; the stop check
// between bands drops the frame; Ctrl-C during one long frame of `tvray
// render` ends it within a second with status 130 and leaves no image and no
// temporary; a frame over --max-pixels is refused before any work unless
// --force.
#include <catch2/catch.hpp>

#include <chrono>
#include <cmath>
#include <cstring>
#include <numeric>
#include <filesystem>
#include <nlohmann/json.hpp>
#include <thread>

#include "cli_test_util.hpp"
#include "device_test_util.hpp"
#include "host/render/frame_bands.hpp"
#include "tvray/pipeline.hpp"
#include "tvray/render/renderer.hpp"
#include "tvray/tools/generate.hpp"

namespace fs = std::filesystem;
using namespace tvray;
using Clock = std::chrono::steady_clock;

namespace {

// One generated step of `name` in its own file (+ sidecar), opened as a series.
VolumeSeries generated_series(const std::string& name, Dims dims) {
  const std::string path = test::tmp(name + "_step.raw");
  GenerateParams gp;
  gp.name = name;
  gp.dims = dims;
  gp.steps = 1;
  Generator gen(&device(), gp);
  write_generated_step(gen, 0, path);
  SeriesSpec spec;
  spec.path = path;
  return VolumeSeries::open(spec);
}

// The developer knobs for the duration of a scope (the context is shared).
class BandPixels {
 public:
  explicit BandPixels(uint64_t pixels) : saved_(device().developer()) {
    DeveloperOptions d = saved_;
    d.band_pixels = pixels;
    device().set_developer(d);
  }
  ~BandPixels() { device().set_developer(saved_); }

 private:
  DeveloperOptions saved_;
};

struct Frame {
  Image image;
  FrameStats stats;
};

Frame render_once(const VolumeSeries& series, const TransferFunction& tf, const RenderSettings& st,
                  const SkipConfig& structure, bool png_bytes) {
  PipelineOptions po;
  po.structure = structure;
  po.cell_size = 4;
  StepPipeline pipeline(device(), series, {0}, tf, st, po);
  REQUIRE(pipeline.next());
  Frame f;
  f.stats.keep_pixel_counts = true;
  const float background[3] = {0.1f, 0.2f, 0.3f};
  f.image = pipeline.render(Camera::orbit(40, 25, 2.6, 35), st, &f.stats, png_bytes ? background : nullptr);
  pipeline.finish_step();
  return f;
}

bool same_floats(const std::vector<float>& a, const std::vector<float>& b) {
  return a.size() == b.size() && std::memcmp(a.data(), b.data(), a.size() * sizeof(float)) == 0;
}

}  // namespace

TEST_CASE("Bands cover every work-group row once, in a scattered order, sized by the rule", "[cancel][bands]") {
  for (size_t groups = 1; groups <= 3000; ++groups) {
    const int s = band_scatter(groups);
    INFO("groups " << groups << ", scatter " << s);
    REQUIRE(s >= 1);
    REQUIRE(std::gcd(size_t(s), groups) == 1);  // g * s mod groups is a permutation
    if (groups >= 20) CHECK(std::abs(double(s) / double(groups) - 0.618) < 0.1);  // far apart
  }
  CHECK(band_scatter(70000) == 1);  // its products would overflow the kernel's 32 bits
  // GPUs: a 4096^2 frame (16x8 work-groups) is one launch in frame order.
  const FrameBands gpu(4096, 4096 / 8, 8, false, 0);
  CHECK(gpu.last());
  CHECK(gpu.groups() == 512);
  CHECK(gpu.scatter() == 1);
  // CPUs: 16384 pixels first, at most 4x the band before, the rows of the frame once.
  FrameBands cpu(3072, 768, 4, true, 0);
  CHECK(cpu.groups() == 1);  // 12288 pixels: one work-group row
  CHECK(cpu.scatter() > 1);
  size_t covered = 0, before = 0;
  int launches = 0;
  while (true) {
    CHECK(cpu.first_group() == covered);
    if (before > 0) CHECK(cpu.groups() <= 4 * before);
    covered += cpu.groups();
    before = cpu.groups();
    ++launches;
    if (cpu.last()) break;
    cpu.advance(launches == 3 ? 400.0 : 10.0);  // a slow band shrinks the next one
    if (launches == 3) CHECK(cpu.groups() == std::max<size_t>(before / 4, 1));
  }
  CHECK(covered == 768);
  // Forced: the same size every band.
  FrameBands forced(64, 10, 4, true, 256);
  for (int i = 0; i < 9; ++i) {
    CHECK(forced.groups() == 1);
    forced.advance(1000);
  }
  CHECK(forced.last());
}

TEST_CASE("A frame in row bands is bitwise the frame of one launch, with the same counters", "[cancel][bands]") {
  const VolumeSeries series = generated_series("blobs", Dims{24, 20, 28});
  const TransferFunction tf = TransferFunction::load("blobs");
  struct Case {
    Structure structure;
    Shading shade;
    AdaptiveMode adaptive;
    bool png_bytes;
  };
  std::vector<Case> cases;
  for (Structure s : {Structure::Naive, Structure::KdTree, Structure::Octree, Structure::Macrocell, Structure::DistMap})
    cases.push_back({s, Shading::On, AdaptiveMode::Bounded, false});
  // The fixed-step hot paths (on CPUs the skipping kernel's sample mask), and the 8-bit read-back.
  cases.push_back({Structure::Naive, Shading::Off, AdaptiveMode::Off, true});
  cases.push_back({Structure::KdTree, Shading::Off, AdaptiveMode::Off, false});
  cases.push_back({Structure::KdTree, Shading::On, AdaptiveMode::Thesis, false});
  for (const Case& c : cases) {
    SkipConfig structure;
    structure.structure = c.structure;
    RenderSettings st;
    st.width = 45;  // neither a multiple of the work-group's width nor of its height
    st.height = 37;
    st.range = series.scan_range();
    st.shade = c.shade;
    st.adaptive = c.adaptive;
    INFO(structure_name(c.structure) << ", shading " << shading_name(c.shade) << ", adaptive "
                                     << adaptive_name(c.adaptive) << (c.png_bytes ? ", 8-bit read-back" : ""));
    const Frame whole = render_once(series, tf, st, structure, c.png_bytes);
    CHECK(whole.stats.bands == 1);  // a small frame is one launch
    Frame banded;
    {
      const BandPixels one_group_row(1);  // every band one work-group row: the most bands there are
      banded = render_once(series, tf, st, structure, c.png_bytes);
    }
    const int group_h = banded.stats.group_h;
    CHECK(banded.stats.bands == (st.height + group_h - 1) / group_h);
    CHECK(banded.stats.bands > 1);
    CHECK(same_floats(banded.image.rgba, whole.image.rgba));
    CHECK(banded.image.rgb8 == whole.image.rgb8);
    CHECK(whole.stats.samples > 0);
    CHECK(banded.stats.samples == whole.stats.samples);
    CHECK(banded.stats.bound_hits == whole.stats.bound_hits);
    CHECK(banded.stats.visited == whole.stats.visited);
    CHECK(banded.stats.empty_boxes == whole.stats.empty_boxes);
    CHECK(banded.stats.filled_boxes == whole.stats.filled_boxes);
    CHECK(banded.stats.pixel_samples == whole.stats.pixel_samples);
    CHECK(banded.stats.pixel_visited == whole.stats.pixel_visited);
    CHECK(banded.stats.pixel_empty_boxes == whole.stats.pixel_empty_boxes);
    CHECK(banded.stats.pixel_filled_boxes == whole.stats.pixel_filled_boxes);
    CHECK(banded.stats.pixel_reads == whole.stats.pixel_reads);
  }
}

TEST_CASE("The stop check between bands drops the frame; a frame of one band always finishes", "[cancel][bands]") {
  const VolumeSeries series = generated_series("blobs", Dims{24, 20, 28});
  const TransferFunction tf = TransferFunction::load("blobs");
  RenderSettings st;
  st.width = 40;
  st.height = 30;
  st.range = series.scan_range();
  const Camera cam = Camera::orbit(40, 25, 2.6, 35);
  bool stop = false;
  int asked = 0;
  PipelineOptions po;
  po.stop_requested = [&] {
    ++asked;
    return stop;
  };
  StepPipeline pipeline(device(), series, {0}, tf, st, po);
  REQUIRE(pipeline.next());
  int bands = 0;
  {
    const BandPixels one_group_row(1);
    FrameStats fs;
    asked = 0;
    const Image img = pipeline.render(cam, st, &fs);
    bands = fs.bands;
    CHECK(bands > 2);
    CHECK(asked == bands - 1);  // between every two bands, not after the last
    CHECK(!pipeline.stopped());
    stop = true;
    CHECK_THROWS_AS(pipeline.render(cam, st, &fs), RenderStopped);
    CHECK(asked == bands);  // stopped after the first band
    CHECK(pipeline.stopped());
  }
  // A frame of one band has no point to stop at: it is finished, as before.
  FrameStats fs;
  const Image img = pipeline.render(cam, st, &fs);
  CHECK(fs.bands == 1);
  CHECK(img.width == st.width);
}

// ------------------------------------------------------------- the CLI

namespace {

// 96^3 blobs: a frame of kLongSize takes well over ten seconds on a 2-core PoCL machine.
const std::string& long_frame_volume() {
  static const std::string path = [] {
    const std::string p = test::tmp("blobs_96x96x96_uint8.raw");
    const test::Run r = test::run_tvray("generate blobs --dims 96,96,96 --steps 1 --out " + p);
    INFO(r.err);
    REQUIRE(r.status == 0);
    return p;
  }();
  return path;
}

const std::string kLongSize = "3072x3072";

// What a run left in `dir`: every entry's name.
std::vector<std::string> entries(const std::string& dir) {
  std::vector<std::string> out;
  if (fs::exists(dir))
    for (const auto& e : fs::directory_iterator(dir)) out.push_back(e.path().filename().string());
  return out;
}

}  // namespace

TEST_CASE("Ctrl-C during one long frame ends the run within a second: status 130, no image, no temporary",
          "[cancel][cli][sigint]") {
  const std::string dir = test::tmp("interrupted_frame");
  fs::remove_all(dir);
  fs::create_directories(dir);
  const std::string stats = test::tmp("interrupted_frame_stats.jsonl");
  fs::remove(stats);
  {  // PoCL compiles a kernel on its first launch, which no signal interrupts: into its cache first
    const test::Run warm = test::run_tvray("render " + long_frame_volume() + " --structure naive --size 32x32 " +
                                           "--no-progress --force --out " + test::tmp("warm-up.png"));
    INFO(warm.err);
    REQUIRE(warm.status == 0);
  }
  // --build-log: the render kernel's build is the marker that the frame is about to render.
  test::Child child({"render", long_frame_volume(), "--structure", "naive", "--size", kLongSize, "--out",
                     dir + "/frame.png", "--stats", stats, "--no-progress", "--build-log"},
                    test::tmp("interrupted_frame_log.txt"));
  const Clock::time_point start = Clock::now();
  while (!child.done() && child.output().find("kernel render_naive:") == std::string::npos &&
         Clock::now() - start < std::chrono::seconds(60))
    std::this_thread::sleep_for(std::chrono::milliseconds(5));
  REQUIRE(!child.done());
  std::this_thread::sleep_for(std::chrono::milliseconds(500));  // well inside the frame's first bands
  REQUIRE(!child.done());
  const Clock::time_point signalled = Clock::now();
  child.signal(SIGINT);
  while (!child.done() && Clock::now() - signalled < std::chrono::seconds(5))
    std::this_thread::sleep_for(std::chrono::milliseconds(2));
  const double exit_s = std::chrono::duration<double>(Clock::now() - signalled).count();
  const std::string log = child.output();
  INFO(log);
  REQUIRE(child.done());
  CHECK(exit_s < 1.0);
  CHECK(child.status() == 130);
  CHECK_THAT(log, Catch::EndsWith("tvray: interrupted (SIGINT) after frame 0 of 1; rerun to resume\n"));
  CHECK(entries(dir).empty());  // no image, no temporary
  CHECK(test::slurp(stats).empty());  // no stats record
}

TEST_CASE("tvray render in row bands writes the image of one launch", "[cancel][cli][bands]") {
  const std::string one = test::tmp("one_band.png"), banded = test::tmp("banded.png");
  const std::string one_stats = test::tmp("one_band.jsonl"), banded_stats = test::tmp("banded.jsonl");
  for (const std::string& f : {one, banded, one_stats, banded_stats}) fs::remove(f);
  const std::string common = "render " + long_frame_volume() + " --size 61x47 --shade on --adaptive bounded --no-progress";
  const test::Run a = test::run_tvray(common + " --out " + one + " --stats " + one_stats);
  INFO(a.err);
  REQUIRE(a.status == 0);
  const test::Run b = test::run_tvray(common + " --out " + banded + " --stats " + banded_stats + " --band-pixels 100");
  INFO(b.err);
  REQUIRE(b.status == 0);
  const std::string bytes = test::slurp(one);
  CHECK(!bytes.empty());
  CHECK(test::slurp(banded) == bytes);
  const nlohmann::json one_rec = nlohmann::json::parse(test::slurp(one_stats));
  const nlohmann::json banded_rec = nlohmann::json::parse(test::slurp(banded_stats));
  CHECK(one_rec.at("bands") == 1);
  CHECK(banded_rec.at("bands").get<int>() > 1);
  CHECK(banded_rec.at("samples") == one_rec.at("samples"));
  CHECK(banded_rec.at("visited") == one_rec.at("visited"));
}

TEST_CASE("A frame over --max-pixels is refused before any work unless --force", "[cancel][cli][budget]") {
  const std::string dir = test::tmp("over_budget");
  fs::remove_all(dir);
  const std::string args = "render " + long_frame_volume() + " --size 40x30 --max-pixels 1000 --no-progress --out " +
                           dir + "/frame.png";
  const test::Run refused = test::run_tvray(args);
  test::require_one_line_error(refused, "--size 40x30: 1200 pixels a frame, more than --max-pixels 1000");
  CHECK_THAT(refused.err, Catch::Contains("--force"));
  CHECK(!fs::exists(dir));  // nothing made: not even the output folder

  const test::Run forced = test::run_tvray(args + " --force");
  INFO(forced.err);
  CHECK(forced.status == 0);
  CHECK(fs::exists(dir + "/frame.png"));

  // Within the budget no --force is needed; the default budget is 8192x8192.
  fs::remove_all(dir);
  const test::Run within = test::run_tvray("render " + long_frame_volume() +
                                           " --size 40x25 --max-pixels 1000 --no-progress --out " + dir + "/frame.png");
  INFO(within.err);
  CHECK(within.status == 0);
  const test::Run too_large = test::run_tvray("render " + long_frame_volume() + " --size 8193x8192 --out " + dir +
                                              "/big.png");
  test::require_one_line_error(too_large, "--size 8193x8192: 67117056 pixels a frame, more than --max-pixels 67108864");
  CHECK(!fs::exists(dir + "/big.png"));
}
