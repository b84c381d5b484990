#include "host/cli/options/stream_options.hpp"

#include <fstream>

#include "host/base/name_table.hpp"
#include "tvray/base/error.hpp"

namespace tvray {

uint64_t available_host_memory() {
  std::ifstream meminfo("/proc/meminfo");
  std::string key;
  uint64_t kib = 0;
  std::string unit;
  while (meminfo >> key >> kib >> unit)
    if (key == "MemAvailable:") return kib * 1024;
  return 0;
}

void StreamOptions::add(CLI::App* cmd, bool writer_flags) {
  cmd->add_option("--prefetch-depth", prefetch_depth, "Steps read ahead of the one rendering (0: none)")
      ->capture_default_str()
      ->check(CLI::Range(0, 256));
  cmd->add_option("--prefetch-mb", prefetch_mb,
                  "Host memory the read-ahead may hold, in MB (default: a quarter of the memory available now; "
                  "at least one step is read ahead)");
  cmd->add_option("--read-threads", read_threads, "Reads in flight per step (0: one per hardware thread, at most 16)")
      ->capture_default_str()
      ->check(CLI::Range(0, 256));
  cmd->add_option("--resident", resident,
                  "Keep the steps on the device: auto (when a step comes back, e.g. --loop, and all fit in 80 % of "
                  "the device memory) | on | off")
      ->capture_default_str();
  if (writer_flags)
    cmd->add_option("--writers", writers, "Threads that encode and write frames beside the render (0: none)")
        ->capture_default_str()
        ->check(CLI::Range(0, 64));
}

void StreamOptions::apply(PipelineOptions& po) const {
  using R = PipelineOptions::Residency;
  static const NameTable<R> kResidency[] = {{R::Auto, "auto"}, {R::On, "on"}, {R::Off, "off"}};
  po.resident = parse_name(kResidency, resident, "--resident");
  if (prefetch_mb != -1 && !(prefetch_mb >= 0)) throw Error("--prefetch-mb: expected a size in MB >= 0");
  po.prefetch = prefetch_depth > 0;
  po.prefetch_depth = std::max(prefetch_depth, 1);
  po.prefetch_bytes = prefetch_mb >= 0 ? uint64_t(prefetch_mb * 1e6) : available_host_memory() / 4;
  po.read.threads = read_threads;
}

}  // namespace tvray
