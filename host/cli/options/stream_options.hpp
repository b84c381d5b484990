#pragma once
// How a series streams through the step pipeline (host/cli/options/stream_options.cpp):
// the read-ahead and its host-memory budget, the reads in flight, residency
// on the device, and the frame writer's threads.
#include <CLI/CLI.hpp>

#include <string>

#include "tvray/pipeline.hpp"

namespace tvray {

struct StreamOptions {
  int prefetch_depth = 4;
  double prefetch_mb = -1;  // -1: a quarter of the host memory available now
  int read_threads = 0;     // 0: one per hardware thread, at most 16
  std::string resident = "auto";
  int writers = 2;          // frame writer threads (0: write on the render thread)
  void add(CLI::App* cmd, bool writer_flags = true);
  // Validated; throws tvray::Error naming the flag.
  void apply(PipelineOptions& po) const;
};

// The host memory available now (MemAvailable of /proc/meminfo), 0 where unknown.
uint64_t available_host_memory();

}  // namespace tvray
