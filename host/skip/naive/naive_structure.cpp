// The naive renderer as a structure: nothing to build, nothing skipped.
#include "host/skip/structures.hpp"
#include "kernels/tvray_skip_method.h"

namespace tvray {

namespace {

class NaiveStructure final : public SkipStructure {
 public:
  void build(const EmptinessGrid&, const SkipConfig&) override {}
  SkipView bind(const EmptinessGrid&, const SkipConfig&) const override { return SkipView{}; }
  uint64_t bytes(const EmptinessGrid&, const SkipConfig&) const override { return 0; }
  void report(const EmptinessGrid&, BuildReport&) const override {}
};

}  // namespace

const StructureInfo kNaiveInfo = {Structure::Naive, "naive", {{Traversal::None, TVRAY_SKIP_NONE}}, structure_key,
                                  [](ClContext&) -> std::unique_ptr<SkipStructure> {
                                    return std::make_unique<NaiveStructure>();
                                  }};

}  // namespace tvray
