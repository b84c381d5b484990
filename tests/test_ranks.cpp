// A series rendered over MPI ranks: the frames are byte for byte those of one
// process (with the kd-tree's update chain restarted on each rank), every step
// is rendered once, rank 0 merges the stats in step order, and a failing or
// killed rank ends the run with a message naming it and leaves whole frames
// only, which a rerun completes.
#include <catch2/catch.hpp>

#include <algorithm>
#include <chrono>
#include <dirent.h>
#include <filesystem>
#include <functional>
#include <map>
#include <nlohmann/json.hpp>
#include <set>
#include <thread>

#include <zlib.h>

#include "cli_test_util.hpp"

namespace fs = std::filesystem;
using namespace tvray::test;

namespace {

// The frames of a folder, by name.
std::map<std::string, std::string> frames_in(const std::string& dir) {
  std::map<std::string, std::string> out;
  for (const auto& e : fs::directory_iterator(dir))
    if (e.path().extension() == ".raw") out[e.path().filename().string()] = slurp(e.path().string());
  return out;
}

std::vector<nlohmann::json> records_of(const std::string& path) {
  std::vector<nlohmann::json> out;
  std::istringstream in(slurp(path));
  std::string line;
  while (std::getline(in, line)) out.push_back(nlohmann::json::parse(line));
  return out;
}

const std::string& blob_series() {  // 12 steps of moving, growing blobs, one file per step
  static const std::string pattern = [] {
    const std::string p = tmp("blobs_%d.raw");
    const Run r = run_tvray("generate blobs --dims 24,24,24 --steps 12 --seed 3 --out " + p);
    INFO(r.err);
    REQUIRE(r.status == 0);
    return p;
  }();
  return pattern;
}

std::string render_args(const std::string& series, const std::string& dir, const std::string& extra) {
  return "render " + series + " --time 0:11 --structure kdtree --update auto --size 40x40 --no-progress --out " + dir +
         "/f_####.raw --stats " + dir + ".jsonl " + extra;
}

// The frames one process renders into a fresh `dir` with `args(dir, "")`.
std::map<std::string, std::string> single_process_frames(
    const std::string& dir, const std::function<std::string(const std::string&, const std::string&)>& args) {
  fs::remove_all(dir);
  fs::remove(dir + ".jsonl");
  const Run r = run_tvray(args(dir, ""));
  INFO(r.err);
  REQUIRE(r.status == 0);
  return frames_in(dir);
}

const std::map<std::string, std::string>& single_frames() {
  static const std::map<std::string, std::string> frames = single_process_frames(
      tmp("single"), [](const std::string& dir, const std::string& extra) { return render_args(blob_series(), dir, extra); });
  return frames;
}

// `data` as one gzip member.
std::string gzip(const std::string& data) {
  z_stream zs{};
  REQUIRE(deflateInit2(&zs, Z_BEST_SPEED, Z_DEFLATED, 15 + 16, 8, Z_DEFAULT_STRATEGY) == Z_OK);
  std::string out(deflateBound(&zs, uLong(data.size())) + 64, '\0');
  zs.next_in = reinterpret_cast<Bytef*>(const_cast<char*>(data.data()));
  zs.avail_in = uInt(data.size());
  zs.next_out = reinterpret_cast<Bytef*>(out.data());
  zs.avail_out = uInt(out.size());
  REQUIRE(deflate(&zs, Z_FINISH) == Z_STREAM_END);
  out.resize(zs.total_out);
  deflateEnd(&zs);
  return out;
}

#ifdef TVRAY_TEST_WITH_MPI
// Open MPI refuses root without these; CI runs as root.
const std::string kMpiEnv = "OMPI_ALLOW_RUN_AS_ROOT=1 OMPI_ALLOW_RUN_AS_ROOT_CONFIRM=1";

// The tvray processes below `parent` (its mpirun's ranks), by MPI rank.
std::map<int, long> rank_pids(long parent) {
  std::map<long, long> ppid;
  std::map<long, std::string> comm;
  for (const auto& e : fs::directory_iterator("/proc")) {
    const std::string name = e.path().filename().string();
    if (name.find_first_not_of("0123456789") != std::string::npos) continue;
    std::istringstream st(slurp(e.path().string() + "/stat"));
    long pid = 0, pp = 0;
    std::string c, state;
    if (!(st >> pid >> c >> state >> pp)) continue;
    ppid[pid] = pp;
    comm[pid] = c;
  }
  std::map<int, long> out;
  for (const auto& [pid, pp] : ppid) {
    long up = pp;
    for (int hops = 0; hops < 4 && up > 1 && up != parent; ++hops) up = ppid.count(up) ? ppid[up] : 0;
    if (up != parent || comm[pid] != "(tvray)") continue;
    const std::string env = slurp("/proc/" + std::to_string(pid) + "/environ");
    const std::string key = std::string("OMPI_COMM_WORLD_RANK=");
    const size_t at = env.find(key);
    if (at != std::string::npos) out[std::atoi(env.c_str() + at + key.size())] = pid;
  }
  return out;
}
#endif

}  // namespace

#ifndef TVRAY_TEST_WITH_MPI

TEST_CASE("--ranks without MPI: a one-line error", "[ranks]") {
  const Run r = run_tvray(render_args(blob_series(), tmp("no_mpi"), "--ranks 2"));
  require_one_line_error(r, "built without MPI");
}

#else

TEST_CASE("2 and 3 ranks render the frames of one process, each step once, stats merged in step order", "[ranks]") {
  const auto& reference = single_frames();
  REQUIRE(reference.size() == 12);
  struct Case {
    std::string name, how;
  };
  for (const Case& c : {Case{"ranks2", "--ranks 2"}, Case{"ranks3", "--ranks 3"}, Case{"mpirun2", "mpirun"}}) {
    INFO(c.name);
    const std::string dir = tmp(c.name);
    fs::remove_all(dir);
    fs::remove(dir + ".jsonl");
    Run r;
    if (c.how == "mpirun") {  // the first form: mpirun starts the ranks
      const std::string cmd = kMpiEnv + " mpirun -n 2 --oversubscribe --bind-to none " + std::string(TVRAY_BINARY) +
                              " " + render_args(blob_series(), dir, "") + " >" + tmp("mpirun_out.txt") + " 2>" +
                              tmp("mpirun_err.txt") + " </dev/null";
      r.status = status_of(std::system(cmd.c_str()));
      r.err = slurp(tmp("mpirun_err.txt"));
    } else {
      r = run_tvray(render_args(blob_series(), dir, c.how), kMpiEnv);
    }
    INFO(r.err);
    REQUIRE(r.status == 0);
    const int ranks = c.name == "ranks3" ? 3 : 2;
    CHECK(r.err.find("tvray: " + std::to_string(ranks) + " ranks over 12 step(s), split by ") != std::string::npos);
    CHECK(r.err.find("12 image(s) written") != std::string::npos);
    CHECK(frames_in(dir) == reference);
    // Stats: one record per step, in step order, each rank a contiguous run of steps.
    const std::vector<nlohmann::json> recs = records_of(dir + ".jsonl");
    REQUIRE(recs.size() == 12);
    std::set<int> ranks_seen;
    int last_rank = -1;
    for (size_t i = 0; i < recs.size(); ++i) {
      CHECK(recs[i].at("step") == int(i));
      const int rank = recs[i].at("rank");
      CHECK(rank >= last_rank);  // contiguous ranges in rank order
      last_rank = rank;
      ranks_seen.insert(rank);
      CHECK(recs[i].at("occupied_cells").get<long>() > 0);
    }
    CHECK(ranks_seen.size() == size_t(ranks));
    CHECK(!fs::exists(dir + ".jsonl.rank-0"));  // the parts are merged away
    CHECK(!fs::exists(dir + ".jsonl.rank-1"));
    // A rerun keeps every frame and renders nothing.
    const Run again = run_tvray(render_args(blob_series(), dir, c.how == "mpirun" ? "--ranks 2" : c.how), kMpiEnv);
    INFO(again.err);
    CHECK(again.status == 0);
    CHECK(again.err.find("0 image(s) written, 12 kept") != std::string::npos);
    CHECK(records_of(dir + ".jsonl").size() == 12);
  }
}

TEST_CASE("a failing rank ends the run naming the rank and the step; frames stay whole; a rerun completes",
          "[ranks]") {
  // The blobs as gzip NRRD files, one per step: a cut gzip stream fails only
  // when its step is read, in the rank that renders it (step 9: the second
  // rank's range of 6 + 6).
  blob_series();
  std::vector<std::string> streams;
  for (int i = 0; i < 12; ++i) {
    const std::string header = "NRRD0004\ntype: uint8\ndimension: 3\nsizes: 24 24 24\nencoding: gzip\n\n";
    streams.push_back(header + gzip(slurp(tmp("blobs_" + std::to_string(i) + ".raw"))));
    std::ofstream(tmp("nrrd_" + std::to_string(i) + ".nrrd"), std::ios::binary) << streams.back();
  }
  const std::string series = tmp("nrrd_%d.nrrd");
  const auto args = [&](const std::string& dir, const std::string& extra) {
    return "render " + series + " --time 0:11 --range 0:255 --structure kdtree --size 40x40 --no-progress --out " +
           dir + "/f_####.raw --stats " + dir + ".jsonl " + extra;
  };
  const auto reference = single_process_frames(tmp("nrrd_single"), args);
  REQUIRE(reference.size() == 12);

  const std::string broken = tmp("nrrd_9.nrrd");
  std::ofstream(broken, std::ios::binary | std::ios::trunc) << streams[9].substr(0, streams[9].size() - 200);
  const std::string dir = tmp("failing");
  fs::remove_all(dir);
  fs::remove(dir + ".jsonl");
  const Run r = run_tvray(args(dir, "--ranks 2"), kMpiEnv);
  INFO(r.err);
  CHECK(r.status != 0);
  CHECK(r.err.find("tvray: rank 1: step 9: ") != std::string::npos);
  CHECK(r.err.find("nrrd_9.nrrd") != std::string::npos);
  CHECK(r.err.find("the 2-rank run failed") != std::string::npos);
  const auto partial = frames_in(dir);
  for (const auto& [name, bytes] : partial) {
    INFO(name);
    CHECK(bytes == reference.at(name));  // a frame that exists is whole
  }
  CHECK(partial.count("f_0009.raw") == 0);
  // Mended, the rerun renders the rest.
  std::ofstream(broken, std::ios::binary | std::ios::trunc) << streams[9];
  const Run again = run_tvray(args(dir, "--ranks 2"), kMpiEnv);
  INFO(again.err);
  REQUIRE(again.status == 0);
  CHECK(frames_in(dir) == reference);
}

TEST_CASE("a rank killed mid-run: non-zero exit naming it, whole frames only, and a rerun completes", "[ranks]") {
  // 60 steps of 48^3 at 128^2, so the run lasts long enough to be killed in the middle.
  const std::string series = tmp("long_%d.raw");
  {
    const Run g = run_tvray("generate blobs --dims 48,48,48 --steps 60 --seed 4 --out " + series);
    INFO(g.err);
    REQUIRE(g.status == 0);
  }
  const auto args = [&](const std::string& dir, const std::string& extra) {
    return "render " + series + " --time 0:59 --size 128x128 --no-progress --out " + dir + "/f_####.raw --stats " +
           dir + ".jsonl " + extra;
  };
  const auto reference = single_process_frames(tmp("long_single"), args);
  REQUIRE(reference.size() == 60);

  const std::string dir = tmp("killed");
  fs::remove_all(dir);
  fs::remove(dir + ".jsonl");
  std::vector<std::string> argv = {"render", series, "--time", "0:59", "--size", "128x128", "--no-progress",
                                   "--out", dir + "/f_####.raw", "--stats", dir + ".jsonl", "--ranks", "2"};
  ::setenv("OMPI_ALLOW_RUN_AS_ROOT", "1", 1);
  ::setenv("OMPI_ALLOW_RUN_AS_ROOT_CONFIRM", "1", 1);
  Child child(argv, tmp("killed_log.txt"));
  // Rank 1 renders steps 30..59: kill it once it has written a few of them.
  const auto started = std::chrono::steady_clock::now();
  while (!child.done() && !fs::exists(dir + "/f_0032.raw")) {
    REQUIRE(std::chrono::steady_clock::now() - started < std::chrono::seconds(120));
    std::this_thread::sleep_for(std::chrono::milliseconds(2));
  }
  REQUIRE(!child.done());
  const std::map<int, long> ranks = rank_pids(child.pid());
  REQUIRE(ranks.count(1) == 1);
  ::kill(pid_t(ranks.at(1)), SIGKILL);
  const int status = child.wait();
  const std::string log = child.output();
  INFO(log);
  CHECK(status != 0);
  CHECK(log.find("rank 1") != std::string::npos);  // mpirun names the killed rank
  CHECK(log.find("the 2-rank run failed") != std::string::npos);
  const auto partial = frames_in(dir);
  CHECK(partial.size() < 60);
  for (const auto& [name, bytes] : partial) {
    INFO(name);
    CHECK(bytes == reference.at(name));
  }
  Child rerun(argv, tmp("killed_rerun_log.txt"));
  const int again = rerun.wait();
  INFO(rerun.output());
  REQUIRE(again == 0);
  CHECK(frames_in(dir) == reference);
  // Every step has at most one record (a frame written just before the kill may have lost its record).
  std::set<int> steps;
  for (const nlohmann::json& rec : records_of(dir + ".jsonl")) CHECK(steps.insert(rec.at("step").get<int>()).second);
  CHECK(steps.size() >= partial.size());
}

#endif
