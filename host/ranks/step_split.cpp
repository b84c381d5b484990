#include "tvray/tools/step_split.hpp"

#include <algorithm>
#include <cmath>
#include <fstream>
#include <map>
#include <nlohmann/json.hpp>

#include "tvray/base/error.hpp"

namespace tvray {

namespace {

// Whether `costs` fit in `parts` contiguous ranges of at most `limit` each.
bool fits(const std::vector<double>& costs, int parts, double limit) {
  int used = 1;
  double sum = 0;
  for (double c : costs) {
    if (c > limit) return false;
    if (sum + c > limit) {
      if (++used > parts) return false;
      sum = 0;
    }
    sum += c;
  }
  return true;
}

}  // namespace

std::vector<StepRange> split_steps(const std::vector<double>& costs_in, int parts) {
  if (parts < 1) throw Error("split_steps: parts must be at least 1, got " + std::to_string(parts));
  for (double c : costs_in)
    if (!std::isfinite(c) || c < 0) throw Error("split_steps: a step's cost must be finite and >= 0");
  const size_t n = costs_in.size();
  std::vector<double> costs = costs_in;
  double total = 0;
  for (double c : costs) total += c;
  if (total <= 0) std::fill(costs.begin(), costs.end(), 1.0), total = double(n);

  // The smallest largest-range cost that fits: a bisection over the limit.
  double lo = 0, hi = total;
  for (double c : costs) lo = std::max(lo, c);
  for (int it = 0; it < 100 && hi - lo > 1e-12 * std::max(1.0, total); ++it) {
    const double mid = 0.5 * (lo + hi);
    (fits(costs, parts, mid) ? hi : lo) = mid;
  }
  // Greedy ranges under the limit; `balanced` also ends a range once its
  // next step would end past an even share of what is left (the midpoint
  // rule), so equal steps split into ranges that differ by one step at most.
  const auto cut = [&](bool balanced) {
    std::vector<StepRange> ranges;
    double left = total;
    size_t i = 0;
    for (int p = 0; p < parts; ++p) {
      StepRange r;
      r.begin = i;
      const size_t later = size_t(parts - p - 1);  // ranges after this one
      const double share = left / double(parts - p);
      double sum = 0;
      if (p == parts - 1) {
        i = n;
      } else {
        while (i < n) {
          if (i > r.begin && (n - i <= later || sum + costs[i] > hi || (balanced && sum + 0.5 * costs[i] > share)))
            break;
          sum += costs[i++];
        }
      }
      r.end = i;
      left -= sum;
      ranges.push_back(r);
    }
    return ranges;
  };
  const auto largest = [&](const std::vector<StepRange>& ranges) {
    double worst = 0;
    for (const StepRange& r : ranges) {
      double sum = 0;
      for (size_t i = r.begin; i < r.end; ++i) sum += costs[i];
      worst = std::max(worst, sum);
    }
    return worst;
  };
  std::vector<StepRange> ranges = cut(true);
  if (largest(ranges) > hi) ranges = cut(false);  // the greedy cut always fits
  return ranges;
}

std::vector<double> predicted_step_costs(const std::vector<int>& steps, const std::string& stats_path,
                                         std::string* basis) {
  std::vector<double> costs(steps.size(), 1.0);
  if (basis) *basis = "step count";
  std::ifstream in(stats_path);
  if (!in || steps.empty()) return costs;
  std::map<int, double> occupied;  // the last record of a step wins
  std::string line;
  while (std::getline(in, line)) {
    const nlohmann::json rec = nlohmann::json::parse(line, nullptr, false);
    if (rec.is_discarded() || !rec.is_object() || !rec.contains("step") || !rec.contains("occupied_cells")) continue;
    if (!rec["step"].is_number_integer() || !rec["occupied_cells"].is_number()) continue;
    occupied[rec["step"].get<int>()] = rec["occupied_cells"].get<double>();
  }
  std::vector<double> known(steps.size());
  double sum = 0;
  for (size_t i = 0; i < steps.size(); ++i) {
    const auto it = occupied.find(steps[i]);
    if (it == occupied.end() || !std::isfinite(it->second) || it->second < 0) return costs;
    known[i] = it->second;
    sum += it->second;
  }
  // A step costs its read and upload even when nothing in it shows.
  const double fixed = std::max(sum / double(steps.size()), 1.0);
  for (size_t i = 0; i < steps.size(); ++i) costs[i] = known[i] + fixed;
  if (basis) *basis = "occupied cells";
  return costs;
}

}  // namespace tvray
