// Splitting a series' steps over ranks: contiguous ranges, balanced by a
// predicted cost per step, so that each rank keeps its own chain of
// structures from step to step (adaptation needs the previous step).
#pragma once

#include <cstddef>
#include <string>
#include <vector>

namespace tvray {

struct StepRange {
  size_t begin = 0, end = 0;  // [begin, end) into the list of steps to render
  size_t size() const { return end - begin; }
};

// `parts` contiguous ranges that cover [0, costs.size()) in order, each step
// once. Boundaries minimise the largest range's cost (the run's wall time
// when cost is time); ranges are non-empty while there are at least `parts`
// steps. Costs must be finite and >= 0; all zero counts as all equal.
std::vector<StepRange> split_steps(const std::vector<double>& costs, int parts);

// The predicted cost of each step in `steps`: the occupied emptiness cells
// that a previous run's stats file (JSON lines with "step" and
// "occupied_cells") recorded for it, plus one mean step's worth of fixed
// cost, where every step has a record; otherwise 1 per step (a step
// count). `basis` says which ("occupied cells" or "step count").
std::vector<double> predicted_step_costs(const std::vector<int>& steps, const std::string& stats_path,
                                         std::string* basis);

}  // namespace tvray
