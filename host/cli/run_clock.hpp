#pragma once
// The clock of the whole run, from the process's own start (the kernel's
// record of it), so start-up counts what a user waits for before main():
// loading the shared libraries takes a few hundred ms with OpenImageIO.
#include <time.h>
#include <unistd.h>

#include <chrono>
#include <fstream>
#include <sstream>
#include <string>

namespace tvray {

namespace detail {

// How long this process has run (ms), from /proc/self/stat's start time;
// 0 where it cannot tell.
inline double process_age_ms() {
  std::ifstream in("/proc/self/stat");
  std::string text((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
  const size_t paren = text.rfind(')');  // the command name may hold spaces
  if (paren == std::string::npos) return 0;
  std::istringstream fields(text.substr(paren + 2));
  std::string field;
  for (int k = 3; k < 22 && fields >> field; ++k) {
  }
  unsigned long long start_ticks = 0;
  if (!(fields >> start_ticks)) return 0;
  timespec boot{};
  if (clock_gettime(CLOCK_BOOTTIME, &boot) != 0) return 0;
  const double now_ms = double(boot.tv_sec) * 1e3 + double(boot.tv_nsec) / 1e6;
  const double age = now_ms - double(start_ticks) * 1e3 / double(sysconf(_SC_CLK_TCK));
  return age > 0 ? age : 0;
}

}  // namespace detail

inline std::chrono::steady_clock::time_point run_start() {
  static const std::chrono::steady_clock::time_point start =
      std::chrono::steady_clock::now() -
      std::chrono::duration_cast<std::chrono::steady_clock::duration>(
          std::chrono::duration<double, std::milli>(detail::process_age_ms()));
  return start;
}

inline double ms_since_run_start() {
  return std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - run_start()).count();
}

}  // namespace tvray
