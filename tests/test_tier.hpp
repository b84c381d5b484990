#pragma once
// The suite's two tiers. The fast tier (scripts/test.sh, the default) checks
// every exactness claim on fewer, well-chosen cameras and steps; the full
// tier (scripts/test.sh --full, CI's .ci/run) on the exhaustive sets. The
// tier comes from $TVRAY_TEST_TIER ("full"; anything else is fast).
#include <cstdlib>
#include <cstring>
#include <vector>

namespace tvray::test {

inline bool full_tier() {
  const char* tier = std::getenv("TVRAY_TEST_TIER");
  return tier && std::strcmp(tier, "full") == 0;
}

// `full` in the full tier, `fast` in the fast one.
inline int tier_count(int fast, int full) { return full_tier() ? full : fast; }

// The fast tier's subset of an ordered list of cases (hard_cameras: per
// axis three orthographic scales and a perspective view, then diagonal
// pairs, cameras inside, grazing ones, random orbits): every k-th, k odd so
// that it walks through every kind of a block of 2 or 4, with about `fast`
// left. The full tier keeps all.
template <class T>
std::vector<T> tier_subset(const std::vector<T>& all, size_t fast) {
  if (full_tier() || fast == 0 || all.size() <= fast) return all;
  const size_t k = ((all.size() + fast - 1) / fast) | 1;
  std::vector<T> out;
  for (size_t i = 0; i < all.size(); i += k) out.push_back(all[i]);
  return out;
}

}  // namespace tvray::test
