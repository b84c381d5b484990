// Batches that stop early and long ones: `tvray render` of a series killed
// with SIGKILL at random points leaves only whole frames and a rerun renders
// exactly the missing ones; SIGINT and SIGTERM finish the frame in progress,
// say so and exit 128 + signal; 1000 steps keep host and device memory flat.
#include <catch2/catch.hpp>

#include <chrono>
#include <filesystem>
#include <fstream>
#include <map>
#include <nlohmann/json.hpp>
#include <random>
#include <set>
#include <thread>

#include "cli_test_util.hpp"

namespace fs = std::filesystem;
using namespace tvray::test;

namespace {

using Clock = std::chrono::steady_clock;

constexpr int kSteps = 80;
// Host memory a 1000-step run may grow by after its 10th step: allocator
// noise. A leak of one 32x32 float image per step would be 16 MB.
constexpr long kRssToleranceKib = 1024;

// 80 steps of a 16^3 moving sphere, written once per run.
const std::string& sphere_series() {
  static const std::string path = [] {
    const std::string p = tmp("sphere_16x16x16x80_uint8.raw");
    const Run r = run_tvray("generate moving-sphere --dims 16,16,16 --steps " + std::to_string(kSteps) + " --out " + p);
    INFO(r.err);
    REQUIRE(r.status == 0);
    return p;
  }();
  return path;
}

std::vector<std::string> render_args(const std::string& series, const std::string& dir, const std::string& stats) {
  return {"render", series, "--size", "32x32", "--out", dir + "/frame_####.png", "--stats", stats, "--no-progress"};
}

std::string frame_name(int step) {
  char name[32];
  std::snprintf(name, sizeof name, "frame_%04d.png", step);
  return name;
}

// The JSON records of a stats file; every line must be whole. With
// `torn_tail_allowed` (a run was just killed) the file may end in a part of a
// record without its newline: the kernel can stop a write() between pages on
// SIGKILL. The next run cuts it off, so a torn record inside the file (one
// that a later run appended to) still fails.
std::vector<nlohmann::json> stats_records(const std::string& path, bool torn_tail_allowed = false) {
  std::vector<nlohmann::json> records;
  std::string text = slurp(path);
  INFO(path);
  if (torn_tail_allowed && !text.empty() && text.back() != '\n') text.erase(text.find_last_of('\n') + 1);
  CHECK((text.empty() || text.back() == '\n'));
  std::istringstream in(text);
  std::string line;
  while (std::getline(in, line)) {
    INFO("line: " << line);
    nlohmann::json rec;
    CHECK_NOTHROW(rec = nlohmann::json::parse(line));
    records.push_back(rec);
  }
  return records;
}

// Every uninterrupted frame, rendered once per run into ref/, and how long
// the run took to its first frame and per frame after it.
struct Reference {
  std::string dir;
  std::map<std::string, std::string> frames;  // name -> bytes
  double first_frame_s = 0, per_frame_s = 0;
};

const Reference& reference() {
  static const Reference ref = [] {
    Reference r;
    r.dir = tmp("ref");
    fs::remove_all(r.dir);
    {  // builds the kernels into PoCL's cache first, so the timings are of runs as the kills see them
      const std::string warm = tmp("warm-up");
      fs::remove_all(warm);
      const Run w = run_tvray("render " + sphere_series() + " --time 0:1 --size 32x32 --no-progress --out " + warm +
                          "/frame_####.png");
      INFO(w.err);
      REQUIRE(w.status == 0);
    }
    const Clock::time_point start = Clock::now();
    Child child(render_args(sphere_series(), r.dir, tmp("ref_stats.jsonl")), tmp("ref_log.txt"));
    const std::string first = r.dir + "/" + frame_name(0);
    while (!child.done() && !fs::exists(first)) std::this_thread::sleep_for(std::chrono::milliseconds(1));
    const Clock::time_point first_at = Clock::now();
    INFO(child.output());
    REQUIRE(child.wait() == 0);
    const Clock::time_point end = Clock::now();
    r.first_frame_s = std::chrono::duration<double>(first_at - start).count();
    r.per_frame_s = std::chrono::duration<double>(end - first_at).count() / (kSteps - 1);
    for (int i = 0; i < kSteps; ++i) r.frames[frame_name(i)] = slurp(r.dir + "/" + frame_name(i));
    REQUIRE(r.frames.size() == size_t(kSteps));
    for (const auto& f : r.frames) REQUIRE(!f.second.empty());
    return r;
  }();
  return ref;
}

// A temporary of write_image (".frame_0003.png.tmp-PID-N") or the output
// folder's write probe (".tvray-write-probe-PID") of one of `pids`.
bool is_temporary_of(const std::string& name, long pid) {
  const std::string p = std::to_string(pid);
  if (name == ".tvray-write-probe-" + p) return true;
  const size_t at = name.find(".tmp-" + p + "-");
  return !name.empty() && name[0] == '.' && at != std::string::npos &&
         name.find_first_not_of("0123456789", at + 6 + p.size()) == std::string::npos;
}

bool is_temporary_of(const std::string& name, const std::set<long>& pids) {
  for (long pid : pids)
    if (is_temporary_of(name, pid)) return true;
  return false;
}

struct FolderState {
  std::set<std::string> frames;       // finished frames, each bitwise the reference's
  std::vector<std::string> hidden;    // names starting with '.'
};

// Every visible file of `dir` must be a finished frame equal to the
// reference's: a truncated or half-written one differs from it.
FolderState check_folder(const std::string& dir) {
  FolderState st;
  const Reference& ref = reference();
  if (!fs::exists(dir)) return st;
  for (const auto& entry : fs::directory_iterator(dir)) {
    const std::string name = entry.path().filename().string();
    if (name[0] == '.') {
      st.hidden.push_back(name);
      continue;
    }
    INFO(dir << "/" << name);
    const auto it = ref.frames.find(name);
    REQUIRE(it != ref.frames.end());
    CHECK(slurp(entry.path().string()) == it->second);
    st.frames.insert(name);
  }
  return st;
}

}  // namespace

TEST_CASE("SIGKILL at random points leaves whole frames only, and a rerun renders exactly the missing ones",
          "[batch][kill]") {
  const Reference& ref = reference();
  const std::string dir = tmp("killed"), stats = tmp("killed_stats.jsonl");
  fs::remove_all(dir);
  fs::remove(stats);
  // Kill points follow the run's own progress, not the clock alone (a
  // shared machine's start-up time varies by seconds): a third of the
  // kills at a random time before the run's first frame, the others a
  // random fraction of a frame's time after its first or second frame; a
  // kill comes at the latest when the frame after that appears. So kills
  // land in start-up, rendering and writing, and 20 of them finish at most
  // 60 of the 80 frames.
  std::mt19937 rng(Catch::rngSeed());
  std::uniform_real_distribution<double> unit(0.0, 1.0);
  std::uniform_int_distribution<int> frames_before(1, 2);
  int kills = 0, in_start_up = 0, mid_write = 0;
  std::set<std::string> frames;
  std::set<long> killed;  // their temporaries may stay until a run gets as far as removing them
  while (kills < 20) {
    std::vector<std::string> todo;  // in the order the run renders them
    for (int i = 0; i < kSteps; ++i)
      if (!frames.count(frame_name(i))) todo.push_back(dir + "/" + frame_name(i));
    REQUIRE(todo.size() >= 3);
    const bool start_up = unit(rng) < 1.0 / 3;
    const int k = start_up ? 0 : frames_before(rng);
    const double window = unit(rng) * (start_up ? ref.first_frame_s : ref.per_frame_s);
    Child child(render_args(sphere_series(), dir, stats), tmp("killed_log.txt"));
    const Clock::time_point start = Clock::now();
    const auto seconds_since = [](Clock::time_point t) {
      return std::chrono::duration<double>(Clock::now() - t).count();
    };
    while (k > 0 && !child.done() && !fs::exists(todo[size_t(k) - 1])) {
      REQUIRE(seconds_since(start) < 120);  // a hang fails, it does not wait forever
      std::this_thread::sleep_for(std::chrono::microseconds(100));
    }
    const Clock::time_point window_start = Clock::now();
    while (!child.done() && seconds_since(window_start) < window && !fs::exists(todo[size_t(k)]))
      std::this_thread::sleep_for(std::chrono::microseconds(100));
    if (child.done()) {  // 80 frames outlast every kill point
      INFO(child.output());
      FAIL("tvray ended before the kill, status " << child.status());
    }
    const long pid = child.pid();
    killed.insert(pid);
    child.signal(SIGKILL);
    {
      INFO(child.output());
      REQUIRE(child.wait() == 128 + SIGKILL);
    }
    ++kills;
    in_start_up += !fs::exists(todo[0]);
    const double d = seconds_since(start);
    INFO("kill " << kills << " after " << d << " s");
    const FolderState st = check_folder(dir);
    // Frames only appear: a resumed run never removes or rewrites one.
    for (const std::string& f : frames) CHECK(st.frames.count(f) == 1);
    frames = st.frames;
    // A kill inside an image write leaves that write's temporary; any
    // other hidden file would be a mistake.
    bool left_temporary = false;
    for (const std::string& h : st.hidden) {
      INFO(h);
      CHECK(is_temporary_of(h, killed));
      left_temporary = left_temporary || (is_temporary_of(h, pid) && h.find(".tmp-") != std::string::npos);
    }
    mid_write += left_temporary;
    // The stats file holds whole records only, each for a finished frame.
    for (const nlohmann::json& rec : stats_records(stats, true))
      CHECK(st.frames.count(fs::path(rec.at("output").get<std::string>()).filename().string()) == 1);
  }
  std::printf("test_batch: %d kills (%d before the run's first frame, %d inside an image write), %zu of %d frames "
              "written before the rerun; uninterrupted: %.3f s to the first frame, %.4f s a frame\n",
              kills, in_start_up, mid_write, frames.size(), kSteps, ref.first_frame_s, ref.per_frame_s);
  REQUIRE(frames.size() < size_t(kSteps));

  // The rerun, without --force, renders exactly the missing frames.
  std::set<std::string> missing;
  for (int i = 0; i < kSteps; ++i)
    if (!frames.count(frame_name(i))) missing.insert(frame_name(i));
  const std::string rerun_stats = tmp("rerun_stats.jsonl");
  fs::remove(rerun_stats);
  Child rerun(render_args(sphere_series(), dir, rerun_stats), tmp("rerun_log.txt"));
  const int status = rerun.wait();
  const std::string log = rerun.output();
  INFO(log);
  REQUIRE(status == 0);
  std::set<std::string> rendered;
  for (const nlohmann::json& rec : stats_records(rerun_stats))
    rendered.insert(fs::path(rec.at("output").get<std::string>()).filename().string());
  CHECK(rendered == missing);
  CHECK_THAT(log, Catch::Contains(std::to_string(missing.size()) + " image(s) written" +
                                  (frames.empty() ? std::string(", e.g.")
                                                  : ", " + std::to_string(frames.size()) + " kept")));
  const FolderState done = check_folder(dir);
  CHECK(done.frames.size() == size_t(kSteps));
  CHECK(done.hidden.empty());  // the killed runs' temporaries are gone
}

TEST_CASE("SIGINT and SIGTERM finish the frame in progress, say so and exit 128 + signal; a rerun resumes",
          "[batch][sigint]") {
  const Reference& ref = reference();
  const int sig = GENERATE(SIGINT, SIGTERM);
  const std::string name = sig == SIGINT ? "SIGINT" : "SIGTERM";
  INFO(name);
  const std::string dir = tmp("interrupted"), stats = tmp("interrupted_stats.jsonl");
  fs::remove_all(dir);
  fs::remove(stats);
  Child child(render_args(sphere_series(), dir, stats), tmp("interrupted_log.txt"));
  // Interrupted once the first frame is written, well before the last.
  while (!child.done() && !fs::exists(dir + "/" + frame_name(0)))
    std::this_thread::sleep_for(std::chrono::microseconds(200));
  child.signal(sig);
  const int status = child.wait();
  const std::string log = child.output();
  INFO(log);
  CHECK(status == 128 + sig);
  const FolderState st = check_folder(dir);
  CHECK(st.hidden.empty());
  CHECK(st.frames.size() >= 1);
  CHECK(st.frames.size() < size_t(kSteps));
  CHECK(count_lines(log) == 1);
  CHECK(log == "tvray: interrupted (" + name + ") after frame " + std::to_string(st.frames.size()) + " of " +
                   std::to_string(kSteps) + "; rerun to resume\n");
  CHECK(stats_records(stats).size() == st.frames.size());  // every finished frame has its record

  Child rerun(render_args(sphere_series(), dir, stats), tmp("interrupted_rerun_log.txt"));
  CHECK(rerun.wait() == 0);
  CHECK(check_folder(dir).frames.size() == size_t(kSteps));
  CHECK(stats_records(stats).size() == size_t(kSteps));
  (void)ref;
}

TEST_CASE("A run cuts off the torn last record of a killed run's stats file before it appends", "[batch][stats]") {
  const std::string dir = tmp("torn"), stats = tmp("torn_stats.jsonl");
  fs::remove_all(dir);
  const std::string whole = "{\"output\":\"earlier\"}\n", torn = "{\"adaptive\":\"off\",\"build_phases\":{\"classify";
  {
    std::ofstream f(stats, std::ios::binary | std::ios::trunc);
    f << whole << torn;
  }
  const Run r = run_tvray("render " + sphere_series() + " --time 0:1 --size 32x32 --no-progress --out " + dir +
                          "/frame_####.png --stats " + stats);
  INFO(r.err);
  REQUIRE(r.status == 0);
  CHECK(r.err.rfind("tvray: removed the unfinished last line (" + std::to_string(torn.size()) +
                        " bytes) of an interrupted run from " + stats + "\n",
                    0) == 0);
  const std::vector<nlohmann::json> records = stats_records(stats);
  REQUIRE(records.size() == 3);
  CHECK(records[0].at("output") == "earlier");
  CHECK(slurp(stats).compare(0, whole.size(), whole) == 0);
  // A file of one torn line only is emptied, then appended to.
  {
    std::ofstream f(stats, std::ios::binary | std::ios::trunc);
    f << torn;
  }
  fs::remove_all(dir);
  const Run again = run_tvray("render " + sphere_series() + " --time 0:0 --size 32x32 --no-progress --out " + dir +
                              "/frame_####.png --stats " + stats);
  INFO(again.err);
  REQUIRE(again.status == 0);
  CHECK(stats_records(stats).size() == 1);
}

TEST_CASE("1000 steps keep host RSS and device allocations flat", "[batch][memory]") {
  const std::string series = tmp("sphere_16x16x16x1000_uint8.raw");
  {
    const Run r = run_tvray("generate moving-sphere --dims 16,16,16 --steps 1000 --out " + series);
    INFO(r.err);
    REQUIRE(r.status == 0);
  }
  const std::string dir = tmp("long"), stats = tmp("long_stats.jsonl");
  fs::remove_all(dir);
  fs::remove(stats);
  const Run r = run_tvray("render " + series + " --size 32x32 --out " + dir + "/frame_####.png --stats " + stats +
                      " --no-progress");
  INFO(r.err);
  REQUIRE(r.status == 0);
  const std::vector<nlohmann::json> records = stats_records(stats);
  REQUIRE(records.size() == 1000);
  // From step 10 on (the first steps allocate what the series keeps), every
  // device allocation is made once per series: objects and bytes stay
  // exactly equal. Host memory may move by allocator noise only.
  const nlohmann::json& at10 = records[10];
  const nlohmann::json& last = records.back();
  const int64_t objects = at10.at("device_objects"), bytes = at10.at("device_bytes");
  CHECK(objects > 0);
  long rss_max = 0;
  for (size_t i = 10; i < records.size(); ++i) {
    INFO("step " << i);
    CHECK(records[i].at("device_objects").get<int64_t>() == objects);
    CHECK(records[i].at("device_bytes").get<int64_t>() == bytes);
    rss_max = std::max(rss_max, records[i].at("host_rss_kib").get<long>());
  }
  const long rss10 = at10.at("host_rss_kib"), rss_end = last.at("host_rss_kib");
  CHECK(rss10 > 0);
  CHECK(rss_max - rss10 <= kRssToleranceKib);
  std::printf("test_batch: 1000 steps: device %lld objects, %lld bytes at step 10 and %lld, %lld at step 999; "
              "host RSS %ld KiB at step 10, %ld at step 999, at most %ld (tolerance %ld KiB)\n",
              (long long)objects, (long long)bytes, (long long)last.at("device_objects").get<int64_t>(),
              (long long)last.at("device_bytes").get<int64_t>(), rss10, rss_end, rss_max, kRssToleranceKib);
}
