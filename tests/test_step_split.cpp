// Splitting a series over ranks: contiguous ranges that cover every step
// once, balanced by cost, and the cost prediction from a previous run's stats.
#include <catch2/catch.hpp>

#include <filesystem>
#include <fstream>
#include <numeric>
#include <random>

#include "tvray/base/error.hpp"
#include "tvray/tools/step_split.hpp"

using namespace tvray;

namespace {

double range_cost(const std::vector<double>& c, const StepRange& r) {
  return std::accumulate(c.begin() + long(r.begin), c.begin() + long(r.end), 0.0);
}

// The best largest-range cost over every way to cut `c` into `parts`
// contiguous ranges (exhaustive; small inputs only).
double best_max(const std::vector<double>& c, size_t from, int parts) {
  if (parts == 1) return std::accumulate(c.begin() + long(from), c.end(), 0.0);
  double best = std::accumulate(c.begin() + long(from), c.end(), 0.0);  // this range takes all, the rest are empty
  double sum = 0;
  for (size_t end = from; end <= c.size(); ++end) {
    if (end > from) sum += c[end - 1];
    best = std::min(best, std::max(sum, best_max(c, end, parts - 1)));
  }
  return best;
}

void check_cover(const std::vector<StepRange>& ranges, size_t n, int parts) {
  REQUIRE(ranges.size() == size_t(parts));
  CHECK(ranges.front().begin == 0);
  CHECK(ranges.back().end == n);
  for (size_t p = 1; p < ranges.size(); ++p) CHECK(ranges[p].begin == ranges[p - 1].end);
  for (const StepRange& r : ranges) {
    CHECK(r.begin <= r.end);
    if (n >= size_t(parts)) CHECK(r.size() >= 1);  // no idle rank while steps remain
  }
}

}  // namespace

TEST_CASE("equal steps split into ranges that differ by at most one step", "[split]") {
  for (int parts = 1; parts <= 9; ++parts)
    for (size_t n = 0; n <= 40; ++n) {
      INFO(n << " steps over " << parts);
      const std::vector<StepRange> r = split_steps(std::vector<double>(n, 1.0), parts);
      check_cover(r, n, parts);
      size_t lo = n, hi = 0;
      for (const StepRange& x : r) lo = std::min(lo, x.size()), hi = std::max(hi, x.size());
      CHECK(hi == (n + size_t(parts) - 1) / size_t(parts));  // the largest range is as small as it can be
      if (n >= size_t(parts)) CHECK(hi - lo <= 1);
    }
}

TEST_CASE("weighted steps: ranges cover every step once and the largest cost is optimal", "[split]") {
  std::mt19937 rng(Catch::rngSeed());
  std::uniform_real_distribution<double> cost(0.0, 10.0);
  for (int trial = 0; trial < 300; ++trial) {
    const size_t n = size_t(rng() % 13);
    const int parts = 1 + int(rng() % 5);
    std::vector<double> c(n);
    for (double& x : c) x = trial % 7 == 0 ? 0.0 : (rng() % 4 == 0 ? 50 * cost(rng) : cost(rng));
    INFO("trial " << trial << ": " << n << " steps over " << parts);
    const std::vector<StepRange> r = split_steps(c, parts);
    check_cover(r, n, parts);
    const bool all_zero = std::all_of(c.begin(), c.end(), [](double x) { return x == 0; });
    const std::vector<double> eff = all_zero ? std::vector<double>(n, 1.0) : c;
    double worst = 0;
    for (const StepRange& x : r) worst = std::max(worst, range_cost(eff, x));
    CHECK(worst <= best_max(eff, 0, parts) * (1 + 1e-9) + 1e-12);
  }
}

TEST_CASE("one expensive step gets a range of its own", "[split]") {
  const std::vector<StepRange> r = split_steps({1, 1, 1, 30, 1, 1, 1, 1}, 3);
  check_cover(r, 8, 3);
  bool alone = false;
  for (const StepRange& x : r) alone = alone || (x.begin == 3 && x.end == 4);
  CHECK(alone);
}

TEST_CASE("bad costs and part counts are refused", "[split]") {
  CHECK_THROWS_AS(split_steps({1, 2}, 0), Error);
  CHECK_THROWS_AS(split_steps({1, -1}, 2), Error);
  CHECK_THROWS_AS(split_steps({1, std::nan("")}, 2), Error);
}

TEST_CASE("costs come from a previous run's occupied cells only when every step has one", "[split]") {
  const std::string path = std::string(TVRAY_TEST_TMP) + "/prior_stats.jsonl";
  {
    std::ofstream f(path, std::ios::trunc);
    f << "{\"step\":0,\"occupied_cells\":100}\n"
      << "{\"step\":1,\"occupied_cells\":300}\n"
      << "not json\n"
      << "{\"step\":2,\"occupied_cells\":200}\n"
      << "{\"step\":2,\"occupied_cells\":500}\n"  // a later run's record wins
      << "{\"step\":3}\n";
  }
  std::string basis;
  const std::vector<double> c = predicted_step_costs({0, 1, 2}, path, &basis);
  CHECK(basis == "occupied cells");
  const double fixed = (100 + 300 + 500) / 3.0;
  REQUIRE(c.size() == 3);
  CHECK(c[0] == Approx(100 + fixed));
  CHECK(c[1] == Approx(300 + fixed));
  CHECK(c[2] == Approx(500 + fixed));
  CHECK(predicted_step_costs({0, 3}, path, &basis) == std::vector<double>{1, 1});  // step 3 has no count
  CHECK(basis == "step count");
  CHECK(predicted_step_costs({0, 1}, path + ".missing", &basis) == std::vector<double>{1, 1});
  CHECK(basis == "step count");
}
