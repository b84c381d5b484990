// `tvray bench SERIES --ranks 1,2,4`: the wall time of rendering the whole
// series with each rank count (`tvray render --ranks N`, one process for 1),
// medians of --repeat runs after one warm-up run, and the parallel efficiency T(b) b / (N T(N))
// against the smallest count b.
#include <unistd.h>

#include <algorithm>
#include <chrono>
#include <cstdio>
#include <filesystem>
#include <fstream>

#include "host/bench/bench_util.hpp"
#include "host/cli/bench/bench_runs.hpp"
#include "host/ranks/rank_launch.hpp"
#include "tvray/base/error.hpp"

namespace tvray {


nlohmann::json run_ranks_bench(const std::vector<std::string>& render_args, const std::vector<int>& ranks, int repeat) {
  if (ranks.empty()) throw Error("bench --ranks: give one or more rank counts, e.g. 1,2,4");
  for (int n : ranks)
    if (n < 1) throw Error("bench --ranks: rank counts must be >= 1");
  if (repeat < 1) throw Error("bench: --repeat must be >= 1");
  const std::filesystem::path dir =
      std::filesystem::temp_directory_path() / ("tvray-ranks-bench-" + std::to_string(::getpid()));
  nlohmann::json results = nlohmann::json::array();
  std::printf("%6s %10s %10s %11s\n", "ranks", "wall_s", "steps/s", "efficiency");
  double base_s = 0;
  int base_ranks = 0;
  long steps = 0;
  std::vector<int> order = ranks;
  std::sort(order.begin(), order.end());
  for (int n : order) {
    std::vector<double> walls;
    for (int r = -1; r < repeat; ++r) {  // run -1 is the warm-up: each rank's kernel cache fills in it
      std::filesystem::remove_all(dir);
      std::vector<std::string> args = render_args;
      for (const char* a : {"--force", "--no-progress"}) args.push_back(a);
      args.insert(args.end(), {"--out", (dir / "f_####.raw").string(), "--stats", (dir / "stats.jsonl").string()});
      if (n > 1) args.insert(args.end(), {"--ranks", std::to_string(n)});
      const auto t0 = std::chrono::steady_clock::now();
      args.insert(args.begin(), self_path("bench --ranks"));
      const int status = run_program(args, "bench --ranks");
      if (r >= 0) walls.push_back(std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count());
      if (status != 0) {
        std::filesystem::remove_all(dir);
        throw Error("bench --ranks: the render with " + std::to_string(n) + " rank(s) failed (exit status " +
                    std::to_string(status) + ")");
      }
      std::ifstream in(dir / "stats.jsonl");
      steps = 0;
      for (std::string line; std::getline(in, line);) ++steps;
    }
    const double wall = median(walls);
    if (base_ranks == 0) base_s = wall, base_ranks = n;
    const double eff = base_s * base_ranks / (n * wall);
    std::printf("%6d %10.3f %10.3f %11.3f\n", n, wall, steps / wall, eff);
    std::fflush(stdout);
    results.push_back({{"ranks", n}, {"wall_s", walls}, {"median_wall_s", wall}, {"steps", steps},
                       {"efficiency", eff}});
  }
  std::filesystem::remove_all(dir);
  return {{"render_args", render_args}, {"repeat", repeat}, {"efficiency_base_ranks", base_ranks},
          {"host_cpus", long(::sysconf(_SC_NPROCESSORS_ONLN))}, {"results", results}};
}

}  // namespace tvray
