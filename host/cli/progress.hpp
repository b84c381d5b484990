#pragma once
// The progress bar of `tvray render` on stderr (only when it is a terminal).
#include <unistd.h>

#include <chrono>
#include <cstdio>
#include <string>

namespace tvray {

class Progress {
 public:
  Progress(int total, bool enabled) : total_(total), enabled_(enabled && isatty(2)) {}
  void update(int done, const std::string& what) {
    if (!enabled_) return;
    const double elapsed = seconds();
    // No estimate before the first frame is done: "--", not a made-up 0.0 s.
    char eta[16] = "  --  ";
    if (done > 0) std::snprintf(eta, sizeof eta, "%5.1fs", elapsed / done * (total_ - done));
    const int width = 30, filled = total_ > 0 ? width * done / total_ : width;
    std::fprintf(stderr, "\r[%.*s%*s] %d/%d  %5.1fs  ETA %s  %-30.30s", filled, "##############################",
                 width - filled, "", done, total_, elapsed, eta, what.c_str());
    std::fflush(stderr);
  }
  void finish() {
    if (enabled_) std::fprintf(stderr, "\n");
  }

 private:
  double seconds() const {
    return std::chrono::duration<double>(std::chrono::steady_clock::now() - start_).count();
  }
  int total_;
  bool enabled_;
  std::chrono::steady_clock::time_point start_ = std::chrono::steady_clock::now();
};

}  // namespace tvray
