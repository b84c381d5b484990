// The house's layering rule (host/README.md), checked on the source tree:
// a file includes no file of a higher stage (base -> device -> volume ->
// skip -> render -> pipeline -> tools -> ranks -> cli), and a public header
// (include/tvray) includes neither a private host header nor a kernel header.
#include <catch2/catch.hpp>

#include <filesystem>
#include <fstream>
#include <map>
#include <regex>
#include <string>
#include <vector>

namespace fs = std::filesystem;

namespace {

const fs::path kRoot = fs::path(TVRAY_SOURCE_KERNEL_DIR).parent_path();

// The stage of a file, by its path relative to the source root; -1 for
// files outside the layered tree.
int stage_of(const std::string& path) {
  static const std::vector<std::pair<std::string, int>> stages = {
      {"kernels/", 0},           {"include/tvray/base/", 0},  {"host/base/", 0},
      {"include/tvray/device/", 1}, {"host/device/", 1},     {"include/tvray/volume/", 2},
      {"host/volume/", 2},       {"include/tvray/skip/", 3},  {"host/skip/", 3},
      {"include/tvray/render/", 4}, {"host/render/", 4},     {"include/tvray/pipeline.hpp", 5},
      {"host/pipeline/", 5},     {"include/tvray/tools/", 6}, {"include/tvray/io/", 6},
      {"host/generate/", 6},     {"host/bench/", 6},          {"host/io/", 6},
      {"host/ranks/", 7},        {"host/cli/", 8}};
  for (const auto& [prefix, stage] : stages)
    if (path.rfind(prefix, 0) == 0) return stage;
  return -1;
}

// The project headers `file` includes, as paths relative to the source root.
std::vector<std::string> includes_of(const fs::path& file) {
  static const std::regex include_line(R"(^\s*#\s*include\s+"([^"]+)\")");
  std::vector<std::string> out;
  std::ifstream in(file);
  std::string line;
  while (std::getline(in, line)) {
    std::smatch m;
    if (!std::regex_search(line, m, include_line)) continue;
    std::string target = m[1];
    if (target.rfind("tvray/", 0) == 0) target = "include/" + target;
    else if (target.find('/') == std::string::npos) target = fs::relative(file.parent_path() / target, kRoot).string();
    out.push_back(target);
  }
  return out;
}

}  // namespace

TEST_CASE("no file includes one of a higher stage; public headers include only public headers", "[layers]") {
  size_t files = 0, edges = 0;
  for (const char* top : {"include", "host", "kernels"}) {
    for (const auto& entry : fs::recursive_directory_iterator(kRoot / top)) {
      const std::string ext = entry.path().extension().string();
      if (!entry.is_regular_file() || (ext != ".cpp" && ext != ".hpp" && ext != ".h" && ext != ".cl")) continue;
      const std::string rel = fs::relative(entry.path(), kRoot).string();
      const int stage = stage_of(rel);
      INFO(rel);
      REQUIRE(stage >= 0);  // every source file lies in a stage's folder
      ++files;
      for (const std::string& target : includes_of(entry.path())) {
        INFO("includes " << target);
        CHECK(fs::exists(kRoot / target));
        const int target_stage = stage_of(target);
        CHECK(target_stage >= 0);
        CHECK(target_stage <= stage);
        if (rel.rfind("include/", 0) == 0) CHECK(target.rfind("include/", 0) == 0);
        ++edges;
      }
    }
  }
  CHECK(files > 100);
  CHECK(edges > 300);
}
