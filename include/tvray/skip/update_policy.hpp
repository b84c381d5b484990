#pragma once
// How a skipping structure follows a series from one time step to the next
// (thesis 4.4, 4.4.1; `--update`). Only the kd-tree adapts; every other
// structure is rebuilt per step whatever the mode (rebuild and auto mean the
// same for them).
#include <cstdint>
#include <string>

namespace tvray {

enum class UpdateMode {
  Rebuild,  // build anew every step
  Adapt,    // thesis 4.4: the old tree adapted (skips what appears in old EMPTY leaves)
  Local,    // + local rebuild of too-big not-really-FULL nodes (4.4.1; the same flaw)
  Safe,     // + every old EMPTY leaf checked against the new summed table: never skips data
  Auto,     // safe while the tree's quality stays within auto_bound of the last build, else rebuild
  Window    // one tree over the union of `window` steps' occupancy, rebuilt every `window` steps
};

struct UpdatePolicy {
  UpdateMode mode = UpdateMode::Rebuild;
  int window = 4;                  // window:K
  int adapt_range = 4;             // compute_newSplit's slabs each side of the old plane
  uint32_t local_min_cells = 2;    // a not-really-FULL node of this many cells or more is rebuilt locally (2: all)
  // auto: rebuild when the adapted tree's cells sampled per occupied cell
  // (KdTreeStats::filled_per_occupied) exceed the last build's by this factor.
  double auto_bound = 1.25;
  std::string name() const;  // "rebuild", "adapt", "local", "safe", "auto", "window:4"
  // Every step rebuilds and nothing of the previous step is read.
  bool rebuilds() const { return mode == UpdateMode::Rebuild; }
};

// "rebuild", "adapt", "local", "safe", "auto" or "window:K" (K >= 1); throws
// tvray::Error naming the accepted values.
UpdatePolicy parse_update(const std::string& name, const std::string& what = "update policy");  // errors name `what`

}  // namespace tvray
